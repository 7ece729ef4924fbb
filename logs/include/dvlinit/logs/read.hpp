#pragma once
/// Every log format dvlinit reads, through one reader, into a VehicleLog (vehicle_log.hpp):
///   - a trajectory folder in the A-KIT layout (TrajectoryN/ with DVL_ and GT_ files; the DVL
///     columns are the DVL-frame measurement, the reference is REF_trajectoryN.csv when dvl_noise
///     wrote one, else the GT body velocity; the body rates from the GT attitude), or its id
///     inside a data folder (akit.hpp);
///   - a CSV log with the header `time,dvl_x,dvl_y,dvl_z` and optionally `ref_x,ref_y,ref_z`
///     (FRD, at a regular rate);
///   - any CSV through a column map (csv_map.hpp: time column and unit, velocity columns,
///     frames, validity, a separate reference file), its streams at their own stamps;
///   - a ROS 1 bag (ros1.hpp), when the build has ROS 1 support;
///   - a ROS 2 log: an MCAP file, a rosbag2 .db3 file or a rosbag2 folder (metadata.yaml),
///     recognized by their magic bytes, not their names (logs/ros2).
/// Where options.topics.dvl_frame is given, the DVL stream is turned from the axes the reader
/// took to those (VehicleLog::dvl_axes says which were used).
/// And the corrected log back out, in the input's own form and axes convention.
#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include "dvlinit/core/output_set.hpp"
#include "dvlinit/logs/vehicle_log.hpp"

namespace dvlinit::logs {

/// Which topics of a ROS log hold what.
struct LogTopics {
  std::string dvl = "/dvl/twist";         ///< the DVL's velocity
  std::string reference = "/nav/odom";    ///< the vehicle's velocity (odometry or twist)
  std::string imu;                        ///< optional body rate ("": odometry's angular twist)
  BodyFrame body_frame = BodyFrame::flu;  ///< the log's body-frame convention
  /// The DVL's axes (--dvl-frame: frd, flu or "phi,theta,psi" [deg], frames.hpp): "" takes them
  /// from the log (the message type where it documents them, else the body's convention for a
  /// ROS twist, FRD for the A-KIT layout and a plain CSV, the column map's `frame`).
  std::string dvl_frame;
};

/// Where and how logs are read.
struct LogOptions {
  std::filesystem::path data_dir;  ///< the folder of trajectory ids
  std::filesystem::path csv_map;   ///< column map (TOML) for CSV logs; empty: the plain CSV layout
  LogTopics topics;                ///< ROS logs
};

/// True for a spec naming a ROS 1 bag (".bag").
bool is_bag(const std::string& spec);

/// Reads a log spec: a TrajectoryN folder, an id (with data_dir), a CSV file or a ROS 1 bag.
/// Throws DataError naming the file, line and column (or topic).
VehicleLog read_log(const std::string& spec, const LogOptions& options = {});

/// Header of the plain CSV log form.
const std::vector<std::string>& csv_log_header(bool with_reference);

/// How a corrected log is written (--output-format, --corrected-topic).
struct CorrectedOptions {
  /// "auto" follows the input (a ROS 1 bag: bag, MCAP: mcap, rosbag2 SQLite: db3, else csv), or
  /// one of csv, bag, mcap, db3.
  std::string format = "auto";
  std::string topic;          ///< ROS outputs: "" gives "<dvl topic>_corrected"
  std::string estimate_json;  ///< ROS 2 outputs store it (MCAP metadata, a db3 table); "" none
};

/// The formats --output-format takes.
const std::vector<std::string>& corrected_formats();
/// The format a log's corrected form is written in; ConfigError naming --output-format and the
/// formats for another name.
std::string corrected_format(const VehicleLog& log, const std::string& format);
/// Where the corrected form of a log goes in `dir`: <name>_corrected.csv, .bag, .mcap, or a
/// rosbag2 folder <name>_corrected/ (metadata.yaml and <name>_corrected_0.db3) for db3.
std::filesystem::path corrected_log_path(const std::filesystem::path& dir, const VehicleLog& log,
                                         const std::string& format = "auto");
/// Adds the corrected log to outputs, in the body frame's convention of the input, at `file`
/// (corrected_log_path): CSV `time,v_x,v_y,v_z`; a bag (ros1.hpp's write_corrected_bag) or ROS 2
/// log of TwistWithCovarianceStamped, one per corrected DVL sample with its stamp and covariance,
/// frame id the body's ("base_link" when the input names none).
void write_corrected_log(OutputSet& outputs, const std::filesystem::path& file,
                         const VehicleLog& log, const CorrectedLog& corrected,
                         const CorrectedOptions& options = {});

/// Writes `time,v_x,v_y,v_z` (body frame).
void write_corrected_csv(std::ostream& out, const std::vector<double>& time_s, const Series3& v_b);

}  // namespace dvlinit::logs
