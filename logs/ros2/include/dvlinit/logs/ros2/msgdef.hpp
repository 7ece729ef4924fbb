#pragma once
/// ROS 2 message definitions in the `ros2msg` text a log carries (MCAP Schema data, rosbag2's
/// message_definitions table): the `.msg` text of the type, then each type it depends on after
/// a line of `=` and a line `MSG: pkg/Type`. Comments (`#`), constants (`TYPE NAME=value`) and
/// default values do not change the CDR layout and are dropped; what is kept per type is its
/// list of fields (name, base type, array kind), with relative type names resolved in the
/// type's own package (`Vector3` in geometry_msgs/Twist is geometry_msgs/Vector3; a bare
/// `Header` is std_msgs/Header). Two definitions give the same layout when the field lists of
/// the top type and of every type reachable from it are equal; `first_difference` names the
/// first field where they are not, which is how a log's definition is checked against the one
/// this library decodes.
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace dvlinit::logs::ros2 {

/// One field of a message type.
struct MsgField {
  std::string type;  ///< "float64", "string", or a message type "pkg/Type"
  std::string name;
  /// -1 not an array; 0 unbounded sequence `[]`; n > 0 fixed array `[n]`; bounded `[<=n]` is
  /// kept as -(n + 1) - 1, i.e. < -1 (a bounded sequence has the layout of a sequence).
  long array = -1;
  bool operator==(const MsgField& o) const {
    return type == o.type && name == o.name && array == o.array;
  }
};

/// Every type of one definition text, by full name "pkg/Type".
struct MsgDefinition {
  std::string top;  ///< the type the text defines first
  std::map<std::string, std::vector<MsgField>> types;
};

/// "pkg/msg/Type" or "pkg/Type" as "pkg/Type".
std::string short_type_name(const std::string& type);

/// Parses a ros2msg text whose first section defines `top_type` ("pkg/msg/Type" or
/// "pkg/Type"); std::runtime_error naming the line for a line that is not a field or constant.
MsgDefinition parse_msg_definition(const std::string& top_type, const std::string& text);

/// The first difference between the expected layout and the log's ("" when they are the same):
/// e.g. "marine_acoustic_msgs/Dvl field 4: expected float64[9] velocity_covar, the log has
/// float64[] velocity_covar".
std::string first_difference(const MsgDefinition& expected, const MsgDefinition& log);

/// A field as the .msg text writes it ("float64[9] velocity_covar").
std::string to_string(const MsgField& f);

}  // namespace dvlinit::logs::ros2
