#include "dvlinit/pipeline/baseline.hpp"

#include <Eigen/Eigenvalues>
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

Correction seed_baseline_correction(const Series3& v_b_ref, const Series3& v_d_meas) {
  const Mat3 B = cross_covariance(v_b_ref, v_d_meas);
  Eigen::JacobiSVD<Mat3> svd(B, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 M = svd.matrixU() * svd.matrixV().transpose();  // no guard: det may be -1
  const double s = scalar_scale(v_b_ref, rotate(M, v_d_meas));
  Correction c;
  c.method = "seed_baseline";
  c.A = s * M;
  if (M.determinant() > 0) c.T_d_to_b = M;
  c.k = Vec3::Constant(s - 1);
  c.estimates_b = false;
  c.has_covariance = false;
  return c;
}

double scalar_scale(const Series3& v_b_ref, const Series3& u) {
  const double den = u.squaredNorm();
  if (!(den > 0)) throw std::invalid_argument("scalar_scale: the DVL window is all zero");
  return (v_b_ref.array() * u.array()).sum() / den;
}

namespace {

/// The baseline's parameters p = [theta, s] respond to the terms its model lacks: the per-axis
/// scale k (beyond the common s), the bias b, and the base sensor's systematic scale and floor,
/// through G = (sum J_m^T W J_m)^-1 sum J_m^T W J_n, with J_m = [-s [u]x, u] its own Jacobian and
/// J_n = [diag(u), I, diag(u), I] that of n = [k, b, f_k, f_b]. Its k (= s - 1 on every axis) then
/// errs by G_s n - k per axis and its rotation by G_theta n (+ the systematic rotation itself).
/// Returns the second moment of those errors over [theta, k] (6 x 6) under the profile's prior.
Eigen::Matrix<double, 6, 6> model_error(const Series3& u, double s, const Vec3& w,
                                        const SensorProfile& profile) {
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  Eigen::Matrix<double, 4, 12> B = Eigen::Matrix<double, 4, 12>::Zero();
  for (Eigen::Index i = 0; i < u.rows(); ++i) {
    const Vec3 ui = u.row(i).transpose();
    Eigen::Matrix<double, 3, 4> Jm;
    Jm.leftCols<3>() = -s * skew(ui);
    Jm.col(3) = ui;
    Eigen::Matrix<double, 3, 12> Jn;
    Jn << Mat3(ui.asDiagonal()), Mat3::Identity(), Mat3(ui.asDiagonal()), Mat3::Identity();
    A += Jm.transpose() * w.asDiagonal() * Jm;
    B += Jm.transpose() * w.asDiagonal() * Jn;
  }
  A.topLeftCorner<3, 3>().diagonal().array() += 1.0 / (kPi * kPi);  // as the covariance's prior
  const Eigen::Matrix<double, 4, 12> G = A.ldlt().solve(B);
  Eigen::Matrix<double, 6, 12> M = Eigen::Matrix<double, 6, 12>::Zero();
  M.topRows<3>() = G.topRows<3>();
  for (int a = 0; a < 3; ++a) {
    M.row(3 + a) = G.row(3);
    M(3 + a, a) -= 1.0;  // the truth of k_a
  }
  const TermPrior prior = profile_prior(profile);
  const SystematicPrior sys = systematic_prior(profile);
  Eigen::Matrix<double, 12, 12> Pn = Eigen::Matrix<double, 12, 12>::Zero();
  Pn.topLeftCorner<6, 6>() = prior.covariance.bottomRightCorner<6, 6>();
  Pn.block<3, 3>(6, 6) = sys.covariance.block<3, 3>(3, 3) +
                         sys.mean.segment<3>(3) * sys.mean.segment<3>(3).transpose();
  Pn.block<3, 3>(9, 9) = sys.covariance.block<3, 3>(6, 6);
  Eigen::Matrix<double, 6, 6> E = M * Pn * M.transpose();
  E.topLeftCorner<3, 3>() +=
      sys.covariance.topLeftCorner<3, 3>() + sys.mean.head<3>() * sys.mean.head<3>().transpose();
  return E;
}

}  // namespace

Correction baseline_correction(const Series3& v_b_ref, const Series3& v_d_meas,
                               const SensorProfile& profile) {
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
  const ResidualNoise noise = residual_noise(v_b_ref - s * u, 2, profile.white_noise);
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
  Eigen::Matrix4d C = info.ldlt().solve(Eigen::Matrix4d::Identity());
  // Where the window leaves the rotation to tens of degrees, or where it is a straight run (the
  // observability diagnostic: the rotation about the velocity is not excited), the SVD's answer
  // about that axis is not near-Gaussian about a true value: it may as well be a half turn away.
  // Such a direction is stated as undetermined, with the variance of an angle uniform on the
  // circle (pi^2 / 3), uncorrelated with the rest.
  auto undetermined = [&C](const Vec3& axis) {
    const Eigen::Vector4d v(axis[0], axis[1], axis[2], 0.0);
    const Eigen::Matrix4d P = Eigen::Matrix4d::Identity() - v * v.transpose();
    C = P * C * P.transpose() + (kPi * kPi / 3.0) * v * v.transpose();
  };
  if (!observability(v_b_ref, v_d_meas).rotation_observable)
    undetermined(v_b_ref.colwise().mean().transpose().normalized());
  {
    const Eigen::SelfAdjointEigenSolver<Mat3> es(C.topLeftCorner<3, 3>());
    for (int j = 0; j < 3; ++j)
      if (es.eigenvalues()[j] > kLinearEulerLimitRad * kLinearEulerLimitRad &&
          es.eigenvalues()[j] < kPi * kPi / 3.0)
        undetermined(es.eigenvectors().col(j));
  }
  corr.covariance.topLeftCorner<3, 3>() = C.topLeftCorner<3, 3>();
  corr.covariance.block<3, 3>(3, 3) = Mat3::Constant(C(3, 3));
  corr.covariance.block<3, 3>(0, 3) = C.topRightCorner<3, 1>().replicate<1, 3>();
  corr.covariance.block<3, 3>(3, 0) = corr.covariance.block<3, 3>(0, 3).transpose();
  // The errors of its model under the profile's prior (model_error): the scalar cannot be the
  // per-axis terms, and no window tells the sensor's own terms from the installation's.
  corr.covariance.topLeftCorner<6, 6>() += model_error(u, s, w, profile);
  corr.has_covariance = true;
  return corr;
}

Mat3 direction_rotation(const Series3& v_b_ref, const Series3& v_d_meas, const Mat3& T_nom) {
  // In the nominal frame the remaining rotation is small: carry the mean DVL direction (mounted
  // by T_nom) onto the reference's, and keep the nominal roll about it.
  const Vec3 d = T_nom * v_d_meas.colwise().mean().transpose();
  const Mat3 R = minimal_rotation(d, v_b_ref.colwise().mean().transpose());
  return R * T_nom;
}

Correction physics_correction(const CalibrationData& data, const SensorProfile& profile,
                              bool install) {
  const Mat3 start =
      direction_rotation(data.ref_window(), data.dvl_window(), profile.nominal_T_d_to_b());
  InstallPosteriorOptions o = posterior_options(profile);
  o.install = install && profile.installation.stated;
  return install_posterior("physics", data, profile_prior13(profile), o,
                           systematic_prior13(profile), &start)
      .correction;
}

Correction physics_correction(const Series3& v_b_ref, const Series3& v_d_meas,
                              const SensorProfile& profile) {
  return physics_correction(
      CalibrationData{v_b_ref, v_d_meas, 0, static_cast<std::size_t>(v_b_ref.rows()), 1.0}, profile,
      false);
}

}  // namespace dvlinit::pipeline
