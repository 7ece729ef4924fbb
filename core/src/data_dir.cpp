#include "dvlinit/core/data_dir.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <fstream>
#include <system_error>

#include "dvlinit/core/errors.hpp"

// Both come from the top CMakeLists.txt, where the install rules and the build tree's file use
// the same values.
#ifndef DVLINIT_BIN_TO_DATA_DIR
#error "DVLINIT_BIN_TO_DATA_DIR (the data folder relative to the installed tools) is not defined"
#endif
#ifndef DVLINIT_PY_TO_DATA_DIR
#error \
    "DVLINIT_PY_TO_DATA_DIR (the data folder relative to the installed Python package) is not defined"
#endif
#ifndef DVLINIT_BUILD_DATA_FILE
#error "DVLINIT_BUILD_DATA_FILE (the file naming the data folder in a build tree) is not defined"
#endif

namespace dvlinit {

namespace {

bool is_dir(const std::filesystem::path& p) {
  std::error_code ec;
  return std::filesystem::is_directory(p, ec);
}

/// The binary this code runs in: the shared object of the Python module when it is one (dladdr of
/// this file's own function), else the executable. `module` says which.
std::filesystem::path own_binary(std::error_code& ec, bool& module) {
  namespace fs = std::filesystem;
  const fs::path exe = fs::canonical("/proc/self/exe", ec);
  module = false;
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&find_data_dir), &info) != 0 && info.dli_fname != nullptr) {
    std::error_code ec2;
    const fs::path object = fs::canonical(info.dli_fname, ec2);
    if (!ec2 && object != exe) {
      module = true;
      ec.clear();
      return object;
    }
  }
  return exe;
}

}  // namespace

DataDirSearch find_data_dir() {
  namespace fs = std::filesystem;
  DataDirSearch s;
  if (const char* env = std::getenv(kDataDirEnv); env && *env) {
    const fs::path p(env);
    if (is_dir(p)) s.found = p;
    s.tried.push_back(std::string(kDataDirEnv) + "=" + env + (s.found ? "" : " (not a folder)"));
    return s;
  }
  std::error_code ec;
  bool module = false;
  const fs::path exe = own_binary(ec, module);
  if (ec) {
    s.tried.push_back("the folder of the running executable (/proc/self/exe: " + ec.message() +
                      ")");
    return s;
  }
  const fs::path installed =
      (exe.parent_path() / (module ? DVLINIT_PY_TO_DATA_DIR : DVLINIT_BIN_TO_DATA_DIR))
          .lexically_normal();
  s.tried.push_back(installed.string() + " (installed beside " + exe.string() + ")");
  if (is_dir(installed)) {
    s.found = installed;
    return s;
  }
  const fs::path named_in = exe.parent_path() / DVLINIT_BUILD_DATA_FILE;
  std::ifstream f(named_in);
  std::string line;
  if (f && std::getline(f, line) && !line.empty()) {
    s.tried.push_back(line + " (named in " + named_in.string() + ")");
    if (is_dir(line)) s.found = fs::path(line);
  } else {
    s.tried.push_back(named_in.string() + " (not there: a build tree writes it)");
  }
  return s;
}

std::filesystem::path data_dir(const std::string& flag) {
  DataDirSearch s = find_data_dir();
  if (s.found) return *s.found;
  std::string tried;
  for (const auto& t : s.tried) tried += "\n  " + t;
  throw ConfigError(flag + ": not given, and the data folder of its default (configs/, " +
                    kPretrainedModels + "/) was not found; looked at:" + tried + "\nPass " + flag +
                    ", or set " + kDataDirEnv + " to the folder (<prefix>/share/dvlinit)");
}

std::filesystem::path shipped_path(const std::string& relative, const std::string& flag) {
  return data_dir(flag) / relative;
}

std::string shipped_default(const std::string& relative) {
  const DataDirSearch s = find_data_dir();
  return s.found ? (*s.found / relative).string() : std::string();
}

}  // namespace dvlinit
