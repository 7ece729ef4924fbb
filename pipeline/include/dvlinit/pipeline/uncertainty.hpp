#pragma once
/// Uncertainty of an initialization (PROTOCOL section 4a): what a calibration window determines of
/// the terms, what it leaves to the sensor profile's prior, and the covariance of every term.
///
/// The window posterior. Body frame, sample i of a window of N, unknowns x = [theta, k, b]:
///   v_b_ref[i] = exp([theta]x) T0 ((1 + k) .* v_d_meas[i]) + b + e[i]
/// (the scale per DVL axis, as a DVL has it and as the ETC applies it: PROTOCOL section 4),
/// with e[i] Gaussian per axis a of variance sigma_a^2 f_a t_a: sigma_a from the residuals of the
/// fit over their N - 3 degrees of freedom, f_a the variance factor of a window mean under their
/// lag-1 autocorrelation rho_a
///   f = (1 + rho) / (1 - rho) - 2 rho (1 - rho^N) / (N (1 - rho)^2)   (1 for white residuals),
/// because slow errors (a time offset, a lever arm, the reference's own errors) average out over a
/// window far less than white noise does, so that the window holds N_eff = N / f independent
/// samples; and t_a = nu / (nu - 2), nu = N_eff - 3, the variance of the Student-t that a sigma
/// estimated from those N_eff samples gives (1.1 for 25 white samples). The information about the
/// rotation is taken from u = T v_d_meas, which holds the DVL's noise: over N samples that noise
/// alone adds N s^2 (tr(M) I - M) to it (M = D W D, s^2 the DVL noise per axis), information about
/// a rotation the vehicle never excited. It is subtracted (errors in variables), with s^2 taken
/// as the whole residual variance (its DVL share is not known), and the block kept positive
/// semi-definite. With a Gaussian
/// prior N(x0, P) the MAP estimate comes from Gauss-Newton on SO(3) (left perturbations) and its
/// covariance is (J^T W J + P^-1)^-1. On a nearly constant-velocity window J^T W J is close to
/// singular along the rotation about the velocity (roll) and along (k_a, b_a) beyond the one
/// combination (1 + k_a) u_a + b_a each axis sees: there the prior decides and the posterior sigma
/// stays the prior's. A term counts as determined by the window when its posterior sigma is below
/// half its prior sigma.
///
/// The prior. The sensor profile's (sensor_profile.hpp): the installation's Euler angles about
/// the nominal mounting, k and b about 0, each uniform range read as a Gaussian of its variance.
///
/// The systematic terms. What the window determines are the apparent terms of the DVL in the
/// data: the installation's on top of the base sensor's own misalignment and scale f and of the
/// floor of unmodelled velocity error (which a window takes for a bias), none of which a window
/// can tell apart. With f ~ N(m, F) independent of the installation's terms x ~ N(x0, P), the
/// apparent terms have the prior N(x0 + m, P + F); the window posterior of the apparent terms
/// N(x_app, C_app) then gives the installation's terms by the linear-Gaussian step
///   G = P (P + F)^-1,  x = x0 + G (x_app - m - x0),  C = P - G P + G C_app G^T.
/// Where the window determines a term that f blurs (k_x, pitch, yaw) x is the data's value less
/// f's mean, drawn towards the prior by G, and C is about F; where it does not, C stays P.
/// m and F come from the profile (measured on logs with GT by measure_systematic, dvl_priors).
#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/vehicle_log.hpp"
#include "dvlinit/noise/etc.hpp"
#include "dvlinit/pipeline/correction.hpp"
#include "dvlinit/pipeline/sensor_profile.hpp"

namespace dvlinit::pipeline {

/// Lag-1 autocorrelation of a series about its mean, clamped to [0, max_rho] (0 for < 3 values).
double lag1_autocorrelation(const Eigen::VectorXd& e, double max_rho = 0.99);
/// Var(mean of n AR(1) samples) / (sigma^2 / n): the formula of the file comment, in [1, n].
double ar1_mean_variance_factor(double rho, std::size_t n);

/// Residual statistics of a window fit, per body axis.
struct ResidualNoise {
  Vec3 sigma_mps = Vec3::Zero();    ///< RMS of the residuals over N - params_per_axis [m/s]
  Vec3 rho = Vec3::Zero();          ///< lag-1 autocorrelation
  Vec3 mean_factor = Vec3::Ones();  ///< ar1_mean_variance_factor of rho
  Vec3 t_factor = Vec3::Ones();     ///< student_t_variance_factor of N / mean_factor
  /// Weight of one sample per axis, 1 / (sigma^2 f t), with sigma at least min_sigma_mps.
  Vec3 weights(double min_sigma_mps) const;
};
/// white: the sensor's errors are known to be white (sensor profile), so no autocorrelation is
/// estimated (a lag-1 estimate of white residuals, clamped at 0, is positive half the time and
/// would widen every sigma by some 15 % on 25 samples).
ResidualNoise residual_noise(const Series3& residual, int params_per_axis, bool white = false);
/// nu / (nu - 2) with nu = n_eff - params: the variance of a Student-t over that of the Gaussian
/// with the same scale, when the scale (the noise sigma) is estimated from n_eff independent
/// samples with params fitted (3 below nu = 3).
double student_t_variance_factor(double n_eff, int params);

/// The errors-in-variables correction of the file comment: `info` (3 x 3, rotation) less
/// n s^2 (tr(M) I - M), M = diag(one_plus_k) diag(w) diag(one_plus_k), s^2 = dvl_var, projected
/// onto the positive semi-definite matrices.
Mat3 rotation_information_without_noise(const Mat3& info, std::size_t n, double dvl_var,
                                        const Vec3& w, const Vec3& one_plus_k);
/// s^2 of the correction from a residual noise: the mean residual variance (the DVL's share of
/// the residual is not known: all of it, the conservative end).
double dvl_noise_variance(const ResidualNoise& noise);

/// Gaussian prior of one window posterior on x = [theta, k, b] about the rotation T0.
struct TermPrior {
  Mat3 T0 = Mat3::Identity();      ///< prior mean of T_d^b (theta = 0 there)
  Vec9 mean = Vec9::Zero();        ///< prior mean of [theta, k, b]
  Mat9 covariance = Mat9::Zero();  ///< prior covariance
};

/// Rotation-vector covariance about T0 of independent Euler-angle sigmas [deg]:
/// J^-1 diag(sigma^2) J^-T with J = euler_jacobian_deg(T0).
Mat3 rotation_covariance_from_euler(const Mat3& T0, const Vec3& euler_sigma_deg);
/// The profile's prior of the installation's terms: T_d^b about the nominal mounting (its Euler
/// sigmas), k at 0, b at 0 with covariance T_nom s^2 (H^T H)^-1 T_nom^T (s the beam-bias sigma).
TermPrior profile_prior(const SensorProfile& profile);

/// The base sensor's own terms over x = [theta, k, b] (file comment): their mean (rotation and
/// scale) and covariance F (rotation, scale, and the floor of unmodelled velocity error on b).
struct SystematicPrior {
  Vec9 mean = Vec9::Zero();
  Mat9 covariance = Mat9::Zero();
};
SystematicPrior systematic_prior(const SensorProfile& profile);

struct PosteriorOptions {
  bool fit_terms = true;        ///< false: rotation only, k = b = 0 with sigma 0
  int noise_iterations = 4;     ///< re-estimations of the residual noise
  int gauss_newton_steps = 3;   ///< per noise estimate
  double min_sigma_mps = 1e-4;  ///< lower bound of the residual sigma per axis [m/s]
  bool white_noise = false;     ///< the residuals are white (the profile's noise.correlation)
};

/// The window posterior (file comment) with its diagnostics.
struct WindowPosterior {
  Correction correction;            ///< MAP estimate and covariance (floor not yet added)
  ResidualNoise noise;              ///< at the solution
  Mat9 information = Mat9::Zero();  ///< J^T W J at the solution (the window alone)
  Vec9 prior_sigma = Vec9::Zero();  ///< sqrt(diag) of the ETC prior's covariance
};

/// A term counts as determined by the window when its prior_ratio is below this.
inline constexpr double kDeterminedRatio = 0.5;
/// ... or when the window moved its mean by more than this many prior sigmas (prior_shift).
inline constexpr double kPriorShift = 1.0;

/// The posterior of the installation's terms: the apparent terms fitted under the prior
/// N(x0 + m, P + F), then the step of the file comment (systematic empty: the fit itself). The
/// Gauss-Newton iterations start at `start` (default: the prior's T0). It is the installation
/// posterior of install_posterior.hpp without dt and lever arm, with its errors-in-variables
/// correction (which replaces the subtraction of the rotation information described above).
WindowPosterior window_posterior(std::string method, const Series3& v_b_ref,
                                 const Series3& v_d_meas, const TermPrior& prior,
                                 const PosteriorOptions& options = {},
                                 const SystematicPrior& systematic = {},
                                 const Mat3* start = nullptr);

/// Covariance of one corrected velocity v_hat = T ((1 + k) .* v) + b [m^2/s^2]: the estimate's
/// J cov J^T with J = d v_hat / d x = [-[u]x, T diag(v), I] (u = T ((1 + k) .* v); for the seed's
/// body-axis form (1 + k) .* (T v) + b: [-D [T v]x, diag(T v), I], D = diag(1 + k)), plus the
/// input's own covariance of v carried through A (when given).
Mat3 corrected_velocity_covariance(const Correction& correction, const Vec3& v_d_meas,
                                   const Mat3* input = nullptr);

/// Names of the 9 terms in the order of x: the rotation-vector axes, then k and b per axis.
const std::vector<std::string>& term_names();

/// The uncertainty of an estimate for estimate.json: the covariance over x with its order and
/// units, the Euler angles' covariance, each reported term's sigma over its stated prior sigma, and
/// the terms at their prior (prior_ratio >= kDeterminedRatio: the window does not determine them).
nlohmann::ordered_json uncertainty_json(const Correction& correction, const SensorProfile& profile);

/// The systematic terms of a base sensor from logs with GT (dvl_priors; any log read_log reads:
/// logs::log_calibration_window cuts a regular log's own samples, resamples any other on its
/// valid spans, each window once): every window of window_s (every stride_s) whose GT body
/// velocity varies by less than max_std_mps per axis is fitted as a
/// window posterior of the recorded DVL on the GT under `profile`'s prior with no systematic terms
/// (the installation is the identity there, so every estimated term is the sensor's own); per
/// term, over the windows that determine it, each recording's mean, then the mean over recordings
/// and the predictive spread of a new window (the spread of the recordings' means, inflated for
/// their number, plus the spread within a recording; file comment of dvl_priors). Throws
/// DataError when no window qualifies.
SystematicTerms measure_systematic(const std::vector<logs::VehicleLog>& logs,
                                   const SensorProfile& profile, double window_s = 25.0,
                                   double stride_s = 5.0, double max_std_mps = 0.03);

}  // namespace dvlinit::pipeline
