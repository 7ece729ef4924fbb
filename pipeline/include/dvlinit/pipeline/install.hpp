#pragma once
/// Installation calibration (beyond the seed paper): the DVL time offset dt, the
/// lever arm l_b and a residual rotation R, fixed properties of an installation,
/// estimated once from logs with some turning and removed from every later log.
///
/// Model (body frame, the recorded DVL of a log with GT attitude):
///   v_dvl(t) = R (v_b(t + dt) + omega_b(t + dt) x l_b),  R = exp([dtheta]x) ~ I + [dtheta]x,
/// with omega_b from attitude differencing, omega_b(t_i) = log(C(t_{i-1})^T C(t_{i+1})) / (t_{i+1}
/// - t_{i-1}). For a fixed dt the model is linear in (l_b, dtheta); dt is found by a grid search on
/// the residual sum of squares refined by a parabola (sub-sample). Interpolation is exact at whole
/// samples only (and removes part of a series' white noise in between: 36 % of its variance at
/// half a sample), so the profile has a ripple of one sample's period; it is averaged over one
/// period before its minimum is taken, which removes the ripple and keeps a quadratic's minimum
/// and curvature. The model's uncertainties come
/// from the curvature of that profile (dt) and the fit's covariance (l_b, dtheta), inflated by
/// sqrt((1 + rho) / (1 - rho)) for the lag-1 autocorrelation rho of the residuals, since 1 Hz model
/// errors are far from white. Those hold only where the model's errors are the residuals' noise:
/// where a log barely determines dt (a long turn, straight legs), slow errors the model does not
/// know move it far more. So the sigmas of dt and l_b are the larger of the model's and a
/// delete-a-block jackknife's (each log cut into 10 time blocks, the estimate again without each;
/// docs/results/README.md, "Installation calibration": mean z^2 197 -> 1.0 for dt on simulated
/// logs with drawn terms).
///
/// --install auto (estimate_install_auto) estimates the terms of each log from that log alone:
/// the corrected DVL against the log's reference, with its body rates. Changes of the time offset
/// within a log (a logger restart) are found by binary segmentation on time blocks: a split is
/// kept where it lowers the residual far more than a split of a log without a jump does (the
/// statistic is scaled by the split's residual variance and autocorrelation) and where the two
/// offsets differ by more than 3.5 of their jackknife sigmas; each segment gets its own offset.
/// (Thresholds chosen on simulated logs of dvl_simulate seed 5: no false jump in 40 logs; docs/
/// results/README.md gives the rate found, which the logs' information about dt limits.) Each term
/// is then judged against the sensor profile's prior ([installation], sensor_profile.hpp): the log
/// determines it when its posterior sigma is below half the prior's. A determined term is the
/// posterior (log and prior combined, each counted once); any other falls back to the prior's value
/// with the prior's sigma (a prior of 0 applies nothing). Where log and prior differ by more than 4
/// sigma of both, neither is applied ("conflict": a wrong profile or frame, never answered with the
/// prior). Last, a term that makes the log's own fit worse is not applied.
///
/// Applying it to a measured DVL series (any frame the later stages estimate):
///   1. shift: v(t) <- v_meas(t - dt) (Catmull-Rom interpolation on the regular grid);
///   2. the initialization method runs on the shifted data;
///   3. after its correction: v_hat(t) <- R^T v_hat(t) - omega_b(t) x l_b.
#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/pipeline/sensor_profile.hpp"

namespace dvlinit::pipeline {

/// A change of the time offset within a log: from at_s on, the offset is dt_s.
struct TimeOffsetJump {
  double at_s = 0.0;        ///< time of the first sample with the new offset (the log's clock) [s]
  double dt_s = 0.0;        ///< the offset from then on [s]
  double dt_sigma_s = 0.0;  ///< its 1-sigma [s]
};

struct InstallTerms {
  double dt_s = 0.0;                       ///< DVL time offset: the DVL reports v(t + dt) [s]
  std::vector<TimeOffsetJump> jumps;       ///< later offsets, by time (empty: dt_s throughout)
  Vec3 lever_arm_m = Vec3::Zero();         ///< DVL position in the body frame l_b [m]
  Vec3 rotation_deg = Vec3::Zero();        ///< residual rotation vector dtheta [deg]
  double dt_sigma_s = 0.0;                 ///< 1-sigma of dt [s]
  Vec3 lever_arm_sigma_m = Vec3::Zero();   ///< 1-sigma of l_b [m]
  Vec3 rotation_sigma_deg = Vec3::Zero();  ///< 1-sigma of dtheta [deg]
  double residual_rms_mps = 0.0;           ///< RMS of the fit's residual [m/s]
  double raw_rms_mps = 0.0;                ///< RMS of v_dvl - v_b_gt before the fit [m/s]
  double yaw_rate_rms_dps = 0.0;           ///< excitation of the logs used [deg/s]
  std::vector<int> trajectories;           ///< logs it was estimated from

  /// The offset at time t of the log's clock (dt_s before the first jump).
  double dt_at(double t_s) const;
  nlohmann::ordered_json to_json() const;
};

struct InstallOptions {
  double max_dt_s = 3.0;          ///< search dt in [-max_dt_s, max_dt_s] [s]
  double grid_step_s = 0.05;      ///< grid of the search [s]
  double min_yaw_rate_dps = 1.0;  ///< observability: RMS yaw rate needed [deg/s]
  double rotation_prior_deg =
      5.0;  ///< weak prior STD on dtheta (its x axis is unobservable on straight runs) [deg]
};

/// Estimates the installation terms from trajectories with GT attitude; throws
/// std::runtime_error naming the trajectory and what it lacks when the yaw-rate
/// excitation is below options.min_yaw_rate_dps.
InstallTerms estimate_install(const std::vector<Trajectory>& trajs,
                              const InstallOptions& options = {});

/// Step 1: the series at t - dt (Catmull-Rom on the regular grid, clamped at the ends).
Series3 shift_series(const Series3& v, double rate_hz, double dt_s);
/// The same with the offset of each sample's time t0_s + i / rate_hz (InstallTerms::dt_at).
Series3 shift_series(const Series3& v, double rate_hz, const InstallTerms& terms, double t0_s);

struct AutoInstallOptions {
  InstallOptions fit;             ///< the search (min_yaw_rate_dps is not a refusal here)
  double determined_ratio = 0.5;  ///< determined: posterior sigma < this x the prior's
  /// The log and the prior disagree where they differ by more than this many sigma (of both):
  /// the term is then not applied (neither answers), and the source says "conflict".
  double conflict_sigmas = 4.0;
  bool jumps = true;             ///< look for changes of the offset
  double min_segment_s = 120.0;  ///< shortest segment with an offset of its own [s]
  double block_s = 30.0;         ///< time blocks of the segmentation and the jackknife [s]
  /// A split is kept where the residual sum of squares falls by more than this many times
  /// sigma^2 (1 + rho) / (1 - rho) (the residuals' variance and lag-1 autocorrelation).
  double jump_threshold = 30.0;
  /// ... and where the two offsets differ by more than this many sigma (their jackknife sigmas).
  double jump_sigmas = 3.5;
};

/// What --install auto did on one log: the log's own estimate, whether it determines each term,
/// and what was applied.
struct AutoInstall {
  std::string log;               ///< the log's name
  bool has_body_rates = true;    ///< without them nothing is estimated
  InstallTerms estimate;         ///< the log's own terms (sigmas: the log's alone)
  InstallTerms applied;          ///< what was applied (rotation: 0, the method's alignment has it)
  std::vector<double> dt_ratio;  ///< posterior / prior sigma, per segment
  Vec3 lever_ratio = Vec3::Constant(1.0);  ///< posterior / prior sigma, per axis
  /// Per segment and per axis: "log" (determined: the posterior), "prior" (not determined: the
  /// profile's value and sigma), "none" (not determined and the prior's value is 0), "refused"
  /// (determined, but it made the log's fit worse: not applied), "conflict" (the log and the prior
  /// disagree: not applied).
  std::vector<std::string> dt_source;
  std::array<std::string, 3> lever_source;
  /// RMS of corrected DVL - reference without the terms [m/s]
  double rms_before_mps = 0.0;
  /// The same with the applied terms, the white noise a fractional shift's interpolation removes
  /// added back (else any fraction of a sample would look better than none) [m/s]
  double rms_after_mps = 0.0;
  nlohmann::ordered_json to_json() const;
};

/// --install auto on one log (file comment): v_b_hat the DVL after the method's correction (body
/// frame), v_b_ref the log's reference, omega_b its body rates (nullptr: the log has none, and
/// nothing is applied), on a regular grid starting at t0_s. ConfigError when the prior is not
/// stated (a profile without [installation]).
AutoInstall estimate_install_auto(const Series3& v_b_hat, const Series3& v_b_ref,
                                  const Series3* omega_b, double rate_hz, double t0_s,
                                  const InstallPrior& prior, const AutoInstallOptions& options,
                                  const std::string& log);

/// Whether step 3 also undoes the residual rotation R: a method that estimates
/// the alignment from the shifted data has already absorbed R; the oracle, which
/// only knows the ETC's rotation, has not.
enum class ResidualRotation { absorbed_by_method, undo };

/// Step 3: v - omega_b x l_b (or R^T v - omega_b x l_b), row by row.
Series3 remove_lever_arm(const Series3& v_b, const Series3& omega_b, const InstallTerms& terms,
                         ResidualRotation rotation);

/// The recorded DVL of traj (body frame) with the installation undone, all three steps:
/// in the body frame it is R (v(t + dt) + omega x l), so shift by dt, remove the lever arm with
/// the GT's body rates, and undo R. What an installation with these terms compensated would
/// have recorded; the base on which dvl_pack --install and dvl_align_eval --install noise.
Series3 recorded_dvl_without_install(const Trajectory& traj, const InstallTerms& terms);

/// The other way round, for making data with known terms: the DVL that an
/// installation with these terms records from the GT of traj,
///   v_dvl(t) = R (v_b_gt(t + dt) + omega_b(t + dt) x l_b)
/// (body frame; R from terms.rotation_deg). A copy of traj whose v_b_dvl is that
/// series can be noised with any ETC on the recorded-DVL base (dvl_noise
/// --inject-install, dvl_pack --inject-install): the result then holds the
/// offset and lever arm exactly, on top of the ETC.
Series3 install_dvl_from_gt(const Trajectory& traj, const InstallTerms& terms);

}  // namespace dvlinit::pipeline
