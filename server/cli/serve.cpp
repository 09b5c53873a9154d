// `facet serve`: flags over FACET_* environment variables over defaults, then the server
// until SIGTERM or SIGINT, which stop it gracefully.
#include <pthread.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "server/cli/cli.h"
#include "server/http/server.h"

namespace facet::cli {

namespace {

const char* kServeUsage =
    "usage: facet serve [options]   (each option also reads the environment variable shown)\n"
    "  --host H               FACET_HOST              listen address (127.0.0.1)\n"
    "  --port P               FACET_PORT              port (8080; 0 picks a free one)\n"
    "  --data DIR             FACET_DATA              data directory (./data)\n"
    "  --store S              FACET_STORE             sqlite (one machine) or postgres (replicas) (sqlite)\n"
    "  --database-url U       FACET_DATABASE_URL      PostgreSQL connection (postgresql://user@host:5432/db)\n"
    "  --artifact-dir DIR     FACET_ARTIFACT_DIR      postgres: mesh files in this shared folder (large objects)\n"
    "  --replica-id ID        FACET_REPLICA_ID        this replica's name in the queue (host name + random)\n"
    "  --lease-seconds S      FACET_LEASE_SECONDS     a dead replica's job runs elsewhere after S (30)\n"
    "  --store-wait S         FACET_STORE_WAIT        postgres: wait this long for the database at start (60)\n"
    "  --workers N            FACET_WORKERS           job worker threads (number of cores)\n"
    "  --max-upload-bytes B   FACET_MAX_UPLOAD_BYTES  upload limit, 413 above (536870912)\n"
    "  --max-faces N          FACET_MAX_FACES         faces per mesh, 422 above (50000000)\n"
    "  --max-grid-cells N     FACET_MAX_GRID_CELLS    grid cells per job, 422 above (134217728)\n"
    "  --max-job-seconds S    FACET_MAX_JOB_SECONDS   run time per job, then failed (3600)\n"
    "  --max-queued-jobs N    FACET_MAX_QUEUED_JOBS   queued jobs, 429 above (1000)\n"
    "  --retention-days D     FACET_RETENTION_DAYS    remove finished jobs and results after D days (0: keep)\n"
    "  --cors-origin O        FACET_CORS_ORIGIN       Access-Control-Allow-Origin (none)\n"
    "  --web DIR              FACET_WEB_DIR           the page served at / (web/ next to the build)\n"
    "  --proto DIR            FACET_PROTO_DIR         openapi.json and schemas (proto/ next to the build)\n"
    "  --grace S              FACET_SHUTDOWN_GRACE    seconds running jobs get on shutdown (30)\n"
    "  --quiet-log            FACET_QUIET_LOG         no request log on stderr\n"
    "                         FACET_API_KEYS          comma-separated bearer tokens; then /v1 needs one\n";

double number(const std::string& flag, const std::string& v) {
  try {
    std::size_t used = 0;
    const double d = std::stod(v, &used);
    if (used != v.size() || !(d >= 0)) throw std::invalid_argument(v);
    return d;
  } catch (const std::exception&) {
    throw InvalidInput(flag + " needs a non-negative number, got '" + v + "'");
  }
}

// A folder shipped beside the executable (build/facet -> ../web), or under ./.
std::string find_beside_exe(const std::string& name) {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  for (const std::filesystem::path& p : {exe.parent_path().parent_path() / name, exe.parent_path() / name,
                                         exe.parent_path().parent_path() / "share/facet" / name, std::filesystem::path(name)})
    if (!ec && std::filesystem::is_directory(p)) return p.string();
  return "";
}

}  // namespace

int serve_main(int argc, char** argv) {
  http::ServerOptions o = http::options_from_environment();
  for (int i = 2; i < argc; ++i) {
    const std::string f = argv[i];
    if (f == "-h" || f == "--help") {
      std::fputs(kServeUsage, stdout);
      return 0;
    }
    if (f == "--quiet-log") {
      o.log_requests = false;
      continue;
    }
    if (i + 1 >= argc) throw InvalidInput(f + " needs a value (facet serve --help)");
    const std::string v = argv[++i];
    if (f == "--host") o.host = v;
    else if (f == "--port") o.port = static_cast<int>(number(f, v));
    else if (f == "--data") o.data_dir = v;
    else if (f == "--store") o.store = v;
    else if (f == "--database-url") o.database_url = v;
    else if (f == "--artifact-dir") o.artifact_dir = v;
    else if (f == "--replica-id") o.queue.replica_id = v;
    else if (f == "--lease-seconds") o.queue.lease_seconds = number(f, v);
    else if (f == "--store-wait") o.store_wait_seconds = number(f, v);
    else if (f == "--workers") o.workers = static_cast<int>(number(f, v));
    else if (f == "--max-upload-bytes") o.limits.max_upload_bytes = static_cast<std::size_t>(number(f, v));
    else if (f == "--max-faces") o.limits.max_faces = static_cast<std::size_t>(number(f, v));
    else if (f == "--max-grid-cells") o.limits.max_grid_cells = static_cast<std::size_t>(number(f, v));
    else if (f == "--max-job-seconds") o.limits.max_job_seconds = number(f, v);
    else if (f == "--max-queued-jobs") o.limits.max_queued = static_cast<std::size_t>(number(f, v));
    else if (f == "--retention-days") o.limits.retention_days = number(f, v);
    else if (f == "--cors-origin") o.cors_origin = v;
    else if (f == "--web") o.web_dir = v;
    else if (f == "--proto") o.proto_dir = v;
    else if (f == "--grace") o.shutdown_grace_seconds = number(f, v);
    else throw InvalidInput("unknown serve option " + f + " (facet serve --help)");
  }
  if (o.port > 65535) throw InvalidInput("--port must be at most 65535");
  if (o.web_dir.empty()) o.web_dir = find_beside_exe("web");
  if (o.proto_dir.empty()) o.proto_dir = find_beside_exe("proto");

  // SIGTERM and SIGINT are taken by sigwait() below, not by any server thread.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  http::Server server(o);
  const int port = server.bind();
  std::fprintf(stderr, "facet %s serving http://%s:%d (%s store, data %s, %d workers%s)\n", FACET_VERSION, o.host.c_str(), port,
               o.store.c_str(), o.data_dir.c_str(), o.workers > 0 ? o.workers : static_cast<int>(std::thread::hardware_concurrency()),
               o.api_keys.empty() ? "" : ", API keys required");
  std::thread listener([&] { server.listen(); });
  int sig = 0;
  sigwait(&signals, &sig);
  std::fprintf(stderr, "facet: %s received, shutting down (grace %.0f s)\n", sig == SIGTERM ? "SIGTERM" : "SIGINT",
               o.shutdown_grace_seconds);
  server.stop();
  listener.join();
  return 0;
}

}  // namespace facet::cli
