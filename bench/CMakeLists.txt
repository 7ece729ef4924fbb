# Benchmarks (measured side by side with the Python references in this folder;
# scripts/bench.sh builds them (the target dvlinit_benchmarks), runs them all and writes
# bench/results.json). Not part of the default build: no test runs them.
add_executable(bench_latency latency.cpp)
target_link_libraries(bench_latency PRIVATE dvlinit::neural)
dvlinit_set_warnings(bench_latency)
dvlinit_torch_pch(bench_latency)

# FLOP count of each network, derived from its layers.
add_executable(bench_flops flops.cpp)
target_link_libraries(bench_flops PRIVATE dvlinit::models nlohmann_json::nlohmann_json)
dvlinit_set_warnings(bench_flops)
dvlinit_torch_pch(bench_flops)

# GEMM peak: torch::mm 1024 x 1024 float32 at 1 and 2 threads.
add_executable(bench_gemm gemm.cpp)
target_link_libraries(bench_gemm PRIVATE ${TORCH_LIBRARIES})
dvlinit_set_warnings(bench_gemm)  # LibTorch alone: not the flags of the shared header

# One initialization of a window from C++: the reference of the Python module's call
# (bench/initialize_python.py).
add_executable(bench_initialize initialize.cpp)
target_link_libraries(bench_initialize PRIVATE dvlinit::neural dvlinit::logs)
dvlinit_set_warnings(bench_initialize)

set(_benchmarks bench_latency bench_flops bench_gemm bench_initialize)
set_target_properties(${_benchmarks} PROPERTIES EXCLUDE_FROM_ALL ON)
add_custom_target(dvlinit_benchmarks)
add_dependencies(dvlinit_benchmarks ${_benchmarks})
