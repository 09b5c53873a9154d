#pragma once
// The HTTP API of SPEC §3 on cpp-httplib. Routes only parse, validate and hand over to the
// JobManager; one exception handler turns every error into problem+json (RFC 9457).

#include <memory>
#include <string>
#include <vector>

#include "server/jobs/job_manager.h"

namespace facet::http {

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;               //!< 0 picks a free port
  std::string data_dir = "data";
  std::string store = "sqlite";  //!< sqlite (one machine) or postgres (replicas sharing a database)
  std::string database_url;      //!< FACET_DATABASE_URL, for postgres
  std::string artifact_dir;      //!< postgres: blobs in this shared directory instead of large objects
  jobs::QueueOptions queue;      //!< replica id, lease
  double store_wait_seconds = 60;  //!< postgres: how long to wait for the database at start
  int workers = 0;               //!< job worker threads; 0 = number of cores
  int http_threads = 64;         //!< connection threads (event streams hold one each)
  jobs::Limits limits;
  std::vector<std::string> api_keys;  //!< bearer tokens; empty = no auth
  std::string cors_origin;            //!< Access-Control-Allow-Origin; empty = no CORS headers
  std::string web_dir;                //!< served at /; empty = none
  std::string proto_dir;              //!< holds openapi.json and schemas/
  double shutdown_grace_seconds = 30;
  bool log_requests = true;
};

class Server {
 public:
  explicit Server(ServerOptions options);
  ~Server();
  //! Binds the socket; returns the port.
  int bind();
  //! Serves until stop(); call bind() first.
  void listen();
  //! Stops accepting, lets running jobs finish for the grace period, requeues the rest.
  void stop();
  int port() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

//! Options from FACET_* environment variables over the defaults; flags come after.
ServerOptions options_from_environment();

}  // namespace facet::http
