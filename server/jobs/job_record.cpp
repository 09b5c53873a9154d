#include "server/jobs/store.h"

namespace facet::jobs {

json job_record_json(const JobRecord& r) {
  json j = {{"id", r.id},
            {"type", r.type},
            {"status", to_string(r.status)},
            {"progress", r.progress},
            {"stage", r.stage},
            {"created_at", r.created_at},
            {"started_at", r.started_at.empty() ? json(nullptr) : json(r.started_at)},
            {"finished_at", r.finished_at.empty() ? json(nullptr) : json(r.finished_at)},
            {"error", r.error.empty() ? json(nullptr) : json(r.error)},
            {"input", r.input_mesh.empty() ? json::object() : json{{"mesh", r.input_mesh}}},
            {"params", r.params},
            {"result", nullptr},
            {"links",
             {{"self", "/v1/jobs/" + r.id}, {"events", "/v1/jobs/" + r.id + "/events"}, {"result", "/v1/jobs/" + r.id + "/result"}}}};
  if (r.status == JobStatus::Succeeded) {
    j["result"] = {{"mesh", r.result_mesh.empty() ? json(nullptr) : json(r.result_mesh)},
                   {"stats", r.result_stats},
                   {"report", r.result_report}};
    j["seconds"] = r.seconds;
  }
  return j;
}

}  // namespace facet::jobs
