/// Bag I/O (ros1.hpp). Reading: every connection of the bag listed, the wanted topics checked
/// (present, of a known type), then one pass over their messages into streams (header stamps,
/// FLU turned to FRD), then the streams checked (stamps non-decreasing, values finite).
/// Writing: a bag in a temporary folder, then its bytes through the caller's OutputSet, so that it
/// is published with the run's other outputs or not at all.
#include "dvlinit/logs/ros1.hpp"

#include <geometry_msgs/TwistStamped.h>
#include <geometry_msgs/TwistWithCovarianceStamped.h>
#include <geometry_msgs/Vector3Stamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Imu.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "dvlinit/core/errors.hpp"
#include "tf_chain.hpp"

namespace dvlinit::logs {

namespace {

constexpr const char* kTwistCov = "geometry_msgs/TwistWithCovarianceStamped";
constexpr const char* kTwist = "geometry_msgs/TwistStamped";
constexpr const char* kVector3 = "geometry_msgs/Vector3Stamped";
constexpr const char* kOdometry = "nav_msgs/Odometry";
constexpr const char* kImu = "sensor_msgs/Imu";
constexpr const char* kTf = "tf2_msgs/TFMessage";
constexpr const char* kTfStatic = "/tf_static";

/// Samples of one topic as they are read.
struct Samples {
  std::vector<double> t;
  std::vector<Vec3> v;
  std::vector<char> valid;
  std::vector<Mat3> covariance;  ///< when the message type has one
  std::string frame_id;          ///< of the first message (header.frame_id or child_frame_id)
  std::vector<Vec3> angular;     ///< odometry's angular twist
};

Vec3 vec(const geometry_msgs::Vector3& v) { return Vec3(v.x, v.y, v.z); }

Mat3 linear_block(const boost::array<double, 36>& c) {
  Mat3 m;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) m(r, k) = c[static_cast<std::size_t>(6 * r + k)];
  return m;
}

std::string listing(const std::map<std::string, std::string>& types) {
  std::string s;
  for (const auto& [topic, type] : types) s += (s.empty() ? "" : ", ") + topic + " (" + type + ")";
  return s.empty() ? std::string("no topics") : s;
}

/// The type of a wanted topic; DataError naming the file and topic otherwise.
std::string type_of(const std::string& file, const std::map<std::string, std::string>& types,
                    const std::string& topic, const std::vector<std::string>& allowed,
                    const std::string& role) {
  const auto it = types.find(topic);
  std::string want;
  for (const auto& a : allowed) want += (want.empty() ? "" : ", ") + a;
  if (it == types.end())
    throw DataError(file, 0, 0,
                    role + " topic " + topic + ": not in the bag (expected " + want +
                        "); the bag has " + listing(types));
  if (std::find(allowed.begin(), allowed.end(), it->second) == allowed.end())
    throw DataError(file, 0, 0,
                    role + " topic " + topic + ": expected " + want + ", found " + it->second);
  return it->second;
}

std::map<std::string, std::string> connection_types(rosbag::Bag& bag) {
  std::map<std::string, std::string> types;
  rosbag::View all(bag);
  for (const rosbag::ConnectionInfo* c : all.getConnections()) types[c->topic] = c->datatype;
  return types;
}

/// Opens a bag for reading; every failure names the file.
void open_bag(rosbag::Bag& bag, const std::filesystem::path& file) {
  if (!std::filesystem::exists(file))
    throw DataError(file.string(), 0, 0, "expected a ROS 1 bag, none exists");
  try {
    bag.open(file.string(), rosbag::bagmode::Read);
  } catch (const std::exception& e) {
    throw DataError(
        file.string(), 0, 0,
        std::string("cannot read the ROS 1 bag (not a bag, or truncated?): ") + e.what());
  }
}

/// Appends one DVL message (TwistWithCovarianceStamped, TwistStamped or Vector3Stamped); a
/// negative first covariance element or a non-finite velocity marks the sample invalid.
void add_dvl(const rosbag::MessageInstance& m, Samples& dvl, const std::string& file,
             const std::string& type) {
  Vec3 v;
  bool valid = true;
  double t = 0;
  std::string frame;
  if (auto a = m.instantiate<geometry_msgs::TwistWithCovarianceStamped>()) {
    v = vec(a->twist.twist.linear), t = a->header.stamp.toSec(), frame = a->header.frame_id;
    dvl.covariance.push_back(linear_block(a->twist.covariance));
    valid = !(a->twist.covariance[0] < 0);
  } else if (auto b = m.instantiate<geometry_msgs::TwistStamped>()) {
    v = vec(b->twist.linear), t = b->header.stamp.toSec(), frame = b->header.frame_id;
  } else if (auto c = m.instantiate<geometry_msgs::Vector3Stamped>()) {
    v = vec(c->vector), t = c->header.stamp.toSec(), frame = c->header.frame_id;
  } else {
    throw DataError(file, 0, 0, "DVL topic " + m.getTopic() + ": a message is not a " + type);
  }
  if (dvl.t.empty()) dvl.frame_id = frame;
  dvl.t.push_back(t);
  dvl.valid.push_back(valid && v.allFinite() ? 1 : 0);
  dvl.v.push_back(v.allFinite() ? v : Vec3::Zero());
}

/// Appends one reference message (Odometry, TwistWithCovarianceStamped or TwistStamped): the
/// linear and the angular twist, the body frame from the first message.
void add_reference(const rosbag::MessageInstance& m, Samples& ref, const std::string& file,
                   const std::string& type) {
  auto add = [&ref](const std::string& frame, double t, const geometry_msgs::Twist& twist) {
    if (ref.t.empty()) ref.frame_id = frame;
    ref.t.push_back(t);
    ref.v.push_back(vec(twist.linear));
    ref.angular.push_back(vec(twist.angular));
    ref.valid.push_back(ref.v.back().allFinite() ? 1 : 0);
  };
  if (auto o = m.instantiate<nav_msgs::Odometry>())
    add(o->child_frame_id, o->header.stamp.toSec(), o->twist.twist);
  else if (auto a = m.instantiate<geometry_msgs::TwistWithCovarianceStamped>())
    add(a->header.frame_id, a->header.stamp.toSec(), a->twist.twist);
  else if (auto b = m.instantiate<geometry_msgs::TwistStamped>())
    add(b->header.frame_id, b->header.stamp.toSec(), b->twist);
  else
    throw DataError(file, 0, 0, "reference topic " + m.getTopic() + ": a message is not a " + type);
}

/// Every transform of the bag's /tf_static (tf2_msgs/TFMessage), as ROS 2 logs give them; none
/// when the bag has no such topic. A /tf_static of another type is named in a DataError.
std::vector<ros2::StaticTransform> static_transforms(
    rosbag::Bag& bag, const std::string& file, const std::map<std::string, std::string>& types) {
  std::vector<ros2::StaticTransform> out;
  if (types.find(kTfStatic) == types.end()) return out;
  type_of(file, types, kTfStatic, {kTf}, "static transform");
  for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery(kTfStatic))) {
    const auto msg = m.instantiate<tf2_msgs::TFMessage>();
    if (!msg) throw DataError(file, 0, 0, std::string(kTfStatic) + ": a message is not a " + kTf);
    for (const auto& x : msg->transforms) {
      ros2::StaticTransform t;
      t.parent = x.header.frame_id;
      t.child = x.child_frame_id;
      t.stamp_ns = static_cast<std::int64_t>(x.header.stamp.toNSec());
      t.translation_m = vec(x.transform.translation);
      const auto& q = x.transform.rotation;
      t.rotation = Eigen::Quaterniond(q.w, q.x, q.y, q.z);
      if (!(t.rotation.norm() > 0) || !t.translation_m.allFinite())
        throw DataError(file, 0, 0,
                        std::string(kTfStatic) + ": the transform " + t.parent + " -> " + t.child +
                            ": expected a finite translation and a non-zero quaternion");
      t.rotation.normalize();
      out.push_back(t);
    }
  }
  return out;
}

Stream to_stream(const std::string& source, const Samples& s, const Mat3& P) {
  Stream out;
  out.source = source;
  out.t_s = s.t;
  out.v.resize(static_cast<Eigen::Index>(s.v.size()), 3);
  for (std::size_t i = 0; i < s.v.size(); ++i)
    out.v.row(static_cast<Eigen::Index>(i)) = (P * s.v[i]).transpose();
  out.valid = s.valid;
  check_stream(out);
  return out;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> bag_topics(const std::filesystem::path& file) {
  rosbag::Bag bag;
  open_bag(bag, file);
  const auto types = connection_types(bag);
  return {types.begin(), types.end()};
}

VehicleLog read_bag(const std::filesystem::path& path, const LogTopics& topics) {
  const std::string file = path.string();
  rosbag::Bag bag;
  open_bag(bag, path);
  const auto types = connection_types(bag);
  if (types.empty())
    throw DataError(file, 0, 0, "expected a bag with messages, found an empty bag");
  const std::string dvl_type =
      type_of(file, types, topics.dvl, {kTwistCov, kTwist, kVector3}, "DVL");
  const std::string ref_type =
      type_of(file, types, topics.reference, {kOdometry, kTwistCov, kTwist}, "reference");
  if (!topics.imu.empty()) type_of(file, types, topics.imu, {kImu}, "IMU");

  Samples dvl, ref, imu;
  try {
    // One view per topic: a view over several topics visits them in time order, which jumps
    // between chunks whenever the topics were written apart (one chunk is cached), and reads
    // each chunk again on each jump (a 1-hour bag written topic by topic: 2.7 s against 0.x s).
    for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery(topics.dvl)))
      add_dvl(m, dvl, file, dvl_type);
    for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery(topics.reference)))
      add_reference(m, ref, file, ref_type);
    if (!topics.imu.empty())
      for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery(topics.imu)))
        if (auto i = m.instantiate<sensor_msgs::Imu>()) {
          imu.t.push_back(i->header.stamp.toSec());
          imu.v.push_back(vec(i->angular_velocity));
          imu.valid.push_back(imu.v.back().allFinite() ? 1 : 0);
        }
  } catch (const DataError&) {
    throw;
  } catch (const std::exception& e) {
    throw DataError(file, 0, 0,
                    std::string("cannot read the messages of the bag (truncated?): ") + e.what());
  }
  if (dvl.t.empty())
    throw DataError(file, 0, 0, "DVL topic " + topics.dvl + ": expected messages, found none");
  if (ref.t.empty())
    throw DataError(file, 0, 0,
                    "reference topic " + topics.reference + ": expected messages, found none");

  const Mat3 P = to_frd(topics.body_frame);
  VehicleLog log;
  log.name = path.stem().string();
  log.source = file;
  log.format = "bag";
  log.body_frame = topics.body_frame;
  log.dvl_axes = body_frame_name(topics.body_frame);
  log.dvl_axes_assumed = true;  // no ROS 1 type of a DVL topic documents its axes
  log.dvl = to_stream(file + ":" + topics.dvl, dvl, P);
  log.ref = to_stream(file + ":" + topics.reference, ref, P);
  for (const Mat3& c : dvl.covariance) log.dvl_covariance.push_back(P * c * P);
  log.dvl_frame_id = dvl.frame_id;
  log.body_frame_id = ref.frame_id;
  log.dvl_topic = topics.dvl;
  if (!log.body_frame_id.empty() && !log.dvl_frame_id.empty() &&
      log.body_frame_id != log.dvl_frame_id) {
    try {
      log.stated_mounting = mounting_from_tf(static_transforms(bag, file, types), log.body_frame_id,
                                             log.dvl_frame_id, P, P);
    } catch (const DataError&) {
      throw;
    } catch (const std::exception& e) {
      throw DataError(file, 0, 0, std::string("cannot read /tf_static (truncated?): ") + e.what());
    }
  }
  if (!topics.imu.empty()) {
    if (imu.t.empty())
      throw DataError(file, 0, 0, "IMU topic " + topics.imu + ": expected messages, found none");
    log.omega = to_stream(file + ":" + topics.imu, imu, P);
  } else if (std::any_of(ref.angular.begin(), ref.angular.end(),
                         [](const Vec3& w) { return w.squaredNorm() > 0; })) {
    Samples w = ref;
    w.v = ref.angular;
    log.omega = to_stream(file + ":" + topics.reference + " (angular twist)", w, P);
  }
  log.rate_hz = log.dvl.step_s > 0 ? 1.0 / log.dvl.step_s : 0.0;
  return log;
}

void write_corrected_bag(OutputSet& outputs, const std::filesystem::path& target,
                         const std::string& topic, const std::string& frame_id,
                         const CorrectedLog& c, BodyFrame frame) {
  const ScratchDir dir("dvlinit_bag");
  const auto tmp = dir.path() / "corrected.bag";
  const Mat3 P = to_frd(frame);
  try {
    rosbag::Bag bag(tmp.string(), rosbag::bagmode::Write);
    for (std::size_t i = 0; i < c.time_s.size(); ++i) {
      geometry_msgs::TwistWithCovarianceStamped m;
      m.header.seq = static_cast<std::uint32_t>(i);
      m.header.stamp = ros::Time(c.time_s[i]);
      m.header.frame_id = frame_id;
      const Vec3 v = P * c.v_b.row(static_cast<Eigen::Index>(i)).transpose();
      m.twist.twist.linear.x = v.x();
      m.twist.twist.linear.y = v.y();
      m.twist.twist.linear.z = v.z();
      const Mat3 cov = P * c.covariance[i] * P;
      m.twist.covariance.fill(0.0);
      for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k)
          m.twist.covariance[static_cast<std::size_t>(6 * r + k)] = cov(r, k);
        m.twist.covariance[static_cast<std::size_t>(6 * (r + 3) + r + 3)] =
            1e6;  // angular: not measured
      }
      bag.write(topic, m.header.stamp, m);
    }
    bag.close();
  } catch (const std::exception& e) {
    throw std::runtime_error(target.string() + ": writing the corrected bag failed: " + e.what());
  }
  outputs.add_copy(target, tmp);
}

}  // namespace dvlinit::logs
