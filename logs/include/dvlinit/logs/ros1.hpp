#pragma once
/// ROS 1 bags in and out, through Debian's rosbag_storage (no ROS master, no catkin):
///   in: the DVL topic (geometry_msgs/TwistWithCovarianceStamped, TwistStamped or Vector3Stamped),
///       the reference topic (nav_msgs/Odometry: the twist in child_frame_id, its angular part as
///       the body rate; TwistWithCovarianceStamped; TwistStamped) and optionally an IMU topic
///       (sensor_msgs/Imu: the body rate), each at its header stamps. The body frame is REP-103
///       (base_link, forward-left-up) unless told frd; the DVL's axes follow the same convention
///       (ROS frames are all FLU). A DVL message is invalid when a velocity is NaN or, with a
///       covariance, when its first element is negative (a driver's "no bottom lock").
///   out: the corrected DVL velocity as TwistWithCovarianceStamped in the body frame (frame id
///       the reference's child_frame_id), one message per corrected DVL message at its stamp; the
///       linear covariance from the estimate's uncertainty and the input's own covariance, the
///       angular part 1e6 on the diagonal (not measured).
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "dvlinit/core/output_set.hpp"
#include "dvlinit/logs/read.hpp"

namespace dvlinit::logs {

/// The topics and types of a bag, sorted by topic; throws DataError naming the file when it
/// cannot be read (not a bag, truncated).
std::vector<std::pair<std::string, std::string>> bag_topics(const std::filesystem::path& file);

/// Reads a bag into a log (streams in FRD); every failure is a DataError naming the file and
/// topic: a missing topic (listing the bag's topics and types), a wrong message type, an empty or
/// truncated bag, time going backwards.
VehicleLog read_bag(const std::filesystem::path& file, const LogTopics& topics);

/// Adds `target` (a bag) to outputs: the corrected log on `topic` in frame `frame_id`, velocities
/// and covariances turned into `frame` (the input's convention).
void write_corrected_bag(OutputSet& outputs, const std::filesystem::path& target,
                         const std::string& topic, const std::string& frame_id,
                         const CorrectedLog& corrected, BodyFrame frame);

}  // namespace dvlinit::logs
