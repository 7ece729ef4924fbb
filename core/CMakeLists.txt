dvlinit_library(core
  SOURCES src/geometry.cpp src/csv.cpp src/trajectory_io.cpp src/atomic_file.cpp
          src/cli_config.cpp src/progress.cpp src/tool.cpp src/simulate.cpp src/model_metadata.cpp
          src/output_set.cpp src/toml_reader.cpp
  PUBLIC_LIBS Eigen3::Eigen spdlog::spdlog CLI11::CLI11 tomlplusplus::tomlplusplus
              nlohmann_json::nlohmann_json)
dvlinit_sanitize(dvlinit_core)
