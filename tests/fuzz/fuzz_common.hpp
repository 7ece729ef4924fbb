#pragma once
/// Shared by the fuzz targets (tests/fuzz/fuzz_*.cpp): a scratch folder per
/// process for the parsers that read files, and the checks that turn a broken
/// contract into a finding. A finding aborts, so that libFuzzer saves the input
/// and the replay test (replay_main.cpp) fails on it.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>

namespace dvlinit::fuzz {

/// A scratch folder for this process ($TMPDIR/dvlinit_fuzz_<target>_<pid>),
/// removed at exit. Never inside the repository's corpus.
inline const std::filesystem::path& scratch_dir(const std::string& target) {
  struct Dir {
    std::filesystem::path path;
    explicit Dir(const std::string& t)
        : path(std::filesystem::temp_directory_path() /
               ("dvlinit_fuzz_" + t + "_" + std::to_string(::getpid()))) {
      std::filesystem::create_directories(path);
    }
    ~Dir() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Dir dir(target);
  return dir.path;
}

/// Writes bytes to a file (replacing it).
inline void write_bytes(const std::filesystem::path& file, const char* data, std::size_t size) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(data, static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write the scratch file %s\n", file.c_str());
    std::abort();  // the harness, not the parser: stop rather than test nothing
  }
}

/// A broken contract: says what and aborts.
[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "FUZZ FINDING: %s\n", what.c_str());
  std::abort();
}

/// A documented error must be a clear one: a non-empty message naming `name`
/// (the file the parser was given). DVLINIT_FUZZ_VERBOSE=1 prints each one.
inline void expect_clear(const std::exception& e, const std::string& name) {
  const std::string msg = e.what();
  static const bool verbose = std::getenv("DVLINIT_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "  error: %s\n", msg.c_str());
  if (msg.empty() || msg.find(name) == std::string::npos)
    finding("error message does not name '" + name + "': '" + msg + "'");
}

}  // namespace dvlinit::fuzz
