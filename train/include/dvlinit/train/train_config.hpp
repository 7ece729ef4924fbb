#pragma once
/// The options of a training run (every field a config key and a flag), their check, the
/// learning-rate schedule they set, what a run returns and the signal that stops it. Torch-free:
/// the training tools' mains and their option binding read it without LibTorch (trainer.hpp has
/// the loop).
#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

#include "dvlinit/core/validation.hpp"
#include "dvlinit/train/dist_config.hpp"

namespace dvlinit::train {

/// Options of one training run (every field a config key and a flag).
struct TrainConfig {
  std::string data;                      ///< pack file (HDF5) from dvl_pack
  std::string out;                       ///< run folder: checkpoint, metrics.csv, best.pt, model
  int epochs = 30;                       ///< maximum number of epochs
  int batch_size = 64;                   ///< windows per step
  double lr = 1e-3;                      ///< learning rate at epoch 0
  std::string optimizer = "adam";        ///< adam (FusedAdam) | sgd (plain SGD, no momentum)
  double weight_decay = 1e-4;            ///< (L2) weight decay of the optimizer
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
  /// Read the pack without its checks before libhdf5 (the digest, the sandboxed first read;
  /// pack_reader.hpp), with a warning.
  bool no_verify = false;
  DistConfig dist;  ///< data-parallel settings ([dist]; used when WORLD_SIZE > 1)
  /// The first value that is out of range, by its config key.
  Validity check() const;
};

/// Learning rate of an epoch under cfg's schedule.
double learning_rate(const TrainConfig& cfg, int epoch);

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

}  // namespace dvlinit::train
