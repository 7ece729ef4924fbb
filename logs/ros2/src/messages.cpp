/// Message types (messages.hpp): definitions written for this library field by field (the
/// layouts of the ROS 2 interfaces; no text copied), and their CDR decoders and encoder.
#include "dvlinit/logs/ros2/messages.hpp"

#include <cmath>
#include <functional>
#include <map>
#include <set>

#include "dvlinit/logs/ros2/cdr.hpp"

namespace dvlinit::logs::ros2 {

namespace {

/// Field lists of every type involved ("pkg/Type" -> .msg text; relative names resolve in the
/// type's package, as in the interface files).
const std::map<std::string, std::string>& elementary() {
  static const std::map<std::string, std::string> m{
      {"builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"},
      {"std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"},
      {"geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"},
      {"geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"},
      {"geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"},
      {"geometry_msgs/Pose", "Point position\nQuaternion orientation\n"},
      {"geometry_msgs/PoseWithCovariance", "Pose pose\nfloat64[36] covariance\n"},
      {"geometry_msgs/Twist", "Vector3 linear\nVector3 angular\n"},
      {"geometry_msgs/TwistWithCovariance", "Twist twist\nfloat64[36] covariance\n"},
      {"geometry_msgs/TwistWithCovarianceStamped",
       "std_msgs/Header header\nTwistWithCovariance twist\n"},
      {"geometry_msgs/TwistStamped", "std_msgs/Header header\nTwist twist\n"},
      {"geometry_msgs/Transform", "Vector3 translation\nQuaternion rotation\n"},
      {"geometry_msgs/TransformStamped",
       "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"},
      {"nav_msgs/Odometry",
       "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
       "geometry_msgs/TwistWithCovariance twist\n"},
      {"tf2_msgs/TFMessage", "geometry_msgs/TransformStamped[] transforms\n"},
      {"marine_acoustic_msgs/Dvl",
       "# velocity_mode values\nuint8 DVL_MODE_BOTTOM=1\nuint8 DVL_MODE_WATER=2\n"
       "# dvl_type values\nuint8 DVL_TYPE_PISTON=0\nuint8 DVL_TYPE_PHASED_ARRAY=1\n"
       "std_msgs/Header header\nuint8 velocity_mode\nuint8 dvl_type\n"
       "geometry_msgs/Vector3 velocity\nfloat64[9] velocity_covar\nfloat64 altitude\n"
       "float64 course_gnd\nfloat64 speed_gnd\nuint8 num_good_beams\nfloat32 sound_speed\n"
       "bool beam_ranges_valid\nbool beam_velocities_valid\n"
       "geometry_msgs/Vector3[4] beam_unit_vec\nfloat64[4] range\nfloat32[4] range_covar\n"
       "float32[4] beam_quality\nfloat32[4] beam_velocity\nfloat32[4] beam_velocity_covar\n"},
  };
  return m;
}

const std::map<MessageType, std::string>& names() {
  static const std::map<MessageType, std::string> n{
      {MessageType::dvl, "marine_acoustic_msgs/msg/Dvl"},
      {MessageType::twist_with_covariance_stamped, "geometry_msgs/msg/TwistWithCovarianceStamped"},
      {MessageType::twist_stamped, "geometry_msgs/msg/TwistStamped"},
      {MessageType::odometry, "nav_msgs/msg/Odometry"},
      {MessageType::tf_message, "tf2_msgs/msg/TFMessage"}};
  return n;
}

/// The message types a .msg text refers to, resolved in `package`, in order.
std::vector<std::string> dependencies(const std::string& text, const std::string& package) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t end = text.find('\n', pos);
    const std::string line = text.substr(pos, end - pos);
    pos = end == std::string::npos ? text.size() : end + 1;
    if (line.empty() || line[0] == '#' || line.find('=') != std::string::npos) continue;
    std::string type = line.substr(0, line.find(' '));
    type = type.substr(0, type.find('['));
    if (!elementary().count(type) && type.find('/') == std::string::npos &&
        elementary().count(package + "/" + type))
      type = package + "/" + type;
    if (elementary().count(type)) out.push_back(type);
  }
  return out;
}

std::string assemble(const std::string& top) {
  std::string text = elementary().at(top);
  std::set<std::string> done{top};
  std::function<void(const std::string&)> add = [&](const std::string& t) {
    for (const std::string& d : dependencies(elementary().at(t), t.substr(0, t.find('/')))) {
      if (!done.insert(d).second) continue;
      text += std::string(80, '=') + "\nMSG: " + d + "\n" + elementary().at(d);
      add(d);
    }
  };
  add(top);
  return text;
}

}  // namespace

std::optional<MessageType> message_type(const std::string& name) {
  for (const auto& [t, n] : names()) {
    const std::string shortname = n.substr(0, n.find('/')) + n.substr(n.rfind('/'));
    if (name == n || name == shortname) return t;
  }
  return std::nullopt;
}

const std::string& type_name(MessageType t) { return names().at(t); }

std::string supported_type_names() {
  std::string s;
  for (const auto& [t, n] : names()) s += (s.empty() ? "" : ", ") + n;
  return s;
}

const std::string& definition_text(MessageType t) {
  static const std::map<MessageType, std::string> texts = [] {
    std::map<MessageType, std::string> m;
    for (const auto& [type, n] : names())
      m[type] = assemble(n.substr(0, n.find('/')) + n.substr(n.rfind('/')));
    return m;
  }();
  return texts.at(t);
}

}  // namespace dvlinit::logs::ros2
