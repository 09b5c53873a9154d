#pragma once
// problem+json (RFC 9457) and the one place every error becomes an HTTP status.

#include <exception>
#include <map>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace httplib {
struct Response;
}

namespace facet::http {

//! An error with its HTTP status; `errors` lists {pointer, message} for bad parameters.
struct HttpError : std::runtime_error {
  HttpError(int status, std::string title, const std::string& detail, nlohmann::json errors = nullptr)
      : std::runtime_error(detail), status(status), title(std::move(title)), errors(std::move(errors)) {}
  int status;
  std::string title;
  nlohmann::json errors;
  std::map<std::string, std::string> headers;
};

//! Maps any exception to its HttpError: ParamErrors 400 (with pointers), Unprocessable 422,
//! QueueFull 429 (Retry-After), InvalidInput 400, bad_alloc 503, anything else 500.
HttpError to_http_error(std::exception_ptr error);

//! Writes `e` as application/problem+json into `res`.
void send_problem(httplib::Response& res, const HttpError& e);

}  // namespace facet::http
