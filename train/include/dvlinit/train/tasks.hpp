#pragma once
/// The two training jobs end to end: read the pack (checking its kind), split by
/// trajectory, take the input normalisation from the training split, build the
/// network with a seeded initialisation, train, export. The tools are thin
/// wrappers over run_training. Torch-free (the tools' run includes it).
#include <string>

#include "dvlinit/train/train_config.hpp"

namespace dvlinit::train {

class Distributed;

/// Architecture settings exposed to the tools (the rest keep the options' defaults).
struct ArchConfig {
  int base_channels = 64;  ///< ResAlignNet: stem/first-stage channels
  bool prealign = false;   ///< ResAlignNet: pre-align by the mean velocity direction (prealign.hpp)
  double dropout = 0.3;    ///< DCNet: dropout after each hidden FC layer
  double k_scale = 0.01;   ///< DCNet: factor on the raw scale outputs
  double b_scale = 0.01;   ///< DCNet: factor on the raw bias outputs [m/s]
  /// DCNet's heads (models/include/dvlinit/models/dcnet.hpp; their defaults need a window of at
  /// least 8 samples): head 1's first dilation and layers, head 2's layers.
  int head1_dilation = 3, head1_layers = 2, head2_layers = 3;
  bool uncertainty = false;  ///< both: a heteroscedastic 1-sigma per output (mean_sigma_loss)
  /// DCNet: what it is trained on. "terms": the true terms of each window's ETC (with
  /// uncertainty, their Gaussian likelihood); "velocity": the seed paper's loss on the
  /// calibrated velocity alone, which lets a network learn the data set's floor instead of the
  /// terms (PROTOCOL section 4).
  std::string objective = "terms";
};

/// ResAlignNet on a "resalign" pack: MSE on [phi, theta, psi] [deg^2] (plus the Gaussian NLL of
/// the sigmas with uncertainty). With dist (join_from_environment), data-parallel: every rank
/// reads the pack; an error on one rank is published for the others (reporting_failures).
TrainResult run_resalign_training(const TrainConfig& cfg, const ArchConfig& arch,
                                  Distributed* dist = nullptr);
/// DCNet on a "dcnet" pack: by arch.objective, the squared error of the terms in units of
/// k_scale / b_scale (plus the NLL of the sigmas), or the MSE of the calibrated velocity.
TrainResult run_dcnet_training(const TrainConfig& cfg, const ArchConfig& arch,
                               Distributed* dist = nullptr);
/// The run of a training tool for a model kind ("resalignnet" | "dcnet"): joins the data-parallel
/// group when started by torchrun (or with RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT), then
/// run_resalign_training or run_dcnet_training.
TrainResult run_training(const TrainConfig& cfg, const ArchConfig& arch, const std::string& kind);

}  // namespace dvlinit::train
