#pragma once
/// The data the tools ship with: configs/ (ETC tables, stated priors, packing and training
/// configs) and models/pretrained/ (the TorchScript models, install/ and their SHA256SUMS), in one
/// folder with that layout: <prefix>/share/dvlinit when installed, the source tree for the
/// binaries of a build tree. Every default of a tool that names a shipped file comes from here.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace dvlinit {

/// The environment variable that names the data folder, instead of the search.
inline constexpr const char* kDataDirEnv = "DVLINIT_DATA_DIR";

/// The shipped files, relative to the data folder.
inline constexpr const char* kPaperEtcs = "configs/etc_paper.toml";    ///< ETC1-ETC5 (PROTOCOL 5)
inline constexpr const char* kSensorProfiles = "configs/sensors";      ///< the sensor profiles
inline constexpr const char* kPretrainedModels = "models/pretrained";  ///< resalignnet.pt, dcnet.pt
/// The models trained with the installation terms removed (the "+install" rows).
inline constexpr const char* kPretrainedInstallModels = "models/pretrained/install";

/// Where the data folder was looked for, in order, and the first place that is a folder.
struct DataDirSearch {
  std::vector<std::string> tried;  ///< each place, with what named it
  std::optional<std::filesystem::path> found;
};

/// Looks for the data folder:
///   1. $DVLINIT_DATA_DIR when it is set (then the only place: a wrong value is an error, never
///      skipped for another folder);
///   2. <folder of the running binary>/../share/dvlinit (the install layout; the relative path
///      follows CMAKE_INSTALL_BINDIR and CMAKE_INSTALL_DATADIR, or for the Python module
///      DVLINIT_PYTHON_INSTALL_DIR);
///   3. the folder named in <folder of the running binary>/dvlinit-data-dir, a file the build
///      writes beside the binaries (and the Python package) of a build tree and never installs.
/// The running binary is /proc/self/exe with its symbolic links resolved, or the shared object
/// this code is linked into when it is one (the Python module's).
DataDirSearch find_data_dir();

/// The data folder; a ConfigError naming every place looked at, `flag` and $DVLINIT_DATA_DIR when
/// there is none.
std::filesystem::path data_dir(const std::string& flag);

/// data_dir(flag) / relative: a shipped file or folder (kSensorProfiles, ...) as the value of
/// `flag` when the flag is not given. Whether the file exists is left to its reader.
std::filesystem::path shipped_path(const std::string& relative, const std::string& flag);

/// The same path as a flag's in-class default (shown by --help), or "" when there is no data
/// folder; a tool then calls shipped_path for the error.
std::string shipped_default(const std::string& relative);

}  // namespace dvlinit
