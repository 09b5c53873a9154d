#include "server/jobs/job_manager.h"

#include <fstream>

#include "core/io/mesh_io.h"

namespace facet::jobs {

using Clock = std::chrono::steady_clock;

// A queued or running job: its record, and the Progress the algorithm reports to and
// checks for cancellation.
struct JobManager::Live : Progress {
  std::mutex m;
  std::condition_variable cv;
  JobRecord rec;
  std::uint64_t version = 1;
  Clock::time_point started;
  bool running = false;
  bool timed_out = false;
  bool requeue = false;  // cancelled by shutdown: back to the queue

  void bump() {
    ++version;
    cv.notify_all();
  }

 protected:
  void on_update(std::string_view stage, double fraction) override {
    std::lock_guard lock(m);
    fraction = std::clamp(fraction, 0.0, 1.0);
    if (stage != rec.stage || fraction - rec.progress >= 0.005 || fraction == 1.0) {
      rec.progress = std::max(rec.progress, fraction);
      rec.stage = stage;
      bump();
    }
  }
};

// Scene `mesh` nodes name stored meshes. The box comes from the record's stats; with
// `read_now` (a run) each mesh is read when the scene is parsed, once per id, so a mesh that
// cannot be read fails the job there rather than inside the parallel evaluation.
class JobManager::StoredMeshes final : public SceneMeshes {
 public:
  StoredMeshes(JobManager& manager, bool read_now) : manager_(manager), read_now_(read_now) {}
  Found find(const std::string& id) const override {
    const std::optional<MeshRecord> rec = manager_.store_.get_mesh(id);
    if (!rec) throw InvalidInput("no mesh with id '" + id + "'");
    Found found;
    found.box = stats_bbox(rec->stats);
    if (!read_now_) {
      found.load = [&manager = manager_, r = *rec] { return std::make_shared<const Mesh>(manager.load_mesh(r)); };
      return found;
    }
    std::shared_ptr<const Mesh>& mesh = read_[id];
    if (!mesh) mesh = std::make_shared<const Mesh>(manager_.load_mesh(*rec));
    found.load = [mesh] { return mesh; };
    return found;
  }

 private:
  JobManager& manager_;
  bool read_now_;
  mutable std::map<std::string, std::shared_ptr<const Mesh>> read_;
};

JobManager::JobManager(Store& store, const JobRegistry& registry, Limits limits, int workers)
    : store_(store), registry_(registry), scene_meshes_(std::make_unique<StoredMeshes>(*this, false)), limits_(limits) {
  counts_.duration_buckets = {0.01, 0.05, 0.1, 0.5, 1, 5, 10, 60, 300, 1800, 3600};
  // Jobs that were queued or running when the last process ended run again.
  for (JobRecord j : store_.unfinished_jobs()) {
    j.status = JobStatus::Queued;
    j.progress = 0;
    j.stage.clear();
    j.started_at.clear();
    store_.put_job(j);
    auto live = std::make_shared<Live>();
    live->rec = j;
    live_[j.id] = live;
    queue_.push_back(j.id);
  }
  for (int i = 0; i < std::max(1, workers); ++i) workers_.emplace_back([this] { worker_loop(); });
  watchdog_ = std::thread([this] { watchdog_loop(); });
}

JobManager::~JobManager() { shutdown(std::chrono::milliseconds(0)); }

JobRecord JobManager::submit(const JobSpec& spec) {
  if (!accepting_) throw std::runtime_error("the server is shutting down");
  std::optional<MeshRecord> input;
  if (spec.mesh && !(input = store_.get_mesh(*spec.mesh)))
    throw ParamErrors(std::vector<ParamError>{{"/input/mesh", "no mesh with id '" + *spec.mesh + "'"}});
  check_job_size(*spec.type, input ? input->stats : json(), spec.params, JobInputs{nullptr, spec.mesh.has_value(), scene_meshes_.get()},
                 {limits_.max_faces, limits_.max_grid_cells});
  auto live = std::make_shared<Live>();
  JobRecord& r = live->rec;
  r.id = random_id("j-");
  r.type = spec.type->name;
  r.input_mesh = spec.mesh.value_or("");
  r.params = spec.params;
  r.created_at = iso_time_now();
  std::lock_guard lock(mu_);
  if (queue_.size() >= limits_.max_queued) {
    const double per_worker = mean_job_seconds_ * double(queue_.size()) / double(workers_.size());
    throw QueueFull(limits_.max_queued, std::clamp(per_worker, 1.0, 3600.0));
  }
  store_.put_job(r);
  live_[r.id] = live;
  queue_.push_back(r.id);
  queue_cv_.notify_one();
  return r;
}

std::optional<JobRecord> JobManager::get(const std::string& id) {
  std::shared_ptr<Live> live;
  {
    std::lock_guard lock(mu_);
    auto it = live_.find(id);
    if (it != live_.end()) live = it->second;
  }
  if (live) {
    std::lock_guard lock(live->m);
    return live->rec;
  }
  return store_.get_job(id);
}

bool JobManager::cancel(const std::string& id) {
  std::shared_ptr<Live> live;
  {
    std::lock_guard lock(mu_);
    auto it = live_.find(id);
    if (it != live_.end()) live = it->second;
  }
  if (!live) return store_.get_job(id).has_value();
  std::unique_lock lock(live->m);
  if (live->rec.status == JobStatus::Queued) {
    live->rec.status = JobStatus::Cancelled;
    live->rec.finished_at = iso_time_now();
    live->rec.error = "cancelled before it started";
    store_.put_job(live->rec);
    live->bump();
    lock.unlock();
    std::lock_guard g(mu_);
    ++counts_.finished[{live->rec.type, "cancelled"}];
    live_.erase(id);  // the worker skips ids it does not find
    return true;
  }
  live->cancel();  // the algorithm throws Cancelled at its next progress update
  return true;
}

std::optional<std::pair<JobRecord, std::uint64_t>> JobManager::wait_change(const std::string& id, std::uint64_t version,
                                                                             std::chrono::milliseconds timeout) {
  std::shared_ptr<Live> live;
  {
    std::lock_guard lock(mu_);
    auto it = live_.find(id);
    if (it != live_.end()) live = it->second;
  }
  if (!live) {
    auto r = store_.get_job(id);
    if (!r) return std::nullopt;
    return std::pair{*r, std::uint64_t(version + 1)};
  }
  std::unique_lock lock(live->m);
  live->cv.wait_for(lock, timeout, [&] { return live->version != version; });
  return std::pair{live->rec, live->version};
}

MeshRecord JobManager::add_mesh_file(const std::string& temp_file, const std::string& format, const std::string& sha256,
                                     std::uint64_t bytes, const std::string& source_job, const std::string& name) {
  std::error_code ec;
  Mesh mesh;
  io::Format f = io::parse_format(format);
  try {
    const std::string data = io::read_file(temp_file, limits_.max_upload_bytes + 1);
    if (f == io::Format::Unknown) f = io::sniff_format(data);
    if (f == io::Format::Unknown)
      throw Unprocessable("the body is not a mesh file this server reads (OBJ, PLY, STL, OFF, glTF, GLB); name one with ?format=");
    io::ReadOptions ro;
    ro.max_bytes = limits_.max_upload_bytes + 1;
    mesh = io::read_mesh(data, f, std::string("upload.") + io::format_name(f), ro);
  } catch (const Unprocessable&) {
    std::filesystem::remove(temp_file, ec);
    throw;
  } catch (const InvalidInput& e) {
    std::filesystem::remove(temp_file, ec);
    throw Unprocessable(e.what());
  }
  if (mesh.num_faces() > limits_.max_faces) {
    std::filesystem::remove(temp_file, ec);
    throw Unprocessable("the mesh has " + std::to_string(mesh.num_faces()) + " faces, over the limit of " +
                        std::to_string(limits_.max_faces) + " (raise it with --max-faces or FACET_MAX_FACES)");
  }
  MeshRecord rec;
  rec.id = random_id("m-");
  rec.format = io::format_name(f);
  rec.sha256 = store_.commit_blob(temp_file, sha256);
  rec.bytes = bytes;
  rec.stats = mesh_stats(mesh);
  rec.created_at = iso_time_now();
  rec.source_job = source_job;
  rec.name = name;
  store_.put_mesh(rec);
  return rec;
}

Mesh JobManager::load_mesh(const MeshRecord& record) {
  const std::string data = io::read_file(store_.blob_path(record.sha256));
  io::ReadOptions ro;
  ro.max_bytes = std::max<std::size_t>(limits_.max_upload_bytes, data.size()) + 1;
  return io::read_mesh(data, io::parse_format(record.format), "mesh " + record.id, ro);
}

void JobManager::worker_loop() {
  for (;;) {
    std::shared_ptr<Live> live;
    {
      std::unique_lock lock(mu_);
      queue_cv_.wait(lock, [&] { return stopping_ || (!queue_.empty() && accepting_); });
      if (stopping_ || !accepting_) return;
      const std::string id = queue_.front();
      queue_.pop_front();
      auto it = live_.find(id);
      if (it == live_.end()) continue;  // cancelled while queued
      live = it->second;
      std::lock_guard g(live->m);
      if (live->rec.status != JobStatus::Queued) continue;
      live->rec.status = JobStatus::Running;
      live->rec.started_at = iso_time_now();
      live->running = true;
      live->started = Clock::now();
      live->bump();
      store_.put_job(live->rec);
    }
    run(live);
  }
}

void JobManager::run(const std::shared_ptr<Live>& live) {
  JobRecord snapshot;
  {
    std::lock_guard g(live->m);
    snapshot = live->rec;
  }
  std::string error;
  JobStatus status = JobStatus::Failed;
  std::string result_mesh;
  json report, stats;
  try {
    const JobType* type = registry_.find(snapshot.type);
    if (!type) throw InvalidInput("unknown job type '" + snapshot.type + "'");
    std::optional<Mesh> input;
    if (!snapshot.input_mesh.empty()) {
      auto rec = store_.get_mesh(snapshot.input_mesh);
      if (!rec) throw InvalidInput("input mesh '" + snapshot.input_mesh + "' no longer exists");
      live->update("load", 0.0);
      input = load_mesh(*rec);
    }
    const StoredMeshes scene_meshes(*this, true);
    JobResult result = type->run(JobInputs{input ? &*input : nullptr, input.has_value(), &scene_meshes}, snapshot.params, *live);
    report = result.report;
    if (result.mesh) {
      live->update("encode", 1.0);
      const std::string bytes = encode_result(
          result, io::Format::Glb, json{{"facet", {{"job", snapshot.id}, {"type", snapshot.type}, {"report", report}}}}.dump());
      const std::string tmp = store_.temp_path();
      {
        std::ofstream out(tmp, std::ios::binary);
        out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        if (!out) throw std::runtime_error("cannot write the result");
      }
      Sha256 sha;
      sha.update(bytes.data(), bytes.size());
      MeshRecord m;
      m.id = random_id("m-");
      m.format = "glb";
      m.sha256 = store_.commit_blob(tmp, sha.hex());
      m.bytes = bytes.size();
      m.stats = mesh_stats(*result.mesh);
      m.created_at = iso_time_now();
      m.source_job = snapshot.id;
      store_.put_mesh(m);
      result_mesh = m.id;
      stats = m.stats;
    }
    status = JobStatus::Succeeded;
  } catch (const Cancelled&) {
    std::lock_guard g(live->m);
    if (live->timed_out) {
      error = "the job ran past the run time limit of " + std::to_string(static_cast<long long>(limits_.max_job_seconds)) +
              " s (raise it with --max-job-seconds or FACET_MAX_JOB_SECONDS)";
    } else if (live->requeue) {
      status = JobStatus::Queued;
    } else {
      status = JobStatus::Cancelled;
      error = "cancelled";
    }
  } catch (const std::bad_alloc&) {
    error = "out of memory";
  } catch (const InvalidInput& e) {
    error = e.what();
  } catch (const std::exception& e) {
    error = std::string("internal error: ") + e.what();
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - live->started).count();
  {
    std::lock_guard g(live->m);
    JobRecord& r = live->rec;
    r.status = status;
    live->running = false;
    if (status == JobStatus::Queued) {  // shutdown: runs again at the next start
      r.progress = 0;
      r.stage.clear();
      r.started_at.clear();
    } else {
      r.finished_at = iso_time_now();
      r.seconds = seconds;
      r.error = error;
      if (status == JobStatus::Succeeded) {
        r.progress = 1.0;
        r.stage = "done";
        r.result_mesh = result_mesh;
        r.result_report = report;
        r.result_stats = stats;
      }
    }
    store_.put_job(r);
    live->bump();
  }
  std::lock_guard lock(mu_);
  if (status != JobStatus::Queued) {
    const std::string s = to_string(status);
    ++counts_.finished[{snapshot.type, s}];
    auto& buckets = counts_.duration_counts[snapshot.type];
    buckets.resize(counts_.duration_buckets.size() + 1, 0);
    for (std::size_t i = 0; i < counts_.duration_buckets.size(); ++i)
      if (seconds <= counts_.duration_buckets[i]) ++buckets[i];
    ++buckets.back();
    counts_.duration_sum[snapshot.type] += seconds;
    mean_job_seconds_ = 0.9 * mean_job_seconds_ + 0.1 * seconds;
  }
  live_.erase(snapshot.id);
}

void JobManager::watchdog_loop() {
  auto last_retention = Clock::now() - std::chrono::hours(2);
  while (!stopping_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::vector<std::shared_ptr<Live>> running;
    {
      std::lock_guard lock(mu_);
      for (auto& [id, live] : live_) running.push_back(live);
    }
    for (auto& live : running) {
      std::lock_guard g(live->m);
      if (live->running && std::chrono::duration<double>(Clock::now() - live->started).count() > limits_.max_job_seconds) {
        live->timed_out = true;
        live->cancel();
      }
    }
    if (limits_.retention_days > 0 && Clock::now() - last_retention > std::chrono::hours(1)) {
      last_retention = Clock::now();
      try {
        store_.remove_finished_before(iso_time_from_now(-limits_.retention_days * 86400));
      } catch (const std::exception&) {
      }
    }
  }
}

void JobManager::shutdown(std::chrono::milliseconds grace) {
  if (stopping_.exchange(true)) return;
  accepting_ = false;
  queue_cv_.notify_all();
  const auto deadline = Clock::now() + grace;
  auto any_running = [&] {
    std::lock_guard lock(mu_);
    for (auto& [id, live] : live_)
      if (live->running) return true;
    return false;
  };
  while (any_running() && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  {
    std::lock_guard lock(mu_);
    for (auto& [id, live] : live_) {
      std::lock_guard g(live->m);
      if (live->running) {
        live->requeue = true;
        live->cancel();
      }
    }
  }
  for (auto& t : workers_)
    if (t.joinable()) t.join();
  if (watchdog_.joinable()) watchdog_.join();
}

JobCounts JobManager::counts() {
  std::lock_guard lock(mu_);
  JobCounts c = counts_;
  c.queued = queue_.size();
  c.running = 0;
  for (auto& [id, live] : live_) {
    std::lock_guard g(live->m);
    if (live->running) ++c.running;
  }
  return c;
}

}  // namespace facet::jobs
