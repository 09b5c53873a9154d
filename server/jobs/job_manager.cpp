#include "server/jobs/job_manager.h"

#include <cstdio>
#include <fstream>
#include <utility>

#include "core/io/mesh_io.h"

namespace facet::jobs {

using Clock = std::chrono::steady_clock;

// A job running here: its record, and the Progress the algorithm reports to and checks for
// cancellation. `version` rises with every change; the heartbeat writes it to the store.
struct JobManager::Live : Progress {
  std::mutex m;
  std::condition_variable cv;
  JobRecord rec;
  std::uint64_t version = 1;
  std::uint64_t written = 0;  // the version the store holds
  Clock::time_point started, renewed;
  bool timed_out = false;
  bool requeue = false;  // cancelled by shutdown: back to the queue
  bool lost = false;     // the lease went to another replica: drop the result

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

JobManager::JobManager(Store& store, const JobRegistry& registry, Limits limits, int workers, QueueOptions queue)
    : store_(store),
      registry_(registry),
      scene_meshes_(std::make_unique<StoredMeshes>(*this, false)),
      limits_(limits),
      queue_(std::move(queue)) {
  counts_.duration_buckets = {0.01, 0.05, 0.1, 0.5, 1, 5, 10, 60, 300, 1800, 3600};
  store_.on_change([this](const std::string& kind, const std::string& id) { on_store_change(kind, id); });
  // Jobs this replica was running when its last process ended run again (on one machine:
  // every running job).
  store_.release_jobs(queue_.replica_id);
  for (int i = 0; i < std::max(1, workers); ++i) workers_.emplace_back([this] { worker_loop(); });
  watchdog_ = std::thread([this] { watchdog_loop(); });
}

JobManager::~JobManager() { shutdown(std::chrono::milliseconds(0)); }

void JobManager::on_store_change(const std::string& kind, const std::string& id) {
  if (kind == "cancel") {
    if (auto live = find_live(id)) live->cancel();
  }
  {
    std::lock_guard lock(mu_);
    if (kind == "queued" || kind.empty()) {
      ++queue_gen_;
      queue_cv_.notify_all();
    }
    ++change_gen_;
  }
  change_cv_.notify_all();
}

std::shared_ptr<JobManager::Live> JobManager::find_live(const std::string& id) {
  std::lock_guard lock(mu_);
  auto it = live_.find(id);
  return it == live_.end() ? nullptr : it->second;
}

JobRecord JobManager::submit(const JobSpec& spec) {
  if (!accepting_) throw std::runtime_error("the server is shutting down");
  std::optional<MeshRecord> input;
  if (spec.mesh && !(input = store_.get_mesh(*spec.mesh)))
    throw ParamErrors(std::vector<ParamError>{{"/input/mesh", "no mesh with id '" + *spec.mesh + "'"}});
  check_job_size(*spec.type, input ? input->stats : json(), spec.params, JobInputs{nullptr, spec.mesh.has_value(), scene_meshes_.get()},
                 {limits_.max_faces, limits_.max_grid_cells});
  JobRecord r;
  r.id = random_id("j-");
  r.type = spec.type->name;
  r.input_mesh = spec.mesh.value_or("");
  r.params = spec.params;
  r.created_at = iso_time_now();
  r.version = 1;
  if (!store_.enqueue_job(r, limits_.max_queued)) {
    double mean;
    {
      std::lock_guard lock(mu_);
      mean = mean_job_seconds_;
    }
    const double per_worker = mean * double(limits_.max_queued) / double(workers_.size());
    throw QueueFull(limits_.max_queued, std::clamp(per_worker, 1.0, 3600.0));
  }
  return r;
}

std::optional<JobRecord> JobManager::get(const std::string& id) {
  if (auto live = find_live(id)) {
    std::lock_guard lock(live->m);
    return live->rec;
  }
  return store_.get_job(id);
}

bool JobManager::cancel(const std::string& id) {
  if (auto live = find_live(id)) {
    live->cancel();  // the algorithm throws Cancelled at its next progress update
    return true;
  }
  switch (store_.cancel_job(id)) {
    case Store::Cancel::Unknown: return false;
    case Store::Cancel::Cancelled: {
      std::optional<JobRecord> r = store_.get_job(id);
      std::lock_guard g(mu_);
      ++counts_.finished[{r ? r->type : std::string("unknown"), "cancelled"}];
      return true;
    }
    case Store::Cancel::Requested:  // the replica running it stops it
    case Store::Cancel::Finished: return true;
  }
  return true;
}

std::optional<std::pair<JobRecord, std::uint64_t>> JobManager::wait_change(const std::string& id, std::uint64_t version,
                                                                             std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    if (auto live = find_live(id)) {
      std::unique_lock lock(live->m);
      live->cv.wait_until(lock, deadline, [&] { return live->version != version; });
      return std::pair{live->rec, live->version};
    }
    // Queued, finished, or running on another replica: the store has it; a change anywhere
    // wakes us to look again.
    std::uint64_t gen;
    {
      std::lock_guard lock(mu_);
      gen = change_gen_;
    }
    std::optional<JobRecord> r = store_.get_job(id);
    if (!r) return std::nullopt;
    if (r->version != version || Clock::now() >= deadline) return std::pair{*r, r->version};
    std::unique_lock lock(mu_);
    change_cv_.wait_until(lock, deadline, [&] { return change_gen_ != gen || stopping_; });
    if (stopping_) return std::pair{*r, r->version};
  }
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
  const std::string data = io::read_file(store_.local_blob(record.sha256));
  io::ReadOptions ro;
  ro.max_bytes = std::max<std::size_t>(limits_.max_upload_bytes, data.size()) + 1;
  return io::read_mesh(data, io::parse_format(record.format), "mesh " + record.id, ro);
}

void JobManager::worker_loop() {
  std::uint64_t seen = 0;
  bool store_away = false;  // said once, not at every poll
  for (;;) {
    {
      std::unique_lock lock(mu_);
      queue_cv_.wait_for(lock, std::chrono::duration<double>(queue_.poll_seconds),
                         [&] { return stopping_ || !accepting_ || queue_gen_ != seen; });
      if (stopping_ || !accepting_) return;
      seen = queue_gen_;
    }
    std::optional<JobRecord> job;
    try {
      job = store_.claim_job(queue_.replica_id, queue_.lease_seconds, queue_.max_attempts);
    } catch (const std::exception& e) {  // the store is away: look again at the next poll
      if (!std::exchange(store_away, true)) std::fprintf(stderr, "facet: cannot claim a job: %s\n", e.what());
      continue;
    }
    store_away = false;
    if (!job) continue;
    auto live = std::make_shared<Live>();
    live->rec = *job;
    live->version = live->written = job->version;
    live->started = live->renewed = Clock::now();
    {
      std::lock_guard lock(mu_);
      live_[job->id] = live;
      ++queue_gen_;  // there may be more: another worker looks
      queue_cv_.notify_one();
    }
    run(live);
  }
}

bool JobManager::giving_up() {
  if (!stopping_) return false;
  std::lock_guard l(mu_);
  return Clock::now() > give_up_;
}

// A store step of a running job (reading its input, storing its result): while the store is
// away the job waits, showing so in its stage, rather than failing.
template <class F>
auto JobManager::waiting_for_store(Live& live, F&& fn) -> decltype(fn()) {
  for (;;) {
    try {
      return fn();
    } catch (const StoreUnavailable&) {
      if (live.cancelled() || giving_up()) throw;
      {
        std::lock_guard g(live.m);
        if (live.rec.stage != "waiting for the store") {
          live.rec.stage = "waiting for the store";
          live.bump();
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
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
  std::optional<MeshRecord> result_mesh;
  json report;
  try {
    const JobType* type = registry_.find(snapshot.type);
    if (!type) throw InvalidInput("unknown job type '" + snapshot.type + "'");
    std::optional<Mesh> input;
    if (!snapshot.input_mesh.empty()) {
      auto rec = waiting_for_store(*live, [&] { return store_.get_mesh(snapshot.input_mesh); });
      if (!rec) throw InvalidInput("input mesh '" + snapshot.input_mesh + "' no longer exists");
      live->update("load", 0.0);
      input = waiting_for_store(*live, [&] { return load_mesh(*rec); });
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
      const std::string digest = sha.hex();  // (finishes the digest: once)
      m.sha256 = waiting_for_store(*live, [&] { return store_.commit_blob(tmp, digest); });
      m.bytes = bytes.size();
      m.stats = mesh_stats(*result.mesh);
      m.created_at = iso_time_now();
      m.source_job = snapshot.id;
      result_mesh = m;  // stored with the job's end, in one transaction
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
  } catch (const StoreUnavailable&) {  // a store step the job could not wait out: it runs again
    status = JobStatus::Queued;
  } catch (const std::bad_alloc&) {
    error = "out of memory";
  } catch (const InvalidInput& e) {
    error = e.what();
  } catch (const std::exception& e) {
    error = std::string("internal error: ") + e.what();
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - live->started).count();
  JobRecord end;
  bool lost;
  {
    std::lock_guard g(live->m);
    lost = live->lost;
    end = live->rec;
  }
  end.status = status;
  if (status == JobStatus::Queued) {  // shutdown: runs again at the next start, or elsewhere
    end.progress = 0;
    end.stage.clear();
    end.started_at.clear();
  } else {
    end.finished_at = iso_time_now();
    end.seconds = seconds;
    end.error = error;
    if (status == JobStatus::Succeeded) {
      end.progress = 1.0;
      end.stage = "done";
      end.result_mesh = result_mesh ? result_mesh->id : "";
      end.result_report = report;
      end.result_stats = result_mesh ? result_mesh->stats : json();
    }
  }
  {
    std::lock_guard g(live->m);
    end.version = live->version + 1;
  }
  // The end is stored while this replica holds the lease; a store that is away is waited
  // for (until the shutdown gives up), so a finished result is not lost.
  bool stored = false;
  while (!lost) {
    try {
      stored = store_.finish_job(end, result_mesh);
      break;
    } catch (const StoreUnavailable&) {
      if (giving_up()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "facet: cannot store the end of job %s: %s\n", end.id.c_str(), e.what());
      break;
    }
  }
  if (!stored)
    std::fprintf(stderr, "facet: job %s: this replica no longer holds its lease; its run here is dropped\n", end.id.c_str());
  if (stored) {
    std::lock_guard g(live->m);
    live->rec = end;
    live->version = end.version;
    live->cv.notify_all();
  }
  std::lock_guard lock(mu_);
  if (stored && status != JobStatus::Queued) {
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
  ++change_gen_;
  change_cv_.notify_all();
}

// Writes progress to the store (at most four times a second) and renews the lease (three
// times per lease); the answer may ask the job to stop.
void JobManager::heartbeat(const std::shared_ptr<Live>& live, Clock::time_point now) {
  const auto renew_every = std::chrono::duration<double>(std::min(queue_.lease_seconds / 3, 5.0));
  JobRecord snapshot;
  {
    std::lock_guard g(live->m);
    const bool changed = live->version != live->written && now - live->renewed >= std::chrono::milliseconds(250);
    if (!changed && now - live->renewed < renew_every) return;
    snapshot = live->rec;
    snapshot.version = live->version;
  }
  Store::Lease lease;
  try {
    lease = store_.renew_job(snapshot, queue_.lease_seconds);
  } catch (const std::exception&) {  // the store is away: the lease may run out; finish_job tells
    return;
  }
  std::lock_guard g(live->m);
  live->renewed = now;
  live->written = snapshot.version;
  if (lease == Store::Lease::CancelRequested) live->cancel();
  if (lease == Store::Lease::Lost) {
    live->lost = true;
    live->cancel();
  }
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
    const auto now = Clock::now();
    for (auto& live : running) {
      {
        std::lock_guard g(live->m);
        if (std::chrono::duration<double>(now - live->started).count() > limits_.max_job_seconds) {
          live->timed_out = true;
          live->cancel();
        }
      }
      heartbeat(live, now);
    }
    if (Clock::now() - last_retention > std::chrono::hours(1)) {  // hourly upkeep
      last_retention = Clock::now();
      try {
        if (limits_.retention_days > 0) store_.remove_finished_before(iso_time_from_now(-limits_.retention_days * 86400));
        store_.remove_unused_blobs(3600);
      } catch (const std::exception&) {
      }
    }
  }
}

void JobManager::shutdown(std::chrono::milliseconds grace) {
  if (stopping_.exchange(true)) return;
  accepting_ = false;
  queue_cv_.notify_all();
  change_cv_.notify_all();
  const auto deadline = Clock::now() + grace;
  auto any_running = [&] {
    std::lock_guard lock(mu_);
    return !live_.empty();
  };
  while (any_running() && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  {
    std::lock_guard lock(mu_);
    give_up_ = Clock::now() + std::chrono::seconds(5);
    for (auto& [id, live] : live_) {
      std::lock_guard g(live->m);
      live->requeue = true;
      live->cancel();
    }
  }
  for (auto& t : workers_)
    if (t.joinable()) t.join();
  if (watchdog_.joinable()) watchdog_.join();
  store_.on_change(nullptr);
}

JobCounts JobManager::counts() {
  std::size_t queued = 0;
  try {
    queued = store_.queued_jobs();
  } catch (const std::exception&) {
  }
  std::lock_guard lock(mu_);
  JobCounts c = counts_;
  c.queued = queued;
  c.running = live_.size();
  return c;
}

}  // namespace facet::jobs
