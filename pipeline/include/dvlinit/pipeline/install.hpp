#pragma once
/// Installation calibration (beyond the seed paper): the DVL time offset dt, the
/// lever arm l_b and a residual rotation R, fixed properties of an installation,
/// estimated once from logs with some turning and removed from every later log.
///
/// Model (body frame, the recorded DVL of a log with GT attitude):
///   v_dvl(t) = R (v_b(t + dt) + omega_b(t + dt) x l_b),  R = exp([dtheta]x) ~ I + [dtheta]x,
/// with omega_b from attitude differencing, omega_b(t_i) = log(C(t_{i-1})^T C(t_{i+1})) / (t_{i+1}
/// - t_{i-1}). For a fixed dt the model is linear in (l_b, dtheta); dt is found by a grid search on
/// the residual sum of squares refined by a parabola (sub-sample). The model's uncertainties come
/// from the curvature of that profile (dt) and the fit's covariance (l_b, dtheta), inflated by
/// sqrt((1 + rho) / (1 - rho)) for the lag-1 autocorrelation rho of the residuals, since 1 Hz model
/// errors are far from white. Those hold only where the model's errors are the residuals' noise:
/// where a log barely determines dt (a long turn, straight legs), slow errors the model does not
/// know move it far more. So the sigmas of dt and l_b are the larger of the model's and a
/// delete-a-block jackknife's (each log cut into 10 time blocks, the estimate again without each;
/// docs/results/README.md, "Installation calibration": mean z^2 197 -> 1.0 for dt on simulated
/// logs with drawn terms).
///
/// Applying it to a measured DVL series (any frame the later stages estimate):
///   1. shift: v(t) <- v_meas(t - dt) (Catmull-Rom interpolation on the regular grid);
///   2. the initialization method runs on the shifted data;
///   3. after its correction: v_hat(t) <- R^T v_hat(t) - omega_b(t) x l_b.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dvlinit/core/trajectory.hpp"

namespace dvlinit::pipeline {

struct InstallTerms {
  double dt_s = 0.0;                       ///< DVL time offset: the DVL reports v(t + dt) [s]
  Vec3 lever_arm_m = Vec3::Zero();         ///< DVL position in the body frame l_b [m]
  Vec3 rotation_deg = Vec3::Zero();        ///< residual rotation vector dtheta [deg]
  double dt_sigma_s = 0.0;                 ///< 1-sigma of dt [s]
  Vec3 lever_arm_sigma_m = Vec3::Zero();   ///< 1-sigma of l_b [m]
  Vec3 rotation_sigma_deg = Vec3::Zero();  ///< 1-sigma of dtheta [deg]
  double residual_rms_mps = 0.0;           ///< RMS of the fit's residual [m/s]
  double raw_rms_mps = 0.0;                ///< RMS of v_dvl - v_b_gt before the fit [m/s]
  double yaw_rate_rms_dps = 0.0;           ///< excitation of the logs used [deg/s]
  std::vector<int> trajectories;           ///< logs it was estimated from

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
