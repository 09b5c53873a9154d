#include "core/io/png.h"

#include <stdexcept>

#include <stb_image_write.h>

namespace facet::io {

std::string encode_png(const std::vector<std::uint8_t>& rgba, int width, int height) {
  if (width <= 0 || height <= 0 || rgba.size() != std::size_t(width) * height * 4)
    throw std::invalid_argument("encode_png: the pixels do not match the size");
  std::string out;
  auto append = [](void* context, void* data, int size) { static_cast<std::string*>(context)->append(static_cast<const char*>(data), std::size_t(size)); };
  if (!stbi_write_png_to_func(append, &out, width, height, 4, rgba.data(), width * 4))
    throw std::runtime_error("encode_png: stb_image_write failed");
  return out;
}

}  // namespace facet::io
