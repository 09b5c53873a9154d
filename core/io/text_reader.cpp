#include "core/io/text_reader.h"

#include <charconv>
#include <cmath>

namespace facet::io {

bool TextReader::next_line(std::string_view& line) {
  if (pos_ >= data_.size()) return false;
  const std::size_t end = data_.find('\n', pos_);
  const std::size_t stop = end == std::string_view::npos ? data_.size() : end;
  line = data_.substr(pos_, stop - pos_);
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  pos_ = stop == data_.size() ? stop : stop + 1;
  ++line_;
  return true;
}

void TextReader::fail(const std::string& what) const {
  throw InvalidInput(name_ + ":" + std::to_string(line_) + ": " + what);
}

bool next_token(std::string_view& s, std::string_view& token) {
  std::size_t i = 0;
  while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r' || s[i] == '\f' || s[i] == '\v' || s[i] == '\n')) ++i;
  if (i == s.size()) {
    s = {};
    return false;
  }
  std::size_t j = i;
  while (j < s.size() && !(s[j] == ' ' || s[j] == '\t' || s[j] == '\r' || s[j] == '\f' || s[j] == '\v' || s[j] == '\n')) ++j;
  token = s.substr(i, j - i);
  s.remove_prefix(j);
  return true;
}

double parse_double(std::string_view token, const TextReader& in, const char* what) {
  double value = 0;
  const char* b = token.data();
  const char* e = b + token.size();
  if (b != e && *b == '+') ++b;
  auto [ptr, ec] = std::from_chars(b, e, value);
  if (ec == std::errc::result_out_of_range)
    in.fail(std::string(what) + " '" + std::string(token) + "' is out of range");
  if (ec != std::errc() || ptr != e)
    in.fail(std::string("expected a number for ") + what + ", got '" + std::string(token.substr(0, 40)) + "'");
  if (!std::isfinite(value)) in.fail(std::string(what) + " is not finite ('" + std::string(token) + "')");
  return value;
}

long long parse_int(std::string_view token, const TextReader& in, const char* what) {
  long long value = 0;
  const char* b = token.data();
  const char* e = b + token.size();
  if (b != e && *b == '+') ++b;
  auto [ptr, ec] = std::from_chars(b, e, value);
  if (ec == std::errc::result_out_of_range)
    in.fail(std::string(what) + " '" + std::string(token.substr(0, 40)) + "' is out of range");
  if (ec != std::errc() || ptr != e)
    in.fail(std::string("expected an integer for ") + what + ", got '" + std::string(token.substr(0, 40)) + "'");
  return value;
}

void ByteReader::need(std::size_t n, const char* what) const {
  if (n > remaining())
    fail(std::string("unexpected end of file reading ") + what + " (" + std::to_string(n) +
         " bytes needed, " + std::to_string(remaining()) + " left)");
}

void ByteReader::fail(const std::string& what) const {
  throw InvalidInput(name_ + ": byte " + std::to_string(pos_) + ": " + what);
}

}  // namespace facet::io
