#pragma once
/// Training of ResAlignNet and DCNet on packed windows. Data flows: a pack file
/// (read_pack) -> tensors kept whole in memory -> split by trajectory into
/// training and validation (never by window) -> epochs of shuffled batches
/// (Adam, weight decay, gradient clipping, a learning-rate schedule) -> after
/// every epoch: validation, metrics.csv, an atomic checkpoint (model, optimizer,
/// epoch, early-stopping state) and, when the validation loss improved, best.pt
/// -> at the end the best model is exported as TorchScript.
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
#include "dvlinit/train/pack.hpp"

namespace dvlinit::train {

/// Options of one training run (every field a config key and a flag).
struct TrainConfig {
  std::string data;                      ///< pack file (HDF5) from dvl_pack
  std::string out;                       ///< run folder: checkpoint, metrics.csv, best.pt, model
  int epochs = 30;                       ///< maximum number of epochs
  int batch_size = 64;                   ///< windows per step
  double lr = 1e-3;                      ///< Adam learning rate at epoch 0
  double weight_decay = 1e-4;            ///< Adam (L2) weight decay
  double clip_norm = 5.0;                ///< gradient clipping: max global L2 norm (0: off)
  std::string schedule = "cosine";       ///< learning-rate schedule: cosine | step | constant
  int step_epochs = 10;                  ///< step schedule: epochs between decays
  double step_gamma = 0.3;               ///< step schedule: factor per decay
  double lr_min = 1e-5;                  ///< cosine schedule: final learning rate
  int patience = 8;                      ///< early stopping: epochs without validation improvement
  std::vector<int> val_trajectories{6};  ///< trajectories held out for validation
  int seed = 1;                          ///< run seed (>= 0)
  int threads = 0;  ///< intra-op threads (0: all cores, shared by the ranks on a machine)
  bool normalize =
      true;            ///< store per-channel input mean/std (from the training split) in the model
  std::string resume;  ///< run folder to resume (its checkpoint.pt)
  double max_epoch_fraction = 1.0;  ///< fraction of the training windows used per epoch (0, 1]
  /// Fine-tuning: start from this exported model (TorchScript, its architecture and
  /// normalisation) instead of a seeded initialisation (models/import.hpp) ("" = off).
  std::string init_from;
  DistConfig dist;  ///< data-parallel settings ([dist]; used when WORLD_SIZE > 1)
  /// The first value that is out of range, by its config key.
  Validity check() const;
};

/// Whole-split tensors.
struct TensorSet {
  torch::Tensor inputs;      ///< [N, 6, W] float32
  torch::Tensor euler_deg;   ///< [N, 3]
  torch::Tensor trajectory;  ///< [N] int32
  /// [N, 6] float32: the true terms [k, b] of each window's ETC in the correction model
  /// (noise::true_terms: k = 1 / (1 + scale) - 1, b = -(T pinv(H) bias_beam) ./ (1 + scale)).
  torch::Tensor terms;
  std::int64_t size() const { return inputs.defined() ? inputs.size(0) : 0; }
  TensorSet select(const torch::Tensor& index) const;
};

/// Tensors of a pack (one copy).
TensorSet to_tensors(const PackData& pack);
/// Splits by trajectory: windows of val_ids go to .second. Throws ConfigError when a side is empty.
std::pair<TensorSet, TensorSet> split_by_trajectory(const TensorSet& all,
                                                    const std::vector<int>& val_ids);
/// Per-channel mean and std over windows and time ([6] each).
std::pair<std::vector<double>, std::vector<double>> channel_stats(const torch::Tensor& inputs);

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

/// Result of a run.
struct TrainResult {
  int epochs_run = 0;   ///< epochs completed in total
  int best_epoch = -1;  ///< epoch of the best validation loss
  double best_val_loss = 0.0;
  bool stopped_early = false;
  bool interrupted = false;  ///< SIGINT/SIGTERM: stopped after saving a mid-epoch checkpoint
  std::filesystem::path model_file;  ///< exported TorchScript (empty when interrupted)
};

/// Set by SIGINT/SIGTERM handlers that install_stop_handlers() installs. The
/// run stops between two steps and saves a checkpoint of exactly that point.
std::atomic<bool>& stop_requested();
/// The signal that set stop_requested() (0 if none).
int stop_signal();
void install_stop_handlers();

/// Runs (or resumes) training; metadata is merged into the export's metadata.json. With a
/// group of several ranks (dist), data-parallel; every rank calls it with the same data and
/// settings. The returned model_file is written by rank 0.
TrainResult train(Task& task, const TensorSet& train_set, const TensorSet& val_set,
                  const TrainConfig& cfg, const nlohmann::json& metadata,
                  Distributed* dist = nullptr);

/// Learning rate of an epoch under cfg's schedule.
double learning_rate(const TrainConfig& cfg, int epoch);

}  // namespace dvlinit::train
