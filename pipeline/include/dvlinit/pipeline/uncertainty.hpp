#pragma once
/// Uncertainty of an initialization (PROTOCOL section 4): what a calibration window determines of
/// the terms, what it leaves to a stated prior, and the 1-sigma of every term.
///
/// The window posterior. Body frame, sample i of a window of N, unknowns x = [theta, k, b]:
///   v_b_ref[i] = (1 + k) .* (exp([theta]x) T0 v_d_meas[i]) + b + e[i],
/// with e[i] Gaussian per axis a of variance sigma_a^2 f_a: sigma_a from the residuals of the fit,
/// f_a the variance factor of a window mean under their lag-1 autocorrelation rho_a
///   f = (1 + rho) / (1 - rho) - 2 rho (1 - rho^N) / (N (1 - rho)^2)   (1 for white residuals),
/// because the slow errors of a real DVL (a time offset, a lever arm, the GT's own errors)
/// average out over a window far less than white noise does. The information about the rotation
/// is taken from u = T v_d_meas, which holds the DVL's noise: over N samples that noise alone
/// adds N s^2 (tr(M) I - M) to it (M = D W D, s^2 the DVL noise per axis), information about a
/// rotation the vehicle never excited. It is subtracted (errors in variables), with s^2 taken as
/// half the residual variance (the residual holds the reference's noise too), and the block kept
/// positive semi-definite; without it a straight window would state a roll of some 10 deg from
/// noise alone. With a Gaussian prior N(x0, P) the
/// MAP estimate comes from Gauss-Newton on SO(3) (left perturbations) and its covariance is
/// (J^T W J + P^-1)^-1. On a nearly constant-velocity window J^T W J is close to singular along
/// the rotation about the velocity (roll) and along (k_a, b_a) beyond the one combination
/// (1 + k_a) u_a + b_a each axis sees: there the prior decides and the posterior sigma stays the
/// prior's. A term counts as determined by the window when its posterior sigma is below half its
/// prior sigma.
///
/// The floor. What the window determines are the apparent terms of the DVL in the data: the
/// ETC's on top of the base sensor's own residual misalignment and scale f, which no window can
/// tell apart (A-KIT's recorded DVL sits 0.3-1.4 deg in yaw and -0.9..+0.7 % in scale from its
/// GT on straight runs). With f ~ N(0, F) independent of the ETC's terms x ~ N(x0, P), the
/// apparent terms have the prior N(x0, P + F); the window posterior of the apparent terms
/// N(x_app, C_app) then gives the ETC's terms by the linear-Gaussian step
///   G = P (P + F)^-1,  x = x0 + G (x_app - x0),  C = P - G P + G C_app G^T.
/// Where the window determines a term that the floor blurs (k_x, pitch, yaw) x is the data's
/// value drawn towards the prior by G and C is about the floor's F; where it does not, C stays P.
/// F is measured on logs with GT (measure_base_floor, dvl_priors) and stated with the priors.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/noise/etc.hpp"
#include "dvlinit/pipeline/correction.hpp"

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
  /// Weight of one sample per axis, 1 / (sigma^2 f), with sigma at least min_sigma_mps.
  Vec3 weights(double min_sigma_mps) const;
};
ResidualNoise residual_noise(const Series3& residual, int params_per_axis);

/// The errors-in-variables correction of the file comment: `info` (3 x 3, rotation) less
/// n s^2 (tr(M) I - M), M = diag(one_plus_k) diag(w) diag(one_plus_k), s^2 = dvl_var, projected
/// onto the positive semi-definite matrices.
Mat3 rotation_information_without_noise(const Mat3& info, std::size_t n, double dvl_var,
                                        const Vec3& w, const Vec3& one_plus_k);
/// s^2 of the correction from a residual noise: half the mean residual variance.
double dvl_noise_variance(const ResidualNoise& noise);

/// The base sensor's own terms, which the window cannot tell from the ETC's (file comment).
struct BaseFloor {
  Vec3 rotation_deg = Vec3::Zero();  ///< 1-sigma of its misalignment about body x, y, z [deg]
  Vec3 k = Vec3::Zero();             ///< 1-sigma of its scale per body axis [fraction]
  std::size_t windows = 0;           ///< windows it was measured on (0: stated, not measured)
  std::string source;                ///< where it was measured
};

/// What is assumed of an installation before a window is seen (PROTOCOL section 4). Defaults:
/// the training ETC ranges of PROTOCOL section 3 (each Euler angle U(-7, 7) deg, scale
/// U(-1, 1) %, beam bias U(-0.001, 0.001) m/s) read as Gaussians of the same variance, and the
/// floor of configs/priors.toml.
struct StatedPriors {
  Vec3 euler_sigma_deg = Vec3::Constant(4.0414518843);  ///< per angle of T_d^b [deg]
  Vec3 k_sigma = Vec3::Constant(0.0057735027);          ///< per axis [fraction]
  double bias_beam_sigma_mps = 0.00057735027;           ///< per beam [m/s]; b = -T pinv(H) bias
  BaseFloor floor;                                      ///< added to every estimate's covariance

  /// Uniform ranges [lo, hi] read as N((lo + hi) / 2 = 0 assumed, (hi - lo)^2 / 12).
  static StatedPriors from_ranges(const noise::EtcRanges& ranges);
  bool is_valid(std::string* why) const;
  nlohmann::ordered_json to_json() const;
};

/// Gaussian prior of one window posterior on x = [theta, k, b] about the rotation T0.
struct TermPrior {
  Mat3 T0 = Mat3::Identity();      ///< prior mean of T_d^b (theta = 0 there)
  Vec9 mean = Vec9::Zero();        ///< prior mean of [theta, k, b]
  Mat9 covariance = Mat9::Zero();  ///< prior covariance
};

/// Rotation-vector covariance about T0 of independent Euler-angle sigmas [deg]:
/// J^-1 diag(sigma^2) J^-T with J = euler_jacobian_deg(T0).
Mat3 rotation_covariance_from_euler(const Mat3& T0, const Vec3& euler_sigma_deg);
/// The stated prior about T0: k at 0, b at 0 with covariance T0 s^2 (H^T H)^-1 T0^T.
TermPrior stated_prior(const StatedPriors& priors, const Mat3& T0);

struct PosteriorOptions {
  bool fit_terms = true;        ///< false: rotation only, k = b = 0 with sigma 0
  int noise_iterations = 4;     ///< re-estimations of the residual noise
  int gauss_newton_steps = 3;   ///< per noise estimate
  double min_sigma_mps = 1e-4;  ///< lower bound of the residual sigma per axis [m/s]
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

/// The posterior of the ETC's terms: the apparent terms fitted under the prior P + F, then the
/// step of the file comment (floor empty: F = 0, the fit itself).
WindowPosterior window_posterior(std::string method, const Series3& v_b_ref,
                                 const Series3& v_d_meas, const TermPrior& prior,
                                 const PosteriorOptions& options = {}, const BaseFloor& floor = {});

/// F of a floor over [theta, k, b] (b has none).
Mat9 floor_covariance(const BaseFloor& floor);
/// Adds F to a covariance (for the baseline, which has no prior to deconvolve against):
/// rotation always, k when the method estimates it.
void add_floor(Correction& correction, const BaseFloor& floor, bool scale_terms);

/// Covariance of one corrected velocity v_hat = (1 + k) .* (T v) + b [m^2/s^2]: the estimate's
/// J cov J^T with J = d v_hat / d x = [-D [u]x, diag(u), I] (u = T v, D = diag(1 + k)), plus the
/// input's own covariance of v carried through A (when given).
Mat3 corrected_velocity_covariance(const Correction& correction, const Vec3& v_d_meas,
                                   const Mat3* input = nullptr);

/// Names of the 9 terms in the order of x: the rotation-vector axes, then k and b per axis.
const std::vector<std::string>& term_names();

/// The uncertainty of an estimate for estimate.json: the covariance over x with its order and
/// units, the Euler angles' covariance, each reported term's sigma over its stated prior sigma, and
/// the terms at their prior (prior_ratio >= kDeterminedRatio: the window does not determine them).
nlohmann::ordered_json uncertainty_json(const Correction& correction, const StatedPriors& priors);

/// The floor of a base sensor from logs with GT: every window of window_s (every stride_s) whose
/// GT body velocity varies by less than max_std_mps per axis is fitted as a window posterior of
/// the recorded DVL on the GT (the ETC is the identity there, so every estimated term is the
/// sensor's own); per term the floor is sqrt(max(0, mean(estimate^2) - mean(posterior sigma^2)))
/// over the windows that determine it, 0 for terms no window determines. Throws DataError when no
/// window qualifies.
BaseFloor measure_base_floor(const std::vector<Trajectory>& trajectories, double window_s = 25.0,
                             double stride_s = 5.0, double max_std_mps = 0.03);

}  // namespace dvlinit::pipeline
