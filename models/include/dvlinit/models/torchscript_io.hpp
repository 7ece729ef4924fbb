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

#include "dvlinit/models/metadata.hpp"

namespace dvlinit::models {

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
