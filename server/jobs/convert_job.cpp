// The `convert` job: the input mesh re-encoded (Draco quantization settings).

#include "server/jobs/registry.h"

namespace facet::jobs {

namespace {

json convert_schema() {
  const io::WriteOptions d;
  return params_schema(
      "convert", "Re-encode a mesh; glTF results are Draco-compressed unless draco is false.",
      {{"draco", bool_param(d.draco, "Compress triangle primitives with KHR_draco_mesh_compression.")},
       {"position_bits", int_param(d.position_bits, 1, 30, "Draco quantization bits for positions.")},
       {"normal_bits", int_param(d.normal_bits, 1, 30, "Draco quantization bits for normals.")},
       {"texcoord_bits", int_param(d.texcoord_bits, 1, 30, "Draco quantization bits for texture coordinates.")},
       {"color_bits", int_param(d.color_bits, 1, 30, "Draco quantization bits for colours.")},
       {"normals", bool_param(d.normals, "glTF: add smooth vertex normals when the mesh has none.")}});
}

JobResult run_convert(const JobInputs& in, const json& params, Progress& progress) {
  progress.update("convert", 0.0);
  JobResult out;
  out.write.draco = params["draco"];
  out.write.position_bits = params["position_bits"];
  out.write.normal_bits = params["normal_bits"];
  out.write.texcoord_bits = params["texcoord_bits"];
  out.write.color_bits = params["color_bits"];
  out.write.normals = params["normals"];
  out.mesh = *in.mesh;
  out.report = {{"draco", out.write.draco}, {"position_bits", out.write.position_bits},
                {"normal_bits", out.write.normal_bits}, {"texcoord_bits", out.write.texcoord_bits},
                {"color_bits", out.write.color_bits}, {"normals", out.write.normals}};
  progress.update("convert", 1.0);
  return out;
}

}  // namespace

void register_convert_job(JobRegistry& registry) {
  registry.add({"convert", "Re-encode a mesh (Draco settings)", convert_schema(), true, run_convert});
}

}  // namespace facet::jobs
