# The metadata.json of a model file, checked without LibTorch (tested and fuzzed in every build).
dvlinit_library(model_metadata
  SOURCES src/metadata.cpp
  PUBLIC_LIBS dvlinit::core nlohmann_json::nlohmann_json)
dvlinit_sanitize(dvlinit_model_metadata)
if(NOT DVLINIT_WITH_TORCH)
  return()
endif()

# ResAlignNet and DCNet (torch::nn) and their TorchScript export.
# torchscript_io is the inference side: it needs only torch::jit, no model classes.
dvlinit_library(models
  SOURCES
    src/resalignnet.cpp
    src/dcnet.cpp
    src/export.cpp
    src/import.cpp
    src/short_conv.cpp
    src/prealign.cpp
    src/torchscript_io.cpp
  PUBLIC_LIBS ${TORCH_LIBRARIES} nlohmann_json::nlohmann_json spdlog::spdlog
              dvlinit::model_metadata dvlinit::core TORCH_PCH)
