#pragma once
/// One training run as its parts share it: the loop (trainer.cpp), its checkpoints
/// (checkpoint.hpp) and its early stopping (early_stopping.hpp). Private to the trainer library.
#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dvlinit/train/distributed.hpp"
#include "dvlinit/train/fused_adam.hpp"
#include "dvlinit/train/trainer.hpp"

namespace dvlinit::train::detail {

/// What a checkpoint holds besides the weights and the optimizer.
struct RunState {
  int epochs_done = 0;
  double best_val = std::numeric_limits<double>::infinity();
  int best_epoch = -1;
  int bad_epochs = 0;
  std::string metrics_csv;
  /// Inside an epoch (SIGINT/SIGTERM): the steps done of the next epoch (0: at its start),
  /// their loss sum and windows (all ranks), torch's CPU generator (dropout) at that step.
  int64_t step = 0;
  double loss_sum = 0.0;
  int64_t seen = 0;
  torch::Tensor generator;
};

/// One run: the task, its data and settings, and what every step uses.
struct Run {
  /// The run folder is cfg.resume's, else cfg.out's; cfg.optimizer at cfg.lr; the key of run_key.
  Run(Task& t, const TensorSet& tr, const TensorSet& va, const TrainConfig& c, Distributed& d);
  Task& task;
  const TensorSet& train_set;
  const TensorSet& val_set;
  const TrainConfig& cfg;
  Distributed& dist;
  std::filesystem::path dir;
  std::unique_ptr<torch::optim::Optimizer> optimizer;  ///< FusedAdam, or plain SGD
  nlohmann::json key;                                  ///< what a resume must match
  int64_t per_epoch = 0, global_batch = 0, steps = 0;  ///< windows, windows per step, steps
  std::vector<std::string> val_names;
  int64_t weight_checks = 0;  ///< dist.check_every: checks passed
};

}  // namespace dvlinit::train::detail
