#pragma once
/// The inference side of the model files: load a TorchScript model and check
/// its metadata. Needs only torch::jit, none of the model classes, so the
/// inference tools depend on the file format (PROTOCOL section 6), not on the
/// training code.
#include <torch/script.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "dvlinit/core/model_metadata.hpp"

namespace dvlinit::models {

// The metadata.json checks are torch-free (dvlinit/core/model_metadata.hpp);
// these are their names on the TorchScript side.
/// Protocol version written into and required from every model file.
using dvlinit::kModelProtocol;
/// Name of the JSON extra file inside the TorchScript archive.
inline constexpr const char* kMetadataFile = dvlinit::kModelMetadataFile;
/// Model kinds.
inline constexpr const char* kKindResAlignNet = dvlinit::kModelKindResAlignNet;
inline constexpr const char* kKindDCNet = dvlinit::kModelKindDCNet;

/// A loaded model: the scripted module (in eval mode), its metadata and the file's SHA-256.
struct LoadedModel {
  torch::jit::Module module;
  nlohmann::json metadata;
  std::string sha256;
};

/// Loads `file` and checks metadata.json with parse_model_metadata: protocol,
/// kind == expected_kind, window (== expected_window [samples] when given) and
/// rate_hz; then that the module has a forward method. Throws
/// std::runtime_error naming the file and what was expected.
LoadedModel load_torchscript(const std::filesystem::path& file, const std::string& expected_kind,
                             std::optional<int> expected_window = std::nullopt);

}  // namespace dvlinit::models
