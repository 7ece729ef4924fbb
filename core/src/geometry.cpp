#include "dvlinit/core/geometry.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <sstream>

namespace dvlinit {

Mat3 rot_x(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << 1, 0, 0, 0, c, -s, 0, s, c;
  return R;
}

Mat3 rot_y(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, 0, s, 0, 1, 0, -s, 0, c;
  return R;
}

Mat3 rot_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}

Mat3 euler_to_matrix(const Vec3& rpy) { return rot_z(rpy[2]) * rot_y(rpy[1]) * rot_x(rpy[0]); }

Vec3 matrix_to_euler(const Mat3& R) {
  // R(2,0) = -sin(pitch); R(2,1) = cos(pitch) sin(roll); R(2,2) = cos(pitch) cos(roll);
  // Pitch by atan2, not asin: near +-90 deg sin(pitch) rounds to +-1 and asin loses
  // ~sqrt(eps) = 1.5e-8 rad, while cos(pitch) = hypot(R(2,1), R(2,2)) keeps it.
  const double sp = std::clamp(-R(2, 0), -1.0, 1.0);
  const double cp = std::hypot(R(2, 1), R(2, 2));
  const double pitch = std::atan2(sp, cp);
  double roll = 0.0, yaw = 0.0;
  // Gimbal lock: only yaw - sp*roll is defined; put it all in yaw (roll = 0).
  if (cp > 1e-12) roll = std::atan2(R(2, 1), R(2, 2));
  // Yaw from M = R Rx(roll)^T = Rz(yaw) Ry(pitch): M(0,1) = -sin(yaw), M(1,1) = cos(yaw).
  // These entries are O(1) at any pitch, so yaw stays consistent with roll near the lock
  // (atan2(R(1,0), R(0,0)) divides by cos(pitch) and loses ~eps/cos(pitch) there).
  const double cr = std::cos(roll), sr = std::sin(roll);
  yaw = std::atan2(R(0, 2) * sr - R(0, 1) * cr, R(1, 1) * cr - R(1, 2) * sr);
  return {wrap_rad(roll), pitch, wrap_rad(yaw)};
}

Mat3 euler_deg_to_matrix(const Vec3& e) { return euler_to_matrix(e * kDegToRad); }
Vec3 matrix_to_euler_deg(const Mat3& R) { return matrix_to_euler(R) * kRadToDeg; }

double wrap_deg(double a) {
  double w = std::fmod(a, 360.0);  // (-360, 360)
  if (w > 180.0) w -= 360.0;
  if (w <= -180.0) w += 360.0;
  return w;
}

double wrap_rad(double a) {
  double w = std::fmod(a, 2 * kPi);
  if (w > kPi) w -= 2 * kPi;
  if (w <= -kPi) w += 2 * kPi;
  return w;
}

double geodesic_angle_deg(const Mat3& R_a, const Mat3& R_b) {
  // Angle from the trace, refined with the skew part for accuracy near 0 and 180.
  const Mat3 D = R_a.transpose() * R_b;
  const double c = std::clamp((D.trace() - 1.0) / 2.0, -1.0, 1.0);
  const Vec3 axis_sin(D(2, 1) - D(1, 2), D(0, 2) - D(2, 0), D(1, 0) - D(0, 1));
  const double s = 0.5 * axis_sin.norm();
  return std::atan2(s, c) * kRadToDeg;
}

Mat3 project_to_so3(const Mat3& M) {
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 U = svd.matrixU(), V = svd.matrixV();
  const double d = (U * V.transpose()).determinant() < 0 ? -1.0 : 1.0;
  return U * Eigen::Vector3d(1, 1, d).asDiagonal() * V.transpose();
}

bool is_rotation(const Mat3& R, double tol) {
  return (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff() <= tol &&
         std::abs(R.determinant() - 1.0) <= tol;
}

std::string euler_text(const Vec3& e) {
  std::ostringstream o;
  o.precision(3);
  o << "[" << e[0] << ", " << e[1] << ", " << e[2] << "]";
  return o.str();
}

}  // namespace dvlinit
