/// CDR reading and writing (cdr.hpp). Alignment is relative to the end of the 4-byte
/// encapsulation header (CDR: "aligned to its size relative to the start of the serialized
/// payload", which in ROS 2 follows the header).
#include "dvlinit/logs/ros2/cdr.hpp"

#include <cstring>

namespace dvlinit::logs::ros2 {

namespace {

constexpr std::size_t kEncapsulationBytes = 4;

template <typename T>
T load(const std::uint8_t* p, bool swap) {
  std::uint8_t b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (swap)
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

}  // namespace

CdrReader::CdrReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {
  if (size < kEncapsulationBytes)
    throw CdrError("CDR: " + std::to_string(size) + " bytes, fewer than the 4-byte header");
  if (data[0] != 0x00 || data[1] > 0x01)
    throw CdrError("CDR: encapsulation " + std::to_string(data[0]) + "," + std::to_string(data[1]) +
                   " is not plain CDR (expected 0,1 little-endian or 0,0 big-endian)");
  big_endian_ = data[1] == 0x00;
}

const std::uint8_t* CdrReader::take(std::size_t n, std::size_t align) {
  std::size_t p = pos_;
  if (align > 1) p = kEncapsulationBytes + ((p - kEncapsulationBytes + align - 1) / align) * align;
  if (p > size_ || n > size_ - p)
    throw CdrError("CDR: " + std::to_string(n) + " bytes needed at byte " + std::to_string(p) +
                   " of a " + std::to_string(size_) + "-byte message");
  pos_ = p + n;
  return data_ + p;
}

std::uint8_t CdrReader::u8() { return *take(1, 1); }
std::uint32_t CdrReader::u32() { return load<std::uint32_t>(take(4, 4), big_endian_); }
float CdrReader::f32() { return load<float>(take(4, 4), big_endian_); }
double CdrReader::f64() { return load<double>(take(8, 8), big_endian_); }

void CdrReader::f64s(double* out, std::size_t n) {
  const std::uint8_t* p = take(8 * n, 8);
  if (!big_endian_) {
    std::memcpy(out, p, 8 * n);
    return;
  }
  for (std::size_t i = 0; i < n; ++i) out[i] = load<double>(p + 8 * i, true);
}

std::string CdrReader::string() {
  const std::uint32_t n = u32();
  const std::uint8_t* p = take(n, 1);
  std::size_t len = n;
  if (len > 0 && p[len - 1] == 0) --len;  // the terminating NUL
  return std::string(reinterpret_cast<const char*>(p), len);
}

std::uint32_t CdrReader::sequence_length(std::size_t min_element_bytes) {
  const std::uint32_t n = u32();
  if (min_element_bytes > 0 && n > (size_ - pos_) / min_element_bytes)
    throw CdrError("CDR: a sequence of " + std::to_string(n) + " elements at byte " +
                   std::to_string(pos_) + " cannot fit in the " + std::to_string(size_ - pos_) +
                   " bytes left");
  return n;
}

void CdrReader::skip(std::size_t n, std::size_t align) { take(n, align); }

CdrWriter::CdrWriter() : buf_{0x00, 0x01, 0x00, 0x00} {}

void CdrWriter::align(std::size_t n) {
  while ((buf_.size() - kEncapsulationBytes) % n != 0) buf_.push_back(0);
}

void CdrWriter::u8(std::uint8_t v) { buf_.push_back(v); }

void CdrWriter::u32(std::uint32_t v) {
  align(4);
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  buf_.insert(buf_.end(), p, p + 4);
}

void CdrWriter::f64(double v) {
  align(8);
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  buf_.insert(buf_.end(), p, p + 8);
}

void CdrWriter::string(const std::string& s) {
  u32(static_cast<std::uint32_t>(s.size() + 1));
  buf_.insert(buf_.end(), s.begin(), s.end());
  buf_.push_back(0);
}

}  // namespace dvlinit::logs::ros2
