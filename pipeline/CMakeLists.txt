if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/baseline.cpp)
dvlinit_library(pipeline
  SOURCES src/correction.cpp src/baseline.cpp src/metrics.cpp src/benchmark.cpp src/report.cpp
  PUBLIC_LIBS dvlinit::noise)
dvlinit_sanitize(dvlinit_pipeline)
endif()
