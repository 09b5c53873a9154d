// Eigen first: <httplib.h> pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include "server/jobs/job_manager.h"

#include "server/http/problem.h"

#include <httplib.h>

#include <cmath>

namespace facet::http {

HttpError to_http_error(std::exception_ptr error) {
  try {
    std::rethrow_exception(error);
  } catch (const HttpError& e) {
    return e;
  } catch (const jobs::ParamErrors& e) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& x : e.errors) list.push_back({{"pointer", x.pointer}, {"message", x.message}});
    return HttpError(400, "Invalid job", e.what(), list);
  } catch (const jobs::Unprocessable& e) {
    return HttpError(422, "Unprocessable mesh", e.what());
  } catch (const jobs::QueueFull& e) {
    HttpError h(429, "Too Many Requests",
                std::string(e.what()) + "; retry later or raise the limit with --max-queued-jobs or FACET_MAX_QUEUED_JOBS");
    h.headers["Retry-After"] = std::to_string(static_cast<long long>(std::ceil(e.retry_after_seconds)));
    return h;
  } catch (const InvalidInput& e) {
    return HttpError(400, "Bad Request", e.what());
  } catch (const jobs::StoreUnavailable& e) {
    std::string detail = e.what();
    detail.append("; retry shortly");
    HttpError h(503, "Service Unavailable", detail);
    h.headers["Retry-After"] = std::to_string(2);
    return h;
  } catch (const std::bad_alloc&) {
    return HttpError(503, "Service Unavailable", "out of memory");
  } catch (const std::exception& e) {
    return HttpError(500, "Internal Server Error", e.what());
  } catch (...) {
    return HttpError(500, "Internal Server Error", "unknown error");
  }
}

void send_problem(httplib::Response& res, const HttpError& e) {
  nlohmann::json body = {{"type", "about:blank"}, {"title", e.title}, {"status", e.status}, {"detail", std::string(e.what())}};
  if (!e.errors.is_null()) body["errors"] = e.errors;
  res.status = e.status;
  for (const auto& [k, v] : e.headers) res.set_header(k, v);
  res.set_content(body.dump(), "application/problem+json");
}

}  // namespace facet::http
