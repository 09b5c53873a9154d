#pragma once
// The store: mesh files (content-addressed blobs under the data directory, written to a
// temporary name and renamed, so a crash never leaves a half file) and records of meshes
// and jobs. Behind this interface so a shared database and object store can replace the
// single-machine SQLite implementation.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace facet::jobs {

using json = nlohmann::json;

struct MeshRecord {
  std::string id;
  std::string format;  //!< obj, ply, stl, off, gltf, glb
  std::string sha256;  //!< of the blob
  std::uint64_t bytes = 0;
  json stats = json::object();
  std::string created_at;
  std::string source_job;  //!< the job that made it; empty for uploads
  std::string name;        //!< the uploaded file's name (?name=), for people; may be empty
};

enum class JobStatus { Queued, Running, Succeeded, Failed, Cancelled };
const char* to_string(JobStatus s);
std::optional<JobStatus> parse_status(std::string_view s);
inline bool is_terminal(JobStatus s) { return s == JobStatus::Succeeded || s == JobStatus::Failed || s == JobStatus::Cancelled; }

struct JobRecord {
  std::string id, type;
  std::string input_mesh;  //!< empty when the type takes none
  json params = json::object();
  JobStatus status = JobStatus::Queued;
  double progress = 0;
  std::string stage;
  std::string created_at, started_at, finished_at;
  std::string error;
  std::string result_mesh;
  json result_report;  //!< null until succeeded
  json result_stats;
  double seconds = 0;  //!< run time
};

//! The job record of SPEC §4 as the API and `facet run --json` show it.
json job_record_json(const JobRecord& record);

class Store {
 public:
  virtual ~Store() = default;

  //! A new temporary file name inside the store (same file system as the blobs).
  virtual std::string temp_path() = 0;
  //! Moves a finished temporary file into the blob store; returns its SHA-256. The file is
  //! renamed into place atomically; an equal blob already stored is kept.
  virtual std::string commit_blob(const std::string& temp_file, const std::string& sha256) = 0;
  virtual std::string blob_path(const std::string& sha256) const = 0;

  virtual void put_mesh(const MeshRecord& mesh) = 0;
  virtual std::optional<MeshRecord> get_mesh(const std::string& id) = 0;
  //! Removes the record, and the blob when no other record uses it.
  virtual bool delete_mesh(const std::string& id) = 0;
  //! Meshes newest first; uploads only (no job results) when `uploads_only`.
  virtual std::vector<MeshRecord> list_meshes(bool uploads_only, std::size_t limit) = 0;

  virtual void put_job(const JobRecord& job) = 0;  //!< insert or replace
  virtual std::optional<JobRecord> get_job(const std::string& id) = 0;
  //! Newest first; empty filters match everything.
  virtual std::vector<JobRecord> list_jobs(std::optional<JobStatus> status, const std::string& type, std::size_t limit) = 0;
  //! Jobs that were queued or running, oldest first (to run again after a restart).
  virtual std::vector<JobRecord> unfinished_jobs() = 0;
  //! Removes finished jobs (and their result meshes) that finished before `before` (ISO time).
  virtual std::size_t remove_finished_before(const std::string& before) = 0;
  //! Total bytes of stored blobs.
  virtual std::uint64_t stored_bytes() = 0;
  virtual bool healthy() = 0;
};

//! The single-machine store: blobs under DATA/blobs, records in DATA/facet.sqlite (WAL).
std::unique_ptr<Store> open_sqlite_store(const std::string& data_dir);

//! Streaming SHA-256 (OpenSSL).
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void update(const void* data, std::size_t size);
  std::string hex();  //!< finishes the digest

 private:
  void* ctx_;
};

//! Current UTC time as ISO 8601 with milliseconds ("2026-12-13T22:53:16.123Z").
std::string iso_time_now();
//! ISO 8601 time `seconds` from now (negative: in the past).
std::string iso_time_from_now(double seconds);
//! A random identifier: prefix + 16 hex digits.
std::string random_id(const std::string& prefix);

}  // namespace facet::jobs
