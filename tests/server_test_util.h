#pragma once
// What the server suites (tests/api, tests/cluster) share: a free loopback port, `facet
// serve` as a child process, and a mesh big enough that a job on it runs a second or more.
// Include it first: Eigen (test_meshes.h) must come before <httplib.h>.

#include "tests/test_meshes.h"

#include <httplib.h>
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "core/io/mesh_io.h"

namespace facet::testing {

//! A port no one listens on now (the kernel's pick for port 0).
inline int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

//! Starts `FACET_EXE serve` with `args` (after "serve"), its stderr into `log` (a file; or
//! /dev/null), and waits up to `seconds` for /healthz on `port` to answer 200. Returns the
//! pid; -1 with `error` set when it exited at start (its pid is then reaped), or the pid with
//! `error` set when it did not answer in time.
inline pid_t start_facet_serve(const std::vector<std::string>& args, const std::string& log, int port, double seconds,
                               std::string& error) {
  std::vector<std::string> all = {FACET_EXE, "serve"};
  all.insert(all.end(), args.begin(), args.end());
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    dup2(fd, 2);
    execv(FACET_EXE, argv.data());
    _exit(127);
  }
  httplib::Client c("127.0.0.1", port);
  c.set_connection_timeout(1);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      error = "the server exited at start with status " + std::to_string(status) + " (its stderr: " + log + ")";
      return -1;
    }
    auto h = c.Get("/healthz");
    if (h && h->status == 200) return pid;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  error = "the server did not answer /healthz within " + std::to_string(seconds) + " s (its stderr: " + log + ")";
  return pid;
}

//! 1.3 M triangles as binary PLY.
inline const std::string& big_mesh() {
  static const std::string bytes = io::write_mesh(icosphere(8), io::Format::Ply);
  return bytes;
}

}  // namespace facet::testing
