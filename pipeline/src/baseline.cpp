#include "dvlinit/pipeline/baseline.hpp"

#include <Eigen/SVD>
#include <sstream>
#include <stdexcept>

#include "dvlinit/core/so3.hpp"

namespace dvlinit::pipeline {

namespace {

Mat3 cross_covariance(const Series3& v_b_ref, const Series3& v_d_meas) {
  if (v_b_ref.rows() != v_d_meas.rows() || v_b_ref.rows() < 2)
    throw std::invalid_argument("baseline: expected two series of equal length >= 2, got " +
                                std::to_string(v_b_ref.rows()) + " and " +
                                std::to_string(v_d_meas.rows()) + " samples");
  return v_b_ref.transpose() * v_d_meas;  // sum_i v_b[i] v_d[i]^T
}

}  // namespace

Observability observability(const Series3& v_b_ref, const Series3& v_d_meas, double threshold) {
  const Mat3 B = cross_covariance(v_b_ref, v_d_meas);
  Eigen::JacobiSVD<Mat3> svd(B);
  Observability obs;
  obs.singular_values = svd.singularValues();
  obs.threshold = threshold;
  obs.ratio_21 = obs.singular_values[0] > 0 ? obs.singular_values[1] / obs.singular_values[0] : 0.0;
  obs.rotation_observable = obs.ratio_21 >= threshold;
  std::ostringstream m;
  m.precision(3);
  m << "singular values of the velocity cross-covariance " << obs.singular_values[0] << ", "
    << obs.singular_values[1] << ", " << obs.singular_values[2] << " (s2/s1 = " << obs.ratio_21
    << ")";
  if (!obs.rotation_observable)
    m << ": the window does not excite the rotation about the velocity direction (s2/s1 < "
      << threshold << "); the SVD roll estimate is unreliable";
  obs.message = m.str();
  return obs;
}

Mat3 align_svd(const Series3& v_b_ref, const Series3& v_d_meas) {
  const Mat3 B = cross_covariance(v_b_ref, v_d_meas);
  Eigen::JacobiSVD<Mat3> svd(B, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 U = svd.matrixU(), V = svd.matrixV();
  const double d = (U * V.transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Mat3 T = U * Vec3(1, 1, d).asDiagonal() * V.transpose();
  if (!is_rotation(T, 1e-9))
    throw std::runtime_error("align_svd: the SVD result is not a rotation");
  return T;
}

double scalar_scale(const Series3& v_b_ref, const Series3& u) {
  const double den = u.squaredNorm();
  if (!(den > 0)) throw std::invalid_argument("scalar_scale: the DVL window is all zero");
  return (v_b_ref.array() * u.array()).sum() / den;
}

Correction baseline_correction(const Series3& v_b_ref, const Series3& v_d_meas,
                               const BaseFloor& floor) {
  const Mat3 T = align_svd(v_b_ref, v_d_meas);
  const Series3 u = rotate(T, v_d_meas);
  const double s = scalar_scale(v_b_ref, u);
  Correction corr;
  corr.method = "baseline";
  corr.A = s * T;
  corr.T_d_to_b = T;
  corr.k = Vec3::Constant(s - 1.0);
  corr.estimates_b = false;

  // Joint information of [theta, s] (file comment); the model is v_b_ref = s exp([theta]x) u.
  const ResidualNoise noise = residual_noise(v_b_ref - s * u, 2);
  const Vec3 w = noise.weights(1e-4);
  Eigen::Matrix4d info = Eigen::Matrix4d::Zero();
  for (Eigen::Index i = 0; i < u.rows(); ++i) {
    const Vec3 ui = u.row(i).transpose();
    Eigen::Matrix<double, 3, 4> J;
    J.leftCols<3>() = -s * skew(ui);
    J.col(3) = ui;
    info += J.transpose() * w.asDiagonal() * J;
  }
  info.topLeftCorner<3, 3>() = rotation_information_without_noise(
      info.topLeftCorner<3, 3>(), static_cast<std::size_t>(u.rows()), dvl_noise_variance(noise), w,
      Vec3::Constant(s));
  info.topLeftCorner<3, 3>().diagonal().array() += 1.0 / (kPi * kPi);
  const Eigen::Matrix4d C = info.ldlt().solve(Eigen::Matrix4d::Identity());
  corr.covariance.topLeftCorner<3, 3>() = C.topLeftCorner<3, 3>();
  corr.covariance.block<3, 3>(3, 3) = Mat3::Constant(C(3, 3));
  corr.covariance.block<3, 3>(0, 3) = C.topRightCorner<3, 1>().replicate<1, 3>();
  corr.covariance.block<3, 3>(3, 0) = corr.covariance.block<3, 3>(0, 3).transpose();
  corr.has_covariance = true;
  add_floor(corr, floor, true);
  return corr;
}

Mat3 direction_rotation(const Series3& v_b_ref, const Series3& v_d_meas) {
  Vec3 e = matrix_to_euler_deg(minimal_rotation(v_d_meas.colwise().mean().transpose(),
                                                v_b_ref.colwise().mean().transpose()));
  e[0] = 0.0;
  return euler_deg_to_matrix(e);
}

Correction physics_correction(const Series3& v_b_ref, const Series3& v_d_meas,
                              const StatedPriors& priors) {
  const Mat3 T0 = direction_rotation(v_b_ref, v_d_meas);
  return window_posterior("physics", v_b_ref, v_d_meas, stated_prior(priors, T0), {}, priors.floor)
      .correction;
}

}  // namespace dvlinit::pipeline
