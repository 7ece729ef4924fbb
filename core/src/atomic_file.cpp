#include "dvlinit/core/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace dvlinit {

namespace {

void fsync_path(const std::filesystem::path& p) {
  const int fd = ::open(p.c_str(), O_RDONLY);
  if (fd < 0) throw std::runtime_error(p.string() + ": cannot open for fsync: " + std::strerror(errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) throw std::runtime_error(p.string() + ": fsync failed: " + std::strerror(err));
}

}  // namespace

std::filesystem::path temp_path_for(const std::filesystem::path& target) {
  return std::filesystem::path(target.string() + ".tmp." + std::to_string(::getpid()));
}

void commit_temp_file(const std::filesystem::path& temp, const std::filesystem::path& target) {
  try {
    fsync_path(temp);
    std::filesystem::rename(temp, target);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(temp, ec);
    throw;
  }
  // Make the rename itself durable.
  const auto dir = target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

void write_file_atomic(const std::filesystem::path& target,
                       const std::function<void(std::ostream&)>& write) {
  const auto temp = temp_path_for(target);
  try {
    {
      std::ofstream out(temp, std::ios::binary | std::ios::trunc);
      if (!out)
        throw std::runtime_error(target.string() + ": cannot create the output file (" +
                                 std::strerror(errno) + ")");
      write(out);
      out.flush();
      if (!out) throw std::runtime_error(target.string() + ": write failed (disk full?)");
      out.close();
      if (out.fail()) throw std::runtime_error(target.string() + ": closing the output failed (disk full?)");
    }
    commit_temp_file(temp, target);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(temp, ec);
    throw;
  }
}

void write_text_atomic(const std::filesystem::path& target, const std::string& text) {
  write_file_atomic(target, [&](std::ostream& out) { out << text; });
}

void ensure_writable_dir(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw std::runtime_error(dir.string() + ": cannot create the output folder (" + ec.message() + ")");
  if (::access(dir.c_str(), W_OK) != 0)
    throw std::runtime_error(dir.string() + ": the output folder is not writable");
}

}  // namespace dvlinit
