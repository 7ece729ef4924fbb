#pragma once
/// CDR as ROS 2 serializes messages (OMG CDR, XCDR version 1, as rmw/Fast-CDR write it):
/// a 4-byte encapsulation header (byte 1: 0x01 little-endian, 0x00 big-endian; bytes 2-3
/// options), then the fields in order, each primitive aligned to its own size (8 for float64)
/// counted from the end of the header, not from the start of the buffer; a string is a u32
/// length including the terminating NUL, the bytes and the NUL; a sequence a u32 count and its
/// elements; a fixed array its elements only. Every read is bounds-checked: a short or damaged
/// message is a CdrError, never a read past the end.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace dvlinit::logs::ros2 {

/// A message that does not hold the layout being read.
class CdrError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class CdrReader {
 public:
  /// Reads the encapsulation header; CdrError for a buffer under 4 bytes or an encapsulation
  /// other than plain CDR (0x0000 big-endian, 0x0001 little-endian).
  CdrReader(const std::uint8_t* data, std::size_t size);

  bool big_endian() const { return big_endian_; }
  std::uint8_t u8();
  bool boolean() { return u8() != 0; }
  std::int32_t i32() { return static_cast<std::int32_t>(u32()); }
  std::uint32_t u32();
  float f32();
  double f64();
  /// n float64 in a row (a fixed array).
  void f64s(double* out, std::size_t n);
  std::string string();
  /// A sequence's element count; CdrError when fewer than count * min_element_bytes bytes are
  /// left (so a damaged count cannot drive a long loop or an allocation).
  std::uint32_t sequence_length(std::size_t min_element_bytes);
  /// Skips n bytes of elements of size `align` (aligned first).
  void skip(std::size_t n, std::size_t align);
  std::size_t position() const { return pos_; }
  std::size_t size() const { return size_; }

 private:
  const std::uint8_t* take(std::size_t n, std::size_t align);
  const std::uint8_t* data_;
  std::size_t size_, pos_ = 4;
  bool big_endian_ = false;
};

/// Little-endian CDR with the header 00 01 00 00.
class CdrWriter {
 public:
  CdrWriter();
  void u8(std::uint8_t v);
  void i32(std::int32_t v) { u32(static_cast<std::uint32_t>(v)); }
  void u32(std::uint32_t v);
  void f64(double v);
  void string(const std::string& s);
  const std::vector<std::uint8_t>& bytes() const { return buf_; }

 private:
  void align(std::size_t n);
  std::vector<std::uint8_t> buf_;
};

}  // namespace dvlinit::logs::ros2
