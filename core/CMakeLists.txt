dvlinit_library(core
  SOURCES src/geometry.cpp src/csv.cpp src/trajectory_io.cpp src/atomic_file.cpp
          src/cli_config.cpp src/progress.cpp src/tool.cpp src/simulate.cpp src/model_metadata.cpp
          src/output_set.cpp src/toml_reader.cpp src/data_dir.cpp
  PUBLIC_LIBS Eigen3::Eigen spdlog::spdlog CLI11::CLI11 tomlplusplus::tomlplusplus
              nlohmann_json::nlohmann_json)
dvlinit_sanitize(dvlinit_core)
# Where the data folder is relative to an installed tool, and the build tree's file naming it
# (set by the top CMakeLists.txt beside the install rules).
set_property(SOURCE src/data_dir.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  DVLINIT_BIN_TO_DATA_DIR="${DVLINIT_BIN_TO_DATA_DIR}" DVLINIT_BUILD_DATA_FILE="${DVLINIT_BUILD_DATA_FILE}")
