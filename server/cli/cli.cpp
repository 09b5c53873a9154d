#include "server/cli/cli.h"

#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "core/io/mesh_io.h"
#include "server/cli/progress_bar.h"
#include "server/jobs/registry.h"
#include "server/jobs/store.h"

namespace facet::cli {

namespace {

using jobs::json;

struct UsageError : InvalidInput {
  using InvalidInput::InvalidInput;
};

const char* kUsage =
    "usage: facet <command> [options]\n"
    "\n"
    "  facet serve   [--host H] [--port P] [--data DIR] [--workers N] [limits...]\n"
    "                                             the HTTP API and the web page (facet serve --help)\n"
    "  facet run     JOB.json [-o OUT] [--json]   run any job (a JSON job document)\n"
    "  facet info    MESH [--json]                analyze a mesh: counts, topology, curvature\n"
    "  facet convert IN OUT [--no-draco] [--no-normals] [--position-bits N]\n"
    "                                             re-encode; the format follows OUT's extension\n"
    "  facet decimate IN OUT (--ratio R | --faces N | --max-error E) [--preserve-boundary]\n"
    "                [--placement optimal|midpoint|endpoint] [--cost quadric|view --eye X,Y,Z] [--ellipsoids N]\n"
    "                                             quadric error metric edge collapse\n"
    "  facet job-types [--json]                   list job types and their parameter schemas\n"
    "  facet version\n"
    "\n"
    "Options: --quiet (no progress bar), -h/--help.\n"
    "Formats in: obj, ply, stl, off, gltf, glb (Draco too). Out: glb (Draco by default), gltf, obj, ply, off, stl.\n"
    "Exit status: 0 done, 2 bad usage or input, 1 internal error, 130 cancelled.\n";

Progress* g_progress = nullptr;
extern "C" void on_sigint(int) {
  if (g_progress) g_progress->cancel();
}

struct Args {
  std::vector<std::string> positional;
  std::string out;
  bool json = false, quiet = false, no_draco = false, no_normals = false, preserve_boundary = false;
  std::optional<int> position_bits;
  jobs::json params = jobs::json::object();  // job parameters given as flags (decimate)
};

Args parse_args(int argc, char** argv, int first) {
  Args a;
  for (int i = first; i < argc; ++i) {
    const std::string s = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw UsageError(s + " needs a value");
      return argv[++i];
    };
    if (s == "-o" || s == "--output") a.out = value();
    else if (s == "--json") a.json = true;
    else if (s == "--quiet" || s == "-q") a.quiet = true;
    else if (s == "--no-draco") a.no_draco = true;
    else if (s == "--no-normals") a.no_normals = true;
    else if (s == "--preserve-boundary") a.params["preserve_boundary"] = true;
    else if (s == "--placement") a.params["placement"] = value();
    else if (s == "--cost") a.params["cost"] = value();
    else if (s == "--ellipsoids") {
      const std::string v = value();
      if (v.empty() || v.find_first_not_of("0123456789") != std::string::npos) throw UsageError("--ellipsoids needs a count, got '" + v + "'");
      a.params["quadric_ellipsoids"] = std::stoll(v);
    } else if (s == "--eye") {
      const std::string v = value();
      jobs::json eye = jobs::json::array();
      std::size_t start = 0;
      try {
        while (start <= v.size()) {
          const std::size_t comma = v.find(',', start);
          const std::string part = v.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
          std::size_t used = 0;
          eye.push_back(std::stod(part, &used));
          if (used != part.size()) throw std::invalid_argument(part);
          if (comma == std::string::npos) break;
          start = comma + 1;
        }
      } catch (const std::exception&) {
        throw UsageError("--eye needs X,Y,Z, got '" + v + "'");
      }
      if (eye.size() != 3) throw UsageError("--eye needs X,Y,Z, got '" + v + "'");
      a.params["eye"] = eye;
    }
    else if (s == "--ratio" || s == "--faces" || s == "--max-error") {
      const std::string v = value();
      const char* key = s == "--ratio" ? "target_ratio" : s == "--faces" ? "target_faces" : "max_error";
      try {
        std::size_t used = 0;
        const double d = std::stod(v, &used);
        if (used != v.size()) throw std::invalid_argument(v);
        if (s == "--faces") a.params[key] = static_cast<long long>(d);
        else a.params[key] = d;
        if (s == "--faces" && d != std::floor(d)) throw std::invalid_argument(v);
      } catch (const std::exception&) {
        throw UsageError(s + " needs a number, got '" + v + "'");
      }
    }
    else if (s == "--position-bits") {
      const std::string v = value();
      try {
        std::size_t used = 0;
        a.position_bits = std::stoi(v, &used);
        if (used != v.size()) throw std::invalid_argument(v);
      } catch (const std::exception&) {
        throw UsageError("--position-bits needs an integer, got '" + v + "'");
      }
    } else if (s.size() > 1 && s[0] == '-') throw UsageError("unknown option " + s);
    else a.positional.push_back(s);
  }
  return a;
}

// Runs a job document; input.mesh is a file path (relative paths also tried against `base`).
int execute(const json& doc, const std::string& source, const std::filesystem::path& base, const Args& args,
            bool human_info) {
  jobs::JobSpec spec;
  try {
    spec = jobs::parse_job(doc);
  } catch (const jobs::ParamErrors& e) {
    throw InvalidInput(source + ": " + e.what());
  }
  jobs::JobRecord rec;
  rec.id = jobs::random_id("cli-");
  rec.type = spec.type->name;
  rec.input_mesh = spec.mesh.value_or("");
  rec.params = spec.params;
  rec.created_at = jobs::iso_time_now();
  std::optional<Mesh> input;
  std::string input_path;
  if (spec.mesh) {
    std::filesystem::path p = *spec.mesh;
    if (p.is_relative() && !std::filesystem::exists(p) && std::filesystem::exists(base / p)) p = base / p;
    input_path = p.string();
    input = io::read_mesh_file(input_path);
  }
  if (!args.out.empty() && io::format_from_path(args.out) == io::Format::Unknown)
    throw UsageError(args.out + ": unknown output format (use .glb, .gltf, .obj, .ply, .off or .stl)");

  ProgressBar progress(!args.quiet);
  g_progress = &progress;
  std::signal(SIGINT, on_sigint);
  const auto t0 = std::chrono::steady_clock::now();
  rec.started_at = jobs::iso_time_now();
  jobs::JobResult result = spec.type->run(input ? &*input : nullptr, spec.params, progress);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.finish();
  g_progress = nullptr;
  std::signal(SIGINT, SIG_DFL);

  rec.status = jobs::JobStatus::Succeeded;
  rec.progress = 1.0;
  rec.stage = "done";
  rec.seconds = seconds;
  rec.result_report = result.report;
  if (result.mesh) rec.result_stats = jobs::mesh_stats(*result.mesh);
  std::optional<std::uintmax_t> bytes;
  if (!args.out.empty()) {
    if (!result.mesh) throw UsageError("a " + spec.type->name + " job makes no mesh to write to " + args.out);
    io::write_file_atomic(args.out, jobs::encode_result(result, io::format_from_path(args.out),
                                                        json{{"facet", {{"type", spec.type->name}, {"report", result.report}}}}.dump()));
    rec.result_mesh = args.out;
    bytes = std::filesystem::file_size(args.out);
  }
  rec.finished_at = jobs::iso_time_now();
  json record = jobs::job_record_json(rec);
  record.erase("links");  // nothing to link to outside the server
  if (bytes) record["result"]["bytes"] = *bytes;

  if (args.json) {
    std::cout << record.dump() << "\n";
  } else if (human_info) {
    const json& r = result.report;
    std::printf("%s\n", input_path.c_str());
    std::printf("  vertices %zu  edges %zu  faces %zu\n", r["vertices"].get<std::size_t>(), r["edges"].get<std::size_t>(),
                r["faces"].get<std::size_t>());
    std::printf("  area %.6g  volume %.6g\n", r["area"].get<double>(), r["volume"].get<double>());
    std::printf("  shells %zu  boundary edges %zu  loops %zu  genus %s  euler %lld\n", r["shells"].get<std::size_t>(),
                r["boundary_edges"].get<std::size_t>(), r["boundary_loops"].get<std::size_t>(),
                r["genus"].is_null() ? "n/a (not manifold)" : r["genus"].dump().c_str(), r["euler"].get<long long>());
    std::printf("  manifold %s  closed %s  non-manifold edges %zu  vertices %zu  degenerate faces %zu\n",
                r["manifold"].get<bool>() ? "yes" : "no", r["closed"].get<bool>() ? "yes" : "no",
                r["non_manifold_edges"].get<std::size_t>(), r["non_manifold_vertices"].get<std::size_t>(),
                r["degenerate_faces"].get<std::size_t>());
    const json& k = r["curvature"];
    std::printf("  gaussian curvature min %.4g max %.4g mean %.4g  (total %.6g = 2π·%.4g)\n",
                k["gaussian"]["min"].get<double>(), k["gaussian"]["max"].get<double>(), k["gaussian"]["mean"].get<double>(),
                k["total_gaussian"].get<double>(), k["total_gaussian"].get<double>() / (2 * 3.141592653589793));
    std::printf("  mean curvature     min %.4g max %.4g mean %.4g\n", k["mean"]["min"].get<double>(),
                k["mean"]["max"].get<double>(), k["mean"]["mean"].get<double>());
  } else {
    std::printf("%s succeeded in %.3f s%s\n", spec.type->name.c_str(), seconds,
                args.out.empty() ? "" : (" -> " + args.out).c_str());
    std::printf("%s\n", result.report.dump(2).c_str());
  }
  return 0;
}

int cmd_run(const Args& a) {
  if (a.positional.size() != 1) throw UsageError("run needs one JOB.json");
  const std::string& path = a.positional[0];
  const std::string text = io::read_file(path, 64u << 20);
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    throw InvalidInput(path + ": invalid JSON: " + std::string(e.what()).substr(std::string(e.what()).find(']') + 2));
  }
  return execute(doc, path, std::filesystem::path(path).parent_path(), a, false);
}

int cmd_info(const Args& a) {
  if (a.positional.size() != 1) throw UsageError("info needs one MESH");
  return execute({{"type", "analyze"}, {"input", {{"mesh", a.positional[0]}}}}, "info", ".", a, true);
}

int cmd_convert(Args a) {
  if (a.positional.size() != 2) throw UsageError("convert needs IN and OUT");
  json params = json::object();
  if (a.no_draco) params["draco"] = false;
  if (a.no_normals) params["normals"] = false;
  if (a.position_bits) params["position_bits"] = *a.position_bits;
  a.out = a.positional[1];
  return execute({{"type", "convert"}, {"input", {{"mesh", a.positional[0]}}}, {"params", params}}, "convert", ".", a,
                 false);
}

int cmd_decimate(Args a) {
  if (a.positional.size() != 2) throw UsageError("decimate needs IN and OUT");
  if (!a.params.contains("target_ratio") && !a.params.contains("target_faces") && !a.params.contains("max_error"))
    throw UsageError("decimate needs --ratio R, --faces N or --max-error E");
  a.out = a.positional[1];
  return execute({{"type", "decimate"}, {"input", {{"mesh", a.positional[0]}}}, {"params", a.params}}, "decimate", ".", a, false);
}

int cmd_job_types(const Args& a) {
  const auto& types = jobs::JobRegistry::builtin().types();
  if (a.json) {
    json out = json::array();
    for (const auto& t : types) out.push_back({{"name", t.name}, {"summary", t.summary}, {"needs_mesh", t.needs_mesh}, {"schema", t.schema}});
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  for (const auto& t : types) {
    std::printf("%-10s %s\n", t.name.c_str(), t.summary.c_str());
    for (auto it = t.schema["properties"].begin(); it != t.schema["properties"].end(); ++it)
      std::printf("    %-18s default %-9s %s\n", it.key().c_str(),
                  it.value().contains("default") ? it.value()["default"].dump().c_str() : "(none)",
                  it.value()["description"].get<std::string>().c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc < 2) {
      std::fputs(kUsage, stderr);
      return 2;
    }
    const std::string cmd = argv[1];
    if (cmd == "-h" || cmd == "--help" || cmd == "help") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (cmd == "version" || cmd == "--version") {
      std::printf("facet %s\n", FACET_VERSION);
      return 0;
    }
    if (cmd == "serve") return serve_main(argc, argv);
    const Args a = parse_args(argc, argv, 2);
    if (cmd == "run") return cmd_run(a);
    if (cmd == "info") return cmd_info(a);
    if (cmd == "convert") return cmd_convert(a);
    if (cmd == "decimate") return cmd_decimate(a);
    if (cmd == "job-types") return cmd_job_types(a);
    throw UsageError("unknown command '" + cmd + "' (try facet --help)");
  } catch (const Cancelled&) {
    std::fprintf(stderr, "\nfacet: cancelled\n");
    return 130;
  } catch (const InvalidInput& e) {
    std::string msg = e.what();
    for (char& c : msg)
      if (c == '\n') c = ' ';
    std::fprintf(stderr, "facet: error: %s\n", msg.c_str());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "facet: error: out of memory\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "facet: internal error: %s\n", e.what());
    return 1;
  }
}

}  // namespace facet::cli
