#pragma once
/// Which manoeuvre next (dvl_plan): each term's sigma predicted after a manoeuvre a survey AUV can
/// fly, from the installation posterior's Fisher information (PROTOCOL section 4c). The posterior
/// so far (sigma (a), this log's installation) is the prior information I0; a manoeuvre adds
///   I_m = sum_i J_i^T W J_i
/// over its samples at the log's rate, J_i the model's Jacobian at the estimate (install_
/// posterior.hpp's model: rows for theta [v_b]x, k T diag(v_d), b I, dt v_b', l [omega_b]x), with
/// the vehicle's body-frame ground velocity v_b and rate omega_b synthesised for the manoeuvre:
/// the speed through the water along x, the vertical speed, and a current fixed in the world,
/// seen from the body as it turns (a turn in a current is what moves the lateral velocity).
/// W = diag(1 / (s_a^2 f_a)) from the window's residuals (s_a their SD, f_a = (1 + rho_a) /
/// (1 - rho_a) their lag-1 autocorrelation's factor). The predicted covariance is
/// (I0 + I_m)^-1; terms the posterior does not model (zero variance) stay fixed.
/// The current: its lateral part from the window's mean lateral ground velocity, its part along
/// the track given (current_along_mps; a straight window cannot tell it from the speed).
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/logs/streams.hpp"
#include "dvlinit/pipeline/correction.hpp"
#include "dvlinit/pipeline/watch.hpp"

namespace dvlinit::pipeline {

/// One manoeuvre: straight for `amount` s, a turn by `amount` deg, a change of speed by `amount`
/// m/s, of depth by `amount` m (down positive), or a zig-zag of +- `amount` deg of heading (three
/// cycles).
struct Manoeuvre {
  std::string kind;  ///< straight, turn, speed, depth, zigzag
  double amount = 0.0;
  std::string text() const;  ///< "turn by 90 deg"
};
/// "straight:60,turn:90,turn:180,speed:0.5,depth:10,zigzag:20" (the default of dvl_plan);
/// ConfigError naming `flag`, the entry and the kinds otherwise.
std::vector<Manoeuvre> parse_manoeuvres(const std::string& text, const std::string& flag);

/// The vehicle as the window shows it, and how it manoeuvres.
struct PlanVehicle {
  double speed_mps = 2.0;         ///< through the water, along x
  Vec3 current_b = Vec3::Zero();  ///< the current in the body frame at the window's end (z 0)
  double turn_rate_dps = 3.0, depth_rate_mps = 0.2, accel_mps2 = 0.1, ramp_s = 5.0;
  double rate_hz = 1.0;
  Vec3 residual_sd_mps = Vec3::Constant(0.01);  ///< s_a
  Vec3 residual_factor = Vec3::Ones();          ///< f_a
  /// The vehicle's own small motions, which go on during a manoeuvre: the window's last 60 s of
  /// ground velocity and body rate about their means (sway, heave, attitude oscillation), repeated.
  std::vector<Vec3> motion_v, motion_omega;
};
/// From a window and its estimate (FRD): the speed and lateral current from its last 10 s, the
/// residuals' SD and autocorrelation factor per axis, the vehicle's own motions.
PlanVehicle plan_vehicle(const logs::StreamWindow& w, const Correction& frd,
                         double current_along_mps, double turn_rate_dps);

/// The synthesised samples of a manoeuvre at the vehicle's rate: body-frame ground velocity, its
/// derivative and the body rate (FRD), from the window's end on.
struct ManoeuvreSamples {
  std::vector<double> t_s;
  std::vector<Vec3> v_b, a_b, omega_b;
};
ManoeuvreSamples synthesise(const Manoeuvre& m, const PlanVehicle& v);

/// A prediction: each term after the manoeuvre (TermReading, as read_terms gives it of the
/// estimate in the log's frames), when each target is first met during it (nullopt: not), and
/// the manoeuvre's length.
struct PlanPrediction {
  Manoeuvre manoeuvre;
  double duration_s = 0.0;
  TermReading after;
  std::vector<std::optional<double>> target_met_s;  ///< per target of the TermTargets given
  std::optional<double> all_met_s;                  ///< every target met
};
/// `frd` the estimate with sigma (a) (this_log); `shown` turns a correction into the log's frames
/// (as_logged) before it is read.
PlanPrediction predict(const Correction& frd, const PlanVehicle& vehicle, const Manoeuvre& m,
                       const TermTargets& targets,
                       const std::function<Correction(const Correction&)>& shown);

/// Every candidate predicted, ranked: fastest to every target first, then those meeting more
/// targets, then the smaller sum of log(sigma / target) over the targets missed.
std::vector<PlanPrediction> plan_manoeuvres(
    const Correction& frd, const PlanVehicle& vehicle, const std::vector<Manoeuvre>& candidates,
    const TermTargets& targets, const std::function<Correction(const Correction&)>& shown);
/// plan.json's fields (PROTOCOL section 6): vehicle, now, ranking, not_reached.
nlohmann::ordered_json plan_json(const PlanVehicle& vehicle, const TermReading& now,
                                 const std::vector<PlanPrediction>& plans,
                                 const TermTargets& targets);

/// estimate.json's `advice`: of the default targets (dvl_watch's) the term furthest from its own
/// (sigma over target), and of the default candidates (dvl_plan's) the manoeuvre that narrows it
/// most, with its predicted sigma; at a turn rate of 3 deg/s and no current along the track (stated
/// in the advice: dvl_plan takes others). null where the estimate has no sigma (a).
nlohmann::ordered_json advice_json(const Correction& frd, const logs::StreamWindow& window,
                                   const std::function<Correction(const Correction&)>& shown);

}  // namespace dvlinit::pipeline
