#include "server/cli/cli.h"

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <iostream>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "core/io/mesh_io.h"
#include "server/cli/progress_bar.h"
#include "core/mesh/mesh_ops.h"
#include "server/jobs/registry.h"
#include "server/jobs/scene_json.h"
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
    "  facet subdivide IN OUT --scheme loop|catmull-clark|adaptive [--levels N]\n"
    "                [--eye X,Y,Z --target X,Y,Z --up X,Y,Z --fov DEG --aspect A --near N --far F]\n"
    "                [--viewport WxH] [--max-pixel-area A]\n"
    "                                             Loop / Catmull–Clark (OpenSubdiv rules) or view-adaptive\n"
    "  facet curve   SPEC.json OUT                Bézier, Hermite or B-spline (SPEC: the curve job's params)\n"
    "  facet implicit SCENE.json OUT [--resolution N]\n"
    "                                             mesh an implicit scene (CSG, blends) by marching cubes\n"
    "  facet levelset SPEC.json OUT [--resolution N]\n"
    "                                             level-set operations on a scene's distance grid\n"
    "  facet fluid   SCENE.json OUT.glb [--frames N] [--resolution N]\n"
    "                                             water with a free surface, one mesh per frame, animated\n"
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

// A flag's number; UsageError naming the flag otherwise.
double number(const std::string& flag, const std::string& v) {
  if (const auto d = jobs::parse_number(v)) return *d;
  throw UsageError(flag + " needs a number, got '" + v + "'");
}

// `count` numbers separated by `sep`, as in --eye 1,2,3 or --viewport 1920x1080.
json numbers(const std::string& flag, const std::string& v, std::size_t count, char sep) {
  const std::string what = count == 3 ? "X,Y,Z" : "WxH";
  auto bad = [&] { return UsageError(flag + " needs " + what + ", got '" + v + "'"); };
  json out = json::array();
  std::size_t start = 0;
  while (true) {
    const std::size_t end = v.find(sep, start);
    try {
      out.push_back(number(flag, v.substr(start, end == std::string::npos ? std::string::npos : end - start)));
    } catch (const UsageError&) {
      throw bad();
    }
    if (end == std::string::npos) break;
    start = end + 1;
  }
  if (out.size() != count) throw bad();
  return out;
}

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
    } else if (s == "--eye" || s == "--target" || s == "--up") {
      a.params[s.substr(2)] = numbers(s, value(), 3, ',');
    } else if (s == "--ratio" || s == "--faces" || s == "--max-error") {
      const double d = number(s, value());
      const char* key = s == "--ratio" ? "target_ratio" : s == "--faces" ? "target_faces" : "max_error";
      if (s == "--faces") {
        if (d != std::floor(d)) throw UsageError(s + " needs a whole number");
        a.params[key] = static_cast<long long>(d);
      } else {
        a.params[key] = d;
      }
    } else if (s == "--scheme") {
      std::string v = value();
      for (char& c : v)
        if (c == '-') c = '_';
      a.params["scheme"] = v;
    } else if (s == "--resolution") {
      const double d = number(s, value());
      if (d != std::floor(d)) throw UsageError(s + " needs a whole number");
      a.params["resolution"] = static_cast<long long>(d);
    } else if (s == "--levels" || s == "--frames") {
      const double d = number(s, value());
      if (d != std::floor(d)) throw UsageError(s + " needs a whole number");
      a.params[s.substr(2)] = static_cast<long long>(d);
    } else if (s == "--fov" || s == "--aspect" || s == "--near" || s == "--far") {
      a.params[s == "--fov" ? "fov_deg" : s.substr(2)] = number(s, value());
    } else if (s == "--viewport") {
      const json wh = numbers(s, value(), 2, 'x');
      a.params["viewport"] = {static_cast<long long>(wh[0].get<double>()), static_cast<long long>(wh[1].get<double>())};
    } else if (s == "--max-pixel-area") {
      a.params["max_pixel_area"] = number(s, value());
    }
    else if (s == "--position-bits") {
      const double d = number(s, value());
      if (d != std::floor(d)) throw UsageError(s + " needs an integer");
      a.position_bits = static_cast<int>(d);
    } else if (s.size() > 1 && s[0] == '-') throw UsageError("unknown option " + s);
    else a.positional.push_back(s);
  }
  return a;
}

// A mesh file path of a job document: relative paths are tried against the working
// directory, then against `base` (the folder of the document).
std::string mesh_path(const std::string& ref, const std::filesystem::path& base) {
  std::filesystem::path p = ref;
  if (p.is_relative() && !std::filesystem::exists(p) && std::filesystem::exists(base / p)) p = base / p;
  return p.string();
}

// Scene `mesh` nodes name mesh files, each read once, when the document is checked.
class MeshFiles final : public jobs::SceneMeshes {
 public:
  explicit MeshFiles(std::filesystem::path base) : base_(std::move(base)) {}
  Found find(const std::string& ref) const override {
    const std::string path = mesh_path(ref, base_);
    std::shared_ptr<const Mesh>& mesh = read_[path];
    if (!mesh) {
      if (!std::filesystem::is_regular_file(path)) throw InvalidInput("no mesh file '" + ref + "'");
      mesh = std::make_shared<const Mesh>(io::read_mesh_file(path));
    }
    return {bounding_box(*mesh), [m = mesh] { return m; }};
  }

 private:
  std::filesystem::path base_;
  mutable std::map<std::string, std::shared_ptr<const Mesh>> read_;
};

// Runs a job document; input.mesh and scene mesh nodes are file paths (see mesh_path).
int execute(const json& doc, const std::string& source, const std::filesystem::path& base, const Args& args,
            bool human_info) {
  jobs::JobSpec spec;
  const MeshFiles scene_meshes(base);
  try {
    spec = jobs::parse_job(doc, &scene_meshes);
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
    input_path = mesh_path(*spec.mesh, base);
    input = io::read_mesh_file(input_path);
  }
  jobs::JobLimits limits;
  if (const char* v = std::getenv("FACET_MAX_FACES")) limits.max_faces = std::strtoull(v, nullptr, 10);
  if (const char* v = std::getenv("FACET_MAX_GRID_CELLS")) limits.max_grid_cells = std::strtoull(v, nullptr, 10);
  const jobs::JobInputs inputs{input ? &*input : nullptr, input.has_value(), &scene_meshes};
  jobs::check_job_size(*spec.type, input ? jobs::mesh_stats(*input) : json(), spec.params, inputs, limits);
  if (!args.out.empty() && io::format_from_path(args.out) == io::Format::Unknown)
    throw UsageError(args.out + ": unknown output format (use .glb, .gltf, .obj, .ply, .off or .stl)");

  ProgressBar progress(!args.quiet);
  g_progress = &progress;
  std::signal(SIGINT, on_sigint);
  const auto t0 = std::chrono::steady_clock::now();
  rec.started_at = jobs::iso_time_now();
  jobs::JobResult result = spec.type->run(inputs, spec.params, progress);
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
    // Images beside it: OUT's name with .NAME.png (dam.glb → dam.slice.png).
    for (const auto& image : result.images) {
      const std::string path = std::filesystem::path(args.out).replace_extension("." + image.name + ".png").string();
      io::write_file_atomic(path, image.png);
    }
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



int cmd_info(Args a) {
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

int cmd_subdivide(Args a) {
  if (a.positional.size() != 2) throw UsageError("subdivide needs IN and OUT");
  if (!a.params.contains("scheme")) throw UsageError("subdivide needs --scheme loop|catmull-clark|adaptive");
  // The camera flags go into params.camera.
  json camera = json::object();
  for (const char* key : {"eye", "target", "up", "fov_deg", "aspect", "near", "far"})
    if (a.params.contains(key)) {
      camera[key] = a.params[key];
      a.params.erase(key);
    }
  if (!camera.empty()) a.params["camera"] = camera;
  a.out = a.positional[1];
  return execute({{"type", "subdivide"}, {"input", {{"mesh", a.positional[0]}}}, {"params", a.params}}, "subdivide", ".", a, false);
}

// A JSON file; InvalidInput naming the file and the position of a syntax error.
json read_json(const std::string& path) {
  const std::string text = io::read_file(path, 64u << 20);
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    throw InvalidInput(path + ": invalid JSON: " + std::string(e.what()).substr(std::string(e.what()).find(']') + 2));
  }
}

// A file holding either the params of a `type` job or the whole job document.
json read_spec(const std::string& path, const std::string& type) {
  json doc = read_json(path);
  if (doc.is_object() && doc.contains("type")) return doc;
  return {{"type", type}, {"params", std::move(doc)}};
}

int cmd_run(Args a) {
  if (a.positional.size() != 1) throw UsageError("run needs one JOB.json");
  const std::string& path = a.positional[0];
  return execute(read_json(path), path, std::filesystem::path(path).parent_path(), a, false);
}

int cmd_curve(Args a) {
  if (a.positional.size() != 2) throw UsageError("curve needs SPEC.json and OUT");
  a.out = a.positional[1];
  return execute(read_spec(a.positional[0], "curve"), a.positional[0], std::filesystem::path(a.positional[0]).parent_path(), a, false);
}

// `facet implicit SCENE.json OUT`: the file holds the scene tree alone, the job's params
// ({"scene": ..., ...}) or the whole job document.
int cmd_implicit(Args a) {
  if (a.positional.size() != 2) throw UsageError("implicit needs SCENE.json and OUT");
  json doc = read_json(a.positional[0]);
  if (!(doc.is_object() && doc.contains("type"))) {
    json params = doc.is_object() && doc.contains("scene") && !doc.contains("op") ? doc : json{{"scene", doc}};
    doc = {{"type", "implicit"}, {"params", params}};
  }
  if (a.params.contains("levels")) throw UsageError("implicit takes --resolution, not --levels");
  if (a.params.contains("resolution")) doc["params"]["resolution"] = a.params["resolution"];
  a.out = a.positional[1];
  return execute(doc, a.positional[0], std::filesystem::path(a.positional[0]).parent_path(), a, false);
}

// `facet levelset SPEC.json OUT`: the file holds the levelset job's params or the whole job.
int cmd_levelset(Args a) {
  if (a.positional.size() != 2) throw UsageError("levelset needs SPEC.json and OUT");
  json doc = read_spec(a.positional[0], "levelset");
  if (a.params.contains("levels")) throw UsageError("levelset takes --resolution, not --levels");
  if (a.params.contains("resolution")) doc["params"]["resolution"] = a.params["resolution"];
  a.out = a.positional[1];
  return execute(doc, a.positional[0], std::filesystem::path(a.positional[0]).parent_path(), a, false);
}

// `facet fluid SCENE.json OUT.glb`: the file holds the fluid job's params (domain, fluid,
// solids, ...) or the whole job; --frames and --resolution override it.
int cmd_fluid(Args a) {
  if (a.positional.size() != 2) throw UsageError("fluid needs SCENE.json and OUT.glb");
  json doc = read_spec(a.positional[0], "fluid");
  if (a.params.contains("levels")) throw UsageError("fluid takes --frames and --resolution, not --levels");
  if (a.params.contains("frames")) doc["params"]["frames"] = a.params["frames"];
  if (a.params.contains("resolution")) {
    if (!doc["params"].contains("domain") || !doc["params"]["domain"].is_object()) doc["params"]["domain"] = json::object();
    doc["params"]["domain"]["resolution"] = a.params["resolution"];
  }
  a.out = a.positional[1];
  return execute(doc, a.positional[0], std::filesystem::path(a.positional[0]).parent_path(), a, false);
}

// A job type's parameters, one line each: name, default, description.
void print_params(const jobs::JobType& t) {
  for (auto it = t.schema["properties"].begin(); it != t.schema["properties"].end(); ++it)
    std::printf("    %-18s default %-9s %s\n", it.key().c_str(),
                it.value().contains("default") ? it.value()["default"].dump().c_str() : "(none)",
                it.value()["description"].get<std::string>().c_str());
}

int cmd_job_types(Args a) {
  const auto& types = jobs::JobRegistry::builtin().types();
  if (a.json) {
    json out = json::array();
    for (const auto& t : types) out.push_back({{"name", t.name}, {"summary", t.summary}, {"needs_mesh", t.needs_mesh},
                       {"accepts_mesh", t.needs_mesh || t.accepts_mesh}, {"schema", t.schema}});
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  for (const auto& t : types) {
    std::printf("%-10s %s\n", t.name.c_str(), t.summary.c_str());
    print_params(t);
  }
  return 0;
}

// `facet CMD --help`: CMD's lines of the usage, the common options, and where CMD runs a job
// type, that job's parameters.
void print_command_help(const std::string& cmd, const char* job) {
  const std::string_view usage(kUsage);
  std::string lines, options;
  bool in = false;
  for (std::size_t at = 0; at < usage.size();) {
    const std::size_t end = std::min(usage.find('\n', at), usage.size());
    const std::string_view line = usage.substr(at, end - at);
    at = end + 1;
    if (line.starts_with("  facet ")) in = line.substr(8).starts_with(cmd + " ") || line.substr(8) == cmd;
    else if (!line.starts_with("  ")) in = false;
    if (in) lines.append(line).append("\n");
    if (line.starts_with("Options:")) options = line;
  }
  std::printf("usage:\n%s\n%s\n", lines.c_str(), options.c_str());
  if (job)
    for (const auto& t : jobs::JobRegistry::builtin().types())
      if (t.name == job) {
        std::printf("\nParameters of the %s job (as in facet run JOB.json; the flags above set some of them):\n", t.name.c_str());
        print_params(t);
      }
}

// The commands after `serve`: each with the job type it runs, if one.
struct Command {
  const char* name;
  int (*run)(Args);
  const char* job;
};
constexpr Command kCommands[] = {
    {"run", cmd_run, nullptr},
    {"info", cmd_info, "analyze"},
    {"convert", cmd_convert, "convert"},
    {"decimate", cmd_decimate, "decimate"},
    {"subdivide", cmd_subdivide, "subdivide"},
    {"curve", cmd_curve, "curve"},
    {"implicit", cmd_implicit, "implicit"},
    {"levelset", cmd_levelset, "levelset"},
    {"fluid", cmd_fluid, "fluid"},
    {"job-types", cmd_job_types, nullptr},
};

// Memory that a step frees stays with the process for the next step or job, up to 128 MiB free
// at the top of the heap, instead of going back to the system to be faulted in again a page at a
// time (4 KiB, about 8 us each on a virtual machine). With glibc's defaults, which give most of
// it back until its thresholds have grown, `facet decimate` of the bunny to 10% took 0.15 s and
// 7 365 page faults; it takes 0.12 s and 4 072 with these. A server's first jobs gain as much
// (glibc's own thresholds catch up after a few). Blocks of 32 MiB and more still come straight
// from the system and go back when freed; MALLOC_TRIM_THRESHOLD_ or MALLOC_MMAP_THRESHOLD_ in
// the environment (glibc's own settings) win over these.
void keep_freed_memory() {
#if defined(__GLIBC__)
  if (std::getenv("MALLOC_TRIM_THRESHOLD_") || std::getenv("MALLOC_MMAP_THRESHOLD_")) return;
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 128 << 20);
#endif
}

}  // namespace

int main(int argc, char** argv) {
  keep_freed_memory();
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
    const auto command = std::find_if(std::begin(kCommands), std::end(kCommands), [&](const Command& c) { return cmd == c.name; });
    if (command == std::end(kCommands)) throw UsageError("unknown command '" + cmd + "' (try facet --help)");
    for (int i = 2; i < argc; ++i)
      if (std::strcmp(argv[i], "-h") == 0 || std::strcmp(argv[i], "--help") == 0) {
        print_command_help(cmd, command->job);
        return 0;
      }
    return command->run(parse_args(argc, argv, 2));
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
