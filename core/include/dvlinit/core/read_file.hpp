#pragma once
/// Reading an input file whole, for the parsers that take text (CSV, TOML).
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

namespace dvlinit {

/// The bytes of a file; nothing when it cannot be opened. The caller's error says which file and
/// what it should have been (std::filesystem::exists tells a missing file from an unreadable one).
inline std::optional<std::string> read_whole_file(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace dvlinit
