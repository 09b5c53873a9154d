#include <openssl/evp.h>
#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <mutex>
#include <random>
#include <stdexcept>

#include "server/jobs/store.h"

namespace facet::jobs {

namespace fs = std::filesystem;

const char* to_string(JobStatus s) {
  switch (s) {
    case JobStatus::Queued: return "queued";
    case JobStatus::Running: return "running";
    case JobStatus::Succeeded: return "succeeded";
    case JobStatus::Failed: return "failed";
    case JobStatus::Cancelled: return "cancelled";
  }
  return "queued";
}

std::optional<JobStatus> parse_status(std::string_view s) {
  for (JobStatus x : {JobStatus::Queued, JobStatus::Running, JobStatus::Succeeded, JobStatus::Failed, JobStatus::Cancelled})
    if (s == to_string(x)) return x;
  return std::nullopt;
}

Sha256::Sha256() : ctx_(EVP_MD_CTX_new()) {
  if (!ctx_ || EVP_DigestInit_ex(static_cast<EVP_MD_CTX*>(ctx_), EVP_sha256(), nullptr) != 1)
    throw std::runtime_error("SHA-256 unavailable");
}
Sha256::~Sha256() { EVP_MD_CTX_free(static_cast<EVP_MD_CTX*>(ctx_)); }
void Sha256::update(const void* data, std::size_t size) { EVP_DigestUpdate(static_cast<EVP_MD_CTX*>(ctx_), data, size); }
std::string Sha256::hex() {
  unsigned char digest[32];
  unsigned int n = 0;
  EVP_DigestFinal_ex(static_cast<EVP_MD_CTX*>(ctx_), digest, &n);
  static const char* h = "0123456789abcdef";
  std::string out;
  for (unsigned i = 0; i < n; ++i) {
    out += h[digest[i] >> 4];
    out += h[digest[i] & 15];
  }
  return out;
}

std::string iso_time_from_now(double seconds) {
  const auto now = std::chrono::system_clock::now() + std::chrono::milliseconds(static_cast<long long>(seconds * 1000));
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm;
  gmtime_r(&t, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[48];
  std::snprintf(out, sizeof out, "%s.%03dZ", buf, static_cast<int>(ms));
  return out;
}
std::string iso_time_now() { return iso_time_from_now(0); }

std::string random_id(const std::string& prefix) {
  static thread_local std::mt19937_64 rng{std::random_device{}() ^ (std::uint64_t(::getpid()) << 32) ^
                                          std::uint64_t(std::chrono::steady_clock::now().time_since_epoch().count())};
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(rng()));
  return prefix + buf;
}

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

json parse_or(const std::string& s, json fallback) {
  if (s.empty()) return fallback;
  json j = json::parse(s, nullptr, false);
  return j.is_discarded() ? fallback : j;
}

#define MESH_COLUMNS "id, format, sha256, bytes, stats, created_at, source_job, name"

class SqliteStore final : public Store {
 public:
  explicit SqliteStore(const std::string& dir) : dir_(dir) {
    fs::create_directories(dir_ / "blobs");
    fs::create_directories(dir_ / "tmp");
    // Temporary files of a previous run are incomplete by definition.
    for (const auto& e : fs::directory_iterator(dir_ / "tmp")) fs::remove_all(e.path());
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
    exec("UPDATE meta SET value = '2' WHERE key = 'schema_version'");
    exec("CREATE INDEX IF NOT EXISTS meshes_created ON meshes(created_at)");
  }
  ~SqliteStore() override { sqlite3_close(db_); }

  std::string temp_path() override { return (dir_ / "tmp" / random_id("upload-")).string(); }

  std::string blob_path(const std::string& sha) const override {
    return (dir_ / "blobs" / sha.substr(0, 2) / sha).string();
  }

  std::string commit_blob(const std::string& temp_file, const std::string& sha) override {
    const fs::path target = blob_path(sha);
    fs::create_directories(target.parent_path());
    std::error_code ec;
    if (fs::exists(target)) {
      fs::remove(temp_file, ec);
    } else {
      // fsync the data before the rename makes it visible.
      if (FILE* f = std::fopen(temp_file.c_str(), "rb")) {
        ::fsync(fileno(f));
        std::fclose(f);
      }
      fs::rename(temp_file, target);
    }
    return sha;
  }

  void put_mesh(const MeshRecord& m) override {
    std::lock_guard lock(mu_);
    Statement s(db_, "INSERT OR REPLACE INTO meshes (" MESH_COLUMNS ") VALUES (?,?,?,?,?,?,?,?)");
    s.bind(1, m.id).bind(2, m.format).bind(3, m.sha256).bind_int(4, static_cast<long long>(m.bytes)).bind(5, m.stats.dump())
        .bind(6, m.created_at).bind(7, m.source_job).bind(8, m.name);
    s.step();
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

  void put_job(const JobRecord& j) override {
    std::lock_guard lock(mu_);
    Statement s(db_, "INSERT OR REPLACE INTO jobs VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
    s.bind(1, j.id).bind(2, j.type).bind(3, j.input_mesh).bind(4, j.params.dump()).bind(5, std::string(to_string(j.status)))
        .bind(6, j.progress).bind(7, j.stage).bind(8, j.created_at).bind(9, j.started_at).bind(10, j.finished_at)
        .bind(11, j.error).bind(12, j.result_mesh).bind(13, j.result_report.is_null() ? std::string() : j.result_report.dump())
        .bind(14, j.result_stats.is_null() ? std::string() : j.result_stats.dump()).bind(15, j.seconds);
    s.step();
  }

  std::optional<JobRecord> get_job(const std::string& id) override {
    std::lock_guard lock(mu_);
    Statement s(db_, "SELECT * FROM jobs WHERE id = ?");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return row(s);
  }

  std::vector<JobRecord> list_jobs(std::optional<JobStatus> status, const std::string& type, std::size_t limit) override {
    std::lock_guard lock(mu_);
    Statement s(db_, "SELECT * FROM jobs WHERE (?1 = '' OR status = ?1) AND (?2 = '' OR type = ?2) ORDER BY created_at DESC, rowid DESC LIMIT ?3");
    s.bind(1, status ? std::string(to_string(*status)) : std::string()).bind(2, type).bind_int(3, static_cast<long long>(limit));
    std::vector<JobRecord> out;
    while (s.step()) out.push_back(row(s));
    return out;
  }

  std::vector<JobRecord> unfinished_jobs() override {
    std::lock_guard lock(mu_);
    Statement s(db_, "SELECT * FROM jobs WHERE status IN ('queued', 'running') ORDER BY created_at, rowid");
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
      return s.step() && fs::is_directory(dir_ / "blobs");
    } catch (const std::exception&) {
      return false;
    }
  }

 private:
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
    m.stats = parse_or(s.text(4), json::object());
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
    if (c.integer(0) == 0) {
      std::error_code ec;
      fs::remove(blob_path(sha), ec);
    }
    return true;
  }

  static JobRecord row(const Statement& s) {
    JobRecord j;
    j.id = s.text(0);
    j.type = s.text(1);
    j.input_mesh = s.text(2);
    j.params = parse_or(s.text(3), json::object());
    j.status = parse_status(s.text(4)).value_or(JobStatus::Queued);
    j.progress = s.real(5);
    j.stage = s.text(6);
    j.created_at = s.text(7);
    j.started_at = s.text(8);
    j.finished_at = s.text(9);
    j.error = s.text(10);
    j.result_mesh = s.text(11);
    j.result_report = parse_or(s.text(12), nullptr);
    j.result_stats = parse_or(s.text(13), nullptr);
    j.seconds = s.real(14);
    return j;
  }

  fs::path dir_;
  sqlite3* db_ = nullptr;
  std::mutex mu_;
};

}  // namespace

std::unique_ptr<Store> open_sqlite_store(const std::string& data_dir) { return std::make_unique<SqliteStore>(data_dir); }

}  // namespace facet::jobs
