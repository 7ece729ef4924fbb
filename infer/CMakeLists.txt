# Thin command-line tools over the libraries.
dvlinit_tool(dvl_simulate SOURCES dvl_simulate.cpp LIBS dvlinit::core)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dvl_noise.cpp)
  dvlinit_tool(dvl_noise SOURCES dvl_noise.cpp LIBS dvlinit::noise)
endif()
dvlinit_tool(dvl_benchmark SOURCES dvl_benchmark.cpp LIBS dvlinit::pipeline)
target_compile_definitions(dvl_benchmark PRIVATE
  DVLINIT_DEFAULT_ETCS="${PROJECT_SOURCE_DIR}/configs/etc_paper.toml")
