# Catch2 v2 tests, one executable per area, registered with CTest.
# Tests that need the A-KIT data read DVLINIT_AKIT_DIR (scripts/test.sh sets it).
add_library(dvlinit_catch_main STATIC catch_main.cpp)
target_link_libraries(dvlinit_catch_main PUBLIC Catch2::Catch2)
dvlinit_sanitize(dvlinit_catch_main)

function(dvlinit_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE dvlinit_catch_main ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE DVLINIT_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
                                             DVLINIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  dvlinit_set_warnings(${name})
  add_test(NAME ${name} COMMAND ${name})
endfunction()

# Torch-free tests (also built with sanitizers).
set(_core_tests test_geometry test_io test_simulate test_cli)
foreach(t ${_core_tests})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}.cpp)
    dvlinit_test(${t} SOURCES ${t}.cpp LIBS dvlinit::core)
    dvlinit_sanitize(${t})
  endif()
endforeach()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_noise.cpp)
  dvlinit_test(test_noise SOURCES test_noise.cpp LIBS dvlinit::noise)
  dvlinit_sanitize(test_noise)
endif()
foreach(t test_baseline test_install)
  dvlinit_test(${t} SOURCES ${t}.cpp LIBS dvlinit::pipeline)
  dvlinit_sanitize(${t})
endforeach()

# Networks and their TorchScript files (needs LibTorch). The Python cross-check
# is a hidden Catch2 case ([.python]) run as its own CTest; it skips with a
# warning when /usr/bin/python3 cannot import torch.
if(DVLINIT_WITH_TORCH)
  dvlinit_test(test_models SOURCES test_models.cpp LIBS dvlinit::models)
  add_test(NAME test_models_python COMMAND test_models "[python]")
endif()

# find_package(dvlinit) from an installed tree, in a downstream project.
add_test(NAME consumer_find_package
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${PROJECT_BINARY_DIR})

# HDF5 window packing (torch-free library; the folder is only built with torch).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_pack.cpp)
  # The test also writes malformed files with the HDF5 C++ API directly.
  dvlinit_test(test_pack SOURCES test_pack.cpp LIBS dvlinit::pack ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES})
  target_include_directories(test_pack SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
  dvlinit_sanitize(test_pack)
endif()

# The training loop (needs LibTorch).
if(DVLINIT_WITH_TORCH)
  dvlinit_test(test_train SOURCES test_train.cpp LIBS dvlinit::trainer)
endif()

# dvl_infer end to end (needs LibTorch).
if(DVLINIT_WITH_TORCH)
  dvlinit_test(test_infer SOURCES test_infer.cpp LIBS dvlinit::core nlohmann_json::nlohmann_json)
endif()

# The shipped pretrained models (checksums; reproduce the committed report).
if(DVLINIT_WITH_TORCH)
  dvlinit_test(test_pretrained SOURCES test_pretrained.cpp LIBS dvlinit::core nlohmann_json::nlohmann_json)
endif()
