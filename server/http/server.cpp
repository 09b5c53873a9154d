// Eigen (through server.h) first: <httplib.h> pulls in <resolv.h>, whose `_res` macro
// breaks Eigen's headers.
#include "server/http/server.h"

#include <httplib.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "core/io/mesh_io.h"
#include "server/http/problem.h"

namespace facet::http {

namespace fs = std::filesystem;
using jobs::json;
using jobs::JobRecord;
using jobs::JobStatus;
using Clock = std::chrono::steady_clock;

namespace {

thread_local Clock::time_point t_request_start;
thread_local std::string t_request_id;

const char* content_type_of(io::Format f) {
  switch (f) {
    case io::Format::Glb: return "model/gltf-binary";
    case io::Format::Gltf: return "model/gltf+json";
    case io::Format::Obj: return "model/obj";
    case io::Format::Stl: return "model/stl";
    case io::Format::Ply: return "application/ply";
    default: return "application/octet-stream";
  }
}

io::Format format_of_content_type(const std::string& ct) {
  const std::string t = ct.substr(0, ct.find(';'));
  if (t == "model/gltf-binary") return io::Format::Glb;
  if (t == "model/gltf+json") return io::Format::Gltf;
  if (t == "model/obj" || t == "text/x-obj") return io::Format::Obj;
  if (t == "model/stl" || t == "application/sla" || t == "model/x.stl-binary" || t == "model/x.stl-ascii") return io::Format::Stl;
  if (t == "application/ply" || t == "model/ply" || t == "text/x-ply") return io::Format::Ply;
  if (t == "model/off" || t == "text/x-off") return io::Format::Off;
  return io::Format::Unknown;
}

// A label for /metrics: the route template, never the raw path (ids would explode it).
std::string route_label(const std::string& method, const std::string& path) {
  static const std::vector<std::pair<std::regex, std::string>> routes = {
      {std::regex("^/v1/meshes/[^/]+/file$"), "/v1/meshes/{id}/file"},
      {std::regex("^/v1/meshes/[^/]+$"), "/v1/meshes/{id}"},
      {std::regex("^/v1/jobs/[^/]+/events$"), "/v1/jobs/{id}/events"},
      {std::regex("^/v1/jobs/[^/]+/result$"), "/v1/jobs/{id}/result"},
      {std::regex("^/v1/jobs/[^/]+/images/[^/]+$"), "/v1/jobs/{id}/images/{name}"},
      {std::regex("^/v1/jobs/[^/]+$"), "/v1/jobs/{id}"},
  };
  for (const char* fixed : {"/healthz", "/metrics", "/openapi.json", "/v1/job-types", "/v1/meshes", "/v1/jobs", "/"})
    if (path == fixed) return method + " " + path;
  for (const auto& [re, name] : routes)
    if (std::regex_match(path, re)) return method + " " + name;
  if (path.rfind("/v1/", 0) == 0) return method + " /v1/other";
  return method + " /static";
}

std::string escape_label(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out;
}

std::optional<double> query_number(const httplib::Request& req, const char* key) {
  if (!req.has_param(key)) return std::nullopt;
  const std::string v = req.get_param_value(key);
  if (const auto d = jobs::parse_number(v)) return d;
  throw HttpError(400, "Bad query parameter", std::string(key) + " must be a number, got '" + v + "'",
                  json::array({{{"pointer", std::string("?") + key}, {"message", "must be a number"}}}));
}

// ?limit= of the list routes: 1..1000, 50 when absent.
std::size_t query_limit(const httplib::Request& req) {
  const double limit = query_number(req, "limit").value_or(50);
  if (!(limit >= 1 && limit <= 1000))
    throw HttpError(400, "Bad query parameter", "limit must be in 1..1000",
                    json::array({{{"pointer", "?limit"}, {"message", "must be in 1..1000"}}}));
  return static_cast<std::size_t>(limit);
}

// ?name= of an upload: the file's name, for people. Kept printable and short; never a path.
std::string upload_name(const httplib::Request& req) {
  if (!req.has_param("name")) return "";
  std::string name = req.get_param_value("name");
  if (const auto slash = name.find_last_of("/\\"); slash != std::string::npos) name = name.substr(slash + 1);
  std::string out;
  for (unsigned char c : name)
    if (c >= 0x20 && c != 0x7f) out += static_cast<char>(c);
  if (out.size() > 200) {
    std::size_t cut = 200;
    while (cut > 0 && (static_cast<unsigned char>(out[cut]) & 0xC0) == 0x80) --cut;  // not inside a UTF-8 character
    out.resize(cut);
  }
  // Invalid UTF-8 becomes U+FFFD, so the records stay valid JSON.
  return json::parse(json(out).dump(-1, ' ', false, json::error_handler_t::replace)).get<std::string>();
}

// ?format=, or `fallback` when it is absent.
io::Format query_format(const httplib::Request& req, io::Format fallback) {
  if (!req.has_param("format")) return fallback;
  const io::Format f = io::parse_format(req.get_param_value("format"));
  if (f == io::Format::Unknown)
    throw HttpError(400, "Bad query parameter", "format must be glb, gltf, obj, ply, off or stl",
                    json::array({{{"pointer", "?format"}, {"message", "unknown format"}}}));
  return f;
}

bool query_bool(const httplib::Request& req, const char* key, bool def) {
  if (!req.has_param(key)) return def;
  const std::string v = req.get_param_value(key);
  if (v == "true" || v == "1") return true;
  if (v == "false" || v == "0") return false;
  throw HttpError(400, "Bad query parameter", std::string(key) + " must be true or false, got '" + v + "'",
                  json::array({{{"pointer", std::string("?") + key}, {"message", "must be true or false"}}}));
}

}  // namespace

struct Server::Impl {
  ServerOptions opt;
  std::unique_ptr<jobs::Store> store;
  std::unique_ptr<jobs::JobManager> manager;
  httplib::Server http;
  int bound_port = 0;
  int listen_fd = -1;
  std::atomic<bool> stopping{false};
  std::mutex metrics_mu;
  std::map<std::pair<std::string, int>, std::uint64_t> requests;

  explicit Impl(ServerOptions o) : opt(std::move(o)) {
    if (opt.workers <= 0) opt.workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    if (opt.queue.replica_id.empty()) {
      char host[256] = "replica";
      ::gethostname(host, sizeof host - 1);
      opt.queue.replica_id = opt.store == "postgres" ? std::string(host) + "-" + jobs::random_id("").substr(0, 6) : "local";
    }
    if (!(opt.queue.lease_seconds >= 1)) throw InvalidInput("the lease must be at least 1 second");
    if (opt.store == "postgres") {
      if (opt.database_url.empty()) throw InvalidInput("FACET_STORE=postgres needs FACET_DATABASE_URL (or --database-url)");
      // Replicas may start before the database does (a compose file, a pod): wait for it.
      const auto deadline = Clock::now() + std::chrono::duration<double>(opt.store_wait_seconds);
      for (int tries = 0;; ++tries) {
        try {
          store = jobs::open_postgres_store({opt.database_url, opt.artifact_dir, (fs::path(opt.data_dir) / "cache").string()});
          break;
        } catch (const jobs::StoreUnavailable& e) {
          if (Clock::now() >= deadline) throw InvalidInput(std::string(e.what()) + " (gave up after FACET_STORE_WAIT seconds)");
          if (tries % 10 == 0) std::fprintf(stderr, "facet: waiting for PostgreSQL: %s\n", e.what());
          std::this_thread::sleep_for(std::chrono::milliseconds(500));
        }
      }
    } else if (opt.store == "sqlite") {
      store = jobs::open_sqlite_store(opt.data_dir);
    } else {
      throw InvalidInput("the store must be sqlite or postgres, got '" + opt.store + "'");
    }
    manager = std::make_unique<jobs::JobManager>(*store, jobs::JobRegistry::builtin(), opt.limits, opt.workers, opt.queue);
    const int threads = std::max(8, opt.http_threads);
    http.new_task_queue = [threads] { return new httplib::ThreadPool(static_cast<std::size_t>(threads)); };
    http.set_payload_max_length(opt.limits.max_upload_bytes);
    // Remember the listening socket: Debian's cpp-httplib listens with a backlog of 5, which
    // drops connections under a burst; bind() raises it.
    http.set_socket_options([this](socket_t sock) {
      int yes = 1;
      ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
      // Accepted sockets inherit TCP_NODELAY: without it a response written in two parts
      // waits for the client's delayed ACK (about 40 ms a request).
      ::setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
      listen_fd = sock;
    });
    http.set_read_timeout(60);
    http.set_write_timeout(60);
    install_hooks();
    install_routes();
  }

  // ---------- records ----------
  static json mesh_json(const jobs::MeshRecord& m) {
    json j = {{"id", m.id}, {"format", m.format}, {"stats", m.stats}, {"created_at", m.created_at}, {"bytes", m.bytes},
              {"links", {{"self", "/v1/meshes/" + m.id}, {"file", "/v1/meshes/" + m.id + "/file"}}}};
    if (!m.source_job.empty()) j["job"] = m.source_job;
    if (!m.name.empty()) j["name"] = m.name;
    return j;
  }
  static void send_json(httplib::Response& res, int status, const json& body) {
    res.status = status;
    res.set_content(body.dump(), "application/json");
  }

  // ---------- hooks: auth, CORS, request ids, errors, logging ----------
  void install_hooks() {
    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      t_request_start = Clock::now();
      t_request_id = req.has_header("X-Request-Id") ? req.get_header_value("X-Request-Id").substr(0, 64) : jobs::random_id("r-");
      res.set_header("X-Request-Id", t_request_id);
      if (!opt.cors_origin.empty()) {
        res.set_header("Access-Control-Allow-Origin", opt.cors_origin);
        res.set_header("Access-Control-Expose-Headers", "X-Request-Id, Retry-After, Location");
        if (req.method == "OPTIONS") {
          res.set_header("Access-Control-Allow-Methods", "GET, POST, DELETE, OPTIONS");
          res.set_header("Access-Control-Allow-Headers", "Authorization, Content-Type, X-Request-Id");
          res.set_header("Access-Control-Max-Age", "600");
          res.status = 204;
          return httplib::Server::HandlerResponse::Handled;
        }
      }
      if (!opt.api_keys.empty() && req.path.rfind("/v1/", 0) == 0) {
        const std::string auth = req.get_header_value("Authorization");
        bool ok = false;
        if (auth.rfind("Bearer ", 0) == 0) {
          const std::string token = auth.substr(7);
          for (const auto& k : opt.api_keys) ok = ok || k == token;
        }
        if (!ok) {
          res.set_header("WWW-Authenticate", "Bearer");
          send_problem(res, HttpError(401, "Unauthorized",
                                      auth.empty() ? "this server needs an API key: send Authorization: Bearer <key>"
                                                   : "the API key is not one of this server's keys (FACET_API_KEYS)"));
          return httplib::Server::HandlerResponse::Handled;
        }
      }
      return httplib::Server::HandlerResponse::Unhandled;
    });
    http.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
      send_problem(res, to_http_error(ep));
    });
    http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;
      if (res.status == 413)
        send_problem(res, HttpError(413, "Payload Too Large", "the body is over the upload limit (raise it with --max-upload-bytes or FACET_MAX_UPLOAD_BYTES)"));
      else if (res.status == 404)
        send_problem(res, HttpError(404, "Not Found", "no route for " + req.method + " " + req.path));
      else
        send_problem(res, HttpError(res.status, res.status >= 500 ? "Server Error" : "Client Error", "HTTP " + std::to_string(res.status)));
    });
    http.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t_request_start).count();
      {
        std::lock_guard lock(metrics_mu);
        ++requests[{route_label(req.method, req.path), res.status}];
      }
      if (!opt.log_requests) return;
      const json line = {{"time", jobs::iso_time_now()}, {"method", req.method}, {"path", req.path}, {"status", res.status},
                         {"bytes", res.body.size()}, {"ms", std::round(ms * 100) / 100}, {"request_id", t_request_id}};
      std::fprintf(stderr, "%s\n", line.dump().c_str());
    });
  }

  // ---------- routes ----------
  void install_routes() {
    // ?live=1: whether this process answers, without asking the store (a liveness probe
    // must not restart every replica while the database is away).
    http.Get("/healthz", [this](const httplib::Request& req, httplib::Response& res) {
      if (query_bool(req, "live", false)) {
        send_json(res, 200, {{"status", "ok"}, {"version", FACET_VERSION}, {"store_kind", opt.store}, {"replica", opt.queue.replica_id}});
        return;
      }
      const bool ok = store->healthy();
      send_json(res, ok ? 200 : 503,
                {{"status", ok ? "ok" : "degraded"}, {"version", FACET_VERSION}, {"store", ok ? "ok" : "unreachable"},
                 {"store_kind", opt.store}, {"replica", opt.queue.replica_id}});
    });
    http.Get("/metrics", [this](const httplib::Request&, httplib::Response& res) { res.set_content(metrics(), "text/plain; version=0.0.4"); });
    http.Get("/openapi.json", [this](const httplib::Request&, httplib::Response& res) {
      const fs::path p = fs::path(opt.proto_dir) / "openapi.json";
      std::ifstream f(p, std::ios::binary);
      if (!f) throw HttpError(404, "Not Found", "the contract is not installed (" + p.string() + ")");
      res.set_content(std::string(std::istreambuf_iterator<char>(f), {}), "application/json");
    });
    http.Get("/v1/job-types", [](const httplib::Request&, httplib::Response& res) {
      json out = json::array();
      for (const auto& t : jobs::JobRegistry::builtin().types())
        out.push_back({{"name", t.name}, {"summary", t.summary}, {"needs_mesh", t.needs_mesh},
                       {"accepts_mesh", t.needs_mesh || t.accepts_mesh}, {"schema", t.schema},
                       {"defaults", jobs::apply_defaults(t.schema, json::object())}});
      send_json(res, 200, out);
    });

    http.Post("/v1/meshes", [this](const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
      upload(req, res, reader);
    });
    http.Get("/v1/meshes", [this](const httplib::Request& req, httplib::Response& res) {
      const std::string source = req.has_param("source") ? req.get_param_value("source") : "upload";
      if (source != "upload" && source != "all")
        throw HttpError(400, "Bad query parameter", "source must be upload or all",
                        json::array({{{"pointer", "?source"}, {"message", "must be upload or all"}}}));
      const std::size_t limit = query_limit(req);
      json out = json::array();
      for (const auto& m : store->list_meshes(source == "upload", limit)) out.push_back(mesh_json(m));
      send_json(res, 200, {{"meshes", out}});
    });
    http.Get(R"(/v1/meshes/([^/]+))", [this](const httplib::Request& req, httplib::Response& res) {
      send_json(res, 200, mesh_json(mesh_or_404(req.matches[1])));
    });
    http.Delete(R"(/v1/meshes/([^/]+))", [this](const httplib::Request& req, httplib::Response& res) {
      if (!store->delete_mesh(req.matches[1])) throw HttpError(404, "Not Found", "no mesh with id '" + std::string(req.matches[1]) + "'");
      res.status = 204;
    });
    http.Get(R"(/v1/meshes/([^/]+)/file)", [this](const httplib::Request& req, httplib::Response& res) {
      send_mesh(req, res, mesh_or_404(req.matches[1]));
    });

    http.Post("/v1/jobs", [this](const httplib::Request& req, httplib::Response& res) { submit(req, res); });
    http.Get("/v1/jobs", [this](const httplib::Request& req, httplib::Response& res) {
      std::optional<JobStatus> status;
      if (req.has_param("status")) {
        status = jobs::parse_status(req.get_param_value("status"));
        if (!status)
          throw HttpError(400, "Bad query parameter", "status must be queued, running, succeeded, failed or cancelled",
                          json::array({{{"pointer", "?status"}, {"message", "unknown status"}}}));
      }
      const std::size_t limit = query_limit(req);
      json out = json::array();
      for (const auto& r : store->list_jobs(status, req.get_param_value("type"), limit)) {
        auto live = manager->get(r.id);
        out.push_back(jobs::job_record_json(live ? *live : r));
      }
      send_json(res, 200, {{"jobs", out}});
    });
    http.Get(R"(/v1/jobs/([^/]+))", [this](const httplib::Request& req, httplib::Response& res) {
      send_json(res, 200, jobs::job_record_json(job_or_404(req.matches[1])));
    });
    http.Delete(R"(/v1/jobs/([^/]+))", [this](const httplib::Request& req, httplib::Response& res) {
      const JobRecord r = job_or_404(req.matches[1]);
      if (jobs::is_terminal(r.status))
        throw HttpError(409, "Conflict", "job " + r.id + " already ended as " + jobs::to_string(r.status));
      manager->cancel(r.id);
      send_json(res, 202, jobs::job_record_json(*manager->get(r.id)));
    });
    http.Get(R"(/v1/jobs/([^/]+)/result)", [this](const httplib::Request& req, httplib::Response& res) {
      const JobRecord r = job_or_404(req.matches[1]);
      if (r.status != JobStatus::Succeeded)
        throw HttpError(409, "Conflict", "job " + r.id + " is " + jobs::to_string(r.status) + "; its result exists once it has succeeded");
      if (r.result_mesh.empty()) throw HttpError(404, "Not Found", "job " + r.id + " made no mesh; its report is in the job record");
      send_mesh(req, res, mesh_or_404(r.result_mesh));
    });
    http.Get(R"(/v1/jobs/([^/]+)/images/([a-z]+))", [this](const httplib::Request& req, httplib::Response& res) {
      const JobRecord r = job_or_404(req.matches[1]);
      if (r.status != JobStatus::Succeeded)
        throw HttpError(409, "Conflict", "job " + r.id + " is " + jobs::to_string(r.status) + "; its images exist once it has succeeded");
      const std::string name = req.matches[2];
      std::optional<std::string> png;
      if (!r.result_mesh.empty()) {
        const jobs::MeshRecord m = mesh_or_404(r.result_mesh);
        std::ifstream in(store->local_blob(m.sha256), std::ios::binary);
        const std::string glb((std::istreambuf_iterator<char>(in)), {});
        png = io::glb_image(glb, name);
      }
      if (!png) throw HttpError(404, "Not Found", "job " + r.id + " made no image '" + name + "' (a levelset job with `slice` makes 'slice')");
      res.set_header("Content-Disposition", "inline; filename=\"" + r.id + "." + name + ".png\"");
      res.set_content(*png, "image/png");
    });
    http.Get(R"(/v1/jobs/([^/]+)/events)", [this](const httplib::Request& req, httplib::Response& res) { events(req, res); });

    if (!opt.web_dir.empty() && fs::is_directory(opt.web_dir)) http.set_mount_point("/", opt.web_dir);
  }

  jobs::MeshRecord mesh_or_404(const std::string& id) {
    auto m = store->get_mesh(id);
    if (!m) throw HttpError(404, "Not Found", "no mesh with id '" + id + "'");
    return *m;
  }
  JobRecord job_or_404(const std::string& id) {
    auto j = manager->get(id);
    if (!j) throw HttpError(404, "Not Found", "no job with id '" + id + "'");
    return *j;
  }

  void upload(const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
    io::Format f = query_format(req, io::Format::Unknown);
    if (!req.has_param("format") && req.has_header("Content-Type")) {
      f = format_of_content_type(req.get_header_value("Content-Type"));
    }
    // Stream the body to a temporary file of the store, hashing as it goes.
    const std::string tmp = store->temp_path();
    std::ofstream out(tmp, std::ios::binary);
    jobs::Sha256 sha;
    std::uint64_t bytes = 0;
    bool too_large = false;
    const bool complete = reader([&](const char* data, std::size_t n) {
      bytes += n;
      if (bytes > opt.limits.max_upload_bytes) {
        too_large = true;
        return false;
      }
      sha.update(data, n);
      out.write(data, static_cast<std::streamsize>(n));
      return static_cast<bool>(out);
    });
    out.close();
    std::error_code ec;
    const std::string length = req.get_header_value("Content-Length");
    if (!too_large && !complete && !length.empty() && std::stoull(length) > opt.limits.max_upload_bytes) too_large = true;
    if (too_large) {
      fs::remove(tmp, ec);
      throw HttpError(413, "Payload Too Large",
                      "the body is over the upload limit of " + std::to_string(opt.limits.max_upload_bytes) +
                          " bytes (raise it with --max-upload-bytes or FACET_MAX_UPLOAD_BYTES)");
    }
    if (!out) {
      fs::remove(tmp, ec);
      throw std::runtime_error("cannot store the upload");
    }
    if (!complete) {
      fs::remove(tmp, ec);
      throw HttpError(400, "Incomplete body", "the request body ended early or could not be read");
    }
    if (bytes == 0) {
      fs::remove(tmp, ec);
      throw HttpError(400, "Empty body", "POST /v1/meshes needs the mesh file as the request body");
    }
    const jobs::MeshRecord m =
        manager->add_mesh_file(tmp, f == io::Format::Unknown ? "" : io::format_name(f), sha.hex(), bytes, "", upload_name(req));
    res.set_header("Location", "/v1/meshes/" + m.id);
    send_json(res, 201, mesh_json(m));
  }

  void send_mesh(const httplib::Request& req, httplib::Response& res, const jobs::MeshRecord& m) {
    const io::Format want = query_format(req, io::Format::Glb);
    const bool draco = query_bool(req, "draco", true);
    const io::Format have = io::parse_format(m.format);
    const std::string path = store->local_blob(m.sha256);
    // The stored file as it is when it already is what was asked for (results are Draco GLB).
    const bool stored_is_draco = have == io::Format::Glb && !m.source_job.empty();
    if (want == have && (want != io::Format::Glb || draco == stored_is_draco)) {
      auto file = std::make_shared<std::ifstream>(path, std::ios::binary);
      if (!*file) throw std::runtime_error("stored file missing for mesh " + m.id);
      res.set_header("Content-Disposition", "attachment; filename=\"" + m.id + "." + io::format_name(want) + "\"");
      res.set_content_provider(static_cast<std::size_t>(fs::file_size(path)), content_type_of(want),
                               [file](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                                 std::vector<char> buf(std::min<std::size_t>(length, 1 << 16));
                                 file->seekg(static_cast<std::streamoff>(offset));
                                 file->read(buf.data(), static_cast<std::streamsize>(buf.size()));
                                 return sink.write(buf.data(), static_cast<std::size_t>(file->gcount()));
                               });
      return;
    }
    const Mesh mesh = manager->load_mesh(m);
    io::WriteOptions w;
    w.draco = draco;
    res.set_header("Content-Disposition", "attachment; filename=\"" + m.id + "." + io::format_name(want) + "\"");
    res.set_content(io::write_mesh(mesh, want, w), content_type_of(want));
  }

  void submit(const httplib::Request& req, httplib::Response& res) {
    json doc = json::parse(req.body, nullptr, false);
    if (doc.is_discarded()) {
      // Find where the parse failed, for the detail.
      std::string where;
      try {
        const json again = json::parse(req.body);
      } catch (const json::parse_error& e) {
        where = " (at byte " + std::to_string(e.byte) + ")";
      }
      throw HttpError(400, "Malformed JSON", "the body is not valid JSON" + where);
    }
    std::optional<double> wait = query_number(req, "wait");
    if (wait && (*wait < 0 || *wait > 600))
      throw HttpError(400, "Bad query parameter", "wait must be in 0..600 seconds", json::array({{{"pointer", "?wait"}, {"message", "must be in 0..600"}}}));
    const jobs::JobSpec spec = jobs::parse_job(doc, &manager->scene_meshes());
    if (stopping) throw HttpError(503, "Service Unavailable", "the server is shutting down");
    JobRecord r = manager->submit(spec);
    res.set_header("Location", "/v1/jobs/" + r.id);
    if (wait && *wait > 0) {
      const auto deadline = Clock::now() + std::chrono::milliseconds(static_cast<long long>(*wait * 1000));
      std::uint64_t version = 0;
      while (Clock::now() < deadline) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
        auto change = manager->wait_change(r.id, version, std::min(left, std::chrono::milliseconds(1000)));
        if (!change) break;
        r = change->first;
        version = change->second;
        if (jobs::is_terminal(r.status)) return send_json(res, 200, jobs::job_record_json(r));
      }
    }
    send_json(res, 202, jobs::job_record_json(r));
  }

  void events(const httplib::Request& req, httplib::Response& res) {
    const JobRecord first = job_or_404(req.matches[1]);
    struct State {
      std::uint64_t version = 0;
      std::string status, stage;
      double progress = -1;
      int idle = 0;
    };
    auto state = std::make_shared<State>();
    const std::string id = first.id;
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    res.set_chunked_content_provider("text/event-stream", [this, id, state](std::size_t, httplib::DataSink& sink) {
      auto change = manager->wait_change(id, state->version, std::chrono::milliseconds(1000));
      if (!change) {
        sink.done();
        return true;
      }
      const auto& [rec, version] = *change;
      if (version == state->version) {  // nothing new: a comment now and then keeps proxies open
        if (stopping) {
          sink.done();
          return true;
        }
        if (++state->idle % 15 == 0) {
          const std::string ping = ": keepalive\n\n";
          return sink.write(ping.data(), ping.size());
        }
        return true;
      }
      state->version = version;
      std::string out;
      const std::string status = jobs::to_string(rec.status);
      if (rec.progress != state->progress || rec.stage != state->stage) {
        state->progress = rec.progress;
        state->stage = rec.stage;
        out += "event: progress\nid: " + std::to_string(version) + "\ndata: " +
               json{{"id", rec.id}, {"progress", rec.progress}, {"stage", rec.stage}}.dump() + "\n\n";
      }
      if (status != state->status) {
        state->status = status;
        out += "event: status\nid: " + std::to_string(version) + "\ndata: " + jobs::job_record_json(rec).dump() + "\n\n";
      }
      if (!out.empty() && !sink.write(out.data(), out.size())) return false;
      if (jobs::is_terminal(rec.status)) sink.done();
      return true;
    });
  }

  std::string metrics() {
    std::string out;
    out += "# HELP facet_replica_info This replica's id and store.\n# TYPE facet_replica_info gauge\nfacet_replica_info{replica=\"" +
           escape_label(opt.queue.replica_id) + "\",store=\"" + opt.store + "\"} 1\n";
    out += "# HELP facet_http_requests_total HTTP requests by route and status.\n# TYPE facet_http_requests_total counter\n";
    {
      std::lock_guard lock(metrics_mu);
      for (const auto& [key, n] : requests)
        out += "facet_http_requests_total{route=\"" + escape_label(key.first) + "\",status=\"" + std::to_string(key.second) +
               "\"} " + std::to_string(n) + "\n";
    }
    const jobs::JobCounts c = manager->counts();
    out += "# HELP facet_jobs_total Finished jobs by type and status (since start).\n# TYPE facet_jobs_total counter\n";
    for (const auto& [key, n] : c.finished)
      out += "facet_jobs_total{type=\"" + key.first + "\",status=\"" + key.second + "\"} " + std::to_string(n) + "\n";
    out += "# HELP facet_queue_depth Jobs waiting for a worker.\n# TYPE facet_queue_depth gauge\nfacet_queue_depth " +
           std::to_string(c.queued) + "\n";
    out += "# HELP facet_jobs_running Jobs running now.\n# TYPE facet_jobs_running gauge\nfacet_jobs_running " +
           std::to_string(c.running) + "\n";
    out += "# HELP facet_job_duration_seconds Run time of finished jobs.\n# TYPE facet_job_duration_seconds histogram\n";
    for (const auto& [type, buckets] : c.duration_counts) {
      for (std::size_t i = 0; i < c.duration_buckets.size(); ++i) {
        char le[32];
        std::snprintf(le, sizeof le, "%g", c.duration_buckets[i]);
        out += "facet_job_duration_seconds_bucket{type=\"" + type + "\",le=\"" + le + "\"} " + std::to_string(buckets[i]) + "\n";
      }
      out += "facet_job_duration_seconds_bucket{type=\"" + type + "\",le=\"+Inf\"} " + std::to_string(buckets.back()) + "\n";
      out += "facet_job_duration_seconds_sum{type=\"" + type + "\"} " + std::to_string(c.duration_sum.at(type)) + "\n";
      out += "facet_job_duration_seconds_count{type=\"" + type + "\"} " + std::to_string(buckets.back()) + "\n";
    }
    try {  // (absent while the store is away: the rest still tells)
      out += "# HELP facet_stored_bytes Bytes of stored mesh files.\n# TYPE facet_stored_bytes gauge\nfacet_stored_bytes " +
             std::to_string(store->stored_bytes()) + "\n";
    } catch (const jobs::StoreUnavailable&) {
    }
    return out;
  }
};

Server::Server(ServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
Server::~Server() { stop(); }

int Server::bind() {
  impl_->bound_port = impl_->opt.port == 0 ? impl_->http.bind_to_any_port(impl_->opt.host)
                                           : (impl_->http.bind_to_port(impl_->opt.host, impl_->opt.port) ? impl_->opt.port : -1);
  if (impl_->bound_port < 0)
    throw InvalidInput("cannot listen on " + impl_->opt.host + ":" + std::to_string(impl_->opt.port) + " (in use or not allowed)");
  if (impl_->listen_fd >= 0) ::listen(impl_->listen_fd, 1024);
  return impl_->bound_port;
}

void Server::listen() { impl_->http.listen_after_bind(); }

void Server::stop() {
  if (impl_->stopping.exchange(true)) return;
  impl_->http.stop();
  impl_->manager->shutdown(std::chrono::milliseconds(static_cast<long long>(impl_->opt.shutdown_grace_seconds * 1000)));
}

int Server::port() const { return impl_->bound_port; }

ServerOptions options_from_environment() {
  ServerOptions o;
  auto env = [](const char* k) -> std::optional<std::string> {
    const char* v = std::getenv(k);
    if (!v || !*v) return std::nullopt;
    return std::string(v);
  };
  auto num = [&](const char* k, double def) {
    auto v = env(k);
    if (!v) return def;
    try {
      return std::stod(*v);
    } catch (const std::exception&) {
      throw InvalidInput(std::string(k) + " must be a number, got '" + *v + "'");
    }
  };
  if (auto v = env("FACET_HOST")) o.host = *v;
  o.port = static_cast<int>(num("FACET_PORT", o.port));
  if (auto v = env("FACET_DATA")) o.data_dir = *v;
  if (auto v = env("FACET_STORE")) o.store = *v;
  if (auto v = env("FACET_DATABASE_URL")) o.database_url = *v;
  if (auto v = env("FACET_ARTIFACT_DIR")) o.artifact_dir = *v;
  if (auto v = env("FACET_REPLICA_ID")) o.queue.replica_id = *v;
  o.queue.lease_seconds = num("FACET_LEASE_SECONDS", o.queue.lease_seconds);
  o.store_wait_seconds = num("FACET_STORE_WAIT", o.store_wait_seconds);
  o.workers = static_cast<int>(num("FACET_WORKERS", o.workers));
  o.limits.max_upload_bytes = static_cast<std::size_t>(num("FACET_MAX_UPLOAD_BYTES", double(o.limits.max_upload_bytes)));
  o.limits.max_faces = static_cast<std::size_t>(num("FACET_MAX_FACES", double(o.limits.max_faces)));
  o.limits.max_grid_cells = static_cast<std::size_t>(num("FACET_MAX_GRID_CELLS", double(o.limits.max_grid_cells)));
  o.limits.max_job_seconds = num("FACET_MAX_JOB_SECONDS", o.limits.max_job_seconds);
  o.limits.max_queued = static_cast<std::size_t>(num("FACET_MAX_QUEUED_JOBS", double(o.limits.max_queued)));
  o.limits.retention_days = num("FACET_RETENTION_DAYS", o.limits.retention_days);
  o.shutdown_grace_seconds = num("FACET_SHUTDOWN_GRACE", o.shutdown_grace_seconds);
  if (auto v = env("FACET_CORS_ORIGIN")) o.cors_origin = *v;
  if (auto v = env("FACET_WEB_DIR")) o.web_dir = *v;
  if (auto v = env("FACET_PROTO_DIR")) o.proto_dir = *v;
  if (auto v = env("FACET_API_KEYS")) {
    std::string s = *v;
    std::size_t start = 0;
    while (start <= s.size()) {
      const std::size_t comma = s.find(',', start);
      std::string key = s.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      while (!key.empty() && key.back() == ' ') key.pop_back();
      while (!key.empty() && key.front() == ' ') key.erase(0, 1);
      if (!key.empty()) o.api_keys.push_back(key);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
  }
  if (env("FACET_QUIET_LOG")) o.log_requests = false;
  return o;
}

}  // namespace facet::http
