#pragma once
/// Early stopping and the best model: best.pt, written by rank 0 whenever the validation loss
/// improves, and at the end exported as TorchScript. Private to the trainer library.
#include <filesystem>
#include <nlohmann/json.hpp>

#include "run.hpp"

namespace dvlinit::train::detail {

/// Early stopping: keeps the best epoch (best.pt, written by rank 0) and counts the epochs
/// without improvement. True when the patience has run out. Every rank decides on the same
/// (all-reduced, broadcast) validation loss.
bool early_stop(Run& r, RunState& st, int epoch, double val_loss);

/// The best weights (best.pt), finalized (the sigma calibration) and exported as TorchScript
/// with metadata.json (rank 0 alone).
std::filesystem::path export_best(Run& r, const RunState& st, const nlohmann::json& metadata);

}  // namespace dvlinit::train::detail
