# The estimator: methods, the baseline, the window posterior, corrections, the installation terms
# and (with LibTorch) the networks at inference time. It opens no log: its inputs are streams and
# windows in memory (logs/: dvlinit::streams), its outputs estimates with their covariance. Its own
# parameter files (sensor profiles, install.json) are read by dvlinit::parameter_files.

# Installation terms (dt, lever arm, residual rotation): estimated here, and undone from the
# recorded DVL by the packer too, which needs nothing else of the pipeline.
dvlinit_library(install
  SOURCES src/install.cpp
  PUBLIC_LIBS dvlinit::core)
dvlinit_sanitize(dvlinit_install)

dvlinit_library(pipeline
  SOURCES src/correction.cpp src/baseline.cpp src/uncertainty.cpp src/install_posterior.cpp
          src/methods.cpp src/watch.cpp src/plan.cpp
          src/apply_log.cpp src/sensor_profile.cpp src/fusion.cpp src/prior_check.cpp
  PUBLIC_LIBS dvlinit::noise dvlinit::install dvlinit::streams)
dvlinit_sanitize(dvlinit_pipeline)

dvlinit_library(parameter_files
  SOURCES src/parameter_files.cpp
  PUBLIC_LIBS dvlinit::pipeline
  PRIVATE_LIBS dvlinit::toml)
dvlinit_sanitize(dvlinit_parameter_files)

# The neural rows at inference time: TorchScript files only (torch::jit).
if(DVLINIT_WITH_TORCH)
  dvlinit_library(neural
    SOURCES src/neural.cpp src/initialize.cpp src/log_estimator.cpp
    PUBLIC_LIBS dvlinit::pipeline dvlinit::models
    PRIVATE_LIBS dvlinit::parameter_files
    TORCH_PCH)
endif()
