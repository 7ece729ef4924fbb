#pragma once
/// The ROS 2 message types dvlinit reads and writes, their definitions and their CDR layouts.
///
/// Data flow: a message's CDR bytes (cdr.hpp) are decoded by the layout of its type into plain
/// data: a VelocitySample for a velocity topic, StaticTransforms for /tf_static. The layouts
/// are the field lists of the definitions below (`definition_text`, the ros2msg text of the type
/// with its dependencies, which the MCAP writer also stores). Decoding reads every field through
/// the end, and a message with more than 7 bytes left after its last field is refused: a
/// message of another layout is an error, not a misread.
///
/// What each type gives (linear velocity in the message's own axes, [m/s]):
///   marine_acoustic_msgs/msg/Dvl: `velocity` in header.frame_id, `velocity_covar` as the
///     linear covariance unless its first element is negative (-1: "unknown"). Valid when the
///     velocity is finite, num_good_beams >= 3 and velocity_mode is not 2 (water track: not a
///     velocity over ground); an unknown covariance alone does not make it invalid.
///   geometry_msgs/msg/TwistWithCovarianceStamped: twist.twist.linear, the covariance's linear
///     3x3 block, twist.twist.angular. Invalid when the velocity is not finite or covariance[0]
///     < 0 (a driver's "no bottom lock", as dvlinit's ROS 1 reader reads it).
///   geometry_msgs/msg/TwistStamped: twist.linear and twist.angular; invalid when not finite.
///   nav_msgs/msg/Odometry: twist.twist.linear and .angular, in child_frame_id (REP-103), the
///     twist covariance's linear block (when covariance[0] >= 0); invalid when not finite.
///   tf2_msgs/msg/TFMessage: each transform (parent header.frame_id, child child_frame_id).
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/core/geometry.hpp"

namespace dvlinit::logs::ros2 {

enum class MessageType { dvl, twist_with_covariance_stamped, twist_stamped, odometry, tf_message };

/// One message of a velocity topic.
struct VelocitySample {
  double stamp_s = 0;             ///< header stamp [s since the epoch]
  std::int64_t stamp_ns = 0;      ///< the same, exact [ns]
  std::uint64_t log_time_ns = 0;  ///< when the recorder received it [ns]
  std::string frame_id;           ///< header.frame_id
  std::string child_frame_id;     ///< Odometry only: the frame of its twist
  Vec3 linear = Vec3::Zero();     ///< as in the message, in its own axes [m/s]
  std::optional<Mat3>
      linear_covariance;  ///< row-major from the message, when it has a known one [m^2/s^2]
  std::optional<Vec3>
      angular;  ///< angular twist (TwistStamped, TwistWithCovarianceStamped, Odometry) [rad/s]
  bool valid = false;  ///< by the rule of its type (see the file comment)
};

/// One transform of /tf_static: p_parent = rotation * p_child + translation_m.
struct StaticTransform {
  std::string parent, child;
  std::int64_t stamp_ns = 0;
  Vec3 translation_m = Vec3::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  ///< normalized
};

/// The type of a name ("pkg/msg/Type" or "pkg/Type"); nullopt for a type not listed here.
std::optional<MessageType> message_type(const std::string& name);
/// "pkg/msg/Type".
const std::string& type_name(MessageType t);
/// Every supported type name, for error messages ("a, b, c").
std::string supported_type_names();
/// The ros2msg text of the type and its dependencies (rosbag2's layout: the type's fields, then
/// each dependency after a line of 80 '=' and "MSG: pkg/Type").
const std::string& definition_text(MessageType t);

/// Decodes one velocity message (not tf_message); CdrError when the bytes do not hold the layout.
VelocitySample decode_velocity(MessageType t, const std::uint8_t* data, std::size_t size);
/// Decodes one tf2_msgs/msg/TFMessage; CdrError when the bytes do not hold the layout or a
/// rotation is not finite or zero.
std::vector<StaticTransform> decode_tf_message(const std::uint8_t* data, std::size_t size);

/// One geometry_msgs/msg/TwistWithCovarianceStamped to write: the linear part and its 3x3
/// covariance; the angular twist 0 with covariance 1e6 on the diagonal ("not measured").
struct TwistOut {
  std::int64_t stamp_ns = 0;
  std::string frame_id;
  Vec3 linear = Vec3::Zero();
  Mat3 linear_covariance = Mat3::Zero();
};
/// Its CDR bytes (little-endian).
std::vector<std::uint8_t> encode_twist_with_covariance(const TwistOut& m);

}  // namespace dvlinit::logs::ros2
