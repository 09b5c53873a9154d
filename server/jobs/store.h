#pragma once
// The store: mesh files (content-addressed blobs, written to a temporary name and committed
// atomically, so a crash never leaves a half file), records of meshes and jobs, and the job
// queue with leases. Two implementations: SQLite with blobs in the data directory (one
// machine), and PostgreSQL with blobs as large objects or in a shared directory (several
// replicas; server/jobs/postgres_store.cpp).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <stdexcept>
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
  // The queue's bookkeeping (not part of the API record):
  std::uint64_t version = 0;  //!< raised by every visible change (events use it)
  std::string owner;          //!< the replica holding the lease while running
  int attempt = 0;            //!< how many times the job was claimed
};

//! The store cannot be reached (the database is down or restarting): the API answers 503
//! and the workers wait and retry.
struct StoreUnavailable : std::runtime_error {
  using std::runtime_error::runtime_error;
};

//! The job record of SPEC §4 as the API and `facet run --json` show it.
json job_record_json(const JobRecord& record);

class Store {
 public:
  virtual ~Store() = default;

  // ---- blobs ----
  //! A new temporary file name on this machine (for an upload or a result being written).
  virtual std::string temp_path() = 0;
  //! Moves a finished temporary file into the blob store; returns its SHA-256. The commit is
  //! atomic (rename, or one transaction); an equal blob already stored is kept.
  virtual std::string commit_blob(const std::string& temp_file, const std::string& sha256) = 0;
  //! A local file holding the blob (fetched into this replica's cache when blobs are remote).
  virtual std::string local_blob(const std::string& sha256) = 0;

  // ---- meshes ----
  virtual void put_mesh(const MeshRecord& mesh) = 0;
  virtual std::optional<MeshRecord> get_mesh(const std::string& id) = 0;
  //! Removes the record, and the blob when no other record uses it.
  virtual bool delete_mesh(const std::string& id) = 0;
  //! Meshes newest first; uploads only (no job results) when `uploads_only`.
  virtual std::vector<MeshRecord> list_meshes(bool uploads_only, std::size_t limit) = 0;

  // ---- jobs ----
  virtual std::optional<JobRecord> get_job(const std::string& id) = 0;
  //! Newest first; empty filters match everything.
  virtual std::vector<JobRecord> list_jobs(std::optional<JobStatus> status, const std::string& type, std::size_t limit) = 0;
  //! Removes finished jobs (and their result meshes) that finished before `before` (ISO time).
  virtual std::size_t remove_finished_before(const std::string& before) = 0;
  //! Removes blobs that no mesh record names and that are older than `older_than_seconds`
  //! (left by a run whose lease was lost, or an upload that failed after its commit).
  virtual std::size_t remove_unused_blobs(double older_than_seconds) = 0;
  //! Total bytes of stored blobs.
  virtual std::uint64_t stored_bytes() = 0;
  //! The records and blobs can be reached.
  virtual bool healthy() = 0;

  // ---- the queue ----
  // A replica claims a job for a lease, renews the lease while it runs, and writes the end
  // only while it still holds it (same owner and attempt): a job whose replica dies is
  // claimed again once its lease has run out, and its result is stored exactly once.

  //! Inserts a new queued job; false when `max_queued` jobs are queued already.
  virtual bool enqueue_job(const JobRecord& job, std::size_t max_queued) = 0;
  //! Claims the oldest queued job, or a running one whose lease ran out, for `owner`; a job
  //! claimed `max_attempts` times already fails instead (its replicas kept dying).
  virtual std::optional<JobRecord> claim_job(const std::string& owner, double lease_seconds, int max_attempts) = 0;
  enum class Lease { Held, CancelRequested, Lost };
  //! Renews the lease of a running job and writes its progress, stage and version.
  virtual Lease renew_job(const JobRecord& job, double lease_seconds) = 0;
  //! Writes the end of a run (succeeded, failed, cancelled; or queued again, at shutdown)
  //! with its result mesh, in one transaction, if `job.owner` still holds the lease.
  virtual bool finish_job(const JobRecord& job, const std::optional<MeshRecord>& result) = 0;
  enum class Cancel { Unknown, Cancelled, Requested, Finished };
  //! Cancels a queued job, or asks the replica running it to stop (it gets a "cancel" change).
  virtual Cancel cancel_job(const std::string& id) = 0;
  //! Queues again the jobs that `owner` was running when it stopped (it restarted).
  virtual std::size_t release_jobs(const std::string& owner) = 0;
  virtual std::size_t queued_jobs() = 0;
  //! `listener(kind, id)` runs when a job changes, from any replica: kind "queued" (a job to
  //! claim), "changed" (its record), "cancel" (asked to stop); kind "" means anything may have
  //! changed (the store reconnected). It runs on the store's listening thread or on the
  //! caller's, under the store's listener lock: it must not call the store.
  virtual void on_change(std::function<void(const std::string& kind, const std::string& id)> listener) = 0;
};

//! Content-addressed files under a directory (DIR/blobs/ab/abcd…, temporaries in DIR/tmp),
//! for the SQLite store and for a directory every replica mounts.
class DirBlobs {
 public:
  //! `shared`: other processes use the directory too, so only temporaries older than a day
  //! are cleared at start (otherwise all of them are).
  DirBlobs(const std::filesystem::path& dir, bool shared);
  std::string temp_path() const;
  std::string commit(const std::string& temp_file, const std::string& sha256) const;
  std::string path(const std::string& sha256) const;
  void remove(const std::string& sha256) const;
  bool healthy() const;

 private:
  std::filesystem::path dir_;
};

//! The error of a job whose replica stopped (crashed, was killed, lost the store) during
//! each of its `attempts` runs.
std::string attempts_error(long long attempts);
//! `text` parsed as JSON, or `fallback` when it is empty or not JSON.
json parse_json_or(const std::string& text, json fallback);

//! The single-machine store: blobs under DATA/blobs, records in DATA/facet.sqlite (WAL).
std::unique_ptr<Store> open_sqlite_store(const std::string& data_dir);

struct PostgresOptions {
  std::string url;           //!< libpq connection string or postgresql:// URL
  std::string artifact_dir;  //!< blobs in this shared directory; empty: PostgreSQL large objects
  std::string cache_dir;     //!< this replica's copies of large objects it has read
};
//! The cluster store: records, queue and (by default) blobs in PostgreSQL; changes cross
//! replicas by LISTEN/NOTIFY. Throws StoreUnavailable when the server cannot be reached.
std::unique_ptr<Store> open_postgres_store(const PostgresOptions& options);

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
