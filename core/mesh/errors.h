#pragma once
// The exceptions that core/ throws. The CLI maps them to exit codes in one place
// (server/cli/cli.cpp) and the server to problem+json in one place.

#include <stdexcept>
#include <string>

namespace facet {

//! The input (a file, a parameter, a mesh) is malformed or out of range: exit 2 / HTTP 4xx.
struct InvalidInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

//! The mesh has a topology the operation cannot work on (e.g. not a triangle mesh).
struct TopologyError : InvalidInput {
  using InvalidInput::InvalidInput;
};

//! The operation was cancelled through its Progress object.
struct Cancelled : std::runtime_error {
  Cancelled() : std::runtime_error("cancelled") {}
};

}  // namespace facet
