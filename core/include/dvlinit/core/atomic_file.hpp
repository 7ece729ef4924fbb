#pragma once
/// Outputs are never half-written. Each is written to an unnamed file in the
/// target's folder (Linux O_TMPFILE), flushed to disk, and only then given the
/// target's name by an atomic rename. A failure (an exception, a full disk) or a
/// kill at any point, SIGKILL included, leaves the previous file as it was and
/// nothing else behind: an unnamed file vanishes with the process. On a
/// filesystem without O_TMPFILE the file is named "<target>.tmp.<pid>" instead
/// (removed on failure, but left behind by SIGKILL).
#include <cstddef>
#include <filesystem>
#include <functional>
#include <ostream>
#include <string>

namespace dvlinit {

/// One output being written. Writers that open files by name (std::ofstream,
/// HDF5, torch serialization) write to write_path(); commit() publishes it. The
/// destructor discards an uncommitted file.
/// A folder's fsync makes a rename durable: publish() leaves it to the caller.
class PendingFile {
 public:
  /// Creates the file next to target; throws std::runtime_error naming target
  /// when the folder is missing or not writable.
  explicit PendingFile(std::filesystem::path target);
  ~PendingFile();
  PendingFile(PendingFile&& other) noexcept;
  PendingFile& operator=(PendingFile&&) = delete;
  PendingFile(const PendingFile&) = delete;
  PendingFile& operator=(const PendingFile&) = delete;

  const std::filesystem::path& target() const { return target_; }
  /// The path to write the contents to ("/proc/self/fd/N" for an unnamed file).
  const std::filesystem::path& write_path() const { return write_path_; }
  /// Flushes the contents to disk and renames them onto target (replacing any
  /// previous file); throws naming target on failure, leaving the previous file.
  /// Same as sync(), publish(), then an fsync of the folder.
  void commit();
  /// The two steps of commit(), for sets of outputs (OutputSet): sync() is the
  /// slow part (fsync of the contents); publish() only renames, in microseconds.
  void sync();
  void publish();

 private:
  std::filesystem::path target_, write_path_;
  int fd_ = -1;  ///< the unnamed file, or -1 in the named fallback
  bool synced_ = false, done_ = false;
};

/// Writes the contents of a pending file through write(out), checking every
/// step (a full disk is an error naming the target, not a short file).
void write_pending(const PendingFile& file, const std::function<void(std::ostream&)>& write);

/// PendingFile + write_pending + commit in one call.
void write_file_atomic(const std::filesystem::path& target,
                       const std::function<void(std::ostream&)>& write);
/// Same for a string body.
void write_text_atomic(const std::filesystem::path& target, const std::string& text);

/// fsync of a folder: makes the renames into it durable (best effort).
void fsync_dir(const std::filesystem::path& dir);

/// Raises the soft limit of open files so that `count` pending files (each holds
/// a descriptor until commit) fit; throws when the hard limit is lower.
void raise_open_file_limit(std::size_t count);

/// Creates a folder (and parents) and checks that it can be written; throws
/// std::runtime_error naming it otherwise.
void ensure_writable_dir(const std::filesystem::path& dir);

}  // namespace dvlinit
