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
    src/sha256.cpp
  PUBLIC_LIBS ${TORCH_LIBRARIES} nlohmann_json::nlohmann_json spdlog::spdlog
              dvlinit::core  # torchscript_io.hpp includes core's model_metadata.hpp
  PRIVATE_LIBS OpenSSL::Crypto)  # SHA-256 of model files
