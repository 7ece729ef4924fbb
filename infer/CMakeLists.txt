# Thin command-line tools over the libraries. Their defaults of shipped files (configs/,
# models/pretrained/) come from dvlinit/core/data_dir.hpp, never from a path compiled in.
dvlinit_tool(dvl_simulate SOURCES dvl_simulate.cpp LIBS dvlinit::logs)
dvlinit_tool(dvl_noise SOURCES dvl_noise.cpp LIBS dvlinit::logs dvlinit::parameter_files)
dvlinit_tool(dvl_calibrate_install SOURCES dvl_calibrate_install.cpp
             LIBS dvlinit::logs dvlinit::parameter_files)
dvlinit_tool(dvl_priors SOURCES dvl_priors.cpp LIBS dvlinit::logs dvlinit::parameter_files)
dvlinit_tool(dvl_navigate SOURCES dvl_navigate.cpp LIBS dvlinit::eval dvlinit::logs)
if(DVLINIT_WITH_TORCH)
  dvlinit_tool(dvl_benchmark SOURCES dvl_benchmark.cpp
               LIBS dvlinit::eval dvlinit::neural dvlinit::logs dvlinit::parameter_files)
  target_compile_definitions(dvl_benchmark PRIVATE DVLINIT_WITH_NEURAL=1)
  dvlinit_tool(dvl_infer SOURCES dvl_infer.cpp
               LIBS dvlinit::neural dvlinit::logs dvlinit::parameter_files)
  dvlinit_tool(dvl_watch SOURCES dvl_watch.cpp
               LIBS dvlinit::neural dvlinit::logs dvlinit::parameter_files)
  dvlinit_tool(dvl_plan SOURCES dvl_plan.cpp
               LIBS dvlinit::neural dvlinit::logs dvlinit::parameter_files)
  dvlinit_tool(dvl_consistency SOURCES dvl_consistency.cpp
               LIBS dvlinit::eval dvlinit::neural dvlinit::logs dvlinit::parameter_files)
  dvlinit_tool(dvl_align_eval SOURCES dvl_align_eval.cpp
               LIBS dvlinit::eval dvlinit::neural dvlinit::logs dvlinit::parameter_files)
else()
  dvlinit_tool(dvl_benchmark SOURCES dvl_benchmark.cpp
               LIBS dvlinit::eval dvlinit::logs dvlinit::parameter_files)
endif()
