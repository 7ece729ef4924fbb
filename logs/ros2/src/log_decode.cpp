/// CDR decoders and the encoder of the message types (messages.hpp). Each reads the fields in
/// the order of the type's definition (messages.cpp), through the end of the message.
#include <cmath>
#include <cstdint>
#include <stdexcept>

#include "dvlinit/logs/ros2/cdr.hpp"
#include "dvlinit/logs/ros2/messages.hpp"

namespace dvlinit::logs::ros2 {

namespace {

/// Bytes a message may have after its last field (padding to an alignment of 8).
constexpr std::size_t kMaxTrailing = 7;

void header(CdrReader& r, std::int64_t& stamp_ns, std::string& frame_id) {
  const std::int32_t sec = r.i32();
  const std::uint32_t nanosec = r.u32();
  stamp_ns = std::int64_t{sec} * 1000000000 + nanosec;
  frame_id = r.string();
}

Vec3 vec3(CdrReader& r) {
  double v[3];
  r.f64s(v, 3);
  return Vec3(v[0], v[1], v[2]);
}

/// The linear 3x3 block of a row-major 6x6 covariance; nullopt when it is unknown (first
/// element negative) or not finite.
std::optional<Mat3> linear_block(const double* c, int row_stride) {
  Mat3 m;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) m(i, k) = c[row_stride * i + k];
  if (c[0] < 0 || !m.allFinite()) return std::nullopt;
  return m;
}

void twist_with_covariance(CdrReader& r, VelocitySample& s) {
  s.linear = vec3(r);
  s.angular = vec3(r);
  double c[36];
  r.f64s(c, 36);
  s.linear_covariance = linear_block(c, 6);
  s.valid = s.linear.allFinite() && !(c[0] < 0);
}

void dvl(CdrReader& r, VelocitySample& s) {
  const std::uint8_t mode = r.u8();
  r.u8();  // dvl_type
  s.linear = vec3(r);
  double covar[9];
  r.f64s(covar, 9);
  s.linear_covariance = linear_block(covar, 3);
  r.skip(3 * 8, 8);  // altitude, course_gnd, speed_gnd
  const std::uint8_t good_beams = r.u8();
  r.f32();               // sound_speed
  r.skip(2, 1);          // beam_ranges_valid, beam_velocities_valid
  r.skip(4 * 3 * 8, 8);  // beam_unit_vec
  r.skip(4 * 8, 8);      // range
  r.skip(4 * 4 * 4, 4);  // range_covar, beam_quality, beam_velocity, beam_velocity_covar
  s.valid = s.linear.allFinite() && good_beams >= 3 && mode != 2;
}

void check_end(const CdrReader& r, MessageType t) {
  if (r.size() - r.position() > kMaxTrailing)
    throw CdrError("CDR: " + std::to_string(r.size() - r.position()) +
                   " bytes left after the last field of " + type_name(t) +
                   ": the message has another layout");
}

}  // namespace

VelocitySample decode_velocity(MessageType t, const std::uint8_t* data, std::size_t size) {
  CdrReader r(data, size);
  VelocitySample s;
  header(r, s.stamp_ns, s.frame_id);
  s.stamp_s = static_cast<double>(s.stamp_ns) * 1e-9;
  switch (t) {
    case MessageType::dvl:
      dvl(r, s);
      break;
    case MessageType::twist_with_covariance_stamped:
      twist_with_covariance(r, s);
      break;
    case MessageType::twist_stamped:
      s.linear = vec3(r);
      s.angular = vec3(r);
      s.valid = s.linear.allFinite();
      break;
    case MessageType::odometry: {
      s.child_frame_id = r.string();
      r.skip((3 + 4 + 36) * 8, 8);  // pose: position, orientation, covariance
      twist_with_covariance(r, s);
      s.valid = s.linear.allFinite();
      break;
    }
    case MessageType::tf_message:
      throw CdrError("CDR: " + type_name(t) + " is not a velocity message");
  }
  check_end(r, t);
  return s;
}

std::vector<StaticTransform> decode_tf_message(const std::uint8_t* data, std::size_t size) {
  CdrReader r(data, size);
  // A TransformStamped takes at least 4 + 4 + 4 + 4 + 7 * 8 bytes.
  const std::uint32_t n = r.sequence_length(72);
  std::vector<StaticTransform> out;
  for (std::uint32_t i = 0; i < n; ++i) {
    StaticTransform tf;
    header(r, tf.stamp_ns, tf.parent);
    tf.child = r.string();
    tf.translation_m = vec3(r);
    double q[4];
    r.f64s(q, 4);
    tf.rotation = Eigen::Quaterniond(q[3], q[0], q[1], q[2]);
    const double norm = tf.rotation.norm();
    if (!std::isfinite(norm) || norm < 1e-9 || !tf.translation_m.allFinite())
      throw CdrError("CDR: transform " + tf.parent + " -> " + tf.child +
                     ": expected a finite translation and a non-zero finite rotation");
    tf.rotation.normalize();
    out.push_back(std::move(tf));
  }
  check_end(r, MessageType::tf_message);
  return out;
}

std::vector<std::uint8_t> encode_twist_with_covariance(const TwistOut& m) {
  CdrWriter w;
  // builtin_interfaces/Time: sec rounds towards minus infinity, nanosec in [0, 1e9).
  std::int64_t sec = m.stamp_ns / 1000000000, nsec = m.stamp_ns % 1000000000;
  if (nsec < 0) sec -= 1, nsec += 1000000000;
  if (sec < INT32_MIN || sec > INT32_MAX)
    throw std::out_of_range("stamp " + std::to_string(m.stamp_ns) +
                            " ns does not fit builtin_interfaces/Time (int32 seconds)");
  w.i32(static_cast<std::int32_t>(sec));
  w.u32(static_cast<std::uint32_t>(nsec));
  w.string(m.frame_id);
  for (int i = 0; i < 3; ++i) w.f64(m.linear[i]);
  for (int i = 0; i < 3; ++i) w.f64(0.0);
  for (int r = 0; r < 6; ++r)
    for (int k = 0; k < 6; ++k)
      w.f64(r < 3 && k < 3 ? m.linear_covariance(r, k) : (r == k ? 1e6 : 0.0));
  return w.bytes();
}

}  // namespace dvlinit::logs::ros2
