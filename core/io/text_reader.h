#pragma once
// Helpers for reading untrusted bytes: a line reader for text formats and a bounds-checked
// cursor for binary ones. Both throw InvalidInput naming the file and the line or byte
// offset.

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "core/mesh/errors.h"

namespace facet::io {

class TextReader {
 public:
  TextReader(std::string_view data, std::string name) : data_(data), name_(std::move(name)) {}
  //! Next line without its end-of-line; false at the end of the data.
  bool next_line(std::string_view& line);
  std::size_t line_number() const { return line_; }
  std::size_t offset() const { return pos_; }
  std::string_view rest() const { return data_.substr(pos_); }
  const std::string& name() const { return name_; }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  std::string_view data_;
  std::string name_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
};

//! Splits off the next whitespace-separated token; false when none is left.
bool next_token(std::string_view& s, std::string_view& token);
//! Parses a finite number; throws through `in` naming `what` otherwise.
double parse_double(std::string_view token, const TextReader& in, const char* what);
long long parse_int(std::string_view token, const TextReader& in, const char* what);

class ByteReader {
 public:
  ByteReader(std::string_view data, std::string name, std::size_t offset = 0)
      : data_(data), name_(std::move(name)), pos_(offset) {}
  std::size_t offset() const { return pos_; }
  std::size_t remaining() const { return data_.size() - pos_; }
  const std::string& name() const { return name_; }
  void skip(std::size_t n, const char* what) {
    need(n, what);
    pos_ += n;
  }
  //! Reads a T stored little-endian (or big-endian when `big`).
  template <class T>
  T read(const char* what, bool big = false) {
    need(sizeof(T), what);
    T value;
    if (!big || sizeof(T) == 1) {
      std::memcpy(&value, data_.data() + pos_, sizeof(T));
    } else {
      unsigned char b[sizeof(T)];
      for (std::size_t i = 0; i < sizeof(T); ++i) b[i] = static_cast<unsigned char>(data_[pos_ + sizeof(T) - 1 - i]);
      std::memcpy(&value, b, sizeof(T));
    }
    pos_ += sizeof(T);
    return value;
  }
  void need(std::size_t n, const char* what) const;
  [[noreturn]] void fail(const std::string& what) const;

 private:
  std::string_view data_;
  std::string name_;
  std::size_t pos_;
};

}  // namespace facet::io
