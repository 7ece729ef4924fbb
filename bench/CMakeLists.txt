# Benchmarks (measured side by side with the Python references in this folder).
add_executable(bench_latency latency.cpp)
target_link_libraries(bench_latency PRIVATE dvlinit::neural)
target_compile_definitions(bench_latency PRIVATE DVLINIT_PRETRAINED_DIR="${PROJECT_SOURCE_DIR}/models/pretrained")
dvlinit_set_warnings(bench_latency)
