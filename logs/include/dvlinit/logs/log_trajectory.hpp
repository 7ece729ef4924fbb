#pragma once
/// Any log as a trajectory: the form of the tools that evaluate, pack and noise (dvl_pack,
/// dvl_align_eval, dvl_noise, dvl_benchmark, dvl_calibrate_install work on Trajectory, one regular
/// grid with the truth beside the DVL). An A-KIT folder is read as it is (read_akit, with its GT
/// attitude). Any other log read_log reads becomes one:
///   - the grid: the log's own samples when it is regular at that rate, else the longest span of
///     valid DVL samples that the reference covers, resampled at rate_hz as a calibration window
///     is (streams.hpp);
///   - v_b_gt: the log's reference (body frame, FRD), which stands for the truth: a log's
///     reference is the best velocity it has (an INS, a DVL-free navigation solution);
///   - v_b_dvl: the DVL in its own frame (FRD), as read (--dvl-frame);
///   - the attitude: integrated from the log's body rate (odometry's angular twist or --imu-topic)
///     from a level, north-facing start: an attitude of a frame of its own, not of NED, whose body
///     rates (body_rates) are the log's; v_n_gt is v_b_gt turned by it and pos_llh is 0. Without a
///     body rate the attitude is constant and has_body_rates is false: what needs the rates (the
///     lever arm of the installation terms) refuses such a log.
#include <string>
#include <vector>

#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/read.hpp"

namespace dvlinit::logs {

/// The number of the i-th log (i = 1, 2, ...) a tool reads as a trajectory: kLogTrajectoryIdOffset
/// + i, above every A-KIT id and every simulated fleet vehicle (1000 + v).
inline constexpr int kLogTrajectoryIdOffset = 2000;

struct LogTrajectory {
  Trajectory trajectory;
  bool has_body_rates = false;  ///< the attitude is the log's (A-KIT GT, or integrated rates)
  std::string format;           ///< VehicleLog::format ("akit", "bag", "mcap", ...)
  std::string sensor;           ///< the sensor profile the log names ("" none)
  std::string description;      ///< which samples: "the log's own 400 samples", "span 2 of 3 ..."
};

/// N of a spec naming a folder TrajectoryN (the A-KIT layout), else 0: the number such a log
/// keeps as a trajectory, the same as the id N of its data folder (the noise of a trajectory is
/// seeded by its number).
int trajectory_folder_id(const std::string& spec);

/// A log as a trajectory numbered `id` (rate_hz 0: the log's own rate, or its DVL's median rate);
/// DataError naming the log when it has no reference or no span the reference covers.
LogTrajectory log_as_trajectory(const VehicleLog& log, int id, double rate_hz = 0.0);

/// read_log(spec) as a trajectory numbered `id`: an A-KIT TrajectoryN folder (or an id with
/// options.data_dir) read by read_akit with its GT attitude, any other log by log_as_trajectory.
LogTrajectory read_log_trajectory(const std::string& spec, const LogOptions& options, int id,
                                  double rate_hz = 0.0);

}  // namespace dvlinit::logs
