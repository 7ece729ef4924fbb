#include "dvlinit/core/output_set.hpp"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>
#include <set>
#include <stdexcept>
#include <string>

namespace dvlinit {

namespace fs = std::filesystem;

namespace {

constexpr const char* kStagingInfix = ".publishing.";

/// The name of the hidden siblings in which sets for folder dir are assembled, but the pid.
std::string staging_prefix(const fs::path& dir) {
  return "." + dir.filename().string() + kStagingInfix;
}

/// This process's staging sibling of dir: ".<name>.publishing.<pid>".
fs::path staging_for(const fs::path& dir) {
  return dir.parent_path() / (staging_prefix(dir) + std::to_string(::getpid()));
}

/// Removes what runs killed before they finished left next to dir (their staging folders).
void remove_stale_staging(const fs::path& dir) {
  const std::string prefix = staging_prefix(dir);
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir.parent_path(), ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const long pid = std::atol(name.c_str() + prefix.size());
    if (pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH)) continue;  // alive
    fs::remove_all(e.path(), ec);
  }
}

}  // namespace

bool OutputSet::publish_by_exchange() {
  // One folder for every file, an existing plain folder that is not the working directory,
  // holding nothing but regular files: then the set is assembled in a staging folder beside
  // it (hard links of the files it keeps, plus the new ones) and swapped in with one
  // renameat2(RENAME_EXCHANGE). Otherwise (or when the file system refuses) the caller
  // falls back to renaming file by file.
  if (files_.empty()) return false;
  std::error_code ec;
  const fs::path dir = fs::absolute(files_.front().target(), ec).parent_path();
  if (ec || dir.filename().empty()) return false;
  std::set<std::string> names, pending;  // the targets; our named temporaries (no O_TMPFILE)
  for (const auto& f : files_) {
    const fs::path t = fs::absolute(f.target(), ec);
    if (ec || t.parent_path() != dir) return false;
    names.insert(t.filename().string());
    const fs::path w = fs::absolute(f.write_path(), ec);
    if (!ec && w.parent_path() == dir)
      pending.insert(w.filename().string());  // not /proc/self/fd/N
  }
  struct stat st {};
  if (::lstat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return false;
  if (fs::equivalent(dir, fs::current_path(ec), ec)) return false;
  std::vector<std::string> keep;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file() || e.is_symlink()) return false;
    const std::string name = e.path().filename().string();
    if (!names.count(name) && !pending.count(name)) keep.push_back(name);
  }
  if (ec) return false;
  remove_stale_staging(dir);
  const fs::path staging = staging_for(dir);
  fs::remove_all(staging, ec);
  if (::mkdir(staging.c_str(), 0700) != 0) return false;
  auto give_up = [&] {
    fs::remove_all(staging, ec);
    return false;
  };
  for (const auto& name : keep)
    if (::link((dir / name).c_str(), (staging / name).c_str()) != 0) return give_up();
  for (const auto& f : files_) {
    const fs::path to = staging / f.target().filename();
    if (::linkat(AT_FDCWD, f.write_path().c_str(), AT_FDCWD, to.c_str(), AT_SYMLINK_FOLLOW) != 0)
      return give_up();
  }
  ::chmod(staging.c_str(), st.st_mode & 07777);
  fsync_dir(staging);
  if (::renameat2(AT_FDCWD, staging.c_str(), AT_FDCWD, dir.c_str(), RENAME_EXCHANGE) != 0)
    return give_up();
  // The staging name now holds the previous set: gone with it. A kill here leaves it behind
  // as a hidden sibling, which the next publish into dir removes.
  fs::remove_all(staging, ec);
  fsync_dir(dir.parent_path());
  return true;
}

void OutputSet::add(const fs::path& target, const std::function<void(std::ostream&)>& write) {
  if (committed_) throw std::logic_error(target.string() + ": OutputSet already committed");
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::vector<fs::path> missing;  // deepest first
  std::error_code ec;
  for (fs::path p = dir; !p.empty() && !fs::exists(p, ec); p = p.parent_path())
    missing.push_back(p);
  if (!missing.empty()) {
    fs::create_directories(dir, ec);
    if (ec)
      throw std::runtime_error(dir.string() + ": cannot create the output folder (" + ec.message() +
                               ")");
    created_dirs_.insert(created_dirs_.end(), missing.begin(), missing.end());
  }
  raise_open_file_limit(files_.size() + 1);  // each pending file holds a descriptor until commit()
  files_.emplace_back(target);
  write_pending(files_.back(), write);
}

void OutputSet::commit() {
  // First every file's contents to disk (the slow part), then the set is
  // published: swapped in whole when it is one folder of files, else by a
  // rename per file (a kill in that loop could leave some files new and some
  // old).
  for (auto& f : files_) f.sync();
  if (publish_by_exchange()) {
    committed_ = true;
    return;
  }
  std::set<fs::path> dirs;
  for (auto& f : files_) {
    f.publish();
    dirs.insert(f.target().has_parent_path() ? f.target().parent_path() : fs::path("."));
  }
  committed_ = true;
  for (const auto& d : dirs) fsync_dir(d);
}

bool OutputSet::contains(const fs::path& target) const {
  return std::any_of(files_.begin(), files_.end(),
                     [&](const PendingFile& f) { return f.target() == target; });
}

OutputSet::~OutputSet() {
  if (committed_) return;
  files_.clear();  // unnamed files are freed with their descriptors
  // Deeper folders first; fs::remove leaves any folder that is not empty.
  std::sort(created_dirs_.begin(), created_dirs_.end(), [](const fs::path& a, const fs::path& b) {
    return a.string().size() > b.string().size();
  });
  for (const auto& d : created_dirs_) {
    std::error_code ec;
    fs::remove(d, ec);
  }
}

void check_output_dir(const fs::path& dir) {
  std::error_code ec;
  const fs::path p = dir.empty() ? fs::path(".") : dir;
  if (fs::exists(p, ec)) {
    if (!fs::is_directory(p, ec))
      throw std::runtime_error(dir.string() + ": expected an output folder, found a file");
    if (::access(p.c_str(), W_OK) != 0)
      throw std::runtime_error(dir.string() + ": the output folder is not writable (" +
                               std::strerror(errno) + ")");
    return;
  }
  fs::path a = p;
  do {
    a = a.has_parent_path() && a.parent_path() != a ? a.parent_path() : fs::path(".");
  } while (!fs::exists(a, ec) && a != ".");
  if (!fs::is_directory(a, ec))
    throw std::runtime_error(dir.string() + ": cannot create the output folder: " + a.string() +
                             " is not a folder");
  if (::access(a.c_str(), W_OK) != 0)
    throw std::runtime_error(dir.string() + ": cannot create the output folder in " + a.string() +
                             " (" + std::strerror(errno) + ")");
}

void OutputSet::add_copy(const std::filesystem::path& target, const std::filesystem::path& source) {
  std::ifstream in(source, std::ios::binary);
  if (!in) throw std::runtime_error(target.string() + ": cannot read " + source.string());
  add(target, [&in](std::ostream& out) { out << in.rdbuf(); });
}

ScratchDir::ScratchDir(const std::string& prefix) {
  std::random_device rd;  // a name, not a draw of the results
  for (int attempt = 0; attempt < 100; ++attempt) {
    path_ = std::filesystem::temp_directory_path() /
            (prefix + "_" + std::to_string(rd()) + "_" + std::to_string(::getpid()));
    std::error_code ec;
    if (std::filesystem::create_directory(path_, ec)) return;
    if (ec)
      throw std::runtime_error("cannot create a scratch folder " + path_.string() + ": " +
                               ec.message());
  }
  throw std::runtime_error("cannot create a scratch folder under " +
                           std::filesystem::temp_directory_path().string());
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

}  // namespace dvlinit
