#pragma once
/// Synthetic AUV trajectories in the A-KIT layout: a kinematic vehicle model
/// (speed, heading rate and depth rate per scenario) with a small attitude
/// oscillation, and a DVL that sees the body velocity at a time offset plus a
/// lever-arm term: v_dvl(t) = v_b(t + dt) + omega_b(t + dt) x l_b (+ white noise).
/// It is the embedded default data and training data for Sim2Real studies.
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
  int id = 1;                      ///< trajectory number written (TrajectoryN)
  double speed_mps = 2.0;          ///< forward speed through the water [m/s]
  double rate_hz = 1.0;            ///< sample rate [Hz]
  double duration_s = 400.0;       ///< length [s]
  double turn_rate_dps = 3.0;      ///< heading rate during turns [deg/s]
  double leg_s = 60.0;             ///< straight leg length of lawnmower/square [s]
  double depth_rate_mps = 0.2;     ///< vertical speed of dive_and_turn [m/s]
  double attitude_osc_deg = 0.5;   ///< amplitude of the roll/pitch/yaw oscillation [deg]
  double osc_period_s = 17.0;      ///< period of that oscillation [s]
  double current_mps = 0.05;       ///< amplitude of a slowly varying sway/heave drift [m/s]
  Vec3 lever_arm_m = Vec3::Zero(); ///< DVL position in the body frame l_b [m]
  double dvl_time_offset_s = 0.0;  ///< dt: the DVL reports v_b(t + dt) [s]
  double dvl_noise_std = 0.0;      ///< white noise on the recorded DVL, per axis [m/s]
  std::uint64_t seed = 1;          ///< seeds the initial heading and the noise
  bool is_valid(std::string* why) const;
};

/// Simulates one trajectory (GT NED velocity, attitude, position, recorded DVL).
Trajectory simulate(const SimOptions& opt);

}  // namespace dvlinit::sim
