#pragma once
/// Several outputs of one run published together (all or nothing): each add()
/// writes one file unnamed next to its target (a PendingFile, see
/// atomic_file.hpp); commit() names them all. When the set is destroyed
/// without commit() (an exception: a full disk, a bad input found late) the
/// files vanish and the folders add() created are removed again, so a failed
/// run leaves no output behind, not even an empty TrajectoryN folder.
/// When every file goes into one folder of plain files (a tool's --out), commit()
/// assembles the new folder beside it (hidden: .<name>.publishing.<pid>) and swaps
/// the two with one renameat2(RENAME_EXCHANGE): a kill at any moment leaves the
/// previous set or the complete new one. Other sets are renamed file by file.
#include <filesystem>
#include <functional>
#include <ostream>
#include <vector>

#include "dvlinit/core/atomic_file.hpp"

namespace dvlinit {

class OutputSet {
 public:
  OutputSet() = default;
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;

  /// Writes target's contents through write(out) (creating its folder if
  /// needed); throws std::runtime_error naming target when anything fails.
  void add(const std::filesystem::path& target, const std::function<void(std::ostream&)>& write);
  /// Adds target with the bytes of the file `source` (what a writer that needs a path, such as
  /// SQLite or rosbag, wrote into a ScratchDir).
  void add_copy(const std::filesystem::path& target, const std::filesystem::path& source);
  /// Names every file; throws naming the first that cannot be named.
  void commit();
  std::size_t size() const { return files_.size(); }
  /// True when a file for target was added.
  bool contains(const std::filesystem::path& target) const;

 private:
  bool publish_by_exchange();

  std::vector<PendingFile> files_;
  std::vector<std::filesystem::path> created_dirs_;
  bool committed_ = false;
};

/// A new folder under the system's temporary folder (<tmp>/<prefix>_<random>), removed with
/// everything in it when destroyed.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& prefix);
  ~ScratchDir();
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

/// Checks, creating nothing, that dir can take outputs: it is a writable
/// folder, or it does not exist and its nearest existing ancestor is one.
/// Throws std::runtime_error naming dir. Tools call it before the work, so a
/// bad --out fails fast, and leave creating the folder to the writing (an
/// OutputSet), so a run that fails leaves no empty output folder either.
void check_output_dir(const std::filesystem::path& dir);

}  // namespace dvlinit
