#pragma once
/// Export of the trained networks to self-contained TorchScript files.
///
/// The architecture is written as TorchScript source (a chain of torch.conv1d,
/// conv2d, max_pool1d, relu, leaky_relu, linear and mean calls), so the file
/// needs no model classes to run, in C++ or Python. BatchNorm is folded into
/// the preceding convolution with its running statistics, the input
/// normalisation runs inside forward, and dropout is gone (eval semantics).
/// The file carries "metadata.json": kind, protocol, window, rate_hz,
/// window_s, architecture options, normalisation, plus the caller's keys.
/// Files are written to "<file>.tmp.<pid>" and renamed, so a reader never
/// sees half a model.
#include <filesystem>
#include <nlohmann/json.hpp>

#include "dvlinit/models/dcnet.hpp"
#include "dvlinit/models/resalignnet.hpp"

namespace dvlinit::models {

/// Exports ResAlignNet: forward(x [B,6,W]) -> [B,3] degrees. `metadata` may hold
/// rate_hz (default 1 Hz, A-KIT) and any training/config keys; keys the export
/// writes itself (kind, protocol, window, ...) must not contradict it.
void export_torchscript(const ResAlignNet& model, const nlohmann::json& metadata,
                        const std::filesystem::path& file);

/// Exports DCNet: forward(x [B,6,W]) -> terms [B,6]; calibrate(x) -> v_hat [B,3,W].
void export_torchscript(const DCNet& model, const nlohmann::json& metadata,
                        const std::filesystem::path& file);

}  // namespace dvlinit::models
