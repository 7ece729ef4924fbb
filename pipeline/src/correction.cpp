#include "dvlinit/pipeline/correction.hpp"

#include "dvlinit/core/so3.hpp"

namespace dvlinit::pipeline {

Series3 rotate(const Mat3& R, const Series3& v) { return v * R.transpose(); }

Series3 Correction::apply(const Series3& v_d_meas) const {
  Series3 out = v_d_meas * A.transpose();
  out.rowwise() += c.transpose();
  return out;
}

Correction Correction::from_terms(std::string method, const Mat3& T, const Vec3& k, const Vec3& b) {
  Correction corr;
  corr.method = std::move(method);
  corr.A = (Vec3::Ones() + k).asDiagonal() * T;
  corr.c = b;
  corr.T_d_to_b = T;
  corr.k = k;
  corr.b = b;
  return corr;
}

Correction Correction::rotation_only(std::string method, const Mat3& T) {
  Correction c = from_terms(std::move(method), T, Vec3::Zero(), Vec3::Zero());
  c.estimates_k = c.estimates_b = false;
  return c;
}

Vec3 Correction::euler_deg() const {
  return T_d_to_b ? matrix_to_euler_deg(*T_d_to_b) : Vec3::Zero();
}

Mat3 Correction::euler_covariance_deg2() const {
  if (!T_d_to_b || !has_covariance) return Mat3::Zero();
  const Mat3 J = euler_jacobian_deg(*T_d_to_b);
  return J * covariance.topLeftCorner<3, 3>() * J.transpose();
}

namespace {
Vec3 sqrt_diagonal(const Mat3& m) { return m.diagonal().cwiseMax(0.0).cwiseSqrt(); }
}  // namespace

Vec3 Correction::euler_sigma_deg() const { return sqrt_diagonal(euler_covariance_deg2()); }
Vec3 Correction::k_sigma() const {
  return has_covariance ? sqrt_diagonal(covariance.block<3, 3>(3, 3)) : Vec3::Zero();
}
Vec3 Correction::b_sigma() const {
  return has_covariance ? sqrt_diagonal(covariance.block<3, 3>(6, 6)) : Vec3::Zero();
}

Correction in_body_frame(const Correction& c, logs::BodyFrame frame) {
  if (frame == logs::BodyFrame::frd) return c;
  const Mat3 P = logs::flu_frd();
  Correction out = c;
  out.A = P * c.A * P;
  out.c = P * c.c;
  if (c.T_d_to_b) out.T_d_to_b = P * *c.T_d_to_b * P;
  out.b = P * c.b;
  Mat9 M = Mat9::Identity();
  M.topLeftCorner<3, 3>() = P;
  M.bottomRightCorner<3, 3>() = P;
  out.covariance = M * c.covariance * M.transpose();
  return out;
}

}  // namespace dvlinit::pipeline
