#pragma once
/// ROS 2 outputs of dvlinit: corrected DVL velocities as geometry_msgs/msg/
/// TwistWithCovarianceStamped, one message per input sample at the stamp given (log time =
/// header stamp), with the estimate (a JSON string from the caller) beside them.
///
/// MCAP (write_mcap): profile ros2, the schema as ros2msg with the full definition text
/// (dependencies included, messages.hpp), message encoding cdr, zstd chunks with Message Index
/// records, a Metadata record named "dvlinit_estimate" whose key "estimate" holds the JSON, and
/// the summary (mcap_writer.hpp). The stream version writes to any std::ostream (an OutputSet's
/// writer); the path version is atomic (core/atomic_file.hpp).
/// rosbag2 SQLite (write_db3): a rosbag2 folder (metadata.yaml + <name>_0.db3 in the layout of
/// rosbag2's schema version 4: tables schema, metadata, topics, message_definitions, messages),
/// the estimate in a table of its own, dvlinit_metadata(name, value), row "dvlinit_estimate"
/// (rosbag2 ignores tables it does not know, and its own metadata table holds the bag's YAML).
/// Assembled in a hidden temporary folder beside the target and renamed into place: a failure
/// leaves nothing behind, an existing target is replaced whole.
#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include "dvlinit/logs/ros2/messages.hpp"

namespace dvlinit::logs::ros2 {

/// What to write.
struct TwistLog {
  std::string topic = "/dvl/twist_corrected";
  std::vector<TwistOut> messages;  ///< stamp, frame id, linear velocity and its covariance
  std::string estimate_json;       ///< stored verbatim
};

/// An MCAP file to a stream.
void write_mcap(std::ostream& out, const TwistLog& log);
/// An MCAP file, atomically; std::runtime_error naming the target on failure.
void write_mcap(const std::filesystem::path& target, const TwistLog& log);
/// A rosbag2 SQLite folder, atomically; std::runtime_error naming the target on failure.
void write_db3(const std::filesystem::path& folder, const TwistLog& log);

}  // namespace dvlinit::logs::ros2
