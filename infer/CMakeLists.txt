# Thin command-line tools over the libraries.
foreach(tool dvl_simulate dvl_noise)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${tool}.cpp)
    dvlinit_tool(${tool} SOURCES ${tool}.cpp LIBS dvlinit::noise)
  endif()
endforeach()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dvl_benchmark.cpp)
  dvlinit_tool(dvl_benchmark SOURCES dvl_benchmark.cpp LIBS dvlinit::pipeline)
endif()
