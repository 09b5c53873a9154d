#pragma once
// JobManager: the worker pool (separate from the HTTP threads) over the store's queue, live
// progress and events, cancellation, the run-time limit, leases, restart recovery and
// graceful shutdown. The queue is in the store, so several replicas on one PostgreSQL share
// it: a worker claims a job for a lease that a heartbeat renews, progress reaches the store
// (and other replicas' event streams) from the heartbeat, and a cancel reaches the replica
// running the job through the store. One Progress object per running job carries both
// progress and cancellation into the algorithm.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "core/mesh/errors.h"
#include "server/jobs/registry.h"
#include "server/jobs/scene_json.h"
#include "server/jobs/store.h"

namespace facet::jobs {

struct Limits {
  std::size_t max_upload_bytes = std::size_t(512) << 20;  //!< 413 above
  std::size_t max_faces = 50'000'000;                     //!< 422 above
  std::size_t max_grid_cells = std::size_t(512) * 512 * 512;  //!< 422 above
  double max_job_seconds = 3600;                          //!< then failed
  std::size_t max_queued = 1000;                          //!< 429 above
  double retention_days = 0;                              //!< 0 keeps results for ever
};

//! The queue is full (429).
struct QueueFull : std::runtime_error {
  QueueFull(std::size_t limit, double retry_after)
      : std::runtime_error("the queue holds its limit of " + std::to_string(limit) + " jobs"), retry_after_seconds(retry_after) {}
  double retry_after_seconds;
};


struct JobCounts {
  std::map<std::pair<std::string, std::string>, std::uint64_t> finished;  //!< (type, status) → count
  std::vector<double> duration_buckets;  //!< upper bounds, seconds
  std::map<std::string, std::vector<std::uint64_t>> duration_counts;  //!< per type, cumulative per bucket
  std::map<std::string, double> duration_sum;
  std::size_t queued = 0, running = 0;
};

//! How this replica takes part in the shared queue.
struct QueueOptions {
  std::string replica_id;     //!< the lease owner's name (FACET_REPLICA_ID); empty: "local" for
                              //!< SQLite, the host name and a random suffix for PostgreSQL
  double lease_seconds = 30;  //!< a dead replica's job is claimed again after this
  int max_attempts = 3;       //!< claims of one job before it fails
  double poll_seconds = 1;    //!< workers look at the queue at least this often
};

class JobManager {
 public:
  JobManager(Store& store, const JobRegistry& registry, Limits limits, int workers, QueueOptions queue = {});
  ~JobManager();

  //! Validates input.mesh, stores and queues the job; throws ParamErrors, QueueFull, or
  //! InvalidInput when the input mesh does not exist.
  JobRecord submit(const JobSpec& spec);
  //! The record with live progress; nullopt for unknown ids.
  std::optional<JobRecord> get(const std::string& id);
  //! Cancels a queued or running job; false when the id is unknown.
  bool cancel(const std::string& id);
  //! Waits until the job's state differs from `version` (or the timeout passes); returns
  //! the record and its new version. Unknown ids give nullopt.
  std::optional<std::pair<JobRecord, std::uint64_t>> wait_change(const std::string& id, std::uint64_t version,
                                                                   std::chrono::milliseconds timeout);
  //! Stores an uploaded or produced mesh file (a temporary file of the store) after decoding
  //! it; throws Unprocessable naming the problem when it cannot be read or is over a limit.
  MeshRecord add_mesh_file(const std::string& temp_file, const std::string& format, const std::string& sha256,
                           std::uint64_t bytes, const std::string& source_job = "", const std::string& name = "");
  //! Decodes a stored mesh.
  Mesh load_mesh(const MeshRecord& record);
  //! The stored meshes that scene `mesh` nodes name, for checking a job before it is
  //! submitted (the box from the record; the mesh is read only if the scene is evaluated).
  const SceneMeshes& scene_meshes() const { return *scene_meshes_; }

  //! Stops taking jobs; lets running jobs finish for `grace`, then cancels them and puts
  //! them back in the queue (in the store) for the next start.
  void shutdown(std::chrono::milliseconds grace);

  JobCounts counts();
  const Limits& limits() const { return limits_; }
  const QueueOptions& queue_options() const { return queue_; }
  Store& store() { return store_; }

 private:
  struct Live;
  void worker_loop();
  void watchdog_loop();
  void heartbeat(const std::shared_ptr<Live>& live, std::chrono::steady_clock::time_point now);
  void run(const std::shared_ptr<Live>& live);
  void on_store_change(const std::string& kind, const std::string& id);
  template <class F>
  auto waiting_for_store(Live& live, F&& fn) -> decltype(fn());
  bool giving_up();
  std::shared_ptr<Live> find_live(const std::string& id);

  class StoredMeshes;
  Store& store_;
  const JobRegistry& registry_;
  std::unique_ptr<SceneMeshes> scene_meshes_;  // a StoredMeshes for checks
  Limits limits_;
  QueueOptions queue_;
  std::mutex mu_;
  std::condition_variable queue_cv_;   // workers: maybe a job to claim
  std::uint64_t queue_gen_ = 1;        // raised by "queued" changes and by claims
  std::condition_variable change_cv_;  // waiters on jobs running elsewhere
  std::uint64_t change_gen_ = 0;       // raised by every change in the store
  std::map<std::string, std::shared_ptr<Live>> live_;  // jobs running here
  std::vector<std::thread> workers_;
  std::thread watchdog_;
  std::atomic<bool> stopping_{false};
  std::atomic<bool> accepting_{true};
  std::chrono::steady_clock::time_point give_up_{std::chrono::steady_clock::time_point::max()};  // shutdown: stop retrying the store
  double mean_job_seconds_ = 1.0;
  JobCounts counts_;
};

}  // namespace facet::jobs
