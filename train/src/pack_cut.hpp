#pragma once
/// Cutting a pack's windows: how many each trajectory gives (the file's layout) and the noised,
/// aligned windows of one (trajectory, ETC draw) with their targets. No HDF5 here. Private to
/// the pack library.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/noise/etc.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/train/pack_writer.hpp"

namespace dvlinit::train::detail {

/// The shape of a pack: W, the stride, and the windows and draws of every trajectory.
struct Layout {
  int window = 0, stride = 0;
  double rate_hz = 0.0;
  std::vector<std::size_t> windows_per_traj;  ///< per trajectory (not per draw)
  std::vector<int> draws_per_traj;            ///< ETC draws of each trajectory
  std::size_t n_windows = 0;
};

/// The layout of cfg over the trajectories read (one sample rate). Throws DataError for
/// another rate, ConfigError when nothing would be packed or too much for one file.
Layout plan(const PackConfig& cfg, const std::vector<Trajectory>& trajs);

/// The windows of one (trajectory, ETC draw), row-major as the datasets of the file.
struct DrawWindows {
  std::size_t n = 0;
  std::vector<float> inputs;                       ///< n * 6 * W
  std::vector<float> euler, scale, bias, perturb;  ///< n * 3, n * 3, n * 4, n * 3
  std::vector<std::int32_t> trajectory, etc_index, start_index;
};

/// The noised windows of draw j of a trajectory (global draw index d) and their targets
/// (PROTOCOL section 6). For DCNet the DVL channels are aligned by `align_model` per window, or
/// else by the truth perturbed by a seeded rotation, as ResAlignNet would leave them.
DrawWindows draw_windows(const PackConfig& cfg, noise::BaseVelocity base,
                         const AlignModel& align_model, const Trajectory& traj,
                         const noise::Etc& etc, std::size_t d, int j, std::size_t n_win,
                         const Layout& l);

}  // namespace dvlinit::train::detail
