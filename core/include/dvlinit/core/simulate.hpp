#pragma once
/// Synthetic AUV trajectories in the A-KIT layout: a kinematic vehicle model
/// (speed, heading rate and depth rate per scenario, an optional surge oscillation) with a small
/// attitude oscillation, and a recorded DVL with the error shapes of a real one: it sees the body
/// velocity at a time offset plus a lever-arm term, through its own residual misalignment and
/// scale, with slow (first-order Gauss-Markov) and white errors:
///   v_dvl(t) = (1 + s) .* (R_m (v_b(t + dt) + omega_b(t + dt) x l_b)) + c(t) + w(t).
/// v_b is the velocity over the ground, as the DVL (bottom track) and the reference see it: the
/// velocity through the water (speed, surge, a body-fixed sway/heave drift) plus a current fixed
/// in the world, C_n^b c_n(t). A turn in that current moves the body-frame ground velocity (it
/// crabs): what excites roll and the lateral terms on a real log.
/// It is the embedded default data and, with draw_vehicle, training data of many vehicles.
#include <cstdint>
#include <string>
#include <vector>

#include "dvlinit/core/trajectory.hpp"

namespace dvlinit::sim {

enum class Scenario { straight, lawnmower, long_turn, square, dive_and_turn };

/// Parses "straight", "lawnmower", "long_turn", "square", "dive_and_turn";
/// throws ConfigError listing the valid names.
Scenario parse_scenario(const std::string& name);
const char* scenario_name(Scenario s);
/// All scenarios, in the order above.
const std::vector<Scenario>& all_scenarios();

struct SimOptions {
  Scenario scenario = Scenario::straight;  ///< manoeuvre pattern
  int id = 1;                              ///< trajectory number written (TrajectoryN)
  double speed_mps = 2.0;                  ///< forward speed through the water [m/s]
  double rate_hz = 1.0;                    ///< sample rate [Hz]
  double duration_s = 400.0;               ///< length [s]
  double turn_rate_dps = 3.0;              ///< heading rate during turns [deg/s]
  double leg_s = 60.0;                     ///< straight leg length of lawnmower/square [s]
  double depth_rate_mps = 0.2;             ///< vertical speed of dive_and_turn [m/s]
  double attitude_osc_deg = 0.5;           ///< amplitude of the roll/pitch/yaw oscillation [deg]
  double osc_period_s = 17.0;              ///< period of that oscillation [s]
  double turn_ramp_s = 5.0;   ///< raised-cosine ramp of every heading/depth-rate change [s]
  double current_mps = 0.05;  ///< amplitude of a slowly varying sway/heave drift [m/s]
  /// A current fixed in the world (NED, horizontal): its speed [m/s], the direction it flows
  /// towards (from north, clockwise) [deg] and a slow turn of that direction [deg/s].
  double world_current_mps = 0.0;
  double world_current_dir_deg = 0.0;
  double world_current_turn_dps = 0.0;
  Vec3 lever_arm_m = Vec3::Zero();         ///< DVL position in the body frame l_b [m]
  double dvl_time_offset_s = 0.0;          ///< dt: the DVL reports v_b(t + dt) [s]
  double dvl_time_offset_jump_s = 0.0;     ///< a change of dt (a logger restart) [s]
  double dvl_time_offset_jump_at_s = 0.0;  ///< from this time on dt is dt + the jump [s]
  double dvl_noise_std = 0.0;              ///< white noise on the recorded DVL, per axis [m/s]
  double surge_amplitude_mps = 0.0;        ///< amplitude of a sine on the forward speed [m/s]
  double surge_period_s = 60.0;            ///< period of that change [s]
  Vec3 dvl_scale_pct = Vec3::Zero();     ///< the recorded DVL's own scale error s per body axis [%]
  Vec3 dvl_misalign_deg = Vec3::Zero();  ///< its own misalignment R_m (Euler angles) [deg]
  double dvl_slow_std = 0.0;             ///< STD of its slow error c(t) per axis [m/s]
  double dvl_slow_tau_s = 20.0;          ///< correlation time of c(t) [s]
  std::uint64_t seed = 1;                ///< seeds the initial heading and the noise
  bool is_valid(std::string* why) const;
};

/// The raised-cosine step every heading, depth-rate and speed change ramps with: 0 before u = 0,
/// 1 after u = len, C1 in between.
double ramp(double u, double len);

/// The analytic vehicle state at one instant (no sampling, no noise).
struct VehicleState {
  Vec3 rpy_rad = Vec3::Zero();       ///< [roll, pitch, yaw] of C_b^n [rad], yaw not wrapped
  Vec3 rpy_rate_rps = Vec3::Zero();  ///< time derivative of rpy_rad [rad/s]
  Vec3 omega_b_rps = Vec3::Zero();   ///< body angular rate of b relative to n, in b [rad/s]
  Vec3 v_b_mps =
      Vec3::Zero();  ///< velocity over the ground in b: through the water + current [m/s]
  Vec3 current_n_mps = Vec3::Zero();                   ///< the world-fixed current in n [m/s]
  Mat3 C_b_to_n = Mat3::Identity();                    ///< C_b^n = R(rpy_rad)
  Vec3 v_n_mps() const { return C_b_to_n * v_b_mps; }  ///< v_n = C_b^n v_b [m/s]
};

/// The kinematic model of one SimOptions: the seeded initial heading and phases
/// are drawn once in the constructor, then at(t) is a pure function of t.
/// Heading rate r(t) and vertical speed w(t) change with raised-cosine ramps,
/// so roll = atan(V r / g) + osc and pitch = -asin(w / V) + osc are smooth and
/// omega_b follows from the ZYX Euler rates in closed form:
/// omega_b = [phi' - psi' s(theta), theta' c(phi) + psi' s(phi) c(theta),
///            -theta' s(phi) + psi' c(phi) c(theta)].
class VehicleModel {
 public:
  /// Throws ConfigError when !opt.is_valid().
  explicit VehicleModel(const SimOptions& opt);
  /// The state at time t [s] (any t, also before 0 or after the end).
  VehicleState at(double t_s) const;

 private:
  struct Turn {
    double start_s;  ///< start of the ramp-up [s]
    double sign;     ///< +1 starboard, -1 port
    double hold_s;   ///< heading change / rate (infinite: the rate stays) [s]
  };
  double heading_rate(double t_s, double* accel) const;
  double heading(double t_s) const;
  double vertical_speed(double t_s, double* accel) const;

  SimOptions opt_;
  double psi0_rad_ = 0.0;
  double base_rate_rps_ = 0.0;  ///< constant heading rate from t = -inf [rad/s]
  double w0_mps_ = 0.0;         ///< vertical speed (down) until level_s_ [m/s]
  double level_s_ = 0.0;        ///< start of the levelling ramp [s]
  std::vector<Turn> turns_;
  Vec3 osc_phase_rad_ = Vec3::Zero();
  double sway_phase_rad_ = 0.0, heave_phase_rad_ = 0.0, surge_phase_rad_ = 0.0;
};

/// Number of samples of opt: round(duration_s * rate_hz).
std::size_t sample_count(const SimOptions& opt);

/// Ranges of the vehicles draw_vehicle makes (uniform [lo, hi] each; the scenario uniform over
/// all).
struct VehicleRanges {
  double speed_mps[2] = {1.0, 3.0};
  double turn_rate_dps[2] = {1.5, 6.0};
  double leg_s[2] = {30.0, 120.0};
  double depth_rate_mps[2] = {0.05, 0.4};
  double attitude_osc_deg[2] = {0.0, 2.0};
  double osc_period_s[2] = {8.0, 30.0};
  double current_mps[2] = {0.0, 0.15};
  double lever_arm_m[2] = {-2.0, 2.0};  ///< each axis
  double dvl_time_offset_s[2] = {-1.5, 1.5};
  double dvl_noise_std[2] = {0.0, 0.015};
  double surge_amplitude_mps[2] = {0.0, 0.3};  ///< drawn 0 for half of the vehicles
  double surge_period_s[2] = {20.0, 120.0};
  double dvl_scale_pct[2] = {-0.6, 0.6};     ///< each axis
  double dvl_misalign_deg[2] = {-1.0, 1.0};  ///< each angle
  double dvl_slow_std[2] = {0.0, 0.02};
  double dvl_slow_tau_s[2] = {3.0, 40.0};
  double world_current_mps[2] = {0.0, 0.5};  ///< direction uniform over the circle
  double world_current_turn_dps[2] = {-0.05, 0.05};
};

/// One vehicle of a fleet: every option drawn from ranges with a generator seeded by
/// (seed, id); duration, rate and id as given.
SimOptions draw_vehicle(std::uint64_t seed, int id, double duration_s, double rate_hz,
                        const VehicleRanges& ranges = {});

/// Simulates one trajectory (GT NED velocity, attitude, position, recorded DVL).
/// Throws ConfigError when !opt.is_valid().
Trajectory simulate(const SimOptions& opt);

}  // namespace dvlinit::sim
