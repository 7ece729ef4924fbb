#pragma once
/// The evaluation metric and the two reference rows of PROTOCOL sections 4-5.
#include "dvlinit/noise/etc.hpp"
#include "dvlinit/pipeline/correction.hpp"

namespace dvlinit::pipeline {

/// VRMSE = sqrt(mean_i |v_b_gt[i] - v_hat[i]|^2) [m/s].
double vrmse(const Series3& v_b_gt, const Series3& v_hat);

/// The true terms of an ETC in the correction model v_hat = (1 + k) .* (T_d^b v_d_meas) + b that
/// undo it to first order (PROTOCOL section 5): the ETC's Euler angles, k_i = 1 / (1 + scale_i) -
/// 1, b = -(T_d^b pinv(H) bias_beam) ./ (1 + scale).
struct TrueTerms {
  Vec3 euler_deg = Vec3::Zero();
  Vec3 k = Vec3::Zero();
  Vec3 b = Vec3::Zero();  ///< [m/s]
};
TrueTerms true_terms(const noise::Etc& etc);

/// The oracle (a floor, not a method): the true ETC inverse. Its k and b are the true terms and
/// its covariance is zero (it states them exactly).
Correction oracle_correction(const noise::Etc& etc);

/// Hindsight (the limit of the correction model): rotation, per-axis scale and
/// bias fitted by least squares (Gauss-Newton from the SVD start) on the
/// evaluation trajectory itself: min sum |v_b_gt - ((1 + k) .* (T v_d_meas) + b)|^2.
Correction hindsight_correction(const Series3& v_b_gt, const Series3& v_d_meas);

/// Wrapped per-angle error [deg] between two Euler triples.
Vec3 euler_error_deg(const Vec3& estimate_deg, const Vec3& truth_deg);

}  // namespace dvlinit::pipeline
