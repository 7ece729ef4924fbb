#pragma once
/// Training of ResAlignNet and DCNet on packed windows. Data flows: a pack file
/// (read_pack) -> tensors kept whole in memory -> split by trajectory into
/// training and validation (never by window) -> epochs of shuffled batches
/// (Adam, weight decay, gradient clipping, a learning-rate schedule) -> after
/// every epoch: validation, metrics.csv, an atomic checkpoint (model, optimizer,
/// epoch, early-stopping state) and, when the validation loss improved, best.pt
/// -> at the end the best model is exported as TorchScript. The options are in
/// train_config.hpp, the tensors and their split in tensor_set.hpp.
///
/// Reproducibility: the shuffle of epoch e and torch's generator (dropout) are
/// seeded from (seed, e), so a run resumed from the checkpoint of epoch e goes
/// on exactly as the uninterrupted run (bit for bit with 1 thread).
///
/// Data-parallel (distributed.hpp, WORLD_SIZE > 1): every rank takes the same shuffle and
/// its contiguous part of every global batch of batch_size x WORLD_SIZE windows; the
/// gradients are all-reduced (weighted by each rank's part: the gradient of the global
/// batch's mean loss); rank 0's weights and BatchNorm statistics are the model's; rank 0
/// alone writes checkpoints, metrics.csv, best.pt and the export; validation batch k is
/// rank k mod N's and the sums are all-reduced; a stop request on any rank stops every
/// rank after the same step. Dropout is seeded per (seed, epoch, step, rank).
#include <torch/torch.h>

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dvlinit/train/distributed.hpp"
#include "dvlinit/train/tensor_set.hpp"
#include "dvlinit/train/train_config.hpp"

namespace dvlinit::train {

/// What differs between the two networks.
struct Task {
  std::string kind;                           ///< "resalignnet" | "dcnet"
  std::shared_ptr<torch::nn::Module> module;  ///< the network
  std::function<torch::Tensor(const torch::Tensor&)> forward;
  /// Loss of a batch from the network output and the batch.
  std::function<torch::Tensor(const torch::Tensor& out, const TensorSet& batch)> loss;
  /// Extra validation figures (name -> value) from outputs and the batch.
  std::function<std::vector<std::pair<std::string, double>>(const torch::Tensor& out,
                                                            const TensorSet& batch)>
      val_metrics;
  /// Writes the TorchScript export of the current weights.
  std::function<void(const nlohmann::json& metadata, const std::filesystem::path& file)>
      export_model;
  /// Optional, run on the best weights before the export: fits what is fitted after training
  /// (the sigma calibration) on the validation set; its JSON goes into the metadata.
  std::function<nlohmann::json(const TensorSet& val_set)> finalize;
  /// Keep the BatchNorm statistics frozen while training (fine-tuning an imported model).
  bool freeze_batchnorm = false;
};

/// Runs (or resumes) training; metadata is merged into the export's metadata.json. With a
/// group of several ranks (dist), data-parallel; every rank calls it with the same data and
/// settings. The returned model_file is written by rank 0.
TrainResult train(Task& task, const TensorSet& train_set, const TensorSet& val_set,
                  const TrainConfig& cfg, const nlohmann::json& metadata,
                  Distributed* dist = nullptr);

}  // namespace dvlinit::train
