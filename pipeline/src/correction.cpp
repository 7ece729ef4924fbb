#include "dvlinit/pipeline/correction.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "dvlinit/core/so3.hpp"

namespace dvlinit::pipeline {

Series3 rotate(const Mat3& R, const Series3& v) { return v * R.transpose(); }

Series3 Correction::apply(const Series3& v_d_meas) const {
  Series3 out = v_d_meas * A.transpose();
  out.rowwise() += c.transpose();
  return out;
}

Correction Correction::from_terms(std::string method, const Mat3& T, const Vec3& k, const Vec3& b,
                                  ScaleAxes axes) {
  Correction corr;
  corr.method = std::move(method);
  corr.scale_axes = axes;
  corr.A = axes == ScaleAxes::dvl ? Mat3(T * (Vec3::Ones() + k).asDiagonal())
                                  : Mat3((Vec3::Ones() + k).asDiagonal() * T);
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
  const Mat3 C = covariance.topLeftCorner<3, 3>();
  const Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (C + C.transpose()));
  const Vec3 sd = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  if (sd.maxCoeff() <= kLinearEulerLimitRad) {
    const Mat3 J = euler_jacobian_deg(*T_d_to_b);
    return J * C * J.transpose();
  }
  // A rotation known only to tens of degrees (the baseline's roll on a straight run): the
  // Jacobian's straight line no longer follows the Euler angles, which mix as the error turns the
  // axes. Each such direction contributes the second moment of the Euler angles' change over the
  // turns about it, at twelve angles evenly spread over its spread (the whole circle for an
  // undetermined one, variance pi^2 / 3); the others, their linearised part.
  const Vec3 e0 = matrix_to_euler_deg(*T_d_to_b);
  const Mat3 J = euler_jacobian_deg(*T_d_to_b);
  Mat3 out = Mat3::Zero();
  for (int j = 0; j < 3; ++j) {
    const Vec3 axis = es.eigenvectors().col(j);
    if (sd[j] <= kLinearEulerLimitRad) {
      out += J * (sd[j] * sd[j] * axis * axis.transpose()) * J.transpose();
      continue;
    }
    // Uniform over [-h, h] with the same variance: h = sqrt(3) sd, at most a half turn.
    const double h = std::min(std::sqrt(3.0) * sd[j], kPi);
    constexpr int kTurns = 12;
    for (int i = 0; i < kTurns; ++i) {
      const double angle = -h + (2 * i + 1) * h / kTurns;
      const Vec3 e = matrix_to_euler_deg(exp_so3(angle * axis) * *T_d_to_b);
      Vec3 d;
      for (int a = 0; a < 3; ++a) d[a] = wrap_deg(e[a] - e0[a]);
      out += d * d.transpose() / kTurns;
    }
  }
  return out;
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

double Correction::dt_sigma_s() const {
  return estimates_install ? std::sqrt(std::max(0.0, covariance13(9, 9))) : 0.0;
}
Vec3 Correction::lever_arm_sigma_m() const {
  return estimates_install ? sqrt_diagonal(covariance13.block<3, 3>(10, 10)) : Vec3::Zero();
}
Mat13 Correction::full_covariance() const {
  if (estimates_install) return covariance13;
  Mat13 C = Mat13::Zero();
  C.topLeftCorner<9, 9>() = covariance;
  return C;
}

ThisLogEstimate this_log_or_own(const Correction& c) {
  if (c.this_log) return *c.this_log;
  return {
      c.T_d_to_b.value_or(Mat3::Identity()), c.k, c.b, c.dt_s, c.lever_arm_m, c.full_covariance()};
}

Correction this_log_correction(const Correction& c) {
  if (!c.this_log) return c;
  const ThisLogEstimate& a = *c.this_log;
  Correction out = Correction::from_terms(c.method, a.T_d_to_b, a.k, a.b, c.scale_axes);
  out.has_covariance = true;
  out.covariance = a.covariance.topLeftCorner<9, 9>();
  out.estimates_k = c.estimates_k;
  out.estimates_b = c.estimates_b;
  out.estimates_install = c.estimates_install;
  out.dt_s = a.dt_s;
  out.lever_arm_m = a.lever_arm_m;
  out.covariance13 = a.covariance;
  return out;
}

Correction in_body_frame(const Correction& c, logs::BodyFrame frame, const Mat3& dvl_axes) {
  if (frame == logs::BodyFrame::frd && dvl_axes.isIdentity(0.0)) return c;
  // B: the body's convention (P = diag(1, -1, -1) for FLU; a rotation, Rx(180 deg)), A: the DVL's
  // axes as logged to FRD. v_body = B (T (1 + k) .* (A v_logged) + b): the map turns as B . A,
  // theta (a body-frame rotation vector, T_true = exp([theta]x) T) and the vectors as B.
  const Mat3 B = logs::to_frd(frame);
  const Mat3& A = dvl_axes;
  Correction out = c;
  out.A = B * c.A * A;
  out.c = B * c.c;
  if (c.T_d_to_b) out.T_d_to_b = B * *c.T_d_to_b * A;
  out.b = B * c.b;
  Mat9 M = Mat9::Identity();
  M.topLeftCorner<3, 3>() = B;
  M.bottomRightCorner<3, 3>() = B;
  out.covariance = M * c.covariance * M.transpose();
  // x13: dt stays, l_b turns as a vector.
  Mat13 M13 = Mat13::Identity();
  M13.topLeftCorner<9, 9>() = M;
  M13.bottomRightCorner<3, 3>() = B;
  out.lever_arm_m = B * c.lever_arm_m;
  out.covariance13 = M13 * c.covariance13 * M13.transpose();
  if (c.this_log) {
    ThisLogEstimate t = *c.this_log;
    t.T_d_to_b = B * c.this_log->T_d_to_b * A;
    t.b = B * c.this_log->b;
    t.lever_arm_m = B * c.this_log->lever_arm_m;
    t.covariance = M13 * c.this_log->covariance * M13.transpose();
    out.this_log = t;
  }
  return out;
}

}  // namespace dvlinit::pipeline
