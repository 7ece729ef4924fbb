#pragma once
/// The metadata.json of a model file (PROTOCOL section 6), checked without
/// LibTorch (target dvlinit::model_metadata, built with or without LibTorch):
/// torchscript_io.hpp reads the text out of the TorchScript archive and hands it
/// here, so the checks can be tested and fuzzed in a torch-free build. Every failure is a
/// std::runtime_error naming the file and what was expected.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "dvlinit/core/protocol.hpp"

namespace dvlinit::models {

/// Name of the JSON extra file inside the TorchScript archive.
inline constexpr const char* kMetadataFile = "metadata.json";
/// Model kinds.
inline constexpr const char* kKindResAlignNet = "resalignnet";
inline constexpr const char* kKindDCNet = "dcnet";
/// Largest window [samples] a metadata.json may declare.
inline constexpr int kMaxModelWindow = 1000000;
/// Deepest nesting of arrays and objects accepted in metadata.json (the
/// exporter writes 3 levels; a deeper file is not one of ours).
inline constexpr int kMaxModelMetadataDepth = 64;

/// The checked fields of a metadata.json, and the whole object.
struct ModelMetadata {
  nlohmann::json json;   ///< the whole object
  std::string kind;      ///< "resalignnet" | "dcnet"
  int window = 0;        ///< input window [samples], 1..kMaxModelWindow
  double rate_hz = 0.0;  ///< sample rate the model was trained at [Hz], finite and > 0
};

/// Parses and checks the text of a metadata.json: a JSON object (nested at most
/// kMaxModelMetadataDepth deep) with protocol == kProtocol, kind ==
/// expected_kind, an integer window in 1..kMaxModelWindow (== expected_window
/// when given) and a positive finite rate_hz. `file` names the model file in
/// messages. Throws std::runtime_error.
ModelMetadata parse_model_metadata(const std::string& text, const std::string& file,
                                   const std::string& expected_kind,
                                   std::optional<int> expected_window = std::nullopt);

}  // namespace dvlinit::models
