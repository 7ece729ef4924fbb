#include "dvlinit/core/output_set.hpp"

#include <unistd.h>

#include <algorithm>
#include <set>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace dvlinit {

namespace fs = std::filesystem;

void OutputSet::add(const fs::path& target, const std::function<void(std::ostream&)>& write) {
  if (committed_) throw std::logic_error(target.string() + ": OutputSet already committed");
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::vector<fs::path> missing;  // deepest first
  std::error_code ec;
  for (fs::path p = dir; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) missing.push_back(p);
  if (!missing.empty()) {
    fs::create_directories(dir, ec);
    if (ec) throw std::runtime_error(dir.string() + ": cannot create the output folder (" + ec.message() + ")");
    created_dirs_.insert(created_dirs_.end(), missing.begin(), missing.end());
  }
  raise_open_file_limit(files_.size() + 1);  // each pending file holds a descriptor until commit()
  files_.emplace_back(target);
  write_pending(files_.back(), write);
}

void OutputSet::commit() {
  // First every file's contents to disk (the slow part), then the renames
  // alone: the moment in which a kill could leave some files new and some old
  // shrinks from many fsyncs to a few renames.
  for (auto& f : files_) f.sync();
  std::set<fs::path> dirs;
  for (auto& f : files_) {
    f.publish();
    dirs.insert(f.target().has_parent_path() ? f.target().parent_path() : fs::path("."));
  }
  committed_ = true;
  for (const auto& d : dirs) fsync_dir(d);
}

bool OutputSet::contains(const fs::path& target) const {
  return std::any_of(files_.begin(), files_.end(), [&](const PendingFile& f) { return f.target() == target; });
}

OutputSet::~OutputSet() {
  if (committed_) return;
  files_.clear();  // unnamed files are freed with their descriptors
  // Deeper folders first; fs::remove leaves any folder that is not empty.
  std::sort(created_dirs_.begin(), created_dirs_.end(),
            [](const fs::path& a, const fs::path& b) { return a.string().size() > b.string().size(); });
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
      throw std::runtime_error(dir.string() + ": the output folder is not writable (" + std::strerror(errno) + ")");
    return;
  }
  fs::path a = p;
  do {
    a = a.has_parent_path() && a.parent_path() != a ? a.parent_path() : fs::path(".");
  } while (!fs::exists(a, ec) && a != ".");
  if (!fs::is_directory(a, ec))
    throw std::runtime_error(dir.string() + ": cannot create the output folder: " + a.string() + " is not a folder");
  if (::access(a.c_str(), W_OK) != 0)
    throw std::runtime_error(dir.string() + ": cannot create the output folder in " + a.string() + " (" +
                             std::strerror(errno) + ")");
}

}  // namespace dvlinit
