#pragma once
/// metrics.csv, one row per epoch: its header, and the upgrade of the rows of a run resumed
/// from an older checkpoint. Private to the trainer library.
#include <string>
#include <vector>

namespace dvlinit::train::detail {

/// The header line (with its newline): epoch, lr, the losses, the task's validation figures
/// (val_names), seconds, train_samples_per_s, world_size, allreduce_share.
std::string metrics_header(const std::vector<std::string>& val_names);

/// metrics.csv of a run resumed from a checkpoint older than the world_size and
/// allreduce_share columns: the columns appended, its rows (one process) filled with
/// world_size 1 and allreduce_share 0.
std::string upgrade_metrics(const std::string& csv);

}  // namespace dvlinit::train::detail
