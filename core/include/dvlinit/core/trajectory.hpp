#pragma once
/// One recorded or simulated trajectory in the A-KIT layout (PROTOCOL section 2):
/// TrajectoryN/DVL_trajectoryN.csv and TrajectoryN/GT_trajectoryN.csv on the same
/// time stamps at a fixed rate. Reading validates everything and builds the GT
/// body velocity v_b_gt = (C_b^n)^T v_n_gt; writing is atomic per file.
#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "dvlinit/core/geometry.hpp"

namespace dvlinit {

/// Samples x 3, one row per time stamp.
using Series3 = Eigen::Matrix<double, Eigen::Dynamic, 3>;

struct Trajectory {
  int id = 0;                  ///< trajectory number N of TrajectoryN
  std::string source;          ///< folder it was read from (for messages)
  double rate_hz = 0.0;        ///< sample rate [Hz], from the mean time step
  std::vector<double> time_s;  ///< time stamps [s], strictly increasing
  Series3 pos_llh;             ///< longitude [rad], latitude [rad], altitude [m]
  Series3 v_n_gt;              ///< GT velocity in NED [m/s]
  Series3 rpy_rad;             ///< GT attitude [roll, pitch, yaw] of C_b^n [rad]
  Series3 v_b_gt;              ///< GT body velocity (C_b^n)^T v_n_gt [m/s]
  Series3 v_b_dvl;             ///< recorded DVL velocity, body frame [m/s]

  std::size_t size() const { return time_s.size(); }
  /// Copy of samples [start, start + count).
  Trajectory slice(std::size_t start, std::size_t count) const;
  /// Recomputes v_b_gt from v_n_gt and rpy_rad.
  void update_body_velocity();
};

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
class OutputSet;

/// Writes TrajectoryN (both files) into data_dir, each file atomically; with
/// `set`, adds both files to it instead (published by the set's commit()).
void write_akit(const std::filesystem::path& data_dir, const Trajectory& traj,
                OutputSet* set = nullptr);
/// Trajectory ids present in a data folder (TrajectoryN subfolders), sorted.
std::vector<int> list_trajectories(const std::filesystem::path& data_dir);

/// Checks that a time column is strictly increasing at a regular rate; returns
/// the rate [Hz]. Throws DataError naming file and line.
double check_regular_time(const std::vector<double>& time_s, const std::string& file,
                          double rate_tolerance, long first_data_line = 2);

}  // namespace dvlinit
