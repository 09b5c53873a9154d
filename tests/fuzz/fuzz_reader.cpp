// libFuzzer target for one reader (FACET_FUZZ_FORMAT): any bytes must give a mesh or an
// InvalidInput, never a crash, a leak, undefined behaviour or a huge allocation. A mesh that
// is read is also built into a half-edge mesh and analysed.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "core/analysis/analyze.h"
#include "core/io/mesh_io.h"
#include "core/mesh/errors.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace facet;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  static const io::Format format = io::parse_format(FACET_FUZZ_FORMAT);
  try {
    const Mesh mesh = io::read_mesh(bytes, format, "fuzz." FACET_FUZZ_FORMAT);
    if (mesh.num_corners() < (1u << 20)) {
      Progress progress;
      analyze(mesh, {}, progress);
    }
  } catch (const InvalidInput&) {
  }
  return 0;
}
