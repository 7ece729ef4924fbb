/// The agreement of a calibration window with the profile's prior (prior_check.hpp). Data flows:
/// window -> baseline_correction (SVD rotation, covariance with the unexcited directions at a
/// uniform angle's variance) -> theta about the nominal mounting less the systematic mean ->
/// Mahalanobis distance under prior + systematic + window covariance -> the same under the other
/// axes convention of the DVL, to name it.
#include "dvlinit/pipeline/prior_check.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <sstream>

#include "dvlinit/core/so3.hpp"
#include "dvlinit/logs/frames.hpp"
#include "dvlinit/pipeline/baseline.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

namespace dvlinit::pipeline {

namespace {

/// The two tests of the file comment for a window whose DVL axes are turned by A (v_d -> A v_d):
/// d^2, and the largest excess of an Euler angle beyond its range in sigmas (0 inside).
struct Conflict {
  double d2 = 0.0, range_excess_sigma = 0.0;
  int angle = -1;  ///< the angle of that excess
  bool agrees() const { return d2 <= kPriorConflictChi2 && range_excess_sigma <= kRangeSigmas; }
};

Conflict conflict(const Series3& ref, const Series3& dvl, const Mat3& A,
                  const SensorProfile& profile, Mat3* T_window) {
  const Series3 turned = dvl * A.transpose();
  const Correction w = baseline_correction(ref, turned, profile);
  const Mat3 T = w.T_d_to_b.value_or(Mat3::Identity());
  if (T_window) *T_window = T;
  const TermPrior prior = profile_prior(profile);
  const SystematicPrior sys = systematic_prior(profile);
  const Vec3 theta = log_so3(T * prior.T0.transpose()) - sys.mean.head<3>();
  const Mat3 C = prior.covariance.topLeftCorner<3, 3>() + sys.covariance.topLeftCorner<3, 3>() +
                 w.covariance.topLeftCorner<3, 3>();
  Conflict c;
  c.d2 = theta.dot(C.ldlt().solve(theta));
  // The ranges are uniform: nothing beyond them. An angle the window determines (its sigma under
  // a quarter of the range) outside range + kRangeSigmas of its own and the systematic spread.
  // The angles and sigmas are the window posterior's (physics): its roll stays at the prior where
  // the window does not excite it, so pitch and yaw keep the sigmas the mean direction gives them
  // (the SVD's would carry an undetermined roll into them).
  const Correction p = physics_correction(ref, turned, profile);
  const Vec3 e = p.euler_deg();
  const Vec3 s = p.euler_sigma_deg();
  for (int i = 0; i < 3; ++i) {
    if (!(s[i] < 0.25 * profile.misalignment_range_deg[i])) continue;
    double off = std::abs(e[i] - profile.nominal_euler_deg[i]);
    off = std::min(off, 360.0 - off);
    const double sd = std::hypot(s[i], profile.systematic.rotation_sd_deg[i]);
    const double excess = (off - profile.misalignment_range_deg[i]) / sd;
    if (excess > c.range_excess_sigma) {
      c.range_excess_sigma = excess;
      c.angle = i;
    }
  }
  return c;
}

}  // namespace

PriorAgreement check_prior_agreement(const Series3& v_b_ref, const Series3& v_d_meas,
                                     const SensorProfile& profile) {
  PriorAgreement a;
  Mat3 T;
  const Conflict c = conflict(v_b_ref, v_d_meas, Mat3::Identity(), profile, &T);
  a.d2 = c.d2;
  a.range_excess_sigma = c.range_excess_sigma;
  a.agrees = c.agrees();
  a.window_euler_deg = matrix_to_euler_deg(T);
  a.angle_from_nominal_deg = log_so3(T * profile.nominal_T_d_to_b().transpose()).norm() * kRadToDeg;
  static const char* names[] = {"roll", "pitch", "yaw"};
  std::ostringstream m;
  m << "the calibration window's own rotation (SVD) is euler " << euler_text(a.window_euler_deg)
    << " deg, " << std::lround(a.angle_from_nominal_deg) << " deg from the sensor profile "
    << profile.name << "'s nominal mounting " << euler_text(profile.nominal_euler_deg)
    << " deg (prior half-range " << euler_text(profile.misalignment_range_deg)
    << " deg; distance d^2 = " << std::lround(a.d2) << ", agreement below " << kPriorConflictChi2;
  if (c.angle >= 0)
    m << "; " << names[c.angle] << " outside its range by "
      << std::lround(10 * c.range_excess_sigma) / 10.0 << " sigma, agreement below "
      << kRangeSigmas;
  m << ")";
  if (!a.agrees) {
    // The DVL read in the other convention: FLU <-> FRD turns its vectors by P.
    const Mat3 P = logs::flu_frd();
    a.other_convention_agrees = conflict(v_b_ref, v_d_meas, P, profile, nullptr).agrees();
    m << ": the data and the prior disagree";
  }
  a.message = m.str();
  return a;
}

}  // namespace dvlinit::pipeline
