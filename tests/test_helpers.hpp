#pragma once
/// Shared test helpers: the A-KIT data path, temporary folders, running tools.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "test_skip.hpp"

namespace dvlinit::test {

/// The A-KIT folder from DVLINIT_AKIT_DIR, or empty when not given.
inline std::filesystem::path akit_dir() {
  const char* p = std::getenv("DVLINIT_AKIT_DIR");
  return (p && *p) ? std::filesystem::path(p) : std::filesystem::path();
}

/// A fresh temporary folder, removed when the object goes out of scope.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    std::random_device rd;
    path = std::filesystem::temp_directory_path() /
           ("dvlinit_test_" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

/// Path of a built tool.
inline std::string tool(const std::string& name) {
  return std::string(DVLINIT_BIN_DIR) + "/" + name;
}

/// Runs a shell command, stdout+stderr captured to out; returns the exit code.
inline int run(const std::string& cmd, std::string* out = nullptr) {
  TempDir d;
  const auto log = d.path / "out.txt";
  const int rc = std::system((cmd + " > '" + log.string() + "' 2>&1").c_str());
  if (out) {
    FILE* f = std::fopen(log.c_str(), "rb");
    out->clear();
    if (f) {
      char buf[4096];
      std::size_t n;
      while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out->append(buf, n);
      std::fclose(f);
    }
  }
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

/// The bytes of a file (empty when it cannot be read).
inline std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace dvlinit::test

/// A case that reads the A-KIT data (tagged [akit], its own CTest): skipped without
/// DVLINIT_AKIT_DIR, failed under CI.
#define DVLINIT_REQUIRE_AKIT()                      \
  DVLINIT_NEEDS(!dvlinit::test::akit_dir().empty(), \
                "DVLINIT_AKIT_DIR is not set; this test needs the A-KIT data")
