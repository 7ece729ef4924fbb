# Geometry, trajectories and their files, atomic outputs, progress, simulation: no command line,
# no config files (those are app/).
dvlinit_library(core
  SOURCES src/geometry.cpp src/so3.cpp src/csv.cpp src/trajectory.cpp src/atomic_file.cpp
          src/progress.cpp src/simulate.cpp src/output_set.cpp src/data_dir.cpp src/sha256.cpp
  PUBLIC_LIBS Eigen3::Eigen spdlog::spdlog nlohmann_json::nlohmann_json
  PRIVATE_LIBS OpenSSL::Crypto)  # SHA-256 of model files and of the pack digest (sha256.hpp)
dvlinit_sanitize(dvlinit_core)

# Strict reading of TOML tables (toml_reader.hpp): the ETC table, the sensor profiles, CSV maps.
dvlinit_library(toml
  SOURCES src/toml_reader.cpp
  PUBLIC_LIBS dvlinit::core tomlplusplus::tomlplusplus)
dvlinit_sanitize(dvlinit_toml)
# Where the data folder is relative to an installed tool, and the build tree's file naming it
# (set by the top CMakeLists.txt beside the install rules).
set_property(SOURCE src/data_dir.cpp PROPERTY SKIP_UNITY_BUILD_INCLUSION ON)  # definitions of its own
set_property(SOURCE src/data_dir.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  DVLINIT_BIN_TO_DATA_DIR="${DVLINIT_BIN_TO_DATA_DIR}"
  DVLINIT_PY_TO_DATA_DIR="${DVLINIT_PY_TO_DATA_DIR}" DVLINIT_BUILD_DATA_FILE="${DVLINIT_BUILD_DATA_FILE}")
