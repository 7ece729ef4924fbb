#include "dvlinit/core/so3.hpp"

#include <cmath>

namespace dvlinit {

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0, -v[2], v[1], v[2], 0, -v[0], -v[1], v[0], 0;
  return S;
}

Vec3 log_so3(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

Mat3 exp_so3(const Vec3& w) {
  const double angle = w.norm();
  if (angle < 1e-300) return Mat3::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

Mat3 euler_jacobian_deg(const Mat3& R) {
  // Central differences with the angle differences wrapped, so that a roll or yaw near 180 deg
  // gives the local slope and not a jump of 360.
  constexpr double h = 1e-6;
  Mat3 J;
  for (int j = 0; j < 3; ++j) {
    Vec3 d = Vec3::Zero();
    d[j] = h;
    const Vec3 plus = matrix_to_euler_deg(exp_so3(d) * R),
               minus = matrix_to_euler_deg(exp_so3(-d) * R);
    for (int i = 0; i < 3; ++i) J(i, j) = wrap_deg(plus[i] - minus[i]) / (2 * h);
  }
  return J;
}

Mat3 left_jacobian(const Vec3& t) {
  const double a = t.norm();
  const Mat3 K = skew(t);
  if (a < 1e-6) return Mat3::Identity() + 0.5 * K;
  return Mat3::Identity() + (1 - std::cos(a)) / (a * a) * K +
         (a - std::sin(a)) / (a * a * a) * K * K;
}
Mat3 left_jacobian_inverse(const Vec3& t) {
  const double a = t.norm();
  const Mat3 K = skew(t);
  const double c = a < 1e-4 ? 1.0 / 12.0 + a * a / 720.0
                            : 1.0 / (a * a) - (1 + std::cos(a)) / (2 * a * std::sin(a));
  return Mat3::Identity() - 0.5 * K + c * K * K;
}

Mat3 minimal_rotation(const Vec3& from, const Vec3& to) {
  const double na = from.norm(), nb = to.norm();
  if (!(na > 0) || !(nb > 0)) return Mat3::Identity();
  const Vec3 a = from / na, b = to / nb;
  const double c = a.dot(b);
  if (c < -1.0 + 1e-12) {
    // Opposite directions: a half turn about any axis normal to a.
    const Vec3 axis =
        (std::abs(a.x()) < 0.9 ? a.cross(Vec3::UnitX()) : a.cross(Vec3::UnitY())).normalized();
    return exp_so3(kPi * axis);
  }
  const Mat3 K = skew(a.cross(b));
  return project_to_so3(Mat3::Identity() + K + K * K / (1.0 + c));
}

}  // namespace dvlinit
