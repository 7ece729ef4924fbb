# Catch2 v2 tests, one executable per area, registered with CTest.
# Tests that need the A-KIT data read DVLINIT_AKIT_DIR (scripts/test.sh sets it).
add_library(dvlinit_catch_main STATIC catch_main.cpp)
target_link_libraries(dvlinit_catch_main PUBLIC Catch2::Catch2)
dvlinit_sanitize(dvlinit_catch_main)

# NO_CTEST: the executable only (its cases are registered as CTests by tag).
# AKIT: the cases tagged [akit] (they read DVLINIT_AKIT_DIR) are their own CTest, <name>_akit,
# so that without the data it shows as Skipped and the others still as Passed.
function(dvlinit_test name)
  cmake_parse_arguments(ARG "NO_CTEST;AKIT;TORCH_PCH" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE dvlinit_catch_main ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE DVLINIT_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
                                             DVLINIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  dvlinit_set_warnings(${name})
  dvlinit_program_optimization(${name})
  dvlinit_test_target(${name})
  if(ARG_TORCH_PCH)
    dvlinit_torch_pch(${name})
  endif()
  if(ARG_AKIT)
    add_test(NAME ${name} COMMAND ${name} "~[akit]")
    add_test(NAME ${name}_akit COMMAND ${name} "[akit]")
  elseif(NOT ARG_NO_CTEST)
    add_test(NAME ${name} COMMAND ${name})
  endif()
endfunction()

# What the tests do with LibTorch (stand-in models, reading model files and checkpoints), compiled
# once, so that the tests' own sources include none of it (standin_models.hpp, model_files.hpp).
if(DVLINIT_WITH_TORCH)
  add_library(dvlinit_test_torch STATIC standin_models.cpp model_files.cpp)
  target_link_libraries(dvlinit_test_torch PUBLIC dvlinit::models)
  dvlinit_set_warnings(dvlinit_test_torch)
  dvlinit_torch_pch(dvlinit_test_torch)
endif()

# Torch-free tests (also built with sanitizers).
foreach(t test_geometry test_output_set)
  dvlinit_test(${t} SOURCES ${t}.cpp LIBS dvlinit::core)
  dvlinit_sanitize(${t})
endforeach()
dvlinit_test(test_simulate SOURCES test_simulate.cpp LIBS dvlinit::logs)
dvlinit_sanitize(test_simulate)
dvlinit_test(test_cli SOURCES test_cli.cpp LIBS dvlinit::app)
dvlinit_sanitize(test_cli)
dvlinit_test(test_io SOURCES test_io.cpp LIBS dvlinit::model_metadata dvlinit::logs AKIT)
dvlinit_sanitize(test_io)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_noise.cpp)
  dvlinit_test(test_noise SOURCES test_noise.cpp LIBS dvlinit::app dvlinit::logs AKIT)
  dvlinit_sanitize(test_noise)
endif()
foreach(t test_baseline test_install)
  dvlinit_test(${t} SOURCES ${t}.cpp LIBS dvlinit::eval dvlinit::logs dvlinit::parameter_files AKIT)
  dvlinit_sanitize(${t})
endforeach()
dvlinit_test(test_uncertainty SOURCES test_uncertainty.cpp
             LIBS dvlinit::eval dvlinit::logs dvlinit::parameter_files)
dvlinit_sanitize(test_uncertainty)
dvlinit_test(test_streams SOURCES test_streams.cpp LIBS dvlinit::pipeline dvlinit::logs dvlinit::ros2)
dvlinit_sanitize(test_streams)
dvlinit_test(test_consistency SOURCES test_consistency.cpp LIBS dvlinit::eval)
dvlinit_sanitize(test_consistency)

# Networks and their TorchScript files (needs LibTorch). The Python cross-check
# is a hidden Catch2 case ([.python]) run as its own CTest; it skips with a
# warning when /usr/bin/python3 cannot import torch.
if(DVLINIT_WITH_TORCH)
  dvlinit_test(test_models SOURCES test_models.cpp LIBS dvlinit::models TORCH_PCH)
  add_test(NAME test_models_python COMMAND test_models "[python]")
endif()

# The installed package on its own (tests/consumer/run.sh): no path of the trees in its binaries,
# its data folder, find_package(dvlinit) from a downstream project, its tools on their defaults.
add_test(NAME consumer_find_package
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 $<BOOL:${DVLINIT_WITH_TORCH}>)
set_tests_properties(consumer_find_package PROPERTIES TIMEOUT 900)

# HDF5 window packing (torch-free library; the folder is only built with torch).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_pack.cpp)
  # The test also writes malformed files with the HDF5 C++ API directly.
  dvlinit_test(test_pack SOURCES test_pack.cpp LIBS dvlinit::pack dvlinit::logs ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES} AKIT)
  target_include_directories(test_pack SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
  dvlinit_sanitize(test_pack)
endif()

# The training loop (needs LibTorch).
if(DVLINIT_WITH_TORCH)
  dvlinit_test(test_train SOURCES test_train.cpp LIBS dvlinit::trainer TORCH_PCH)
  # Data-parallel training, 2 processes on loopback (free ports; every wait has a deadline):
  # one CTest per part, so that they run side by side.
  # It runs the training tools as processes; it only reads their models itself.
  dvlinit_test(test_distributed SOURCES test_distributed.cpp LIBS dvlinit_test_torch NO_CTEST)
  foreach(part equivalence resume failure faults uneven)
    add_test(NAME distributed_${part} COMMAND test_distributed "[${part}]")
    set_tests_properties(distributed_${part} PROPERTIES TIMEOUT 300)
  endforeach()
endif()

# dvl_infer end to end (needs LibTorch).
if(DVLINIT_WITH_TORCH)
  dvlinit_test(test_infer SOURCES test_infer.cpp LIBS dvlinit::core nlohmann_json::nlohmann_json AKIT)
endif()

# Edge cases of vehicle logs (FRD/FLU twists, a gap in the calibration window, empty topics,
# duplicate and swapped stamps, files cut off), written from code and read by the library and
# dvl_infer (needs LibTorch for the tool).
if(DVLINIT_WITH_TORCH)
  dvlinit_test(test_log_edges SOURCES test_log_edges.cpp
               LIBS dvlinit::logs dvlinit::ros2 nlohmann_json::nlohmann_json)
endif()

# The Python module (python/, import dvlinit) under /usr/bin/python3, against dvl_infer on the same
# windows (tests/python/test_module.py).
if(TARGET dvlinit_python)
  add_test(NAME python_module
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/test_module.py
                   --bin-dir ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(python_module PROPERTIES ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
                       TIMEOUT 300)
endif()

# Every data tool on one recording as a CSV, a ROS 1 bag (Python's rosbag), an MCAP and a db3
# (Foxglove's libraries): the same results (tests/python/test_same_recording.py).
if(DVLINIT_WITH_TORCH AND EXISTS /usr/bin/python3)
  add_test(NAME same_recording
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/test_same_recording.py
                   --bin-dir ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} --source-dir ${PROJECT_SOURCE_DIR})
  set_tests_properties(same_recording PROPERTIES TIMEOUT 600)
  # The published transform, used as tf2 uses it, on MCAPs of Foxglove's writer: the raw DVL (FRD,
  # FLU, a 45 deg yaw mounting) through it meets the corrected topic (test_published_transform.py).
  add_test(NAME published_transform
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/test_published_transform.py
                   --bin-dir ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} --source-dir ${PROJECT_SOURCE_DIR})
  set_tests_properties(published_transform PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
  # docs/OWN_VEHICLE.md run as written: a simulated vehicle's logs to fine-tuned models, no worse
  # than the shipped ones on its held-out mission (tests/python/test_walkthrough.py).
  add_test(NAME own_vehicle
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/test_walkthrough.py
                   --bin-dir ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} --source-dir ${PROJECT_SOURCE_DIR})
  set_tests_properties(own_vehicle PROPERTIES TIMEOUT 1200)
  # full against the baseline on 20 simulated vehicles of settings no training used
  # (scripts/fleet_vs_baseline.py, issue 29): full's VRMSE averaged over the fleet is the lower,
  # with each ETC table.
  add_test(NAME fleet_full_vs_baseline
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/fleet_vs_baseline.py
                   --bin-dir ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} --n 20 --seed 2026 --threads 2
                   --require-full-better)
  set_tests_properties(fleet_full_vs_baseline PROPERTIES TIMEOUT 600)
endif()

# Stand-in models (tests/standin_models.hpp: given outputs, real file format) through the
# pipeline, dvl_infer and dvl_benchmark: their terms must come out as the oracle's.
if(DVLINIT_WITH_TORCH)
  dvlinit_test(test_standin SOURCES test_standin.cpp
               LIBS dvlinit_test_torch dvlinit::neural dvlinit::eval dvlinit::logs dvlinit::parameter_files nlohmann_json::nlohmann_json)
endif()

# The installation posterior against known truth: full's sigmas on simulated windows (25 s
# straight, 200 s turning in a current) with the installation drawn from the prior; dt and the
# lever arm recovered; no errors-in-variables attenuation (tests/reliability/inject_faults.sh
# checks that each fault it guards against fails it).
if(DVLINIT_WITH_TORCH)
  dvlinit_test(test_install_posterior SOURCES test_install_posterior.cpp
               LIBS dvlinit::neural dvlinit::eval dvlinit::parameter_files)
  set_tests_properties(test_install_posterior PROPERTIES TIMEOUT 900)
endif()

# The shipped pretrained models (checksums; reproduce the committed report).
if(DVLINIT_WITH_TORCH)
  dvlinit_test(test_pretrained SOURCES test_pretrained.cpp
               LIBS dvlinit_test_torch dvlinit::neural dvlinit::eval dvlinit::logs dvlinit::parameter_files nlohmann_json::nlohmann_json AKIT)
endif()

# Fuzz targets: replayed over their corpus and regressions in every build
# (fuzz_<t>_regression); libFuzzer binaries with -DDVLINIT_FUZZ=ON (scripts/fuzz.sh).
add_subdirectory(fuzz)

# The table of bad inputs: every tool run as a subprocess on one bad
# input per case (tests/bad_input/cases.toml), asserting a non-zero exit, a
# message naming the file and line/column/key and what was expected, and no
# output. Cases that need the A-KIT data (DVLINIT_AKIT_DIR), a tool this build
# lacks, h5py, or mount permission (the full-disk and read-only cases) print SKIP. A
# build without LibTorch (the sanitizer stage) runs every case of its tools; those of
# the LibTorch tools and models are out of its scope (--without-torch), not a skip.
if(EXISTS /usr/bin/python3)
  set(_bad_input_scope)
  if(NOT DVLINIT_WITH_TORCH)
    set(_bad_input_scope --without-torch)
  endif()
  add_test(NAME bad_input
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/bad_input/run_cases.py
                   --bin-dir ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} --source-dir ${PROJECT_SOURCE_DIR}
                   ${_bad_input_scope})
  set_tests_properties(bad_input PROPERTIES TIMEOUT 600)
endif()

# The skip check of scripts/test.sh (scripts/check_skips.py, tests/allowed_skips.txt) on its
# fixtures (tests/skips/): a skip under CI that the list does not allow fails, an allowed one does
# not. Standard library only, well under a second.
if(EXISTS /usr/bin/python3)
  add_test(NAME check_skips_selftest
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/check_skips.py --self-test)
endif()

# Kill tests ("no data lost"): train_resalign killed with SIGKILL at 5
# seeded random moments, then --resume, must end with the reference model bit
# for bit (SIGTERM and SIGINT too); dvl_pack, dvl_infer and dvl_benchmark
# killed midway must leave their output folder exactly as it was.
if(DVLINIT_WITH_TORCH)
  add_test(NAME kill_train COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/reliability/kill_train.sh
                                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PROJECT_SOURCE_DIR} 5 2026)
  add_test(NAME kill_outputs COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/reliability/kill_outputs.sh
                                     ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PROJECT_SOURCE_DIR} 3 7)
  set_tests_properties(kill_train kill_outputs PROPERTIES TIMEOUT 900)
endif()

# The ROS 2 log layer (dvlinit::ros2) against fixtures of Foxglove's writer (tests/data/ros2/),
# and the hidden [node] case as its own CTest: our MCAP read back by Foxglove's reader (needs
# tests/node/node_modules, which scripts/setup.sh installs with npm ci; Skipped without it).
dvlinit_test(test_ros2 SOURCES test_ros2.cpp LIBS dvlinit::ros2 ${DVLINIT_SQLITE_LIB})
target_include_directories(test_ros2 SYSTEM PRIVATE ${DVLINIT_SQLITE_INCLUDE})
target_include_directories(test_ros2 PRIVATE ${PROJECT_SOURCE_DIR}/logs/ros2/src)  # crc32.hpp
dvlinit_sanitize(test_ros2)
add_test(NAME ros2_node_readback COMMAND test_ros2 "[node]")
set_tests_properties(ros2_node_readback PROPERTIES TIMEOUT 300)

# A test that could not run exits 77 (tests/test_skip.hpp, run_cases.py, the scripts): Skipped.
get_property(_tests DIRECTORY PROPERTY TESTS)
set_tests_properties(${_tests} PROPERTIES SKIP_RETURN_CODE 77)
