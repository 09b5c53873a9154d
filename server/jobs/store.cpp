// What both stores share: status names, the job record's JSON, SHA-256, times and ids,
// and content-addressed blob directories.
#include <openssl/evp.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <random>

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

json job_record_json(const JobRecord& r) {
  json j = {{"id", r.id},
            {"type", r.type},
            {"status", to_string(r.status)},
            {"progress", r.progress},
            {"stage", r.stage},
            {"created_at", r.created_at},
            {"started_at", r.started_at.empty() ? json(nullptr) : json(r.started_at)},
            {"finished_at", r.finished_at.empty() ? json(nullptr) : json(r.finished_at)},
            {"error", r.error.empty() ? json(nullptr) : json(r.error)},
            {"input", r.input_mesh.empty() ? json::object() : json{{"mesh", r.input_mesh}}},
            {"params", r.params},
            {"result", nullptr},
            {"links",
             {{"self", "/v1/jobs/" + r.id}, {"events", "/v1/jobs/" + r.id + "/events"}, {"result", "/v1/jobs/" + r.id + "/result"}}}};
  if (r.status == JobStatus::Succeeded) {
    j["result"] = {{"mesh", r.result_mesh.empty() ? json(nullptr) : json(r.result_mesh)},
                   {"stats", r.result_stats},
                   {"report", r.result_report}};
    j["seconds"] = r.seconds;
  }
  return j;
}

std::string attempts_error(long long attempts) {
  return "the job was started " + std::to_string(attempts) +
         " times and its replica stopped each time (crashed, was killed, or lost the store); it is not tried again";
}

json parse_json_or(const std::string& text, json fallback) {
  if (text.empty()) return fallback;
  json j = json::parse(text, nullptr, false);
  return j.is_discarded() ? fallback : j;
}

DirBlobs::DirBlobs(const fs::path& dir, bool shared) : dir_(dir) {
  fs::create_directories(dir_ / "blobs");
  fs::create_directories(dir_ / "tmp");
  // Temporary files of a previous run are incomplete by definition; in a shared directory
  // only old ones are surely nobody's.
  const auto cutoff = fs::file_time_type::clock::now() - std::chrono::hours(24);
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir_ / "tmp"))
    if (!shared || fs::last_write_time(e.path(), ec) < cutoff) fs::remove_all(e.path(), ec);
}

std::string DirBlobs::temp_path() const {
  std::error_code ec;
  fs::create_directories(dir_ / "tmp", ec);  // again, should someone have removed it
  return (dir_ / "tmp" / random_id("upload-")).string();
}

std::string DirBlobs::path(const std::string& sha) const { return (dir_ / "blobs" / sha.substr(0, 2) / sha).string(); }

std::string DirBlobs::commit(const std::string& temp_file, const std::string& sha) const {
  const fs::path target = path(sha);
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

void DirBlobs::remove(const std::string& sha) const {
  std::error_code ec;
  fs::remove(path(sha), ec);
}

bool DirBlobs::healthy() const { return fs::is_directory(dir_ / "blobs"); }

}  // namespace facet::jobs
