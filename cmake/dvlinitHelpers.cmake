# Warning and sanitizer settings, applied per target (never globally).

function(dvlinit_set_warnings target)
  target_compile_options(${target} PRIVATE
    $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter>)
endfunction()

# __FILE__ relative to the checkout (TORCH_CHECK messages name it): an installed library or tool
# carries no path of the machine that built it.
function(dvlinit_relative_file_macros target)
  target_compile_options(${target} PRIVATE
    $<$<CXX_COMPILER_ID:GNU,Clang>:-fmacro-prefix-map=${PROJECT_SOURCE_DIR}/=>)
endfunction()

# Adds ASan+UBSan to a target when DVLINIT_SANITIZE is on. Only used on targets
# that do not link LibTorch (its prebuilt library is not instrumented).
# DVLINIT_FUZZ implies it and adds libFuzzer's coverage instrumentation.
function(dvlinit_sanitize target)
  if(DVLINIT_SANITIZE OR DVLINIT_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
  if(DVLINIT_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
endfunction()

# A program the tests run (a tool, a test executable, a fuzz replay, the Python module):
# `cmake --build B --target dvlinit_test_targets` builds these and what they link, nothing else
# (the sanitizer stage of scripts/test.sh).
function(dvlinit_test_target target)
  set_property(GLOBAL APPEND PROPERTY DVLINIT_TEST_TARGETS ${target})
endfunction()

# A library of this project: namespaced alias, warnings, sanitizer, install/export and a unity
# build (TORCH_PCH: it uses LibTorch and takes its precompiled header; cmake/dvlinitBuildSpeed.cmake).
function(dvlinit_library name)
  cmake_parse_arguments(ARG "TORCH_PCH" "" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  add_library(dvlinit_${name} ${ARG_SOURCES})
  add_library(dvlinit::${name} ALIAS dvlinit_${name})
  set_target_properties(dvlinit_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME dvlinit_${name})
  target_include_directories(dvlinit_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(dvlinit_${name} PUBLIC ${ARG_PUBLIC_LIBS} PRIVATE ${ARG_PRIVATE_LIBS})
  target_compile_features(dvlinit_${name} PUBLIC cxx_std_17)
  dvlinit_unity(dvlinit_${name})
  if(ARG_TORCH_PCH)
    dvlinit_torch_pch(dvlinit_${name})
  endif()
  dvlinit_set_warnings(dvlinit_${name})
  dvlinit_relative_file_macros(dvlinit_${name})
  install(TARGETS dvlinit_${name} EXPORT dvlinitTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()

# A thin command-line tool linked against project libraries and the tools' frame (dvlinit::app:
# run_tool, ConfigBinder); lands in build/bin.
function(dvlinit_tool name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE dvlinit::app ${ARG_LIBS})
  dvlinit_program_optimization(${name})
  dvlinit_set_warnings(${name})
  dvlinit_relative_file_macros(${name})
  # Eigen switches allocators under ASan: a tool must be built like its libraries.
  if(NOT DVLINIT_WITH_TORCH)
    dvlinit_sanitize(${name})
  endif()
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  dvlinit_test_target(${name})
endfunction()
