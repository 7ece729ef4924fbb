#pragma once
/// Outputs are never half-written: each is written to a temporary file in the
/// same folder, flushed to disk, then renamed over the target. A failure (an
/// exception, a full disk, a kill) leaves the previous file as it was.
#include <filesystem>
#include <functional>
#include <ostream>
#include <string>

namespace dvlinit {

/// A temporary path next to target, unique per process: "<target>.tmp.<pid>".
std::filesystem::path temp_path_for(const std::filesystem::path& target);

/// Writes target through write(out): temp file, flush, fsync, rename. Throws
/// std::runtime_error naming the file when anything fails; the temp file is removed.
void write_file_atomic(const std::filesystem::path& target,
                       const std::function<void(std::ostream&)>& write);
/// Same for a string body.
void write_text_atomic(const std::filesystem::path& target, const std::string& text);
/// Renames a finished temporary file onto target after fsync (for writers such
/// as HDF5 that manage their own file); removes temp on failure.
void commit_temp_file(const std::filesystem::path& temp, const std::filesystem::path& target);

/// Creates a folder (and parents) and checks that it can be written; throws
/// std::runtime_error naming it otherwise.
void ensure_writable_dir(const std::filesystem::path& dir);

}  // namespace dvlinit
