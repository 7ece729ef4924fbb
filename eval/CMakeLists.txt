# Evaluation: the benchmark procedure of PROTOCOL section 5 (ETCs as the truth), its metrics
# and the reports. It reads estimates (pipeline) and the truth (noise); it opens no log itself.
dvlinit_library(eval
  SOURCES src/benchmark.cpp src/consistency.cpp src/consistency_report.cpp src/metrics.cpp
          src/report.cpp src/consistency_run.cpp src/navigation.cpp
  PUBLIC_LIBS dvlinit::pipeline dvlinit::noise)
dvlinit_sanitize(dvlinit_eval)
