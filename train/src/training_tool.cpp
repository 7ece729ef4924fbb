#include "dvlinit/train/training_tool.hpp"

#include <spdlog/spdlog.h>

#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/models/metadata.hpp"
#include "dvlinit/train/pack_reader.hpp"
#include "dvlinit/train/tasks.hpp"

namespace dvlinit::train {
namespace {

/// Binds every TrainConfig field to a config key and flag ("dist.<field>" for its DistConfig).
void bind_train_config(ConfigBinder& b, TrainConfig& c) {
  b.bind("data", c.data, "pack file (HDF5) from dvl_pack");
  b.bind("out", c.out, "run folder (checkpoint.pt, metrics.csv, best.pt, the exported model)");
  b.bind("epochs", c.epochs, "maximum number of epochs");
  b.bind("batch_size", c.batch_size, "windows per optimizer step");
  b.bind("lr", c.lr, "learning rate at epoch 0");
  b.bind("optimizer", c.optimizer,
         "adam | sgd (plain SGD, no momentum: its step scales with the gradient)");
  b.bind("weight_decay", c.weight_decay, "weight decay (L2) of the optimizer");
  b.bind("clip_norm", c.clip_norm, "gradient clipping: maximum global L2 norm (0: off)");
  b.bind("schedule", c.schedule, "learning-rate schedule: cosine | step | constant");
  b.bind("step_epochs", c.step_epochs, "step schedule: epochs between decays");
  b.bind("step_gamma", c.step_gamma, "step schedule: factor per decay");
  b.bind("lr_min", c.lr_min, "cosine schedule: final learning rate");
  b.bind("patience", c.patience, "early stopping: epochs without validation improvement");
  b.bind("val_trajectories", c.val_trajectories,
         "trajectories held out for validation (split by trajectory)");
  b.bind("seed", c.seed, "run seed (shuffles, initial weights, dropout)");
  b.bind("threads", c.threads,
         "intra-op threads (0: all cores; data-parallel, the cores / the ranks on this machine)");
  b.bind("normalize", c.normalize,
         "store per-channel input mean/std from the training split in the model");
  b.bind("resume", c.resume, "resume the run in this folder from its checkpoint (same settings)");
  b.bind("max_epoch_fraction", c.max_epoch_fraction,
         "fraction of the training windows used per epoch");
  b.bind("init_from", c.init_from,
         "fine-tune: start from this exported model (its architecture and normalisation; BatchNorm "
         "frozen)");
  b.bind("no_verify", c.no_verify,
         "read the pack without checking its digest or reading it first in a sandboxed process "
         "(PROTOCOL section 6); a damaged file can then crash the tool");
  b.bind("dist.timeout_s", c.dist.timeout_s,
         "data-parallel: seconds after which a rank that hangs or never connects ends the run");
  b.bind("dist.bucket_mb", c.dist.bucket_mb,
         "data-parallel: gradient all-reduce bucket size [MiB]");
  b.bind("dist.overlap", c.dist.overlap,
         "data-parallel: all-reduce gradient buckets during the backward pass (false: after it)");
  b.bind("dist.shared_memory", c.dist.shared_memory,
         "data-parallel: all-reduce gradients through shared memory when every rank is on this "
         "machine (false: Gloo)");
  b.bind("dist.check_every", c.dist.check_every,
         "data-parallel: check every N steps that all ranks hold identical weights (0: off)");
}

/// Binds the ArchConfig fields of a kind ("resalignnet" | "dcnet") to keys "arch.<field>".
void bind_arch_config(ConfigBinder& b, ArchConfig& a, const std::string& kind) {
  b.bind("arch.uncertainty", a.uncertainty,
         "a 1-sigma per output (heteroscedastic head, Gaussian likelihood)");
  if (kind == models::kKindResAlignNet) {
    b.bind("arch.base_channels", a.base_channels,
           "ResAlignNet: channels of the stem and first stage");
    b.bind("arch.prealign", a.prealign,
           "ResAlignNet: rotate the DVL by the window's mean-direction rotation first; the network "
           "gives the rest");
  } else {
    b.bind("arch.dropout", a.dropout, "DCNet: dropout after each hidden FC layer");
    b.bind("arch.k_scale", a.k_scale, "DCNet: factor on the raw scale outputs");
    b.bind("arch.b_scale", a.b_scale, "DCNet: factor on the raw bias outputs [m/s]");
    b.bind("arch.head1_dilation", a.head1_dilation,
           "DCNet: dilation of head 1's first layer (1 for windows under 8 samples)");
    b.bind("arch.head1_layers", a.head1_layers, "DCNet: layers of head 1 (difference head)");
    b.bind("arch.head2_layers", a.head2_layers, "DCNet: layers of head 2 (axis-pair head)");
    b.bind("arch.objective", a.objective,
           "DCNet: terms (the true terms of each window) | velocity (the seed's "
           "calibrated-velocity loss)");
  }
}

}  // namespace

int run_training_tool(int argc, char** argv, const std::string& description,
                      const std::string& kind) {
  ConfigBinder binder(description);
  TrainConfig cfg;
  ArchConfig arch;
  bind_train_config(binder, cfg);
  bind_arch_config(binder, arch, kind);
  return run_tool(binder, argc, argv, [&] {
    binder.apply();
    if (const Validity bad = cfg.check()) throw binder.error(*bad);
    set_pack_verification(!cfg.no_verify);
    spdlog::info("resolved options: {}", binder.resolved().dump());
    install_stop_handlers();
    const TrainResult result = run_training(cfg, arch, kind);
    if (result.interrupted)
      throw Interrupted(stop_signal(),
                        "interrupted; the checkpoint is saved: continue with --resume " +
                            (cfg.resume.empty() ? cfg.out : cfg.resume));
    spdlog::info("done: {} epochs, best epoch {}, model {}", result.epochs_run, result.best_epoch,
                 result.model_file.string());
  });
}

}  // namespace dvlinit::train
