#pragma once
/// What a PackConfig packs: its trajectories (the data folders' and the fleet's, by pack id),
/// the ETC draws of each, and the text that names them (the "source" attribute). Defined in
/// pack_config.cpp; private to the pack library.
#include <string>
#include <vector>

#include "dvlinit/train/pack_writer.hpp"

namespace dvlinit::train::detail {

/// (folder, id in the folder, id in the pack) of a trajectory packed; for a log, its spec.
struct SourceTrajectory {
  std::string dir;
  int id = 0, pack_id = 0;
  std::string log;  ///< PackConfig::logs' entry ("" for a data folder's or the fleet's)
};

/// Every trajectory packed, in pack order: the data folders' (folder major), the fleet's, then
/// the logs'.
std::vector<SourceTrajectory> source_trajectories(const PackConfig& cfg);

/// Draws of a trajectory by its pack id: the fleet's own count, else the data folders'.
int draws_of(const PackConfig& cfg, int pack_id);

/// The data folders, trajectories and fleet of cfg as text (the "source" attribute).
std::string source_text(const PackConfig& cfg);

}  // namespace dvlinit::train::detail
