#pragma once
/// ROS 2 logs (MCAP, a rosbag2 SQLite .db3 file or a rosbag2 folder) as read_log reads them and
/// the corrected log back out as MCAP (read.hpp). Internal to dvlinit::logs: the storage and CDR
/// code is dvlinit::ros2's (logs/ros2), linked privately.
///
/// Axes: a geometry_msgs twist or an Odometry's twist is in the body frame's convention
/// (LogTopics::body_frame, FLU by REP-103); marine_acoustic_msgs/msg/Dvl documents its own axes
/// (x forward, z along the DVL's axis, pointing down: FRD-like), so it is taken as "frd" whatever
/// the body's. --dvl-frame overrides either (read.cpp).
#include <filesystem>

#include "dvlinit/core/output_set.hpp"
#include "dvlinit/logs/read.hpp"

namespace dvlinit::logs {

/// True for an MCAP or SQLite file (by magic bytes) or a folder holding metadata.yaml.
bool is_ros2_log(const std::filesystem::path& path);
/// The log's DVL, reference and (optional) body-rate topics; DataError naming the file and topic.
VehicleLog read_ros2_log(const std::filesystem::path& path, const LogTopics& topics);
/// The corrected log as MCAP (`format` "mcap": a file) or rosbag2 SQLite ("db3": the folder
/// `file`, its two files added to outputs): TwistWithCovarianceStamped on `topic`, in the body's
/// convention, the estimate (if any) as a metadata record or table.
void write_corrected_ros2(OutputSet& outputs, const std::filesystem::path& file,
                          const VehicleLog& log, const CorrectedLog& c, const std::string& topic,
                          const std::string& estimate_json, const std::string& format);

}  // namespace dvlinit::logs
