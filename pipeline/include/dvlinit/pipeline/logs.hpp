#pragma once
/// Vehicle logs as dvl_infer takes them, each read into asynchronous streams (streams.hpp):
///   - a trajectory folder in the A-KIT layout (TrajectoryN/ with DVL_ and GT_ files; the DVL
///     columns are the DVL-frame measurement, the reference is REF_trajectoryN.csv when dvl_noise
///     wrote one, else the GT body velocity; the body rates from the GT attitude), or its id
///     inside a data folder;
///   - a CSV log with the header `time,dvl_x,dvl_y,dvl_z` and optionally `ref_x,ref_y,ref_z`
///     (FRD, at a regular rate);
///   - any CSV through a column map (csv_map.hpp: time column and unit, velocity columns,
///     frames, validity, a separate reference file), its streams at their own stamps;
///   - a ROS 1 bag (bags.hpp, its own library).
/// A-KIT folders and the plain CSV log are `regular`: the DVL and the reference share their
/// stamps at one rate, and the calibration window is cut from them sample for sample.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/pipeline/correction.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/streams.hpp"

namespace dvlinit::pipeline {

struct VehicleLog {
  std::string name;             ///< for output file names: "Trajectory7", "log1", ...
  std::string source;           ///< file or folder it came from
  std::string format;           ///< "akit", "csv", "csv-map", "bag"
  Stream dvl;                   ///< DVL velocity, DVL frame (FRD convention) [m/s]
  std::optional<Stream> ref;    ///< reference velocity, body frame (FRD) [m/s]
  std::optional<Stream> omega;  ///< body angular rate (FRD) [rad/s]
  std::vector<Mat3>
      dvl_covariance;  ///< per DVL sample, the input's own covariance (FRD); empty if none
  BodyFrame body_frame = BodyFrame::frd;    ///< the input's convention: outputs are given in it
  std::string body_frame_id, dvl_frame_id;  ///< frame ids of the input (ROS), "" when it has none
  std::string dvl_topic;                    ///< the DVL's topic (bags)
  bool regular = false;  ///< DVL and reference on the same stamps at one rate (the A-KIT layout,
                         ///< the plain CSV)
  double rate_hz = 0.0;  ///< that rate, or the DVL's median rate
  std::size_t size() const { return dvl.size(); }
};

/// Where and how logs are read.
struct LogOptions {
  std::filesystem::path data_dir;  ///< the folder of trajectory ids
  std::filesystem::path csv_map;   ///< column map (TOML) for CSV logs; empty: the plain CSV layout
};

/// Reads a log spec that is not a bag: a TrajectoryN folder, an id (with data_dir), or a CSV file.
/// Throws DataError naming the file, line and column.
VehicleLog read_log(const std::string& spec, const LogOptions& options = {});

/// The log with its DVL moved by an installation's time offset (the DVL reports v(t + dt)):
/// a regular log's samples shifted on its grid (shift_series), a stream's stamps moved by +dt.
VehicleLog with_time_offset(const VehicleLog& log, double dt_s);

/// The calibration window of a log at rate_hz. A regular log whose rate is within 1 % of it
/// gives its own samples from start_s (window_samples, as the benchmark cuts them); any other
/// (irregular stamps, another rate, dropouts) goes through calibration_window of streams.hpp.
/// Throws DataError naming the log when it has no reference or no such window.
StreamWindow log_calibration_window(const VehicleLog& log, double rate_hz, double start_s,
                                    double window_s, const ResampleOptions& options = {});

/// The corrected body velocity (FRD) at every valid DVL sample of a log, at its stamp, with its
/// covariance (corrected_velocity_covariance of uncertainty.hpp, with the input's own covariance).
/// With installation terms: the DVL at t - dt (the regular log: shift_series; streams: linear
/// interpolation inside its span), then the lever arm removed with the body rate at t; a sample
/// whose t - dt or rate falls in a gap is skipped and counted.
struct CorrectedLog {
  std::vector<double> time_s;       ///< stamps of the corrected samples
  Series3 v_b;                      ///< corrected velocity, body frame FRD [m/s]
  std::vector<Mat3> covariance;     ///< of each [m^2/s^2]
  std::vector<std::size_t> sample;  ///< index of the DVL sample each comes from
  std::size_t skipped = 0;          ///< valid samples that could not be corrected
  std::size_t invalid = 0;          ///< samples flagged invalid in the input
};
CorrectedLog correct_log(const VehicleLog& log, const Correction& correction,
                         const InstallTerms* install);

/// Header of the plain CSV log form.
const std::vector<std::string>& csv_log_header(bool with_reference);

/// Writes `time,v_x,v_y,v_z` (body frame).
void write_corrected_csv(std::ostream& out, const std::vector<double>& time_s, const Series3& v_b);

}  // namespace dvlinit::pipeline
