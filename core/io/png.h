#pragma once
// PNG encoding (8-bit RGBA), for images Facet makes, such as level-set slices: stb_image_write
// (Debian's libstb) does the work.

#include <cstdint>
#include <string>
#include <vector>

namespace facet::io {

//! Encodes `rgba` (width·height·4 bytes, rows top to bottom) as a PNG file's bytes.
std::string encode_png(const std::vector<std::uint8_t>& rgba, int width, int height);

}  // namespace facet::io
