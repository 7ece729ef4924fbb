#pragma once
/// Checkpoints of a training run: checkpoint.pt, written atomically by rank 0 after every epoch
/// and on SIGINT/SIGTERM between two steps, holds the weights, the optimizer, the run state and
/// the key of the settings a resume must match; every rank resumes from rank 0's bytes.
/// Private to the trainer library.
#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include "dvlinit/train/train_config.hpp"
#include "run.hpp"

namespace dvlinit::train::detail {

/// The config fields that must match for a resume (threads and resume may change).
nlohmann::json resume_key(const TrainConfig& c);

/// The resume key: the settings, the architecture (the weights of one model would load into
/// another where the shapes agree, prealign or short_conv, and silently mean another model),
/// the world size (it sets the global batch) and the intra-op thread count in use (it sets the
/// order of the floating-point sums, so another count would not resume bit for bit).
nlohmann::json run_key(const TrainConfig& cfg, torch::nn::Module& module, int world_size);

/// Writes checkpoint.pt (rank 0 alone): everything needed to continue after st.epochs_done
/// epochs plus st.step steps of the next.
void save_checkpoint(Run& r, const RunState& st);

/// Restores the weights, the optimizer and the run state from checkpoint.pt: every rank from
/// the same bytes (rank 0's file). Throws ConfigError when the settings differ from the run's.
RunState load_checkpoint(Run& r);

}  // namespace dvlinit::train::detail
