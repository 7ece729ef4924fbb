# Benchmarks (measured side by side with the Python references in this folder;
# scripts/bench.sh runs them all and writes bench/results.json).
add_executable(bench_latency latency.cpp)
target_link_libraries(bench_latency PRIVATE dvlinit::neural)
dvlinit_set_warnings(bench_latency)

# FLOP count of each network, derived from its layers.
add_executable(bench_flops flops.cpp)
target_link_libraries(bench_flops PRIVATE dvlinit::models nlohmann_json::nlohmann_json)
dvlinit_set_warnings(bench_flops)

# GEMM peak: torch::mm 1024 x 1024 float32 at 1 and 2 threads.
add_executable(bench_gemm gemm.cpp)
target_link_libraries(bench_gemm PRIVATE ${TORCH_LIBRARIES})
dvlinit_set_warnings(bench_gemm)

# One initialization of a window from C++: the reference of the Python module's call
# (bench/initialize_python.py).
add_executable(bench_initialize initialize.cpp)
target_link_libraries(bench_initialize PRIVATE dvlinit::neural dvlinit::logs)
dvlinit_set_warnings(bench_initialize)
