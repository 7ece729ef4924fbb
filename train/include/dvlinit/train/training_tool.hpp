#pragma once
/// The training tools (train_resalign, train_dcnet): the config keys and flags of the training
/// options, and the run both tools are.
#include <string>

#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/train/tasks.hpp"
#include "dvlinit/train/trainer.hpp"

namespace dvlinit::train {

/// Binds every TrainConfig field to a config key and flag ("dist.<field>" for its DistConfig).
void bind_train_config(ConfigBinder& binder, TrainConfig& cfg);

/// Binds the ArchConfig fields of a kind ("resalignnet" | "dcnet") to keys "arch.<field>".
void bind_arch_config(ConfigBinder& binder, ArchConfig& arch, const std::string& kind);

/// The whole of a training tool for a model kind: binds the options, checks them before the pack
/// is read (a message names the config line or the flag), joins the data-parallel group when
/// started by torchrun, trains and exports; an interrupted run exits 128 + signal after saving its
/// checkpoint. Returns the exit code (run_tool).
int run_training_tool(int argc, char** argv, const std::string& description,
                      const std::string& kind);

}  // namespace dvlinit::train
