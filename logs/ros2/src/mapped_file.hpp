#pragma once
/// The bytes of a log file: mapped read-only (mmap) so that only the pages the reader touches are
/// read, or held in memory (the fuzz targets and tests give bytes directly).
#include <filesystem>
#include <memory>
#include <vector>

#include "bytes.hpp"

namespace dvlinit::logs::ros2::detail {

class FileBytes {
 public:
  /// Maps a file; DataError naming it when it cannot be opened or read.
  static std::shared_ptr<const FileBytes> map(const std::filesystem::path& file);
  /// Holds bytes given in memory.
  static std::shared_ptr<const FileBytes> hold(std::vector<std::uint8_t> bytes);
  ~FileBytes();
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;

  Span span() const { return span_; }

 private:
  FileBytes() = default;
  Span span_;
  void* map_ = nullptr;  ///< the mapping, or null for held bytes
  std::vector<std::uint8_t> held_;
};

}  // namespace dvlinit::logs::ros2::detail
