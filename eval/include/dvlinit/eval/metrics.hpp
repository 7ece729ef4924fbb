#pragma once
/// The evaluation metric and the two reference rows of PROTOCOL sections 4-5 (the true terms of an
/// ETC, which they judge against, are noise/noise_model.hpp's true_terms).
#include <vector>

#include "dvlinit/noise/etc.hpp"
#include "dvlinit/pipeline/correction.hpp"

namespace dvlinit::eval {

/// VRMSE = sqrt(mean_i |v_b_gt[i] - v_hat[i]|^2) [m/s].
double vrmse(const Series3& v_b_gt, const Series3& v_hat);

/// The median (the mean of the middle two of an even count); NaN for none.
double median(std::vector<double> v);

/// The oracle (a floor, not a method): the true ETC inverse. Its k and b are the true terms and
/// its covariance is zero (it states them exactly).
pipeline::Correction oracle_correction(const noise::Etc& etc);

/// Hindsight (the limit of the correction model): rotation, per-axis scale and
/// bias fitted by least squares (Gauss-Newton from the SVD start) on the
/// evaluation trajectory itself: min sum |v_b_gt - (T ((1 + k) .* v_d_meas) + b)|^2.
pipeline::Correction hindsight_correction(const Series3& v_b_gt, const Series3& v_d_meas);

/// Wrapped per-angle error [deg] between two Euler triples.
Vec3 euler_error_deg(const Vec3& estimate_deg, const Vec3& truth_deg);

}  // namespace dvlinit::eval
