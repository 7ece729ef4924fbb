#pragma once
/// The installation posterior (PROTOCOL section 4c): one posterior over every term of a DVL's
/// installation that a calibration window holds,
///   x = [theta (3), k (3), b (3), dt, l_b (3)]            (13 terms, kTerms13)
/// with the model, body frame (FRD), sample i of the window at time t_i,
///   v_b_ref(t_i) = exp([theta]x) T0 ((1 + k) .* v_d_meas(t_i - dt)) + b - omega_b(t_i) x l_b +
///   e_i:
/// the DVL reports the velocity of dt seconds later, at its position l_b (install.hpp), turned and
/// scaled by the correction model of PROTOCOL section 4. v_d_meas is read at t_i - dt by
/// Catmull-Rom interpolation of the whole series (a sample whose four neighbours would leave the
/// series is left out), omega_b is the log's body rate. Without a body rate l_b has no effect and
/// stays at its prior; dt needs none (it acts where the velocity changes), and on a window of
/// constant velocity it stays at its prior as well. The prior: the sensor profile's mounting,
/// terms and [installation] (its dt and lever arm), each Gaussian.
///
/// The noise sits where the sensors put it. e_i = n_ref(t_i) - T D n_dvl(t_i - dt) + slow errors,
/// the DVL's white noise S (its own frame, any shape: beam level, per axis) read through the
/// interpolation (its covariance times g0, the sum of the squared weights). S is measured on the
/// window by the cross moment of consecutive differences: the residual's dr = dn_ref - A dn_dvl
/// and the model's da = dv + A dn_dvl share only the DVL's noise, E[dr da^T] = -g1 A S A^T (A =
/// T D, g1 the interpolation's lag-1 factor; the signal and the reference's noise drop out), with
/// the relative variance of its scale from the spread of the per-pair products.
///
/// Errors in variables. The DVL's noise is in the regressor: least squares attenuates k_a by
/// var(v_a) / (var(v_a) + s^2) where the axis' excitation is small against the noise (k_y, k_z of
/// a long straight run), and a rotation likewise. The fit minimises the corrected objective
/// (Fuller 1987, "Measurement Error Models", corrected least squares)
///   Phi(x) = 1/2 sum_i r_i^T W r_i - 1/2 sum_i tr(W S_dvl,i(theta, k)) + 1/2 |x - x0|^2_{P^-1},
/// S_dvl,i = g0 T D S D T^T the DVL noise's share of the residual's covariance, whose
/// expectation no longer depends on x through that noise. W = diag(1 / (s_a^2 f_a t_a)) per axis
/// from the residuals, as the window posterior (uncertainty.hpp): autocorrelation and Student-t
/// factors. Its covariance is the sandwich A^-1 B A^-1 (A the Hessian of Phi, B = J^T W J + P^-1
/// the variance of its score), plus the uncertainty of S's scale through the fit's sensitivity to
/// it.
///
/// dt enters nonlinearly: a grid over the prior's +- 3 sigma (every quarter sample, dt held, the
/// other terms fitted) gives the start, then Gauss-Newton on all terms. The DVL is read at t - dt
/// through a 16-tap Lanczos kernel (fewer taps within 8 samples of an end), nearly all-pass, so
/// that its white noise keeps its variance at every fractional shift (a 4-tap interpolator keeps 64
/// % of it half-way, a ripple of one sample's period in the objective). dt's regressor is the
/// reference's local slope over about 1 s (at least 2 samples each side), not a central difference:
/// on a window with little excitation the difference's noise, even with its expectation taken off,
/// made dt look determined where it was not (25 s straight at 1 Hz: mean z^2 of dt about 3). The
/// result is the posterior of the apparent terms (sigma (a): this log's installation) and, after
/// the systematic step of uncertainty.hpp, of the installation's own terms (sigma (b): another
/// recording of the same vehicle).
#include <optional>
#include <string>

#include "dvlinit/pipeline/correction.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/sensor_profile.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

namespace dvlinit::pipeline {

/// The calibration data of one estimate: whole regular series and the window's samples.
struct CalibrationData {
  const Series3& v_b_ref;            ///< reference, body frame [m/s]
  const Series3& v_d_meas;           ///< DVL, DVL frame [m/s]
  std::size_t start = 0, count = 0;  ///< the window [start, start + count)
  double rate_hz = 0.0;              ///< the series' rate [Hz]
  const Series3* omega_b = nullptr;  ///< body rate [rad/s] of every sample (nullptr: none)
  Series3 ref_window() const {
    return v_b_ref.middleRows(static_cast<Eigen::Index>(start), static_cast<Eigen::Index>(count));
  }
  Series3 dvl_window() const {
    return v_d_meas.middleRows(static_cast<Eigen::Index>(start), static_cast<Eigen::Index>(count));
  }
};

/// The base sensor's own terms over x13 (uncertainty.hpp's SystematicPrior; none on dt and l_b).
struct SystematicPrior13 {
  Vec13 mean = Vec13::Zero();
  Mat13 covariance = Mat13::Zero();
};

/// The Gaussian prior of the 13 terms about the rotation T0.
struct TermPrior13 {
  Mat3 T0 = Mat3::Identity();
  Vec13 mean = Vec13::Zero();
  Mat13 covariance = Mat13::Zero();
};
/// The profile's prior (profile_prior, and [installation] for dt and l_b; a profile without it
/// gives dt and l_b a prior of 0 with a zero covariance, so that they are not modelled).
TermPrior13 profile_prior13(const SensorProfile& profile);
/// The systematic terms over the 13 (systematic_prior; none on dt and l_b).
SystematicPrior13 systematic_prior13(const SensorProfile& profile);

struct InstallPosteriorOptions {
  bool fit_terms = true;     ///< false: rotation only, k = b = 0 held (the alignment stage)
  bool install = true;       ///< model dt and l_b (false: the window posterior of 9 terms)
  bool eiv = true;           ///< the corrected objective (file comment); false: plain least squares
  bool white_noise = false;  ///< the residuals are white (the profile's [noise] white)
  int noise_iterations = 4;  ///< re-estimations of the noise and the weights
  int gauss_newton_steps = 3;   ///< per noise estimate
  double min_sigma_mps = 1e-4;  ///< lower bound of the residual sigma per axis [m/s]
  double max_dt_s = 5.0;        ///< the dt grid stays within +- this [s]
};
/// The options of a sensor profile (noise ranges, whiteness).
InstallPosteriorOptions posterior_options(const SensorProfile& profile);

/// The posterior of one window with its diagnostics.
struct InstallPosterior {
  Correction correction;  ///< sigma (b) (the installation's terms); this_log holds sigma (a)
  ResidualNoise noise;    ///< at the solution
  Vec3 dvl_noise_mps = Vec3::Zero();  ///< the DVL's white noise measured, per DVL axis [m/s]
  std::size_t samples = 0;            ///< window samples fitted (those whose interpolation fits)
  Mat13 information = Mat13::Zero();  ///< J^T W J at the solution (the window alone)
};

/// The posterior of the file comment. `start`: the first rotation of Gauss-Newton (default the
/// prior's T0). Throws std::invalid_argument on a window of fewer than 3 usable samples or a
/// non-finite value.
InstallPosterior install_posterior(std::string method, const CalibrationData& data,
                                   const TermPrior13& prior, const InstallPosteriorOptions& options,
                                   const SystematicPrior13& systematic = {},
                                   const Mat3* start = nullptr);

/// The installation terms of an estimate, to apply it (apply_estimate): its dt and lever arm with
/// their sigmas; zero terms where it does not model them.
InstallTerms install_terms_of(const Correction& c);

}  // namespace dvlinit::pipeline
