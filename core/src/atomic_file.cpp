#include "dvlinit/core/atomic_file.hpp"

#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace dvlinit {

namespace fs = std::filesystem;

namespace {

fs::path parent_of(const fs::path& target) {
  return target.has_parent_path() ? target.parent_path() : fs::path(".");
}

fs::path named_temp_for(const fs::path& target) {
  return fs::path(target.string() + ".tmp." + std::to_string(::getpid()));
}

[[noreturn]] void fail(const fs::path& target, const std::string& what, int err) {
  throw std::runtime_error(target.string() + ": " + what + " (" + std::strerror(err) + ")");
}

}  // namespace

void fsync_dir(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

PendingFile::PendingFile(fs::path target) : target_(std::move(target)) {
  const fs::path dir = parent_of(target_);
  fd_ = ::open(dir.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0666);
  if (fd_ >= 0) {
    write_path_ = "/proc/self/fd/" + std::to_string(fd_);
    return;
  }
  const int err = errno;
  if (err == ENOENT || err == ENOTDIR)
    fail(target_, "cannot create the output file: no folder " + dir.string(), err);
  if (err == EACCES || err == EROFS || err == ENOSPC || err == EDQUOT)
    fail(target_, "cannot create the output file in " + dir.string(), err);
  // The filesystem has no unnamed files (EOPNOTSUPP, EISDIR on old kernels): a named temp.
  write_path_ = named_temp_for(target_);
  const int fd = ::open(write_path_.c_str(), O_CREAT | O_TRUNC | O_WRONLY | O_CLOEXEC, 0666);
  if (fd < 0) fail(target_, "cannot create the output file", errno);
  ::close(fd);
}

PendingFile::PendingFile(PendingFile&& o) noexcept
    : target_(std::move(o.target_)),
      write_path_(std::move(o.write_path_)),
      fd_(o.fd_),
      done_(o.done_) {
  o.fd_ = -1;
  o.done_ = true;
}

PendingFile::~PendingFile() {
  if (fd_ >= 0) ::close(fd_);  // an unnamed file that was never linked is freed here
  if (!done_ && fd_ < 0 && !write_path_.empty()) {
    std::error_code ec;
    fs::remove(write_path_, ec);
  }
}

void PendingFile::sync() {
  if (fd_ >= 0) {
    if (::fsync(fd_) != 0) fail(target_, "flushing the output to disk failed", errno);
  } else {
    const int fd = ::open(write_path_.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0 || ::fsync(fd) != 0) {
      const int err = errno;
      if (fd >= 0) ::close(fd);
      fail(target_, "flushing the output to disk failed", err);
    }
    ::close(fd);
  }
  synced_ = true;
}

void PendingFile::publish() {
  if (done_) throw std::logic_error(target_.string() + ": PendingFile committed twice");
  if (!synced_) sync();
  fs::path temp = write_path_;
  if (fd_ >= 0) {
    // Give the unnamed file a temporary name (linkat cannot replace), then rename
    // it over the target: readers see the old file or the new one, never a mix.
    temp = named_temp_for(target_);
    if (::linkat(AT_FDCWD, write_path_.c_str(), AT_FDCWD, temp.c_str(), AT_SYMLINK_FOLLOW) != 0)
      fail(target_, "naming the finished output failed", errno);
  }
  if (::rename(temp.c_str(), target_.c_str()) != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    fail(target_, "renaming the finished output into place failed", err);
  }
  done_ = true;
}

void PendingFile::commit() {
  sync();
  publish();
  fsync_dir(parent_of(target_));  // make the rename itself durable
}

void write_pending(const PendingFile& file, const std::function<void(std::ostream&)>& write) {
  std::ofstream out(file.write_path(), std::ios::binary | std::ios::trunc);
  if (!out) fail(file.target(), "cannot open the output file for writing", errno);
  write(out);
  out.flush();
  if (!out) throw std::runtime_error(file.target().string() + ": write failed (disk full?)");
  out.close();
  if (out.fail())
    throw std::runtime_error(file.target().string() + ": closing the output failed (disk full?)");
}

void write_file_atomic(const fs::path& target, const std::function<void(std::ostream&)>& write) {
  PendingFile file(target);
  write_pending(file, write);
  file.commit();
}

void write_text_atomic(const fs::path& target, const std::string& text) {
  write_file_atomic(target, [&](std::ostream& out) { out << text; });
}

void raise_open_file_limit(std::size_t count) {
  rlimit lim{};
  if (::getrlimit(RLIMIT_NOFILE, &lim) != 0) return;
  const rlim_t want = static_cast<rlim_t>(count) + 64;  // + what the process holds anyway
  if (lim.rlim_cur != RLIM_INFINITY && lim.rlim_cur >= want) return;
  if (lim.rlim_max != RLIM_INFINITY && lim.rlim_max < want)
    throw std::runtime_error("writing " + std::to_string(count) + " outputs at once needs " +
                             std::to_string(want) + " open files, but the limit is " +
                             std::to_string(lim.rlim_max) +
                             " (ulimit -Hn); apply fewer logs per run");
  lim.rlim_cur = want;
  ::setrlimit(RLIMIT_NOFILE, &lim);
}

void ensure_writable_dir(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw std::runtime_error(dir.string() + ": cannot create the output folder (" + ec.message() +
                             ")");
  if (::access(dir.c_str(), W_OK) != 0)
    throw std::runtime_error(dir.string() + ": the output folder is not writable");
}

}  // namespace dvlinit
