#pragma once
/// What an initialization produces and how it is applied: every method's result
/// is an affine map of the measured DVL, v_hat = A v_d_meas + c, in the body frame.
///   baseline:   A = s T_d^b,              c = 0
///   neural:     A = diag(1 + k) T_d^b,    c = b        (PROTOCOL section 4)
///   oracle:     A = T_d^b diag(1/(1+k)),  c = -A pinv(H) bias_beam
/// Beside the map, the terms it was built from and their covariance (PROTOCOL section 4:
/// every estimate carries a 1-sigma per term), over x = [theta, k, b]:
///   theta  rotation error vector in the body frame [rad]: T_true = exp([theta]x) T_hat;
///   k      per-axis scale terms [fraction], b per-axis biases [m/s] of v_hat = (1 + k) .* u + b.
/// The Euler angles' covariance follows from theta's through one Jacobian, so the coupling of
/// roll, pitch and yaw (a roll error about the velocity shows in pitch and yaw) is kept.
/// The installation posterior (install_posterior.hpp) adds the DVL's time offset dt [s] and lever
/// arm l_b [m]: x13 = [theta, k, b, dt, l_b], with one covariance of all 13 (PROTOCOL section 4c),
/// and gives two answers: sigma (b), the installation's own terms for another recording of the
/// vehicle (the estimate itself), and sigma (a), this log's installation (this_log).
#include <optional>
#include <string>

#include "dvlinit/core/geometry.hpp"
#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/frames.hpp"

namespace dvlinit::pipeline {

using Vec9 = Eigen::Matrix<double, 9, 1>;
/// The rotation sigma [rad] (10 deg) up to which the Euler angles' covariance is linearised.
inline constexpr double kLinearEulerLimitRad = 10.0 * kDegToRad;
using Mat9 = Eigen::Matrix<double, 9, 9>;
/// The terms of the installation posterior: [theta (3), k (3), b (3), dt, l_b (3)].
inline constexpr int kTerms13 = 13;
using Vec13 = Eigen::Matrix<double, 13, 1>;
using Mat13 = Eigen::Matrix<double, 13, 13>;

/// Which axes the scale terms k act on.
enum class ScaleAxes {
  dvl,  ///< v_hat = T_d^b ((1 + k) .* v_d_meas) + b: the DVL's own axes (every method but the seed)
  body  ///< v_hat = (1 + k) .* (T_d^b v_d_meas) + b: the body axes (the seed paper's DCNet)
};

/// Sigma (a) of an installation posterior: this log's own installation (the apparent terms, the
/// base sensor's own misalignment and scale and the floor included), for a filter started on this
/// log.
struct ThisLogEstimate {
  Mat3 T_d_to_b = Mat3::Identity();
  Vec3 k = Vec3::Zero(), b = Vec3::Zero();
  double dt_s = 0.0;
  Vec3 lever_arm_m = Vec3::Zero();
  Mat13 covariance = Mat13::Zero();  ///< over x13, theta about T_d_to_b
};

struct Correction {
  std::string method;            ///< row name of the report
  Mat3 A = Mat3::Identity();     ///< linear part (DVL frame -> body frame)
  Vec3 c = Vec3::Zero();         ///< offset [m/s], body frame
  std::optional<Mat3> T_d_to_b;  ///< the rotation estimate, when the method makes one
  Vec3 k = Vec3::Zero();         ///< per-axis scale terms (fraction), for reports
  Vec3 b = Vec3::Zero();         ///< per-axis bias terms [m/s], for reports
  /// Covariance of [theta (rad), k, b] (see the file comment); meaningful when has_covariance.
  Mat9 covariance = Mat9::Zero();
  bool has_covariance = false;  ///< false: the method states no uncertainty
  bool estimates_k = true;      ///< false: k is fixed at 0 by the method (not an estimate)
  bool estimates_b = true;      ///< false: b is fixed at 0 by the method (not an estimate)
  ScaleAxes scale_axes = ScaleAxes::dvl;  ///< the axes k acts on (the form of A)
  /// Per term of x13, the sigma the window leaves over the prior's (of the apparent terms;
  /// uncertainty.hpp): below 0.5 the window determines the term, near 1 the prior does. Empty when
  /// the method has no prior (the last 4 are 1 where the installation is not modelled).
  std::optional<Vec13> prior_ratio;
  /// Per term of x13, how far the data moved its mean from the prior's, in prior sigmas: a term
  /// is at its prior only where the data moved neither its sigma nor its mean.
  std::optional<Vec13> prior_shift;
  /// The installation terms (install_posterior.hpp), when the method models them: the DVL's time
  /// offset [s] and lever arm [m], and the covariance of all 13 terms (its top-left 9 x 9 is
  /// `covariance`).
  bool estimates_install = false;
  double dt_s = 0.0;
  Vec3 lever_arm_m = Vec3::Zero();
  Mat13 covariance13 = Mat13::Zero();
  /// Sigma (a), where the method distinguishes it from the estimate's own (sigma (b)).
  std::optional<ThisLogEstimate> this_log;

  /// v_hat = A v + c, row by row.
  Series3 apply(const Series3& v_d_meas) const;
  /// The terms' form: v_hat = T_d^b ((1 + k) .* v) + b (ScaleAxes::dvl), or the seed's
  /// (1 + k) .* (T_d^b v) + b (ScaleAxes::body).
  static Correction from_terms(std::string method, const Mat3& T_d_to_b, const Vec3& k,
                               const Vec3& b, ScaleAxes axes = ScaleAxes::dvl);
  /// Rotation only (ResAlignNet without calibration).
  static Correction rotation_only(std::string method, const Mat3& T_d_to_b);

  /// [phi, theta, psi] of T_d^b [deg] (zeros without a rotation).
  Vec3 euler_deg() const;
  /// Covariance of the Euler angles [deg^2]: J cov_theta J^T (euler_jacobian_deg) while every
  /// rotation sigma is below kLinearEulerLimitRad; beyond, that direction's part is the second
  /// moment of the angles over turns spread along it (the Jacobian does not follow them that far).
  Mat3 euler_covariance_deg2() const;
  /// 1-sigma of the Euler angles [deg], of k and of b [m/s] (zeros without a covariance).
  Vec3 euler_sigma_deg() const;
  Vec3 k_sigma() const;
  Vec3 b_sigma() const;
  /// 1-sigma of dt [s] and of the lever arm [m] (zeros where not modelled).
  double dt_sigma_s() const;
  Vec3 lever_arm_sigma_m() const;
  /// The covariance of x13 (the 9 terms' with zeros for dt and l_b where not modelled).
  Mat13 full_covariance() const;
};

/// Sigma (a)'s terms of an estimate: its this_log where it has one, else its own terms with their
/// covariance over x13.
ThisLogEstimate this_log_or_own(const Correction& c);
/// Sigma (a) as a correction: this_log_or_own's terms, their 9 x 9 covariance and x13's (dt and
/// the lever arm), with c's method, scale axes and which terms it estimates.
Correction this_log_correction(const Correction& c);

/// An estimate made in FRD (the DVL's axes as read, turned to FRD) expressed as the log gives its
/// vectors (PROTOCOL section 1): the body in `frame`'s convention (B: P = diag(1, -1, -1) for
/// FLU, I for FRD) and the DVL in its axes as logged (dvl_axes = A, v_frd = A v_logged). T and
/// the map A turn as B T A, c and b as B c, k stays (it acts on the DVL's axes; where A is a
/// change of signs, as for flu and frd, these are the logged axes), and the covariance of
/// [theta, k, b] as M C M^T with M = diag(B, I, B) (theta is a body-frame rotation vector), the
/// lever arm as B l. With A = P (a twist in the body's FLU axes) T turns as P T P, Euler angles
/// [phi, -theta, -psi]; with A = I (a DVL logging its own FRD axes) as P T: the half turn is in it.
Correction in_body_frame(const Correction& frd, logs::BodyFrame frame,
                         const Mat3& dvl_axes = Mat3::Identity());

/// Rotates a series: out.row(i) = R * v.row(i).
Series3 rotate(const Mat3& R, const Series3& v);

}  // namespace dvlinit::pipeline
