# Packing (dvl_pack) and training (train_resalign, train_dcnet).
# The pack library is torch-free on purpose: it only turns A-KIT trajectories
# into HDF5 windows (PROTOCOL section 6) and reads them back into plain vectors.
dvlinit_library(pack
  SOURCES src/pack_schema.cpp src/pack_h5.cpp src/pack_config.cpp src/pack_cut.cpp
          src/pack_writer.cpp src/pack_reader.cpp src/h5_precheck.cpp src/pack_digest.cpp
          src/pack_sandbox.cpp
  # logs: the A-KIT folders and any vehicle log read (PackConfig::logs, log_options)
  PUBLIC_LIBS dvlinit::noise dvlinit::logs
  # install, parameter_files: the installation terms taken off the recorded DVL
  # (PackConfig::install, install.json)
  PRIVATE_LIBS dvlinit::install dvlinit::parameter_files ${HDF5_CXX_LIBRARIES}
               ${HDF5_LIBRARIES})
target_include_directories(dvlinit_pack SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(dvlinit_pack PRIVATE ${HDF5_DEFINITIONS} ${HDF5_CXX_DEFINITIONS})
dvlinit_sanitize(dvlinit_pack)

set(_dvl_pack_libs dvlinit::pack)
if(DVLINIT_WITH_TORCH)  # --align-model: DCNet windows aligned by a trained ResAlignNet
  list(APPEND _dvl_pack_libs dvlinit::neural)
endif()
dvlinit_tool(dvl_pack SOURCES dvl_pack.cpp LIBS ${_dvl_pack_libs})
if(DVLINIT_WITH_TORCH)
  target_compile_definitions(dvl_pack PRIVATE DVLINIT_WITH_TORCH=1)
endif()

if(DVLINIT_WITH_TORCH)
  dvlinit_library(trainer
    SOURCES src/train_config.cpp src/tensor_set.cpp src/trainer.cpp src/checkpoint.cpp
            src/early_stopping.cpp src/metrics_csv.cpp src/tasks.cpp src/fused_adam.cpp
            src/distributed.cpp src/shm_reduce.cpp
    PUBLIC_LIBS dvlinit::pack dvlinit::models
    TORCH_PCH)
  # c10d's ProcessGroupGloo (src/distributed.cpp includes it): declared only with
  # USE_C10D_GLOO, and it includes Gloo's headers. Its code is in LibTorch.
  target_compile_definitions(dvlinit_trainer PRIVATE USE_C10D_GLOO)
  target_include_directories(dvlinit_trainer SYSTEM PRIVATE ${GlooHeaders_INCLUDE_DIR})
  # sqrt without errno lets the compiler vectorize FusedAdam's loop (3x faster, measured). For
  # the whole library, so that fused_adam.cpp stays in its unity build: nothing in it reads errno.
  target_compile_options(dvlinit_trainer PRIVATE -fno-math-errno)
  # The training tools (train_resalign, train_dcnet): their options' keys and their run.
  dvlinit_library(train_tool
    SOURCES src/training_tool.cpp
    PUBLIC_LIBS dvlinit::app dvlinit::trainer)
  dvlinit_tool(train_resalign SOURCES train_resalign.cpp LIBS dvlinit::train_tool)
  dvlinit_tool(train_dcnet SOURCES train_dcnet.cpp LIBS dvlinit::train_tool)
endif()
