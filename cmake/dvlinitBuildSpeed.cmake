# Build speed (issue 37; figures in docs/PERFORMANCE.md, "Build"): a compiler cache, unity builds
# of the libraries, -O2 for the programs' own code, and (off by default) a precompiled header of
# LibTorch. None changes a result: floating point is compiled to the same IEEE operations at -O2
# and -O3 (no -ffast-math, no FMA on x86-64's baseline), so the reports are the same to the bit
# (scripts/results.sh, checked); only the speed of the programs' own thin code may differ.

option(DVLINIT_CCACHE "Compile through ccache when it is installed (scripts/setup.sh installs it)" ON)

# ccache as the launcher, unless the user chose one. The precompiled header needs the sloppiness
# pch_defines,time_macros (ccache's manual, "Precompiled headers"); ccache 4.7 takes its settings
# from the environment only, hence `cmake -E env`. No base_dir: it would hand the compiler
# relative paths, and __FILE__ would then escape -fmacro-prefix-map (an installed program would
# name this checkout); a clone at another path starts with a cold cache.
if(DVLINIT_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(DVLINIT_CCACHE_PROGRAM ccache)
  if(DVLINIT_CCACHE_PROGRAM)
    set(CMAKE_CXX_COMPILER_LAUNCHER
        ${CMAKE_COMMAND} -E env CCACHE_SLOPPINESS=pch_defines,time_macros
        ${DVLINIT_CCACHE_PROGRAM})
    message(STATUS "dvlinit: compiling through ${DVLINIT_CCACHE_PROGRAM}")
  endif()
endif()

# Unity builds of the libraries: the sources of a library compiled as one translation unit, so that
# the headers they share (LibTorch, Eigen, nlohmann/json, fmt) are parsed, instantiated and
# compiled once per library instead of once per source. GCC's precompiled header only saves the
# parsing; in a source that includes LibTorch most of the time goes to instantiating and compiling
# its inline code (measured: the trainer's 9 sources take 147 s one by one, 28 s as one unit).
# Names local to a source (anonymous namespaces, statics) must therefore be unique within its
# library; a source that needs flags of its own is left out (SKIP_UNITY_BUILD_INCLUSION).
option(DVLINIT_UNITY "Compile each library's sources as one translation unit" ON)
function(dvlinit_unity target)
  if(DVLINIT_UNITY)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
    # gcc takes a source included by the unity file for a header, and warns where a class of it
    # holds a type of its anonymous namespace, which is right in a source.
    target_compile_options(${target} PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-subobject-linkage>)
  endif()
endfunction()

# The programs (tools, tests, fuzz replays) at -O2 in Release: their own code parses options,
# calls the libraries and asserts; -O3's extra passes (more inlining, loop versioning) buy it
# nothing and cost 10-15 % of its compile time (measured: test_noise.cpp 31 -> 28 s, dvl_infer.cpp
# 21 -> 18 s). The libraries, where the work is, keep CMake's -O3.
function(dvlinit_program_optimization target)
  target_compile_options(${target} PRIVATE $<$<CONFIG:Release>:-O2>)
endfunction()

# A precompiled header of LibTorch (torch/torch.h with the TorchScript API: 15 s to parse in every
# translation unit that includes it), for the targets that use it. Off by default: measured on 2
# cores (docs/PERFORMANCE.md, "Build"), making it costs more than it saves in a clean build, since
# the unity builds leave three library units and four test programs that include LibTorch, and
# gcc's header saves only the parsing, not the instantiation and compilation of LibTorch's inline
# code, which is most of their time. It helps a rebuild of one of them once the header exists.
# gcc uses a compiled header only where it was made with the same code-generation flags (-fPIC for
# libraries, -fPIE for programs) and every macro it was made with is defined alike; a macro the
# header never reads may be added (a target's own definitions). So it is made by an owner of its
# own, an object library that links only LibTorch, nlohmann/json and spdlog (whose macros every
# user has), once for libraries and once for programs; the users reuse it (REUSE_FROM). One that
# does not fit is not an error: gcc says so (-Winvalid-pch) and parses the headers as usual.
option(DVLINIT_PCH "Precompile LibTorch's headers once for the targets that include them" OFF)
if(DVLINIT_FUZZ)
  set(DVLINIT_PCH OFF)  # clang refuses a header whose macros differ from the command line's
endif()
function(dvlinit_torch_pch target)
  if(NOT DVLINIT_PCH)
    return()
  endif()
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "EXECUTABLE")
    set(owner dvlinit_torch_pch_program)
  else()
    set(owner dvlinit_torch_pch_library)
  endif()
  if(NOT TARGET ${owner})
    add_library(${owner} OBJECT ${PROJECT_SOURCE_DIR}/cmake/pch_owner.cpp)
    target_link_libraries(${owner} PRIVATE ${TORCH_LIBRARIES} nlohmann_json::nlohmann_json
                                           spdlog::spdlog)
    target_compile_features(${owner} PRIVATE cxx_std_17)
    dvlinit_set_warnings(${owner})  # -Wpedantic changes predefined macros (__cpp_runtime_arrays)
    if(type STREQUAL "EXECUTABLE")  # compiled as the programs are
      set_target_properties(${owner} PROPERTIES POSITION_INDEPENDENT_CODE OFF)
      target_compile_options(${owner} PRIVATE -fPIE)
    endif()
    target_precompile_headers(${owner} PRIVATE <torch/torch.h> <torch/script.h>)
  endif()
  target_precompile_headers(${target} REUSE_FROM ${owner})
endfunction()
