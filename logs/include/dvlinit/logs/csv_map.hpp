#pragma once
/// Logs of other vehicles as CSV, read through a column map (TOML), so that no conversion script
/// is needed. A map names, per stream, the file (optional: the log itself), the time column and its
/// unit, the three velocity columns, the axes' convention and optionally a validity column:
///
///     [dvl]                            # the DVL's velocity in its own axes
///     time = "%time"                   # column of the stamps
///     time_unit = "ns"                 # s | ms | us | ns
///     velocity = ["vx", "vy", "vz"]
///     frame = "flu"                    # frd | flu (ROS frames are flu, REP-103)
///     valid = "valid"                  # optional: non-zero marks a valid sample
///     [reference]                      # the vehicle's velocity in its body frame
///     file = "{dir}/{stem}_odom.csv"   # optional: {dir} and {stem} of the log given
///     time = "%time"
///     time_unit = "ns"
///     velocity = ["field.twist.twist.linear.x", "field.twist.twist.linear.y",
///     "field.twist.twist.linear.z"] frame = "flu"                    # the body frame's
///     convention; outputs are given in it [angular_rate]                   # optional: body rates,
///     for --install's lever arm time = ...; time_unit = ...; rate = [...]; unit = "rad/s" |
///     "deg/s"
///
/// Rows where a stream's cells are empty carry no sample of it (merged logs); every stream is read
/// at its own stamps and goes through the resampling of streams.hpp. configs/csv_map_rostopic.toml
/// is the map of `rostopic echo -b BAG -p TOPIC` exports of a DVL twist and a nav_msgs/Odometry.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/logs/vehicle_log.hpp"

namespace dvlinit::logs {

/// One stream of a map.
struct CsvStreamMap {
  std::string file;                  ///< "" : the log given; may hold {dir} and {stem}
  std::string time;                  ///< time column
  double time_scale = 1.0;           ///< seconds per unit of the time column
  std::vector<std::string> columns;  ///< the three value columns
  BodyFrame frame = BodyFrame::frd;  ///< convention of the axes
  std::string valid;                 ///< validity column ("" : every sample with values is valid)
  double value_scale = 1.0;          ///< to SI units (angular rates in deg/s: pi / 180)
};

struct CsvMap {
  std::string file;  ///< where it was read from
  CsvStreamMap dvl, reference;
  std::optional<CsvStreamMap> angular_rate;
  /// Reads a map; throws ConfigError naming the file, table, key and line.
  static CsvMap load(const std::filesystem::path& file);
};

/// Reads a CSV log through a map: the DVL from `log_file` (or dvl.file), the reference and the
/// rates from theirs; FLU streams turned to FRD (streams.hpp). Throws DataError naming the file,
/// line and column.
VehicleLog read_mapped_log(const std::filesystem::path& log_file, const CsvMap& map);

}  // namespace dvlinit::logs
