#pragma once
/// The A-KIT layout (PROTOCOL section 2, ../shared/data/akit/README.md): a data folder of
/// TrajectoryN/ folders, each with DVL_trajectoryN.csv and GT_trajectoryN.csv on the same time
/// stamps at a fixed rate. Reading validates everything (header, numbers, regular time, matching
/// stamps) and builds the GT body velocity; writing is atomic per file. The simulator and
/// dvl_noise write the same layout, so every tool takes either.
#include <filesystem>
#include <string>
#include <vector>

#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/trajectory.hpp"

namespace dvlinit::logs {

/// Validation settings of the reader.
struct ReadOptions {
  /// Allowed deviation of each time step from the mean step, as a fraction of it.
  double rate_tolerance = 0.01;
  /// Allowed difference between DVL and GT time stamps [s].
  double stamp_tolerance_s = 1e-6;
  /// Minimum number of samples.
  std::size_t min_samples = 2;
};

/// Column names of the A-KIT files, exactly as published.
const std::vector<std::string>& akit_dvl_header();
const std::vector<std::string>& akit_gt_header();

/// Path of TrajectoryN inside a data folder.
std::filesystem::path trajectory_dir(const std::filesystem::path& data_dir, int id);

/// Reads and validates TrajectoryN from an A-KIT data folder; throws DataError.
Trajectory read_akit(const std::filesystem::path& data_dir, int id, const ReadOptions& opt = {});

/// Writes TrajectoryN (both files) into data_dir, each file atomically; with
/// `set`, adds both files to it instead (published by the set's commit()).
void write_akit(const std::filesystem::path& data_dir, const Trajectory& traj,
                OutputSet* set = nullptr);
/// Trajectory ids present in a data folder (TrajectoryN subfolders), sorted.
std::vector<int> list_trajectories(const std::filesystem::path& data_dir);

/// The sensor profile a data folder names for its trajectory `id`: the "sensor" key of
/// TrajectoryN/SIM_trajectoryN.json (dvl_simulate), else the first line of DATA/SENSOR (a profile
/// name, or a file relative to DATA); "" when it names none.
std::string named_sensor(const std::filesystem::path& data_dir, int id);

/// Checks that a time column is strictly increasing at a regular rate; returns
/// the rate [Hz]. Throws DataError naming file and line.
double check_regular_time(const std::vector<double>& time_s, const std::string& file,
                          double rate_tolerance, long first_data_line = 2);

}  // namespace dvlinit::logs
