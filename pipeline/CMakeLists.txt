# Installation terms (dt, lever arm, residual rotation): estimated here, and undone from the
# recorded DVL by the packer too, which needs nothing else of the pipeline.
dvlinit_library(install
  SOURCES src/install.cpp
  PUBLIC_LIBS dvlinit::core)
dvlinit_sanitize(dvlinit_install)

dvlinit_library(pipeline
  SOURCES src/correction.cpp src/baseline.cpp src/metrics.cpp src/benchmark.cpp src/report.cpp
          src/logs.cpp src/uncertainty.cpp src/streams.cpp src/csv_map.cpp src/methods.cpp
  PUBLIC_LIBS dvlinit::noise dvlinit::install
  PRIVATE_LIBS dvlinit::toml)
dvlinit_sanitize(dvlinit_pipeline)

# ROS 1 bags (bags.hpp), when Debian's rosbag_storage is installed (cmake/dvlinitRosbag.cmake).
if(DVLINIT_HAVE_ROSBAG)
  dvlinit_library(bags
    SOURCES src/bags.cpp
    PUBLIC_LIBS dvlinit::pipeline
    PRIVATE_LIBS ${DVLINIT_ROSBAG_LIBRARIES})
  target_include_directories(dvlinit_bags SYSTEM PRIVATE ${DVLINIT_ROSBAG_INCLUDE_DIRS})
  dvlinit_sanitize(dvlinit_bags)
endif()

# The neural rows at inference time: TorchScript files only (torch::jit).
if(DVLINIT_WITH_TORCH)
  dvlinit_library(neural
    SOURCES src/neural.cpp
    PUBLIC_LIBS dvlinit::pipeline dvlinit::models)
endif()
