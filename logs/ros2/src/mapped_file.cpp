/// FileBytes (mapped_file.hpp): open, fstat, mmap; the mapping lives as long as a reader holds it.
#include "mapped_file.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace dvlinit::logs::ros2::detail {

std::shared_ptr<const FileBytes> FileBytes::map(const std::filesystem::path& file) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    throw DataError(file.string(), 0, 0,
                    std::string("cannot open the log (") + std::strerror(errno) + ")");
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw DataError(file.string(), 0, 0, "expected a regular file");
  }
  std::shared_ptr<FileBytes> out(new FileBytes());
  const auto size = static_cast<std::size_t>(st.st_size);
  if (size > 0) {
    void* p = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
    if (p == MAP_FAILED) {
      const int err = errno;
      ::close(fd);
      throw DataError(file.string(), 0, 0,
                      std::string("cannot map the log into memory (") + std::strerror(err) + ")");
    }
    ::madvise(p, size, MADV_SEQUENTIAL);
    out->map_ = p;
    out->span_ = Span{static_cast<const std::uint8_t*>(p), size};
  }
  ::close(fd);
  return out;
}

std::shared_ptr<const FileBytes> FileBytes::hold(std::vector<std::uint8_t> bytes) {
  std::shared_ptr<FileBytes> out(new FileBytes());
  out->held_ = std::move(bytes);
  out->span_ = Span{out->held_.data(), out->held_.size()};
  return out;
}

FileBytes::~FileBytes() {
  if (map_) ::munmap(map_, span_.size);
}

}  // namespace dvlinit::logs::ros2::detail
