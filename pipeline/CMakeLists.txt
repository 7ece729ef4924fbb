dvlinit_library(pipeline
  SOURCES src/correction.cpp src/baseline.cpp src/metrics.cpp src/benchmark.cpp src/report.cpp
          src/logs.cpp src/install.cpp src/uncertainty.cpp
  PUBLIC_LIBS dvlinit::noise)
dvlinit_sanitize(dvlinit_pipeline)

# The neural rows at inference time: TorchScript files only (torch::jit).
if(DVLINIT_WITH_TORCH)
  dvlinit_library(neural
    SOURCES src/neural.cpp
    PUBLIC_LIBS dvlinit::pipeline dvlinit::models)
endif()
