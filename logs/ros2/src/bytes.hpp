#pragma once
/// Little-endian fields of MCAP records, read through a bounds-checked cursor (MCAP spec,
/// "Serialization": integers little-endian; String = u32 byte length + UTF-8; Bytes with a u32
/// or u64 length; Map = u32 byte length + key/value pairs). Every length read from the file is
/// checked against what is left before it is used, so a damaged record is an error naming the
/// file, the record and its offset, never a read past the end or an allocation sized by it.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "dvlinit/core/errors.hpp"

namespace dvlinit::logs::ros2::detail {

/// A view of bytes.
struct Span {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};

inline std::uint64_t load_u64(const std::uint8_t* p) {
  std::uint64_t v;
  std::memcpy(&v, p, 8);  // little-endian host, as MCAP
  return v;
}
inline std::uint32_t load_u32(const std::uint8_t* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}
inline std::uint16_t load_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}

/// Reads the fields of one record; errors name it ("Chunk record at offset 1234[, part]"), the
/// name built only when it is needed.
class Fields {
 public:
  Fields(const std::string& file, const char* record, std::uint64_t offset, Span s,
         const char* part = nullptr)
      : file_(file), record_(record), part_(part), offset_(offset), s_(s) {}

  std::uint8_t u8(const char* field) { return need(1, field)[0]; }
  std::uint16_t u16(const char* field) { return load_u16(need(2, field)); }
  std::uint32_t u32(const char* field) { return load_u32(need(4, field)); }
  std::uint64_t u64(const char* field) { return load_u64(need(8, field)); }
  /// A String (u32 length + bytes).
  std::string string(const char* field) {
    const Span b = bytes32(field);
    return std::string(reinterpret_cast<const char*>(b.data), b.size);
  }
  /// Bytes with a u32 length prefix (also the body of an Array or a Map).
  Span bytes32(const char* field) { return take(u32(field), field); }
  /// Bytes with a u64 length prefix.
  Span bytes64(const char* field) { return take(u64(field), field); }
  /// The rest of the record.
  Span rest() { return take(s_.size - pos_, "rest"); }
  std::size_t left() const { return s_.size - pos_; }
  bool done() const { return pos_ == s_.size; }

  [[noreturn]] void fail(const std::string& why) const {
    throw DataError(file_, 0, 0,
                    std::string(record_) + " record at offset " + std::to_string(offset_) +
                        (part_ ? std::string(", ") + part_ : std::string()) + ": " + why);
  }

 private:
  const std::uint8_t* need(std::size_t n, const char* field) {
    if (n > s_.size - pos_)
      fail(std::string("field ") + field + " needs " + std::to_string(n) + " bytes, " +
           std::to_string(s_.size - pos_) + " left in the record");
    const std::uint8_t* p = s_.data + pos_;
    pos_ += n;
    return p;
  }
  Span take(std::uint64_t n, const char* field) {
    if (n > s_.size - pos_)
      fail(std::string("field ") + field + " claims " + std::to_string(n) + " bytes, " +
           std::to_string(s_.size - pos_) + " left in the record");
    return Span{need(static_cast<std::size_t>(n), field), static_cast<std::size_t>(n)};
  }

  const std::string& file_;
  const char* record_;
  const char* part_;
  std::uint64_t offset_;
  Span s_;
  std::size_t pos_ = 0;
};

}  // namespace dvlinit::logs::ros2::detail
