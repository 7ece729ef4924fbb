#pragma once
/// Does the calibration window agree with the sensor profile's prior of the mounting (PROTOCOL
/// section 4a, "Data against the prior")? A log whose DVL velocity is in other axes than assumed
/// (a twist in the DVL's own axes read as FLU) gives a window that the prior cannot explain; the
/// posterior would then answer with the prior, silently wrong. So before any estimate:
///   - the window's own rotation, the Wahba/SVD solution T_w with the baseline's covariance C_w
///     (a direction the window does not excite has the variance of a uniform angle there, so it
///     weighs nothing), is compared with the prior: theta = log(T_w T_nom^T) - m (m the base
///     sensor's systematic rotation mean), d^2 = theta^T (P + F + C_w)^-1 theta, P the prior's
///     and F the systematic rotation covariance;
///   - the two agree when d^2 is below the chi-square quantile of 3 degrees of freedom at
///     1 - 1e-6 (30.7): a mounting inside the prior never trips it (one window in a million at
///     the prior's own tails), one 180 deg off about an excited axis always does;
///   - and the ranges are uniform, with nothing beyond them: an Euler angle of the window
///     posterior (physics_correction, the systematic mean removed) that the window determines (its
///     sigma under a quarter of its range) may not lie outside nominal +- range by
///     more than kRangeSigmas of sqrt(its sigma^2 + the systematic spread^2): a mounting far from
///     the nominal one (a DVL at 45 deg described by a profile at 0) is caught on a straight run.
/// Reading the DVL's axes mirrored (FRD for FLU) is a roll of 180 deg of T_d^b and nothing else:
/// the first test sees it where the window excites roll; a window that does not (a straight run,
/// or turns whose body-frame velocity stays forward) carries no sign of it, and nothing can.
/// Where they disagree, the axes conventions that would make them agree are tried (FRD and FLU,
/// P = diag(1, -1, -1), on either side), so that the error can name the frame the data point to.
#include <optional>
#include <string>

#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/pipeline/sensor_profile.hpp"

namespace dvlinit::pipeline {

/// The threshold of the file comment: chi-square, 3 dof, upper tail 1e-6.
inline constexpr double kPriorConflictChi2 = 30.66;
/// The range test of the file comment: sigmas beyond the range.
inline constexpr double kRangeSigmas = 5.0;

struct PriorAgreement {
  double d2 = 0.0;                      ///< theta^T (P + F + C_w)^-1 theta
  double range_excess_sigma = 0.0;      ///< the largest angle's excess beyond its range [sigma]
  bool agrees = true;                   ///< d2 <= kPriorConflictChi2
  Vec3 window_euler_deg;                ///< T_w's Euler angles [deg]
  double angle_from_nominal_deg = 0.0;  ///< |log(T_w T_nom^T)| [deg]
  /// Where it disagrees: whether the DVL read in the other of FRD and FLU (turned by
  /// P = diag(1, -1, -1)) agrees.
  bool other_convention_agrees = false;
  std::string message;  ///< a sentence for logs and errors
};

/// The check of the file comment on one calibration window (body FRD reference, DVL as read).
PriorAgreement check_prior_agreement(const Series3& v_b_ref, const Series3& v_d_meas,
                                     const SensorProfile& profile);

}  // namespace dvlinit::pipeline
