/// ROS 2 logs into a VehicleLog and back out (ros2_log.hpp). Data flows: ros2::Log::open ->
/// read_velocities of the DVL, reference and rate topics in one pass -> per topic a Stream in
/// FRD (the message type's or the body's axes convention) -> the VehicleLog; and the corrected
/// samples -> TwistOut messages in the body's convention -> ros2::write_mcap.
#include "ros2_log.hpp"

#include <algorithm>
#include <cmath>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/logs/ros2/log.hpp"
#include "dvlinit/logs/ros2/write.hpp"
#include "tf_chain.hpp"

namespace dvlinit::logs {

namespace {

Stream to_stream(const std::string& source, const std::vector<ros2::VelocitySample>& s,
                 const Mat3& A, bool angular) {
  Stream out;
  out.source = source;
  out.v.resize(static_cast<Eigen::Index>(s.size()), 3);
  for (std::size_t i = 0; i < s.size(); ++i) {
    out.t_s.push_back(s[i].stamp_s);
    const Vec3 v = angular ? s[i].angular.value_or(Vec3::Constant(std::nan(""))) : s[i].linear;
    out.v.row(static_cast<Eigen::Index>(i)) = (A * v).transpose();
    out.valid.push_back(s[i].valid && v.allFinite() ? 1 : 0);
  }
  check_stream(out);
  return out;
}

std::string type_of(const ros2::Log& log, const std::string& topic) {
  for (const auto& t : log.topics())
    if (t.name == topic) return t.type;
  return "";
}

}  // namespace

bool is_ros2_log(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    return std::filesystem::exists(path / "metadata.yaml", ec);
  return std::filesystem::is_regular_file(path, ec) &&
         (ros2::is_mcap(path) || ros2::is_sqlite(path));
}

VehicleLog read_ros2_log(const std::filesystem::path& path, const LogTopics& topics) {
  const ros2::Log log = ros2::Log::open(path);
  std::vector<std::string> wanted{topics.dvl, topics.reference};
  if (!topics.imu.empty()) wanted.push_back(topics.imu);
  const auto samples = log.read_velocities(wanted);
  const std::string file = path.string();
  const Mat3 P = to_frd(topics.body_frame);
  const std::string dvl_type = type_of(log, topics.dvl);
  // marine_acoustic_msgs/Dvl documents its own axes (file comment); a twist has the body's.
  const BodyFrame dvl_frame =
      dvl_type == "marine_acoustic_msgs/msg/Dvl" ? BodyFrame::frd : topics.body_frame;
  const Mat3 A = to_frd(dvl_frame);

  VehicleLog out;
  out.name =
      path.filename().empty() ? path.parent_path().filename().string() : path.stem().string();
  out.source = file;
  out.format = log.storage() == ros2::Storage::mcap ? "mcap" : "db3";
  out.body_frame = topics.body_frame;
  out.dvl_axes = body_frame_name(dvl_frame);
  out.dvl_axes_assumed = dvl_type != "marine_acoustic_msgs/msg/Dvl";
  const auto& dvl = samples.at(topics.dvl);
  const auto& ref = samples.at(topics.reference);
  out.dvl = to_stream(file + ":" + topics.dvl, dvl, A, false);
  out.ref = to_stream(file + ":" + topics.reference, ref, P, false);
  for (const auto& s : dvl)
    if (s.linear_covariance) out.dvl_covariance.push_back(A * *s.linear_covariance * A.transpose());
  if (out.dvl_covariance.size() != dvl.size()) out.dvl_covariance.clear();
  out.dvl_frame_id = dvl.empty() ? "" : dvl.front().frame_id;
  out.body_frame_id = ref.empty()
                          ? ""
                          : (ref.front().child_frame_id.empty() ? ref.front().frame_id
                                                                : ref.front().child_frame_id);
  out.dvl_topic = topics.dvl;
  if (!out.body_frame_id.empty() && !out.dvl_frame_id.empty() &&
      out.body_frame_id != out.dvl_frame_id)  // a log whose DVL is in the body's frame reads no tf
    out.stated_mounting =
        mounting_from_tf(log.read_static_transforms(), out.body_frame_id, out.dvl_frame_id, P, A);
  if (!topics.imu.empty()) {
    out.omega = to_stream(file + ":" + topics.imu, samples.at(topics.imu), P, true);
  } else if (std::any_of(ref.begin(), ref.end(), [](const ros2::VelocitySample& s) {
               return s.angular && s.angular->squaredNorm() > 0;
             })) {
    out.omega = to_stream(file + ":" + topics.reference + " (angular twist)", ref, P, true);
  }
  out.warnings = log.warnings();
  out.rate_hz = out.dvl.step_s > 0 ? 1.0 / out.dvl.step_s : 0.0;
  return out;
}

void write_corrected_ros2(OutputSet& outputs, const std::filesystem::path& file,
                          const VehicleLog& log, const CorrectedLog& c, const std::string& topic,
                          const std::string& estimate_json, const std::string& format) {
  const Mat3 P = to_frd(log.body_frame);
  ros2::TwistLog out;
  out.topic = topic;
  out.estimate_json = estimate_json;
  for (std::size_t i = 0; i < c.time_s.size(); ++i) {
    ros2::TwistOut m;
    m.stamp_ns = std::llround(c.time_s[i] * 1e9);
    m.frame_id = log.body_frame_id.empty() ? "base_link" : log.body_frame_id;
    m.linear = P * c.v_b.row(static_cast<Eigen::Index>(i)).transpose();
    m.linear_covariance = i < c.covariance.size() ? Mat3(P * c.covariance[i] * P) : Mat3::Zero();
    out.messages.push_back(m);
  }
  if (format != "db3") {
    outputs.add(file, [&out](std::ostream& f) { ros2::write_mcap(f, out); });
    return;
  }
  // SQLite writes a file by its path: the folder is made in a scratch folder, and its two files
  // join the output set (published with the run's other outputs, or not at all).
  const ScratchDir scratch("dvlinit_db3");
  const std::filesystem::path folder = scratch.path() / file.filename();
  ros2::write_db3(folder, out);
  for (const auto& name : {std::string("metadata.yaml"), file.filename().string() + "_0.db3"})
    outputs.add_copy(file / name, folder / name);
}

}  // namespace dvlinit::logs
