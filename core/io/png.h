#pragma once
// PNG encoding (8-bit RGBA, no interlace), for images Facet makes, such as level-set slices.
// zlib does the deflate and the CRCs; the chunks are written here (PNG spec, ISO 15948).

#include <cstdint>
#include <string>
#include <vector>

namespace facet::io {

//! Encodes `rgba` (width·height·4 bytes, rows top to bottom) as a PNG file's bytes.
std::string encode_png(const std::vector<std::uint8_t>& rgba, int width, int height);

}  // namespace facet::io
