#pragma once
/// The training tools (train_resalign, train_dcnet): the run both tools are. Declared alone, so
/// that a tool's main includes no LibTorch (the options' keys and flags are bound in
/// training_tool.cpp).
#include <string>

namespace dvlinit::train {

/// The whole of a training tool for a model kind: binds the options, checks them before the pack
/// is read (a message names the config line or the flag), joins the data-parallel group when
/// started by torchrun, trains and exports; an interrupted run exits 128 + signal after saving its
/// checkpoint. Returns the exit code (run_tool).
int run_training_tool(int argc, char** argv, const std::string& description,
                      const std::string& kind);

}  // namespace dvlinit::train
