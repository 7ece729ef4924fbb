#include "tf_chain.hpp"

#include <algorithm>

namespace dvlinit::logs {

std::optional<StatedMounting> mounting_from_tf(const std::vector<ros2::StaticTransform>& tf,
                                               const std::string& body_id,
                                               const std::string& dvl_id, const Mat3& P,
                                               const Mat3& A) {
  if (body_id.empty() || dvl_id.empty() || body_id == dvl_id) return std::nullopt;
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  std::string at = dvl_id;
  for (std::size_t step = 0; at != body_id; ++step) {
    const auto up =
        std::find_if(tf.begin(), tf.end(), [&](const auto& x) { return x.child == at; });
    if (up == tf.end() || step > tf.size()) return std::nullopt;  // no parent, or a cycle
    const Mat3 Ru = up->rotation.toRotationMatrix();
    t = Ru * t + up->translation_m;
    R = Ru * R;
    at = up->parent;
  }
  return StatedMounting{P * R * A.transpose(), P * t, "/tf_static " + body_id + " -> " + dvl_id};
}

}  // namespace dvlinit::logs
