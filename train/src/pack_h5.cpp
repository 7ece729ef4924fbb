#include "pack_h5.hpp"

#include <cstring>
#include <stdexcept>

namespace dvlinit::train::detail {

namespace {

/// Innermost-first descriptions of the current HDF5 error stack ("" when empty).
std::string hdf5_error_stack() {
  std::string out;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned n, const H5E_error2_t* err, void* data) -> herr_t {
        auto* s = static_cast<std::string*>(data);
        if (n < 3 && err->desc && *err->desc)
          *s += (s->empty() ? "" : "; ") + std::string(err->desc);
        return 0;
      },
      &out);
  return out;
}

constexpr std::uint32_t rot(std::uint32_t x, int k) { return (x << k) | (x >> (32 - k)); }

void mix(std::uint32_t& a, std::uint32_t& b, std::uint32_t& c) {
  a -= c, a ^= rot(c, 4), c += b;
  b -= a, b ^= rot(a, 6), a += c;
  c -= b, c ^= rot(b, 8), b += a;
  a -= c, a ^= rot(c, 16), c += b;
  b -= a, b ^= rot(a, 19), a += c;
  c -= b, c ^= rot(b, 4), b += a;
}

void final_mix(std::uint32_t& a, std::uint32_t& b, std::uint32_t& c) {
  c ^= b, c -= rot(b, 14);
  a ^= c, a -= rot(c, 11);
  b ^= a, b -= rot(a, 25);
  c ^= b, c -= rot(b, 16);
  a ^= c, a -= rot(c, 4);
  b ^= a, b -= rot(a, 14);
  c ^= b, c -= rot(b, 24);
}

/// Little-endian word of up to 4 bytes.
std::uint32_t word(const unsigned char* k, std::size_t n) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < n && i < 4; ++i) v |= std::uint32_t(k[i]) << (8 * i);
  return v;
}

}  // namespace

std::uint32_t lookup3(const unsigned char* k, std::size_t n) {
  std::uint32_t a, b, c;
  a = b = c = 0xdeadbeef + static_cast<std::uint32_t>(n);
  for (; n > 12; n -= 12, k += 12) {
    a += word(k, 4), b += word(k + 4, 4), c += word(k + 8, 4);
    mix(a, b, c);
  }
  if (n == 0) return c;
  // The last 1-12 bytes, zero-padded (hashlittle's byte-wise tail).
  a += word(k, n);
  if (n > 4) b += word(k + 4, n - 4);
  if (n > 8) c += word(k + 8, n - 8);
  final_mix(a, b, c);
  return c;
}

void fix_image_superblock(std::vector<char>& image) {
  // Superblock v2/v3: signature (8), version, sizes of offsets and lengths, status flags, then
  // four addresses of the offset size, then the checksum of everything before it.
  static const char kSignature[] = "\x89HDF\r\n\x1a\n";
  if (image.size() < 12 || std::memcmp(image.data(), kSignature, 8) != 0 || image[8] != 3)
    throw std::logic_error("pack: the HDF5 file image does not start with a version 3 superblock");
  const auto* u = reinterpret_cast<unsigned char*>(image.data());
  const std::size_t at = 12 + 4 * std::size_t(u[9]);
  if (image.size() < at + 4) throw std::logic_error("pack: the HDF5 file image is truncated");
  const std::uint32_t sum = lookup3(u, at);
  for (int i = 0; i < 4; ++i) image[at + i] = static_cast<char>((sum >> (8 * i)) & 0xff);
}

const H5::PredType& file_type(PackDtype dtype) {
  return dtype == PackDtype::f32 ? H5::PredType::IEEE_F32LE : H5::PredType::STD_I32LE;
}

const H5::PredType& memory_type(PackDtype dtype) {
  return dtype == PackDtype::f32 ? H5::PredType::NATIVE_FLOAT : H5::PredType::NATIVE_INT32;
}

bool has_dtype(const H5::DataType& type, PackDtype dtype) {
  return dtype == PackDtype::f32 ? (type.getClass() == H5T_FLOAT && type.getSize() == 4)
                                 : (type.getClass() == H5T_INTEGER && type.getSize() == 4 &&
                                    H5Tget_sign(type.getId()) == H5T_SGN_2);
}

std::vector<hsize_t> h5_shape(const PackDataset& dataset, hsize_t rows, hsize_t window) {
  const std::vector<std::uint64_t> dims = pack_shape(dataset, rows, window);
  return {dims.begin(), dims.end()};
}

std::string describe(const H5::Exception& e) {
  std::string msg = e.getFuncName() + ": " + e.getDetailMsg();
  const std::string stack = hdf5_error_stack();
  if (!stack.empty()) msg += " (" + stack + ")";
  return msg;
}

}  // namespace dvlinit::train::detail
