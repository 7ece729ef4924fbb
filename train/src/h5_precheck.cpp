/// See h5_precheck.hpp. The layout is that of the HDF5 file format
/// specification (superblock; global heap collection: "GCOL", version 1, 3
/// reserved bytes, collection size; each object: index u16, reference count
/// u16, 4 reserved bytes, size, data padded to 8 bytes; object 0 is the free
/// space and its size covers its own header).
#include "h5_precheck.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <string>

namespace dvlinit::train::detail {

namespace {

/// Little-endian unsigned of `width` bytes (1..8).
std::uint64_t le(const unsigned char* p, unsigned width) {
  std::uint64_t v = 0;
  for (unsigned i = 0; i < width; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}

/// The file's bytes, mapped read-only.
struct Mapped {
  const unsigned char* data = nullptr;
  std::size_t size = 0;
  explicit Mapped(const std::filesystem::path& file) {
    const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return;
    struct stat st {};
    if (::fstat(fd, &st) == 0 && st.st_size > 0) {
      void* m =
          ::mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE, fd, 0);
      if (m != MAP_FAILED) {
        data = static_cast<const unsigned char*>(m);
        size = static_cast<std::size_t>(st.st_size);
      }
    }
    ::close(fd);
  }
  ~Mapped() {
    if (data) ::munmap(const_cast<unsigned char*>(data), size);
  }
  Mapped(const Mapped&) = delete;
  Mapped& operator=(const Mapped&) = delete;
};

/// "Size of lengths" from the superblock (at 0, 512, 1024, 2048, ...); 0 when
/// there is none or it is not one this check can decode.
unsigned size_of_lengths(const Mapped& m) {
  static const unsigned char kSig[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  for (std::size_t at = 0; at + 16 <= m.size; at = at ? 2 * at : 512) {
    if (std::memcmp(m.data + at, kSig, 8) != 0) continue;
    const unsigned version = m.data[at + 8];
    const unsigned width = version < 2 ? m.data[at + 14] : m.data[at + 10];
    return (width >= 1 && width <= 8) ? width : 0;
  }
  return 0;
}

}  // namespace

std::string damaged_global_heap(const std::filesystem::path& file) {
  const Mapped m(file);
  if (!m.data) return "";
  const unsigned L = size_of_lengths(m);
  if (L == 0) return "";
  // HDF5's sec2 driver reads the bytes past the end of the file as zeros.
  const auto le_at = [&m](std::uint64_t pos, unsigned width) {
    unsigned char b[8] = {0};
    for (unsigned i = 0; i < width; ++i)
      if (pos + i < m.size) b[i] = m.data[pos + i];
    return le(b, width);
  };
  const std::uint64_t header = 8 + L;      // "GCOL", version, 3 reserved, collection size
  const std::uint64_t obj_header = 8 + L;  // index, reference count, 4 reserved, size
  for (std::size_t at = 0; at + header <= m.size; ++at) {
    const void* hit = ::memmem(m.data + at, m.size - at, "GCOL", 4);
    if (!hit) break;
    at = static_cast<std::size_t>(static_cast<const unsigned char*>(hit) - m.data);
    if (at + header > m.size || m.data[at + 4] != 1) continue;  // HDF5 refuses other versions
    const std::uint64_t size = le_at(at + 8, L);
    if (size > UINT64_MAX - at) continue;  // no address HDF5 can read
    const std::uint64_t end = at + size;
    const std::string where = "global heap collection at byte " + std::to_string(at);
    for (std::uint64_t p = at + header; p < end && obj_header <= end - p;) {
      const auto index = static_cast<unsigned>(le_at(p, 2));
      const std::uint64_t obj_size = le_at(p + 8, L);
      const std::uint64_t left = end - p;
      if (obj_size > left)
        return where + ": object " + std::to_string(index) + " of " + std::to_string(obj_size) +
               " bytes runs past the end of the collection";
      // Object 0 (free space) counts its own header; the others do not, and are padded to 8.
      const std::uint64_t need = index == 0 ? obj_size : obj_header + ((obj_size + 7) / 8) * 8;
      if (need == 0) return where + ": a free-space object of size 0";
      if (need > left)
        return where + ": object " + std::to_string(index) + " runs past the end of the collection";
      p += need;
    }
  }
  return "";
}

}  // namespace dvlinit::train::detail
