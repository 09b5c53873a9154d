#pragma once
// What the server suites (tests/api, tests/cluster) share: a free loopback port, and a mesh
// big enough that a job on it runs a second or more.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <string>

#include "core/io/mesh_io.h"
#include "tests/test_meshes.h"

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

//! 1.3 M triangles as binary PLY.
inline const std::string& big_mesh() {
  static const std::string bytes = io::write_mesh(icosphere(8), io::Format::Ply);
  return bytes;
}

}  // namespace facet::testing
