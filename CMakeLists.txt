# dvlinit: neural-aided DVL alignment and calibration (ResAlignNet + DCNet) on LibTorch.
# Rooms and floors (dependencies point down; docs/ARCHITECTURE.md): core (geometry, SO(3), data)
# <- logs (streams; readers of every log format) and noise (the ETC model) <- pipeline (the
# estimator) and models (networks) <- eval (benchmark, reports) and train (packs, training);
# app (CLI11, config files) is the tools' frame, linked by the tools of train/ and infer/ only.
cmake_minimum_required(VERSION 3.18)
project(dvlinit VERSION 0.1.0 LANGUAGES CXX)

option(DVLINIT_BUILD_TESTS "Build the Catch2 test suite" ON)
option(DVLINIT_WITH_TORCH "Build the LibTorch parts (models, training, neural inference)" ON)
option(DVLINIT_SANITIZE "Build the torch-free libraries and tests with ASan and UBSan" OFF)
option(DVLINIT_FUZZ "Build the libFuzzer targets of tests/fuzz (clang, torch-free, ASan+UBSan)" OFF)
if(DVLINIT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DVLINIT_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  if(DVLINIT_WITH_TORCH)
    message(FATAL_ERROR "DVLINIT_FUZZ needs -DDVLINIT_WITH_TORCH=OFF (LibTorch is not instrumented)")
  endif()
  if(NOT DVLINIT_BUILD_TESTS)
    message(FATAL_ERROR "DVLINIT_FUZZ needs DVLINIT_BUILD_TESTS=ON (the targets live in tests/fuzz)")
  endif()
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(dvlinitHelpers)
include(dvlinitBuildSpeed)
include(GNUInstallDirs)

# The data the tools ship with (core/include/dvlinit/core/data_dir.hpp): configs/ and
# models/pretrained/ under <prefix>/share/dvlinit, found by the tools relative to their own
# folder. A build tree's binaries find the source tree through a file beside them instead, so
# that no path of this machine is compiled into an installed binary.
set(DVLINIT_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/dvlinit)
if(IS_ABSOLUTE "${CMAKE_INSTALL_BINDIR}" OR IS_ABSOLUTE "${CMAKE_INSTALL_DATADIR}")
  message(FATAL_ERROR "CMAKE_INSTALL_BINDIR and CMAKE_INSTALL_DATADIR must be relative to the prefix: "
                      "the tools find their data relative to their own folder")
endif()
file(RELATIVE_PATH DVLINIT_BIN_TO_DATA_DIR /prefix/${CMAKE_INSTALL_BINDIR} /prefix/${DVLINIT_INSTALL_DATADIR})
# The Python module (python/, import dvlinit) installs into the prefix's Python dist-packages
# (Debian's layout) and finds the same data folder relative to its own file.
set(DVLINIT_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "where cmake --install puts the Python package dvlinit, relative to the prefix")
file(RELATIVE_PATH DVLINIT_PY_TO_DATA_DIR /prefix/${DVLINIT_PYTHON_INSTALL_DIR}/dvlinit
     /prefix/${DVLINIT_INSTALL_DATADIR})
set(DVLINIT_BUILD_DATA_FILE dvlinit-data-dir)
file(CONFIGURE OUTPUT ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/${DVLINIT_BUILD_DATA_FILE}
     CONTENT "${PROJECT_SOURCE_DIR}\n")

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS CXX)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # SHA-256 (core/sha256.hpp)
include(dvlinitRosbag)
if(DVLINIT_WITH_TORCH)
  find_package(Torch REQUIRED)
  find_package(GlooHeaders REQUIRED)  # c10d's ProcessGroupGloo (data-parallel training)
endif()

add_subdirectory(core)
add_subdirectory(logs)
add_subdirectory(noise)
add_subdirectory(pipeline)
add_subdirectory(eval)
add_subdirectory(models)  # without LibTorch, only the metadata.json checks
add_subdirectory(app)
add_subdirectory(train)
add_subdirectory(infer)
if(DVLINIT_WITH_TORCH)
  add_subdirectory(bench)
  add_subdirectory(python)
endif()

if(DVLINIT_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
  enable_testing()
  add_subdirectory(tests)
  get_property(_test_targets GLOBAL PROPERTY DVLINIT_TEST_TARGETS)
  add_custom_target(dvlinit_test_targets)
  add_dependencies(dvlinit_test_targets ${_test_targets})
endif()

# Package config so that a downstream project can find_package(dvlinit).
include(CMakePackageConfigHelpers)
install(EXPORT dvlinitTargets NAMESPACE dvlinit:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dvlinit)
configure_package_config_file(cmake/dvlinitConfig.cmake.in
  ${PROJECT_BINARY_DIR}/dvlinitConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dvlinit
  PATH_VARS DVLINIT_INSTALL_DATADIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/dvlinitConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/dvlinitConfig.cmake ${PROJECT_BINARY_DIR}/dvlinitConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dvlinit)
install(DIRECTORY configs/ DESTINATION ${DVLINIT_INSTALL_DATADIR}/configs)
install(DIRECTORY models/pretrained/ DESTINATION ${DVLINIT_INSTALL_DATADIR}/models/pretrained)
