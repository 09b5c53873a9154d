// The single-machine store: records and the queue in SQLite (WAL), blobs in the data
// directory. One process uses it, so every running job at start was that process's.
#include <sqlite3.h>

#include <chrono>
#include <filesystem>
#include <mutex>
#include <stdexcept>

#include "server/jobs/store.h"

namespace facet::jobs {

namespace fs = std::filesystem;

namespace {

class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &st_, nullptr) != SQLITE_OK) throw std::runtime_error(std::string("sqlite: ") + sqlite3_errmsg(db));
  }
  ~Statement() { sqlite3_finalize(st_); }
  Statement& bind(int i, const std::string& s) {
    sqlite3_bind_text(st_, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& bind(int i, double x) {
    sqlite3_bind_double(st_, i, x);
    return *this;
  }
  Statement& bind_int(int i, long long x) {
    sqlite3_bind_int64(st_, i, x);
    return *this;
  }
  bool step() {
    const int rc = sqlite3_step(st_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw std::runtime_error(std::string("sqlite: ") + sqlite3_errmsg(db_));
  }
  std::string text(int col) const {
    const auto* p = sqlite3_column_text(st_, col);
    return p ? std::string(reinterpret_cast<const char*>(p), sqlite3_column_bytes(st_, col)) : std::string();
  }
  double real(int col) const { return sqlite3_column_double(st_, col); }
  long long integer(int col) const { return sqlite3_column_int64(st_, col); }

 private:
  sqlite3* db_;
  sqlite3_stmt* st_ = nullptr;
};

#define MESH_COLUMNS "id, format, sha256, bytes, stats, created_at, source_job, name"
#define JOB_COLUMNS                                                                                                  \
  "id, type, input_mesh, params, status, progress, stage, created_at, started_at, finished_at, error, result_mesh, " \
  "result_report, result_stats, seconds, version, owner, attempts"

double epoch_now() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

class SqliteStore final : public Store {
 public:
  explicit SqliteStore(const std::string& dir) : dir_(dir), blobs_(dir_, false) {
    if (sqlite3_open((dir_ / "facet.sqlite").c_str(), &db_) != SQLITE_OK)
      throw std::runtime_error("cannot open " + (dir_ / "facet.sqlite").string());
    sqlite3_busy_timeout(db_, 5000);
    exec("PRAGMA journal_mode=WAL");
    exec("PRAGMA synchronous=NORMAL");
    exec("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)");
    exec("CREATE TABLE IF NOT EXISTS meshes (id TEXT PRIMARY KEY, format TEXT, sha256 TEXT, bytes INTEGER, stats TEXT,"
         " created_at TEXT, source_job TEXT)");
    exec("CREATE INDEX IF NOT EXISTS meshes_sha ON meshes(sha256)");
    exec("CREATE TABLE IF NOT EXISTS jobs (id TEXT PRIMARY KEY, type TEXT, input_mesh TEXT, params TEXT, status TEXT,"
         " progress REAL, stage TEXT, created_at TEXT, started_at TEXT, finished_at TEXT, error TEXT, result_mesh TEXT,"
         " result_report TEXT, result_stats TEXT, seconds REAL)");
    exec("CREATE INDEX IF NOT EXISTS jobs_created ON jobs(created_at)");
    exec("INSERT OR IGNORE INTO meta VALUES ('schema_version', '1')");
    // Version 2: meshes remember the uploaded file's name.
    if (!has_column("meshes", "name")) exec("ALTER TABLE meshes ADD COLUMN name TEXT NOT NULL DEFAULT ''");
    // Version 3: the queue lives in the jobs table (version, lease owner and time, attempts,
    // a cancel request).
    if (!has_column("jobs", "version")) {
      exec("ALTER TABLE jobs ADD COLUMN version INTEGER NOT NULL DEFAULT 1");
      exec("ALTER TABLE jobs ADD COLUMN owner TEXT NOT NULL DEFAULT ''");
      exec("ALTER TABLE jobs ADD COLUMN attempts INTEGER NOT NULL DEFAULT 0");
      exec("ALTER TABLE jobs ADD COLUMN lease_until REAL NOT NULL DEFAULT 0");
      exec("ALTER TABLE jobs ADD COLUMN cancel_requested INTEGER NOT NULL DEFAULT 0");
    }
    exec("UPDATE meta SET value = '3' WHERE key = 'schema_version'");
    exec("CREATE INDEX IF NOT EXISTS meshes_created ON meshes(created_at)");
    exec("CREATE INDEX IF NOT EXISTS jobs_status ON jobs(status)");
  }
  ~SqliteStore() override { sqlite3_close(db_); }

  std::string temp_path() override { return blobs_.temp_path(); }
  std::string local_blob(const std::string& sha) override { return blobs_.path(sha); }
  std::string commit_blob(const std::string& temp_file, const std::string& sha) override { return blobs_.commit(temp_file, sha); }

  void put_mesh(const MeshRecord& m) override {
    std::lock_guard lock(mu_);
    insert_mesh(m);
  }

  std::optional<MeshRecord> get_mesh(const std::string& id) override {
    std::lock_guard lock(mu_);
    Statement s(db_, "SELECT " MESH_COLUMNS " FROM meshes WHERE id = ?");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return mesh_row(s);
  }

  std::vector<MeshRecord> list_meshes(bool uploads_only, std::size_t limit) override {
    std::lock_guard lock(mu_);
    Statement s(db_, "SELECT " MESH_COLUMNS " FROM meshes WHERE (?1 = 0 OR source_job = '') ORDER BY created_at DESC, rowid DESC LIMIT ?2");
    s.bind_int(1, uploads_only ? 1 : 0).bind_int(2, static_cast<long long>(limit));
    std::vector<MeshRecord> out;
    while (s.step()) out.push_back(mesh_row(s));
    return out;
  }

  bool delete_mesh(const std::string& id) override {
    std::lock_guard lock(mu_);
    return delete_mesh_locked(id);
  }

  std::optional<JobRecord> get_job(const std::string& id) override {
    std::lock_guard lock(mu_);
    return job_locked(id);
  }

  std::vector<JobRecord> list_jobs(std::optional<JobStatus> status, const std::string& type, std::size_t limit) override {
    std::lock_guard lock(mu_);
    Statement s(db_, "SELECT " JOB_COLUMNS " FROM jobs WHERE (?1 = '' OR status = ?1) AND (?2 = '' OR type = ?2) ORDER BY created_at DESC, rowid DESC LIMIT ?3");
    s.bind(1, status ? std::string(to_string(*status)) : std::string()).bind(2, type).bind_int(3, static_cast<long long>(limit));
    std::vector<JobRecord> out;
    while (s.step()) out.push_back(row(s));
    return out;
  }

  std::size_t remove_finished_before(const std::string& before) override {
    std::lock_guard lock(mu_);
    std::vector<std::pair<std::string, std::string>> victims;
    {
      Statement s(db_, "SELECT id, result_mesh FROM jobs WHERE status IN ('succeeded','failed','cancelled') AND finished_at < ?");
      s.bind(1, before);
      while (s.step()) victims.emplace_back(s.text(0), s.text(1));
    }
    for (const auto& [job, mesh] : victims) {
      if (!mesh.empty()) delete_mesh_locked(mesh);
      Statement d(db_, "DELETE FROM jobs WHERE id = ?");
      d.bind(1, job);
      d.step();
    }
    return victims.size();
  }

  // One process, which removes a blob with its last record: nothing is left over.
  std::size_t remove_unused_blobs(double) override { return 0; }

  std::uint64_t stored_bytes() override {
    std::lock_guard lock(mu_);
    Statement s(db_, "SELECT COALESCE(SUM(bytes), 0) FROM (SELECT DISTINCT sha256, bytes FROM meshes)");
    s.step();
    return static_cast<std::uint64_t>(s.integer(0));
  }

  bool healthy() override {
    std::lock_guard lock(mu_);
    try {
      Statement s(db_, "SELECT value FROM meta WHERE key = 'schema_version'");
      return s.step() && blobs_.healthy();
    } catch (const std::exception&) {
      return false;
    }
  }

  // ---- the queue ----
  bool enqueue_job(const JobRecord& j, std::size_t max_queued) override {
    {
      std::lock_guard lock(mu_);
      if (count_queued() >= max_queued) return false;
      Statement s(db_, "INSERT INTO jobs (" JOB_COLUMNS ") VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
      bind_job(s, j);
      s.step();
    }
    notify("queued", j.id);
    return true;
  }

  std::optional<JobRecord> claim_job(const std::string& owner, double lease_seconds, int max_attempts) override {
    std::vector<std::string> failed;  // ended here instead (cancelled, or out of attempts)
    std::optional<JobRecord> claimed;
    {
      std::lock_guard lock(mu_);
      for (;;) {
        std::string id;
        long long attempts = 0;
        bool cancel = false;
        {
          Statement s(db_, "SELECT id, attempts, cancel_requested FROM jobs WHERE status = 'queued' OR (status = 'running' AND lease_until < ?)"
                           " ORDER BY created_at, rowid LIMIT 1");
          s.bind(1, epoch_now());
          if (!s.step()) break;
          id = s.text(0);
          attempts = s.integer(1);
          cancel = s.integer(2) != 0;
        }
        if (cancel) {  // asked to stop before its holder went: it ends here
          Statement f(db_, "UPDATE jobs SET status = 'cancelled', owner = '', finished_at = ?, version = version + 1,"
                           " error = 'cancelled' WHERE id = ?");
          f.bind(1, iso_time_now()).bind(2, id);
          f.step();
          failed.push_back(id);
          continue;
        }
        if (attempts >= max_attempts) {
          Statement f(db_, "UPDATE jobs SET status = 'failed', owner = '', finished_at = ?, version = version + 1, error = ? WHERE id = ?");
          f.bind(1, iso_time_now()).bind(2, attempts_error(attempts)).bind(3, id);
          f.step();
          failed.push_back(id);
          continue;
        }
        Statement u(db_, "UPDATE jobs SET status = 'running', owner = ?, attempts = attempts + 1, lease_until = ?, started_at = ?,"
                         " progress = 0, stage = '', cancel_requested = 0, version = version + 1 WHERE id = ?");
        u.bind(1, owner).bind(2, epoch_now() + lease_seconds).bind(3, iso_time_now()).bind(4, id);
        u.step();
        claimed = job_locked(id);
        break;
      }
    }
    for (const auto& id : failed) notify("changed", id);
    if (claimed) notify("changed", claimed->id);
    return claimed;
  }

  Lease renew_job(const JobRecord& j, double lease_seconds) override {
    Lease lease = Lease::Lost;
    {
      std::lock_guard lock(mu_);
      Statement u(db_, "UPDATE jobs SET progress = ?, stage = ?, version = ?, lease_until = ? WHERE id = ? AND owner = ?"
                       " AND attempts = ? AND status = 'running'");
      u.bind(1, j.progress).bind(2, j.stage).bind_int(3, static_cast<long long>(j.version)).bind(4, epoch_now() + lease_seconds)
          .bind(5, j.id).bind(6, j.owner).bind_int(7, j.attempt);
      u.step();
      if (sqlite3_changes(db_) == 0) return Lease::Lost;
      Statement c(db_, "SELECT cancel_requested FROM jobs WHERE id = ?");
      c.bind(1, j.id);
      lease = c.step() && c.integer(0) ? Lease::CancelRequested : Lease::Held;
    }
    notify("changed", j.id);
    return lease;
  }

  bool finish_job(const JobRecord& j, const std::optional<MeshRecord>& result) override {
    {
      std::lock_guard lock(mu_);
      exec("BEGIN IMMEDIATE");
      try {
        const bool requeue = j.status == JobStatus::Queued;
        Statement u(db_, "UPDATE jobs SET status = ?, progress = ?, stage = ?, started_at = ?, finished_at = ?, error = ?,"
                         " result_mesh = ?, result_report = ?, result_stats = ?, seconds = ?, version = ?, owner = ?,"
                         " attempts = attempts - ?, lease_until = 0 WHERE id = ? AND owner = ? AND attempts = ? AND status = 'running'");
        u.bind(1, std::string(to_string(j.status))).bind(2, j.progress).bind(3, j.stage).bind(4, j.started_at).bind(5, j.finished_at)
            .bind(6, j.error).bind(7, j.result_mesh).bind(8, dump_or_empty(j.result_report)).bind(9, dump_or_empty(j.result_stats))
            .bind(10, j.seconds).bind_int(11, static_cast<long long>(j.version)).bind(12, requeue ? std::string() : j.owner)
            .bind_int(13, requeue ? 1 : 0).bind(14, j.id).bind(15, j.owner).bind_int(16, j.attempt);
        u.step();
        if (sqlite3_changes(db_) == 0) {
          exec("ROLLBACK");
          return false;
        }
        if (result) insert_mesh(*result);
        exec("COMMIT");
      } catch (...) {
        exec("ROLLBACK");
        throw;
      }
    }
    notify(j.status == JobStatus::Queued ? "queued" : "changed", j.id);
    return true;
  }

  Cancel cancel_job(const std::string& id) override {
    Cancel outcome = Cancel::Unknown;
    {
      std::lock_guard lock(mu_);
      Statement u(db_, "UPDATE jobs SET status = 'cancelled', finished_at = ?, error = 'cancelled before it started',"
                       " version = version + 1 WHERE id = ? AND status = 'queued'");
      u.bind(1, iso_time_now()).bind(2, id);
      u.step();
      if (sqlite3_changes(db_) > 0) {
        outcome = Cancel::Cancelled;
      } else {
        Statement r(db_, "UPDATE jobs SET cancel_requested = 1 WHERE id = ? AND status = 'running'");
        r.bind(1, id);
        r.step();
        if (sqlite3_changes(db_) > 0) {
          outcome = Cancel::Requested;
        } else {
          Statement e(db_, "SELECT 1 FROM jobs WHERE id = ?");
          e.bind(1, id);
          outcome = e.step() ? Cancel::Finished : Cancel::Unknown;
        }
      }
    }
    if (outcome == Cancel::Cancelled) notify("changed", id);
    if (outcome == Cancel::Requested) notify("cancel", id);
    return outcome;
  }

  std::size_t release_jobs(const std::string&) override {
    std::size_t n = 0;
    {
      std::lock_guard lock(mu_);
      exec("UPDATE jobs SET status = 'queued', owner = '', progress = 0, stage = '', started_at = '', lease_until = 0,"
           " version = version + 1 WHERE status = 'running'");
      n = static_cast<std::size_t>(sqlite3_changes(db_));
    }
    if (n > 0) notify("queued", "");
    return n;
  }

  std::size_t queued_jobs() override {
    std::lock_guard lock(mu_);
    return count_queued();
  }

  void on_change(std::function<void(const std::string&, const std::string&)> listener) override {
    std::lock_guard lock(listener_mu_);
    listener_ = std::move(listener);
  }

 private:
  void notify(const std::string& kind, const std::string& id) {
    std::lock_guard lock(listener_mu_);
    if (listener_) listener_(kind, id);
  }

  std::size_t count_queued() {
    Statement c(db_, "SELECT COUNT(*) FROM jobs WHERE status = 'queued'");
    c.step();
    return static_cast<std::size_t>(c.integer(0));
  }

  std::optional<JobRecord> job_locked(const std::string& id) {
    Statement s(db_, "SELECT " JOB_COLUMNS " FROM jobs WHERE id = ?");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return row(s);
  }

  void insert_mesh(const MeshRecord& m) {
    Statement s(db_, "INSERT OR REPLACE INTO meshes (" MESH_COLUMNS ") VALUES (?,?,?,?,?,?,?,?)");
    s.bind(1, m.id).bind(2, m.format).bind(3, m.sha256).bind_int(4, static_cast<long long>(m.bytes)).bind(5, m.stats.dump())
        .bind(6, m.created_at).bind(7, m.source_job).bind(8, m.name);
    s.step();
  }

  static std::string dump_or_empty(const json& j) { return j.is_null() ? std::string() : j.dump(); }

  static void bind_job(Statement& s, const JobRecord& j) {
    s.bind(1, j.id).bind(2, j.type).bind(3, j.input_mesh).bind(4, j.params.dump()).bind(5, std::string(to_string(j.status)))
        .bind(6, j.progress).bind(7, j.stage).bind(8, j.created_at).bind(9, j.started_at).bind(10, j.finished_at)
        .bind(11, j.error).bind(12, j.result_mesh).bind(13, dump_or_empty(j.result_report)).bind(14, dump_or_empty(j.result_stats))
        .bind(15, j.seconds).bind_int(16, static_cast<long long>(j.version)).bind(17, j.owner).bind_int(18, j.attempt);
  }

  void exec(const char* sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
      std::string msg = err ? err : "error";
      sqlite3_free(err);
      throw std::runtime_error("sqlite: " + msg);
    }
  }

  bool has_column(const char* table, const char* column) {
    Statement s(db_, (std::string("PRAGMA table_info(") + table + ")").c_str());
    while (s.step())
      if (s.text(1) == column) return true;
    return false;
  }

  static MeshRecord mesh_row(const Statement& s) {
    MeshRecord m;
    m.id = s.text(0);
    m.format = s.text(1);
    m.sha256 = s.text(2);
    m.bytes = static_cast<std::uint64_t>(s.integer(3));
    m.stats = parse_json_or(s.text(4), json::object());
    m.created_at = s.text(5);
    m.source_job = s.text(6);
    m.name = s.text(7);
    return m;
  }

  bool delete_mesh_locked(const std::string& id) {
    std::string sha;
    {
      Statement s(db_, "SELECT sha256 FROM meshes WHERE id = ?");
      s.bind(1, id);
      if (!s.step()) return false;
      sha = s.text(0);
    }
    Statement d(db_, "DELETE FROM meshes WHERE id = ?");
    d.bind(1, id);
    d.step();
    Statement c(db_, "SELECT COUNT(*) FROM meshes WHERE sha256 = ?");
    c.bind(1, sha);
    c.step();
    if (c.integer(0) == 0) blobs_.remove(sha);
    return true;
  }

  static JobRecord row(const Statement& s) {
    JobRecord j;
    j.id = s.text(0);
    j.type = s.text(1);
    j.input_mesh = s.text(2);
    j.params = parse_json_or(s.text(3), json::object());
    j.status = parse_status(s.text(4)).value_or(JobStatus::Queued);
    j.progress = s.real(5);
    j.stage = s.text(6);
    j.created_at = s.text(7);
    j.started_at = s.text(8);
    j.finished_at = s.text(9);
    j.error = s.text(10);
    j.result_mesh = s.text(11);
    j.result_report = parse_json_or(s.text(12), nullptr);
    j.result_stats = parse_json_or(s.text(13), nullptr);
    j.seconds = s.real(14);
    j.version = static_cast<std::uint64_t>(s.integer(15));
    j.owner = s.text(16);
    j.attempt = static_cast<int>(s.integer(17));
    return j;
  }

  fs::path dir_;
  DirBlobs blobs_;
  sqlite3* db_ = nullptr;
  std::mutex mu_;
  std::mutex listener_mu_;
  std::function<void(const std::string&, const std::string&)> listener_;
};

}  // namespace

std::unique_ptr<Store> open_sqlite_store(const std::string& data_dir) { return std::make_unique<SqliteStore>(data_dir); }

}  // namespace facet::jobs
