# Thin command-line tools over the libraries.
dvlinit_tool(dvl_simulate SOURCES dvl_simulate.cpp LIBS dvlinit::core)
dvlinit_tool(dvl_noise SOURCES dvl_noise.cpp LIBS dvlinit::noise dvlinit::pipeline)
dvlinit_tool(dvl_calibrate_install SOURCES dvl_calibrate_install.cpp LIBS dvlinit::pipeline)
dvlinit_tool(dvl_priors SOURCES dvl_priors.cpp LIBS dvlinit::pipeline)
if(DVLINIT_WITH_TORCH)
  dvlinit_tool(dvl_benchmark SOURCES dvl_benchmark.cpp LIBS dvlinit::neural)
  target_compile_definitions(dvl_benchmark PRIVATE DVLINIT_WITH_NEURAL=1)
  dvlinit_tool(dvl_infer SOURCES dvl_infer.cpp LIBS dvlinit::neural)
  if(DVLINIT_HAVE_ROSBAG)
    target_link_libraries(dvl_infer PRIVATE dvlinit::bags)
    target_compile_definitions(dvl_infer PRIVATE DVLINIT_WITH_BAGS=1)
  endif()
  dvlinit_tool(dvl_align_eval SOURCES dvl_align_eval.cpp LIBS dvlinit::neural)
  target_compile_definitions(dvl_align_eval PRIVATE
    DVLINIT_DEFAULT_PRIORS="${PROJECT_SOURCE_DIR}/configs/priors.toml"
    DVLINIT_DEFAULT_ETCS="${PROJECT_SOURCE_DIR}/configs/etc_paper.toml"
    DVLINIT_PRETRAINED_DIR="${PROJECT_SOURCE_DIR}/models/pretrained")
  target_compile_definitions(dvl_infer PRIVATE DVLINIT_PRETRAINED_DIR="${PROJECT_SOURCE_DIR}/models/pretrained"
    DVLINIT_DEFAULT_PRIORS="${PROJECT_SOURCE_DIR}/configs/priors.toml")
else()
  dvlinit_tool(dvl_benchmark SOURCES dvl_benchmark.cpp LIBS dvlinit::pipeline)
endif()
target_compile_definitions(dvl_benchmark PRIVATE
  DVLINIT_DEFAULT_ETCS="${PROJECT_SOURCE_DIR}/configs/etc_paper.toml"
  DVLINIT_DEFAULT_PRIORS="${PROJECT_SOURCE_DIR}/configs/priors.toml"
  DVLINIT_PRETRAINED_DIR="${PROJECT_SOURCE_DIR}/models/pretrained")
