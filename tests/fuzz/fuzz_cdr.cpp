/// Fuzz target: the CDR decoders of dvlinit::ros2 (decode_velocity, decode_tf_message).
///
/// Input: one byte choosing the type (0 Dvl, 1 TwistWithCovarianceStamped, 2 TwistStamped,
/// 3 Odometry, 4 TFMessage; taken modulo 5), then the message's CDR bytes (seeds: one message
/// of each type from Foxglove's serializer, tests/node/make_fixtures.mjs).
///
/// Contract: a message that does not hold the layout is a CdrError with a message; a decoded
/// TwistWithCovarianceStamped encodes back (encode_twist_with_covariance) to bytes that decode
/// to the same velocity, covariance, stamp and frame; a valid sample is finite; rotations are
/// unit quaternions.
#include <cmath>
#include <cstdint>
#include <string>

#include "dvlinit/logs/ros2/cdr.hpp"
#include "dvlinit/logs/ros2/messages.hpp"
#include "fuzz_common.hpp"

using namespace dvlinit;
using namespace dvlinit::logs::ros2;

namespace {

void round_trip(const VelocitySample& s) {
  if (!s.linear_covariance || !s.linear.allFinite() || !s.linear_covariance->allFinite()) return;
  TwistOut m;
  m.stamp_ns = s.stamp_ns;
  m.frame_id = s.frame_id;
  m.linear = s.linear;
  m.linear_covariance = *s.linear_covariance;
  const auto bytes = encode_twist_with_covariance(m);
  const VelocitySample b =
      decode_velocity(MessageType::twist_with_covariance_stamped, bytes.data(), bytes.size());
  if (b.stamp_ns != s.stamp_ns || b.frame_id != s.frame_id || b.linear != s.linear ||
      !b.linear_covariance || *b.linear_covariance != *s.linear_covariance)
    fuzz::finding("TwistWithCovarianceStamped does not survive encode and decode");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const MessageType types[] = {MessageType::dvl, MessageType::twist_with_covariance_stamped,
                               MessageType::twist_stamped, MessageType::odometry,
                               MessageType::tf_message};
  const MessageType t = types[data[0] % 5];
  try {
    if (t == MessageType::tf_message) {
      for (const StaticTransform& tf : decode_tf_message(data + 1, size - 1))
        if (std::abs(tf.rotation.norm() - 1) > 1e-9 || !tf.translation_m.allFinite())
          fuzz::finding("a transform not finite or not normalized");
      return 0;
    }
    const VelocitySample s = decode_velocity(t, data + 1, size - 1);
    if (s.valid && !s.linear.allFinite()) fuzz::finding("a valid sample with a NaN velocity");
    if (t == MessageType::twist_with_covariance_stamped) round_trip(s);
  } catch (const CdrError& e) {
    fuzz::expect_clear(e, "CDR");
  } catch (const std::out_of_range& e) {
    fuzz::expect_clear(e, "builtin_interfaces/Time");  // re-encoding a stamp out of int32 seconds
  }
  return 0;
}
