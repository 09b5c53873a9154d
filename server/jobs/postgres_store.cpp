// The cluster store on PostgreSQL (libpq): records and the queue in tables (migrations under
// an advisory lock, so replicas starting together apply them once), claims with
// SELECT … FOR UPDATE SKIP LOCKED and a lease in database time, changes to every replica by
// NOTIFY on channel `facet`, and blobs as large objects (streamed in 1 MiB pieces, each blob
// in one transaction) or in a directory every replica mounts.
#include <libpq-fe.h>
#include <libpq/libpq-fs.h>
#include <poll.h>

#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <thread>

#include "server/jobs/store.h"

namespace facet::jobs {

namespace fs = std::filesystem;

namespace {

constexpr const char* kChannel = "facet";
constexpr std::size_t kChunk = std::size_t(1) << 20;

#define MESH_COLUMNS "id, format, sha256, bytes, stats, created_at, source_job, name"
#define JOB_COLUMNS                                                                                                  \
  "id, type, input_mesh, params, status, progress, stage, created_at, started_at, finished_at, error, result_mesh, " \
  "result_report, result_stats, seconds, version, owner, attempts"

// Schema versions, applied in order, each once.
const char* const kMigrations[] = {
    // 1: meshes, blobs (large objects by content hash), jobs with the queue's bookkeeping.
    "CREATE TABLE meshes (id text PRIMARY KEY, format text NOT NULL, sha256 text NOT NULL, bytes bigint NOT NULL,"
    " stats text NOT NULL, created_at text NOT NULL, source_job text NOT NULL DEFAULT '', name text NOT NULL DEFAULT '',"
    " seq bigserial);"
    "CREATE INDEX meshes_sha ON meshes (sha256);"
    "CREATE INDEX meshes_created ON meshes (created_at, seq);"
    "CREATE TABLE blobs (sha256 text PRIMARY KEY, oid oid NOT NULL, bytes bigint NOT NULL,"
    " created timestamptz NOT NULL DEFAULT now());"
    "CREATE TABLE jobs (id text PRIMARY KEY, type text NOT NULL, input_mesh text NOT NULL DEFAULT '', params text NOT NULL,"
    " status text NOT NULL, progress double precision NOT NULL DEFAULT 0, stage text NOT NULL DEFAULT '',"
    " created_at text NOT NULL, started_at text NOT NULL DEFAULT '', finished_at text NOT NULL DEFAULT '',"
    " error text NOT NULL DEFAULT '', result_mesh text NOT NULL DEFAULT '', result_report text NOT NULL DEFAULT '',"
    " result_stats text NOT NULL DEFAULT '', seconds double precision NOT NULL DEFAULT 0, version bigint NOT NULL DEFAULT 1,"
    " owner text NOT NULL DEFAULT '', attempts integer NOT NULL DEFAULT 0, lease_until timestamptz,"
    " cancel_requested boolean NOT NULL DEFAULT false, seq bigserial);"
    "CREATE INDEX jobs_open ON jobs (seq) WHERE status IN ('queued', 'running');"
    "CREATE INDEX jobs_created ON jobs (created_at, seq);"
    "CREATE INDEX jobs_finished ON jobs (finished_at) WHERE status IN ('succeeded', 'failed', 'cancelled');",
};

// SQLSTATEs that mean the server is away (class 08: connection exception; 57P01-57P03:
// shutting down, crashed, starting up), rather than a bad statement.
bool unavailable_state(const char* state) {
  if (!state) return true;
  return std::strncmp(state, "08", 2) == 0 || std::strcmp(state, "57P01") == 0 || std::strcmp(state, "57P02") == 0 ||
         std::strcmp(state, "57P03") == 0;
}

class Result {
 public:
  explicit Result(PGresult* r) : r_(r) {}
  ~Result() { PQclear(r_); }
  Result(Result&& o) noexcept : r_(std::exchange(o.r_, nullptr)) {}
  Result(const Result&) = delete;
  Result& operator=(const Result&) = delete;
  int rows() const { return PQntuples(r_); }
  std::string text(int row, int col) const { return PQgetisnull(r_, row, col) ? std::string() : std::string(PQgetvalue(r_, row, col), PQgetlength(r_, row, col)); }
  double real(int row, int col) const { return PQgetisnull(r_, row, col) ? 0.0 : std::strtod(PQgetvalue(r_, row, col), nullptr); }
  long long integer(int row, int col) const { return PQgetisnull(r_, row, col) ? 0 : std::strtoll(PQgetvalue(r_, row, col), nullptr, 10); }
  PGresult* raw() const { return r_; }
  long long affected() const { return std::strtoll(PQcmdTuples(r_), nullptr, 10); }

 private:
  PGresult* r_;
};

// One connection, borrowed from the pool for one operation.
class Conn {
 public:
  explicit Conn(PGconn* c) : c_(c) {}
  PGconn* raw() const { return c_; }
  bool ok() const { return PQstatus(c_) == CONNECTION_OK; }

  Result exec(const char* sql, const std::vector<std::string>& params = {}) {
    std::vector<const char*> values;
    values.reserve(params.size());
    for (const auto& p : params) values.push_back(p.c_str());
    Result r(PQexecParams(c_, sql, static_cast<int>(values.size()), nullptr, values.data(), nullptr, nullptr, 0));
    check(r, sql);
    return r;
  }

  void notify(const std::string& kind, const std::string& id) { exec("SELECT pg_notify($1, $2)", {kChannel, kind + ":" + id}); }

  [[noreturn]] void fail(const std::string& what) const {
    const std::string msg = std::string(what) + ": " + PQerrorMessage(c_);
    if (!ok()) throw StoreUnavailable("PostgreSQL is unreachable (" + msg + ")");
    throw std::runtime_error("postgres: " + msg);
  }

 private:
  void check(const Result& r, const char* sql) const {
    PGresult* raw = r.raw();
    const ExecStatusType st = PQresultStatus(raw);
    if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) return;
    const char* state = PQresultErrorField(raw, PG_DIAG_SQLSTATE);
    std::string msg = PQresultErrorMessage(raw);
    while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
    if (!ok() || unavailable_state(state)) throw StoreUnavailable("PostgreSQL is unreachable (" + msg + ")");
    throw std::runtime_error("postgres: " + msg + " (in: " + std::string(sql).substr(0, 80) + ")");
  }

  PGconn* c_;
};

PGconn* connect(const std::string& url) {
  const char* keys[] = {"connect_timeout", "dbname", nullptr};
  const char* values[] = {"5", url.c_str(), nullptr};
  PGconn* c = PQconnectdbParams(keys, values, 1);
  if (!c || PQstatus(c) != CONNECTION_OK) {
    std::string msg = c ? PQerrorMessage(c) : "out of memory";
    while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
    PQfinish(c);
    throw StoreUnavailable("cannot reach PostgreSQL (" + msg + ")");
  }
  PQsetNoticeProcessor(c, [](void*, const char*) {}, nullptr);
  return c;
}

// A transaction that rolls back unless committed.
class Tx {
 public:
  explicit Tx(Conn& c) : c_(c) { c_.exec("BEGIN"); }
  ~Tx() {
    if (!done_ && c_.ok()) PQclear(PQexec(c_.raw(), "ROLLBACK"));
  }
  void commit() {
    c_.exec("COMMIT");
    done_ = true;
  }

 private:
  Conn& c_;
  bool done_ = false;
};

std::string num(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}
std::string num(long long x) { return std::to_string(x); }
std::string dump_or_empty(const json& j) { return j.is_null() ? std::string() : j.dump(); }

MeshRecord mesh_row(const Result& r, int i) {
  MeshRecord m;
  m.id = r.text(i, 0);
  m.format = r.text(i, 1);
  m.sha256 = r.text(i, 2);
  m.bytes = static_cast<std::uint64_t>(r.integer(i, 3));
  m.stats = parse_json_or(r.text(i, 4), json::object());
  m.created_at = r.text(i, 5);
  m.source_job = r.text(i, 6);
  m.name = r.text(i, 7);
  return m;
}

JobRecord job_row(const Result& r, int i) {
  JobRecord j;
  j.id = r.text(i, 0);
  j.type = r.text(i, 1);
  j.input_mesh = r.text(i, 2);
  j.params = parse_json_or(r.text(i, 3), json::object());
  j.status = parse_status(r.text(i, 4)).value_or(JobStatus::Queued);
  j.progress = r.real(i, 5);
  j.stage = r.text(i, 6);
  j.created_at = r.text(i, 7);
  j.started_at = r.text(i, 8);
  j.finished_at = r.text(i, 9);
  j.error = r.text(i, 10);
  j.result_mesh = r.text(i, 11);
  j.result_report = parse_json_or(r.text(i, 12), nullptr);
  j.result_stats = parse_json_or(r.text(i, 13), nullptr);
  j.seconds = r.real(i, 14);
  j.version = static_cast<std::uint64_t>(r.integer(i, 15));
  j.owner = r.text(i, 16);
  j.attempt = static_cast<int>(r.integer(i, 17));
  return j;
}

class PostgresStore final : public Store {
 public:
  explicit PostgresStore(const PostgresOptions& o) : url_(o.url), cache_(o.cache_dir, false) {
    if (!o.artifact_dir.empty()) shared_.emplace(o.artifact_dir, true);
    with([&](Conn& c) { migrate(c); });
    listener_thread_ = std::thread([this] { listen_loop(); });
    // Changes made from here on reach the listener: wait until LISTEN is in place.
    std::unique_lock lock(listener_mu_);
    listening_cv_.wait_for(lock, std::chrono::seconds(10), [&] { return listening_; });
  }

  ~PostgresStore() override {
    stopping_ = true;
    if (listener_thread_.joinable()) listener_thread_.join();
    for (PGconn* c : idle_) PQfinish(c);
  }

  // ---- blobs ----
  std::string temp_path() override { return shared_ ? shared_->temp_path() : cache_.temp_path(); }

  std::string commit_blob(const std::string& temp_file, const std::string& sha) override {
    if (shared_) return shared_->commit(temp_file, sha);
    with([&](Conn& c) {
      Tx tx(c);
      c.exec("SELECT pg_advisory_xact_lock(hashtext($1))", {sha});
      if (c.exec("SELECT 1 FROM blobs WHERE sha256 = $1", {sha}).rows() == 0) {
        const Oid oid = lo_creat(c.raw(), INV_READ | INV_WRITE);
        if (oid == InvalidOid) c.fail("lo_creat");
        const int fd = lo_open(c.raw(), oid, INV_WRITE);
        if (fd < 0) c.fail("lo_open");
        std::ifstream in(temp_file, std::ios::binary);
        if (!in) throw std::runtime_error("cannot read " + temp_file);
        std::vector<char> buf(kChunk);
        long long bytes = 0;
        while (in) {
          in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
          const std::size_t n = static_cast<std::size_t>(in.gcount());
          if (n == 0) break;
          if (lo_write(c.raw(), fd, buf.data(), n) != static_cast<int>(n)) c.fail("lo_write");
          bytes += static_cast<long long>(n);
        }
        if (lo_close(c.raw(), fd) < 0) c.fail("lo_close");
        c.exec("INSERT INTO blobs (sha256, oid, bytes) VALUES ($1, $2, $3)", {sha, std::to_string(oid), num(bytes)});
      }
      tx.commit();
    });
    return cache_.commit(temp_file, sha);  // this replica keeps its copy
  }

  std::string local_blob(const std::string& sha) override {
    if (shared_) return shared_->path(sha);
    const std::string path = cache_.path(sha);
    std::error_code ec;
    if (fs::exists(path, ec)) return path;
    const std::string tmp = cache_.temp_path();
    with([&](Conn& c) {
      Tx tx(c);
      Result r = c.exec("SELECT oid FROM blobs WHERE sha256 = $1", {sha});
      if (r.rows() == 0) throw std::runtime_error("the stored file " + sha.substr(0, 12) + "… is missing from the database");
      const Oid oid = static_cast<Oid>(r.integer(0, 0));
      const int fd = lo_open(c.raw(), oid, INV_READ);
      if (fd < 0) c.fail("lo_open");
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      std::vector<char> buf(kChunk);
      for (;;) {
        const int n = lo_read(c.raw(), fd, buf.data(), buf.size());
        if (n < 0) c.fail("lo_read");
        if (n == 0) break;
        out.write(buf.data(), n);
      }
      lo_close(c.raw(), fd);
      tx.commit();
      if (!out) throw std::runtime_error("cannot write the cache file " + tmp);
    });
    cache_.commit(tmp, sha);
    return path;
  }

  // ---- meshes ----
  void put_mesh(const MeshRecord& m) override {
    with([&](Conn& c) { insert_mesh(c, m); });
  }

  std::optional<MeshRecord> get_mesh(const std::string& id) override {
    return with([&](Conn& c) -> std::optional<MeshRecord> {
      Result r = c.exec("SELECT " MESH_COLUMNS " FROM meshes WHERE id = $1", {id});
      if (r.rows() == 0) return std::nullopt;
      return mesh_row(r, 0);
    });
  }

  bool delete_mesh(const std::string& id) override {
    std::string unused;
    return with([&](Conn& c) {
      Tx tx(c);
      const bool found = delete_mesh_in(c, id, unused);
      tx.commit();
      if (!unused.empty()) drop_cached(unused);
      return found;
    });
  }

  std::vector<MeshRecord> list_meshes(bool uploads_only, std::size_t limit) override {
    return with([&](Conn& c) {
      Result r = c.exec("SELECT " MESH_COLUMNS " FROM meshes WHERE ($1 = '0' OR source_job = '') ORDER BY created_at DESC, seq DESC LIMIT $2",
                        {uploads_only ? "1" : "0", std::to_string(limit)});
      std::vector<MeshRecord> out;
      for (int i = 0; i < r.rows(); ++i) out.push_back(mesh_row(r, i));
      return out;
    });
  }

  // ---- jobs ----
  std::optional<JobRecord> get_job(const std::string& id) override {
    return with([&](Conn& c) -> std::optional<JobRecord> {
      Result r = c.exec("SELECT " JOB_COLUMNS " FROM jobs WHERE id = $1", {id});
      if (r.rows() == 0) return std::nullopt;
      return job_row(r, 0);
    });
  }

  std::vector<JobRecord> list_jobs(std::optional<JobStatus> status, const std::string& type, std::size_t limit) override {
    return with([&](Conn& c) {
      Result r = c.exec("SELECT " JOB_COLUMNS " FROM jobs WHERE ($1 = '' OR status = $1) AND ($2 = '' OR type = $2)"
                        " ORDER BY created_at DESC, seq DESC LIMIT $3",
                        {status ? std::string(to_string(*status)) : std::string(), type, std::to_string(limit)});
      std::vector<JobRecord> out;
      for (int i = 0; i < r.rows(); ++i) out.push_back(job_row(r, i));
      return out;
    });
  }

  std::size_t remove_finished_before(const std::string& before) override {
    std::vector<std::string> unused_all;
    const std::size_t n = with([&](Conn& c) {
      Tx tx(c);
      Result r = c.exec("DELETE FROM jobs WHERE status IN ('succeeded', 'failed', 'cancelled') AND finished_at < $1"
                        " RETURNING result_mesh",
                        {before});
      for (int i = 0; i < r.rows(); ++i) {
        std::string unused;
        if (!r.text(i, 0).empty()) delete_mesh_in(c, r.text(i, 0), unused);
        if (!unused.empty()) unused_all.push_back(unused);
      }
      tx.commit();
      return static_cast<std::size_t>(r.rows());
    });
    for (const auto& sha : unused_all) drop_cached(sha);
    return n;
  }

  std::size_t remove_unused_blobs(double older_than_seconds) override {
    if (shared_) return 0;  // a shared directory's files go with their last record
    return with([&](Conn& c) {
      Tx tx(c);
      Result r = c.exec("DELETE FROM blobs b WHERE created < now() - make_interval(secs => $1::float8)"
                        " AND NOT EXISTS (SELECT 1 FROM meshes m WHERE m.sha256 = b.sha256) RETURNING oid, sha256",
                        {num(older_than_seconds)});
      for (int i = 0; i < r.rows(); ++i)
        if (lo_unlink(c.raw(), static_cast<Oid>(r.integer(i, 0))) < 0) c.fail("lo_unlink");
      tx.commit();
      for (int i = 0; i < r.rows(); ++i) cache_.remove(r.text(i, 1));
      return static_cast<std::size_t>(r.rows());
    });
  }

  std::uint64_t stored_bytes() override {
    return with([&](Conn& c) {
      return static_cast<std::uint64_t>(
          c.exec("SELECT COALESCE(SUM(bytes), 0) FROM (SELECT DISTINCT sha256, bytes FROM meshes) b").integer(0, 0));
    });
  }

  bool healthy() override {
    try {
      return with([&](Conn& c) { return c.exec("SELECT 1").rows() == 1; }) && (!shared_ || shared_->healthy());
    } catch (const std::exception&) {
      return false;
    }
  }

  // ---- the queue ----
  bool enqueue_job(const JobRecord& j, std::size_t max_queued) override {
    return with([&](Conn& c) {
      if (static_cast<std::size_t>(c.exec("SELECT COUNT(*) FROM jobs WHERE status = 'queued'").integer(0, 0)) >= max_queued) return false;
      Tx tx(c);
      c.exec("INSERT INTO jobs (id, type, input_mesh, params, status, created_at, version) VALUES ($1, $2, $3, $4, 'queued', $5, $6)",
             {j.id, j.type, j.input_mesh, j.params.dump(), j.created_at, num(static_cast<long long>(j.version))});
      c.notify("queued", j.id);
      tx.commit();
      return true;
    });
  }

  std::optional<JobRecord> claim_job(const std::string& owner, double lease_seconds, int max_attempts) override {
    return with([&](Conn& c) -> std::optional<JobRecord> {
      for (;;) {
        Tx tx(c);
        Result pick = c.exec(
            "SELECT id, attempts, cancel_requested FROM jobs WHERE status = 'queued' OR (status = 'running' AND lease_until < now())"
            " ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED");
        if (pick.rows() == 0) return std::nullopt;
        const std::string id = pick.text(0, 0);
        const long long attempts = pick.integer(0, 1);
        if (pick.text(0, 2) == "t") {  // asked to stop before its holder went: it ends here
          c.exec("UPDATE jobs SET status = 'cancelled', owner = '', lease_until = NULL, finished_at = $2, version = version + 1,"
                 " error = 'cancelled' WHERE id = $1",
                 {id, iso_time_now()});
          c.notify("changed", id);
          tx.commit();
          continue;
        }
        if (attempts >= max_attempts) {
          c.exec("UPDATE jobs SET status = 'failed', owner = '', lease_until = NULL, finished_at = $2, version = version + 1,"
                 " error = $3 WHERE id = $1",
                 {id, iso_time_now(), attempts_error(attempts)});
          c.notify("changed", id);
          tx.commit();
          continue;
        }
        Result r = c.exec(
            "UPDATE jobs SET status = 'running', owner = $2, attempts = attempts + 1,"
            " lease_until = now() + make_interval(secs => $3::float8), started_at = $4, progress = 0, stage = '',"
            " cancel_requested = false, version = version + 1 WHERE id = $1 RETURNING " JOB_COLUMNS,
            {id, owner, num(lease_seconds), iso_time_now()});
        c.notify("changed", id);
        tx.commit();
        return job_row(r, 0);
      }
    });
  }

  Lease renew_job(const JobRecord& j, double lease_seconds) override {
    return with([&](Conn& c) {
      Tx tx(c);
      Result r = c.exec(
          "UPDATE jobs SET progress = $4, stage = $5, version = $6, lease_until = now() + make_interval(secs => $7::float8)"
          " WHERE id = $1 AND owner = $2 AND attempts = $3 AND status = 'running' RETURNING cancel_requested",
          {j.id, j.owner, std::to_string(j.attempt), num(j.progress), j.stage, num(static_cast<long long>(j.version)),
           num(lease_seconds)});
      if (r.rows() == 0) return Lease::Lost;
      c.notify("changed", j.id);
      tx.commit();
      return r.text(0, 0) == "t" ? Lease::CancelRequested : Lease::Held;
    });
  }

  bool finish_job(const JobRecord& j, const std::optional<MeshRecord>& result) override {
    return with([&](Conn& c) {
      Tx tx(c);
      const bool requeue = j.status == JobStatus::Queued;
      Result r = c.exec(
          "UPDATE jobs SET status = $4, progress = $5, stage = $6, started_at = $7, finished_at = $8, error = $9,"
          " result_mesh = $10, result_report = $11, result_stats = $12, seconds = $13, version = $14,"
          " owner = CASE WHEN $15 = '1' THEN '' ELSE owner END, attempts = attempts - $15::int, lease_until = NULL"
          " WHERE id = $1 AND owner = $2 AND attempts = $3 AND status = 'running'",
          {j.id, j.owner, std::to_string(j.attempt), to_string(j.status), num(j.progress), j.stage, j.started_at, j.finished_at,
           j.error, j.result_mesh, dump_or_empty(j.result_report), dump_or_empty(j.result_stats), num(j.seconds),
           num(static_cast<long long>(j.version)), requeue ? "1" : "0"});
      if (r.affected() == 0) return false;
      if (result) insert_mesh(c, *result);
      c.notify(requeue ? "queued" : "changed", j.id);
      tx.commit();
      return true;
    });
  }

  Cancel cancel_job(const std::string& id) override {
    return with([&](Conn& c) {
      Tx tx(c);
      if (c.exec("UPDATE jobs SET status = 'cancelled', finished_at = $2, error = 'cancelled before it started',"
                 " version = version + 1 WHERE id = $1 AND status = 'queued'",
                 {id, iso_time_now()})
              .affected() > 0) {
        c.notify("changed", id);
        tx.commit();
        return Cancel::Cancelled;
      }
      if (c.exec("UPDATE jobs SET cancel_requested = true WHERE id = $1 AND status = 'running'", {id}).affected() > 0) {
        c.notify("cancel", id);
        tx.commit();
        return Cancel::Requested;
      }
      return c.exec("SELECT 1 FROM jobs WHERE id = $1", {id}).rows() > 0 ? Cancel::Finished : Cancel::Unknown;
    });
  }

  std::size_t release_jobs(const std::string& owner) override {
    return with([&](Conn& c) {
      Tx tx(c);
      const long long n = c.exec("UPDATE jobs SET status = 'queued', owner = '', progress = 0, stage = '', started_at = '',"
                                 " lease_until = NULL, version = version + 1 WHERE status = 'running' AND owner = $1",
                                 {owner})
                              .affected();
      if (n > 0) c.notify("queued", "");
      tx.commit();
      return static_cast<std::size_t>(n);
    });
  }

  std::size_t queued_jobs() override {
    return with([&](Conn& c) { return static_cast<std::size_t>(c.exec("SELECT COUNT(*) FROM jobs WHERE status = 'queued'").integer(0, 0)); });
  }

  void on_change(std::function<void(const std::string&, const std::string&)> listener) override {
    std::lock_guard lock(listener_mu_);
    listener_ = std::move(listener);
  }

 private:
  // Runs `fn` on a pooled connection. A connection found broken (the server restarted since
  // it was last used) is replaced once before the error reaches the caller.
  template <class F>
  auto with(F&& fn) -> decltype(fn(std::declval<Conn&>())) {
    for (int attempt = 0;; ++attempt) {
      bool reused = false;
      PGconn* raw = acquire(reused);
      Conn c(raw);
      try {
        if constexpr (std::is_void_v<decltype(fn(c))>) {
          fn(c);
          release(raw);
          return;
        } else {
          auto out = fn(c);
          release(raw);
          return out;
        }
      } catch (const StoreUnavailable&) {
        PQfinish(raw);
        if (reused && attempt == 0) continue;
        throw;
      } catch (...) {
        release(raw);
        throw;
      }
    }
  }

  PGconn* acquire(bool& reused) {
    {
      std::lock_guard lock(pool_mu_);
      if (!idle_.empty()) {
        PGconn* c = idle_.back();
        idle_.pop_back();
        reused = true;
        return c;
      }
    }
    reused = false;
    return connect(url_);
  }

  void release(PGconn* c) {
    if (PQstatus(c) != CONNECTION_OK || PQtransactionStatus(c) != PQTRANS_IDLE) {
      PQfinish(c);
      return;
    }
    std::lock_guard lock(pool_mu_);
    if (idle_.size() < 16) {
      idle_.push_back(c);
      return;
    }
    PQfinish(c);
  }

  void migrate(Conn& c) {
    Tx tx(c);
    c.exec("SELECT pg_advisory_xact_lock(7146)");  // one replica migrates; the others wait
    c.exec("CREATE TABLE IF NOT EXISTS facet_schema (version integer NOT NULL)");
    Result v = c.exec("SELECT COALESCE(MAX(version), 0) FROM facet_schema");
    const long long have = v.integer(0, 0);
    const long long want = static_cast<long long>(std::size(kMigrations));
    if (have > want)
      throw std::runtime_error("the database has schema version " + std::to_string(have) + ", newer than this Facet's " +
                               std::to_string(want) + "; upgrade this replica");
    for (long long i = have; i < want; ++i) {
      Result r(PQexec(c.raw(), kMigrations[i]));  // several statements: the simple protocol
      if (PQresultStatus(r.raw()) != PGRES_COMMAND_OK) c.fail("migration " + std::to_string(i + 1));
      c.exec("INSERT INTO facet_schema (version) VALUES ($1)", {std::to_string(i + 1)});
    }
    tx.commit();
  }

  void insert_mesh(Conn& c, const MeshRecord& m) {
    c.exec("INSERT INTO meshes (" MESH_COLUMNS ") VALUES ($1, $2, $3, $4, $5, $6, $7, $8) ON CONFLICT (id) DO UPDATE SET"
           " format = EXCLUDED.format, sha256 = EXCLUDED.sha256, bytes = EXCLUDED.bytes, stats = EXCLUDED.stats,"
           " created_at = EXCLUDED.created_at, source_job = EXCLUDED.source_job, name = EXCLUDED.name",
           {m.id, m.format, m.sha256, num(static_cast<long long>(m.bytes)), m.stats.dump(), m.created_at, m.source_job, m.name});
  }

  // Deletes the record inside the caller's transaction; `unused` gets the blob's hash when
  // no record uses it any more (its large object is unlinked here).
  bool delete_mesh_in(Conn& c, const std::string& id, std::string& unused) {
    Result r = c.exec("DELETE FROM meshes WHERE id = $1 RETURNING sha256", {id});
    if (r.rows() == 0) return false;
    const std::string sha = r.text(0, 0);
    c.exec("SELECT pg_advisory_xact_lock(hashtext($1))", {sha});
    if (c.exec("SELECT 1 FROM meshes WHERE sha256 = $1 LIMIT 1", {sha}).rows() > 0) return true;
    unused = sha;
    if (shared_) return true;
    Result b = c.exec("DELETE FROM blobs WHERE sha256 = $1 RETURNING oid", {sha});
    if (b.rows() > 0 && lo_unlink(c.raw(), static_cast<Oid>(b.integer(0, 0))) < 0) c.fail("lo_unlink");
    return true;
  }

  void drop_cached(const std::string& sha) {
    if (shared_) shared_->remove(sha);
    cache_.remove(sha);
  }

  void deliver(const std::string& kind, const std::string& id) {
    std::lock_guard lock(listener_mu_);
    if (listener_) listener_(kind, id);
  }

  // LISTEN on a connection of its own; after every (re)connection everything may have
  // changed, so the listener hears kind "".
  void listen_loop() {
    PGconn* c = nullptr;
    while (!stopping_) {
      if (!c) {
        try {
          c = connect(url_);
          Conn(c).exec("LISTEN facet");
          {
            std::lock_guard lock(listener_mu_);
            listening_ = true;
          }
          listening_cv_.notify_all();
          deliver("", "");
        } catch (const std::exception&) {
          if (c) PQfinish(c);
          c = nullptr;
          for (int i = 0; i < 5 && !stopping_; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
          continue;
        }
      }
      pollfd p{PQsocket(c), POLLIN, 0};
      ::poll(&p, 1, 200);
      if (!PQconsumeInput(c) || PQstatus(c) != CONNECTION_OK) {
        PQfinish(c);
        c = nullptr;
        continue;
      }
      while (PGnotify* n = PQnotifies(c)) {
        const std::string payload = n->extra ? n->extra : "";
        PQfreemem(n);
        const std::size_t colon = payload.find(':');
        if (colon == std::string::npos) continue;
        deliver(payload.substr(0, colon), payload.substr(colon + 1));
      }
    }
    if (c) PQfinish(c);
  }

  std::string url_;
  DirBlobs cache_;                 // this replica's copies of large objects, and its temporaries
  std::optional<DirBlobs> shared_;  // blobs in a shared directory instead
  std::mutex pool_mu_;
  std::vector<PGconn*> idle_;
  std::mutex listener_mu_;
  std::function<void(const std::string&, const std::string&)> listener_;
  bool listening_ = false;  // LISTEN was in place once
  std::condition_variable listening_cv_;
  std::atomic<bool> stopping_{false};
  std::thread listener_thread_;
};

}  // namespace

std::unique_ptr<Store> open_postgres_store(const PostgresOptions& options) { return std::make_unique<PostgresStore>(options); }

}  // namespace facet::jobs
