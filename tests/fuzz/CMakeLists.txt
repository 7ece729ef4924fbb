# Fuzz targets (one LLVMFuzzerTestOneInput per file) and their replay tests.
#
# Every build (gcc included, and the sanitizer build) compiles each target with
# replay_main.cpp and runs it as a CTest over the seed corpus and the saved
# regressions: fuzz_<t>_regression. With -DDVLINIT_FUZZ=ON (clang,
# -DDVLINIT_WITH_TORCH=OFF) the same sources also link with libFuzzer as
# fuzz_<t>, which scripts/fuzz.sh builds and runs.
set(_fuzz_dir ${CMAKE_CURRENT_SOURCE_DIR})
set(_fuzz_libs_csv dvlinit::logs)
set(_fuzz_libs_etc dvlinit::app)
set(_fuzz_libs_pack dvlinit::pack)
set(_fuzz_libs_metadata dvlinit::model_metadata)
set(_fuzz_libs_mcap dvlinit::ros2)
set(_fuzz_libs_db3 dvlinit::ros2)
set(_fuzz_libs_cdr dvlinit::ros2)

# replay_main.cpp is compiled once, for all seven.
add_library(dvlinit_fuzz_replay_main OBJECT replay_main.cpp)
dvlinit_set_warnings(dvlinit_fuzz_replay_main)
dvlinit_sanitize(dvlinit_fuzz_replay_main)

foreach(t csv etc pack metadata mcap db3 cdr)
  add_executable(fuzz_${t}_replay fuzz_${t}.cpp $<TARGET_OBJECTS:dvlinit_fuzz_replay_main>)
  target_link_libraries(fuzz_${t}_replay PRIVATE ${_fuzz_libs_${t}})
  dvlinit_set_warnings(fuzz_${t}_replay)
  dvlinit_sanitize(fuzz_${t}_replay)
  dvlinit_test_target(fuzz_${t}_replay)
  dvlinit_program_optimization(fuzz_${t}_replay)
  add_test(NAME fuzz_${t}_regression
           COMMAND fuzz_${t}_replay ${_fuzz_dir}/corpus/${t} ${_fuzz_dir}/regressions/${t})
  # Read by the sanitizer build only, as in scripts/fuzz.sh: a malloc that cannot
  # be met returns NULL (as glibc's does; libhdf5 handles it), and leaks of
  # libhdf5's own error paths are suppressed.
  set_tests_properties(fuzz_${t}_regression PROPERTIES ENVIRONMENT
    "ASAN_OPTIONS=allocator_may_return_null=1;LSAN_OPTIONS=suppressions=${_fuzz_dir}/lsan.supp:print_suppressions=0")
  if(DVLINIT_FUZZ)
    add_executable(fuzz_${t} fuzz_${t}.cpp)
    target_link_libraries(fuzz_${t} PRIVATE ${_fuzz_libs_${t}})
    dvlinit_set_warnings(fuzz_${t})
    dvlinit_sanitize(fuzz_${t})
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()
