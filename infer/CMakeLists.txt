# Thin command-line tools over the libraries.
foreach(tool dvl_simulate dvl_noise)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${tool}.cpp)
    dvlinit_tool(${tool} SOURCES ${tool}.cpp LIBS dvlinit::noise)
  endif()
endforeach()
dvlinit_tool(dvl_benchmark SOURCES dvl_benchmark.cpp LIBS dvlinit::pipeline)
target_compile_definitions(dvl_benchmark PRIVATE
  DVLINIT_DEFAULT_ETCS="${PROJECT_SOURCE_DIR}/configs/etc_paper.toml")
