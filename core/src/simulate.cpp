/// The simulator in three steps: VehicleModel turns SimOptions into closed-form
/// heading, vertical-speed and attitude profiles (seeded initial heading and
/// phases); simulate() samples it at i / rate_hz, integrates v_n = C_b^n v_b into
/// longitude/latitude/altitude, and evaluates the same model at t + dt for the
/// DVL (v_b + omega_b x l_b + white noise). Nothing is interpolated.
#include "dvlinit/core/simulate.hpp"

#include <cmath>
#include <limits>
#include <random>
#include <sstream>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/seed.hpp"

namespace dvlinit::sim {

namespace {

constexpr double kGravity = 9.80665;           // [m/s^2]
constexpr double kWgs84A = 6378137.0;          // semi-major axis [m]
constexpr double kWgs84E2 = 6.69437999014e-3;  // first eccentricity squared
constexpr double kStartLon = 0.609;            // [rad], near the A-KIT trials off Haifa
constexpr double kStartLat = 0.5733;           // [rad]
constexpr double kStartAlt = -20.0;            // [m], altitude = -depth
constexpr double kSwayPeriod = 150.0;          // [s], slow drift of the sway velocity
constexpr double kHeavePeriod = 110.0;         // [s], slow drift of the heave velocity

double ramp_rate(double u, double len) {
  if (u <= 0 || u >= len) return 0.0;
  return 0.5 * kPi / len * std::sin(kPi * u / len);
}
// Integral of ramp from 0 to u.
double ramp_integral(double u, double len) {
  if (u <= 0) return 0.0;
  if (u >= len) return u - 0.5 * len;
  return 0.5 * (u - len / kPi * std::sin(kPi * u / len));
}

bool turns(Scenario s) { return s != Scenario::straight; }
bool has_legs(Scenario s) { return s == Scenario::lawnmower || s == Scenario::square; }

}  // namespace

double ramp(double u, double len) {
  if (u <= 0) return 0.0;
  if (u >= len) return 1.0;
  return 0.5 * (1.0 - std::cos(kPi * u / len));
}

Scenario parse_scenario(const std::string& name) {
  for (Scenario s : all_scenarios())
    if (name == scenario_name(s)) return s;
  std::string valid;
  for (Scenario s : all_scenarios())
    valid += (valid.empty() ? "" : ", ") + std::string(scenario_name(s));
  throw ConfigError("scenario: expected one of " + valid + ", got '" + name + "'");
}

const char* scenario_name(Scenario s) {
  switch (s) {
    case Scenario::straight:
      return "straight";
    case Scenario::lawnmower:
      return "lawnmower";
    case Scenario::long_turn:
      return "long_turn";
    case Scenario::square:
      return "square";
    case Scenario::dive_and_turn:
      return "dive_and_turn";
  }
  return "unknown";
}

const std::vector<Scenario>& all_scenarios() {
  static const std::vector<Scenario> all{Scenario::straight, Scenario::lawnmower,
                                         Scenario::long_turn, Scenario::square,
                                         Scenario::dive_and_turn};
  return all;
}

bool SimOptions::is_valid(std::string* why) const {
  std::ostringstream m;
  auto finite = [](double v) { return std::isfinite(v); };
  if (id < 1) m << "id must be >= 1 (got " << id << "); ";
  if (!(finite(rate_hz) && rate_hz > 0)) m << "rate_hz must be > 0 (got " << rate_hz << "); ";
  if (!(finite(duration_s) && duration_s > 0))
    m << "duration_s must be > 0 (got " << duration_s << "); ";
  if (finite(rate_hz) && rate_hz > 0 && finite(duration_s) && duration_s > 0 &&
      std::llround(duration_s * rate_hz) < 2)
    m << "duration_s * rate_hz must give at least 2 samples; ";
  if (!(finite(speed_mps) && speed_mps > 0))
    m << "speed_mps must be > 0 (got " << speed_mps << "); ";
  if (turns(scenario) && !(finite(turn_rate_dps) && turn_rate_dps > 0))
    m << "turn_rate_dps must be > 0 for " << scenario_name(scenario) << " (got " << turn_rate_dps
      << "); ";
  if (has_legs(scenario) && !(finite(leg_s) && leg_s > 0))
    m << "leg_s must be > 0 for " << scenario_name(scenario) << " (got " << leg_s << "); ";
  if (!(finite(depth_rate_mps) && std::abs(depth_rate_mps) < speed_mps))
    m << "depth_rate_mps must be finite and smaller in size than speed_mps (got " << depth_rate_mps
      << "); ";
  if (!(finite(attitude_osc_deg) && attitude_osc_deg >= 0 && attitude_osc_deg <= 20))
    m << "attitude_osc_deg must be in [0, 20] (got " << attitude_osc_deg << "); ";
  if (!(finite(osc_period_s) && osc_period_s > 0))
    m << "osc_period_s must be > 0 (got " << osc_period_s << "); ";
  if (!(finite(turn_ramp_s) && turn_ramp_s > 0))
    m << "turn_ramp_s must be > 0 (got " << turn_ramp_s << "); ";
  if (!(finite(current_mps) && current_mps >= 0 && current_mps < speed_mps))
    m << "current_mps must be in [0, speed_mps) (got " << current_mps << "); ";
  if (!lever_arm_m.allFinite()) m << "lever_arm_m must be finite; ";
  if (!finite(dvl_time_offset_s)) m << "dvl_time_offset_s must be finite; ";
  if (!finite(dvl_time_offset_jump_s) || !finite(dvl_time_offset_jump_at_s))
    m << "dvl_time_offset_jump_s and dvl_time_offset_jump_at_s must be finite; ";
  if (!(finite(dvl_noise_std) && dvl_noise_std >= 0))
    m << "dvl_noise_std must be >= 0 (got " << dvl_noise_std << "); ";
  if (!(finite(surge_amplitude_mps) && surge_amplitude_mps >= 0 &&
        surge_amplitude_mps + current_mps < speed_mps))
    m << "surge_amplitude_mps must be >= 0 and keep the speed positive (got " << surge_amplitude_mps
      << "); ";
  if (!(finite(world_current_mps) && world_current_mps >= 0 &&
        world_current_mps + current_mps + surge_amplitude_mps < speed_mps))
    m << "world_current_mps must be >= 0 and below the speed less the drift and surge (got "
      << world_current_mps << "); ";
  if (!finite(world_current_dir_deg) || !finite(world_current_turn_dps))
    m << "world_current_dir_deg and world_current_turn_dps must be finite; ";
  if (!(finite(surge_period_s) && surge_period_s > 0))
    m << "surge_period_s must be > 0 (got " << surge_period_s << "); ";
  if (!dvl_scale_pct.allFinite() || (dvl_scale_pct.array() <= -50).any() ||
      (dvl_scale_pct.array() >= 50).any())
    m << "dvl_scale_pct must be finite and in (-50, 50) %; ";
  if (!dvl_misalign_deg.allFinite() || (dvl_misalign_deg.array().abs() > 45).any())
    m << "dvl_misalign_deg must be finite and within 45 deg; ";
  if (!(finite(dvl_slow_std) && dvl_slow_std >= 0))
    m << "dvl_slow_std must be >= 0 (got " << dvl_slow_std << "); ";
  if (!(finite(dvl_slow_tau_s) && dvl_slow_tau_s > 0))
    m << "dvl_slow_tau_s must be > 0 (got " << dvl_slow_tau_s << "); ";
  const std::string msg = m.str();
  if (why) *why = msg.empty() ? "" : msg.substr(0, msg.size() - 2);
  return msg.empty();
}

std::size_t sample_count(const SimOptions& opt) {
  return static_cast<std::size_t>(std::llround(opt.duration_s * opt.rate_hz));
}

VehicleModel::VehicleModel(const SimOptions& opt) : opt_(opt) {
  std::string why;
  if (!opt.is_valid(&why)) throw ConfigError("simulator options: " + why);
  std::mt19937_64 rng(opt.seed);
  std::uniform_real_distribution<double> heading(-kPi, kPi), phase(0.0, 2 * kPi);
  psi0_rad_ = heading(rng);
  for (int k = 0; k < 3; ++k) osc_phase_rad_[k] = phase(rng);
  sway_phase_rad_ = phase(rng);
  heave_phase_rad_ = phase(rng);
  surge_phase_rad_ = phase(rng);

  const double rate = opt.turn_rate_dps * kDegToRad;
  const double inf = std::numeric_limits<double>::infinity();
  // Turns are laid out beyond the end, so that t + dt of the DVL is covered too.
  const double end_s = opt.duration_s + std::abs(opt.dvl_time_offset_s) +
                       std::abs(opt.dvl_time_offset_jump_s) + opt.turn_ramp_s;
  switch (opt.scenario) {
    case Scenario::straight:
      break;
    case Scenario::long_turn:
      base_rate_rps_ = rate;
      break;
    case Scenario::lawnmower:
    case Scenario::square: {
      const double turn_rad = opt.scenario == Scenario::lawnmower ? kPi : kPi / 2;
      const double hold = turn_rad / rate;
      const double cycle = opt.leg_s + hold + opt.turn_ramp_s;
      for (int k = 0; k * cycle < end_s; ++k) {
        const double sign = opt.scenario == Scenario::lawnmower && k % 2 ? -1.0 : 1.0;
        turns_.push_back({k * cycle + opt.leg_s, sign, hold});
      }
      break;
    }
    case Scenario::dive_and_turn:
      // Descend in a steady turn for the first half, then level out and go straight.
      base_rate_rps_ = rate;
      w0_mps_ = opt.depth_rate_mps;
      level_s_ = 0.5 * opt.duration_s;
      turns_.push_back({level_s_, -1.0, inf});
      break;
  }
}

double VehicleModel::heading_rate(double t, double* accel) const {
  const double rate = opt_.turn_rate_dps * kDegToRad, len = opt_.turn_ramp_s;
  double r = base_rate_rps_, a = 0.0;
  for (const Turn& k : turns_) {
    r += k.sign * rate * (ramp(t - k.start_s, len) - ramp(t - k.start_s - k.hold_s, len));
    a += k.sign * rate * (ramp_rate(t - k.start_s, len) - ramp_rate(t - k.start_s - k.hold_s, len));
  }
  if (accel) *accel = a;
  return r;
}

double VehicleModel::heading(double t) const {
  const double rate = opt_.turn_rate_dps * kDegToRad, len = opt_.turn_ramp_s;
  double psi = psi0_rad_ + base_rate_rps_ * t;
  for (const Turn& k : turns_)
    psi += k.sign * rate *
           (ramp_integral(t - k.start_s, len) - ramp_integral(t - k.start_s - k.hold_s, len));
  return psi;
}

double VehicleModel::vertical_speed(double t, double* accel) const {
  if (w0_mps_ == 0.0) {
    if (accel) *accel = 0.0;
    return 0.0;
  }
  if (accel) *accel = -w0_mps_ * ramp_rate(t - level_s_, opt_.turn_ramp_s);
  return w0_mps_ * (1.0 - ramp(t - level_s_, opt_.turn_ramp_s));
}

VehicleState VehicleModel::at(double t) const {
  const double V = opt_.speed_mps;
  const double A = opt_.attitude_osc_deg * kDegToRad;
  const double w_osc = 2 * kPi / opt_.osc_period_s;
  VehicleState s;

  double r_dot = 0.0, w_dot = 0.0;
  const double r = heading_rate(t, &r_dot);
  const double w = vertical_speed(t, &w_dot);
  // Coordinated bank into the turn, flight-path pitch from the vertical speed.
  const double b = V * r / kGravity;
  const double bank = std::atan(b), bank_rate = V * r_dot / kGravity / (1.0 + b * b);
  const double sw = w / V;
  const double path_pitch = -std::asin(sw);
  const double path_pitch_rate = -(w_dot / V) / std::sqrt(1.0 - sw * sw);

  Vec3 osc, osc_rate;
  for (int k = 0; k < 3; ++k) {
    osc[k] = A * std::sin(w_osc * t + osc_phase_rad_[k]);
    osc_rate[k] = A * w_osc * std::cos(w_osc * t + osc_phase_rad_[k]);
  }
  s.rpy_rad = Vec3(bank, path_pitch, heading(t)) + osc;
  s.rpy_rate_rps = Vec3(bank_rate, path_pitch_rate, r) + osc_rate;

  const double phi = s.rpy_rad[0], theta = s.rpy_rad[1];
  const double dphi = s.rpy_rate_rps[0], dtheta = s.rpy_rate_rps[1], dpsi = s.rpy_rate_rps[2];
  s.omega_b_rps = Vec3(dphi - dpsi * std::sin(theta),
                       dtheta * std::cos(phi) + dpsi * std::sin(phi) * std::cos(theta),
                       -dtheta * std::sin(phi) + dpsi * std::cos(phi) * std::cos(theta));
  s.C_b_to_n = euler_to_matrix(s.rpy_rad);
  const double c = opt_.current_mps;
  const double surge =
      opt_.surge_amplitude_mps * std::sin(2 * kPi * t / opt_.surge_period_s + surge_phase_rad_);
  const double dir = (opt_.world_current_dir_deg + opt_.world_current_turn_dps * t) * kDegToRad;
  s.current_n_mps = opt_.world_current_mps * Vec3(std::cos(dir), std::sin(dir), 0.0);
  s.v_b_mps = Vec3(V + surge, c * std::sin(2 * kPi * t / kSwayPeriod + sway_phase_rad_),
                   0.5 * c * std::sin(2 * kPi * t / kHeavePeriod + heave_phase_rad_)) +
              s.C_b_to_n.transpose() * s.current_n_mps;
  return s;
}

Trajectory simulate(const SimOptions& opt) {
  const VehicleModel model(opt);  // validates
  const std::size_t n = sample_count(opt);
  const auto rows = static_cast<Eigen::Index>(n);
  // The noise stream is separate from the model's draws, so noise never moves the path.
  std::mt19937_64 noise_rng(opt.seed ^ 0x9E3779B97F4A7C15ULL);
  std::normal_distribution<double> noise(0.0, 1.0);
  // The recorded DVL's own terms and its slow error, a first-order Gauss-Markov process per axis
  // started in its stationary distribution (its own stream, so that white noise keeps its draws).
  const Mat3 R_mis = euler_deg_to_matrix(opt.dvl_misalign_deg);
  const Vec3 one_plus_s = Vec3::Ones() + opt.dvl_scale_pct / 100.0;
  std::mt19937_64 slow_rng(opt.seed ^ 0xD1B54A32D192ED03ULL);
  const double a_slow = std::exp(-1.0 / (opt.rate_hz * opt.dvl_slow_tau_s));
  Vec3 slow;
  for (int k = 0; k < 3; ++k) slow[k] = opt.dvl_slow_std * noise(slow_rng);

  Trajectory traj;
  traj.id = opt.id;
  traj.source = std::string("simulated:") + scenario_name(opt.scenario);
  traj.rate_hz = opt.rate_hz;
  traj.time_s.resize(n);
  traj.pos_llh.resize(rows, 3);
  traj.v_n_gt.resize(rows, 3);
  traj.rpy_rad.resize(rows, 3);
  traj.v_b_dvl.resize(rows, 3);

  double lon = kStartLon, lat = kStartLat, alt = kStartAlt;
  for (Eigen::Index i = 0; i < rows; ++i) {
    const double t = static_cast<double>(i) / opt.rate_hz;
    traj.time_s[static_cast<std::size_t>(i)] = t;
    const VehicleState s = model.at(t);
    const Vec3 v_n = s.v_n_mps();
    if (i > 0) {
      // Simpson's rule of the analytic v_n over the step, radii at the step start.
      const double t0 = traj.time_s[static_cast<std::size_t>(i - 1)];
      const Vec3 v_mean =
          (traj.v_n_gt.row(i - 1).transpose() + 4.0 * model.at(0.5 * (t0 + t)).v_n_mps() + v_n) /
          6.0;
      const double h = t - t0;
      const double sl = std::sin(lat);
      const double den = std::sqrt(1.0 - kWgs84E2 * sl * sl);
      const double R_n = kWgs84A / den;                                   // prime vertical
      const double R_m = kWgs84A * (1.0 - kWgs84E2) / (den * den * den);  // meridian
      lat += h * v_mean[0] / (R_m + alt);
      lon += h * v_mean[1] / ((R_n + alt) * std::cos(lat));
      alt -= h * v_mean[2];
    }
    traj.pos_llh.row(i) << lon, lat, alt;
    traj.v_n_gt.row(i) = v_n.transpose();
    traj.rpy_rad.row(i) << wrap_rad(s.rpy_rad[0]), s.rpy_rad[1], wrap_rad(s.rpy_rad[2]);

    const double dt = opt.dvl_time_offset_s +
                      (t >= opt.dvl_time_offset_jump_at_s ? opt.dvl_time_offset_jump_s : 0.0);
    const VehicleState d = model.at(t + dt);
    Vec3 v_dvl =
        one_plus_s.cwiseProduct(R_mis * (d.v_b_mps + d.omega_b_rps.cross(opt.lever_arm_m)));
    if (opt.dvl_slow_std > 0) {
      if (i > 0)
        for (int k = 0; k < 3; ++k)
          slow[k] = a_slow * slow[k] +
                    opt.dvl_slow_std * std::sqrt(1 - a_slow * a_slow) * noise(slow_rng);
      v_dvl += slow;
    }
    if (opt.dvl_noise_std > 0)
      for (int k = 0; k < 3; ++k) v_dvl[k] += opt.dvl_noise_std * noise(noise_rng);
    traj.v_b_dvl.row(i) = v_dvl.transpose();
  }
  traj.update_body_velocity();
  return traj;
}

SimOptions draw_vehicle(std::uint64_t seed, int id, double duration_s, double rate_hz,
                        const VehicleRanges& r) {
  std::mt19937_64 rng(vehicle_draw_seed(seed, id));
  auto u = [&rng](const double(&lohi)[2]) {
    return std::uniform_real_distribution<double>(lohi[0], lohi[1])(rng);
  };
  SimOptions o;
  o.id = id;
  o.duration_s = duration_s;
  o.rate_hz = rate_hz;
  const auto& all = all_scenarios();
  o.scenario = all[std::uniform_int_distribution<std::size_t>(0, all.size() - 1)(rng)];
  o.speed_mps = u(r.speed_mps);
  o.turn_rate_dps = u(r.turn_rate_dps);
  o.leg_s = u(r.leg_s);
  o.depth_rate_mps = std::min(u(r.depth_rate_mps), 0.5 * o.speed_mps);
  o.attitude_osc_deg = u(r.attitude_osc_deg);
  o.osc_period_s = u(r.osc_period_s);
  o.current_mps = std::min(u(r.current_mps), 0.25 * o.speed_mps);
  for (int k = 0; k < 3; ++k) o.lever_arm_m[k] = u(r.lever_arm_m);
  o.dvl_time_offset_s = u(r.dvl_time_offset_s);
  o.dvl_noise_std = u(r.dvl_noise_std);
  const bool surge = std::uniform_int_distribution<int>(0, 1)(rng) == 1;
  o.surge_amplitude_mps =
      surge ? std::min(u(r.surge_amplitude_mps), 0.5 * (o.speed_mps - o.current_mps)) : 0.0;
  o.surge_period_s = u(r.surge_period_s);
  for (int k = 0; k < 3; ++k) o.dvl_scale_pct[k] = u(r.dvl_scale_pct);
  for (int k = 0; k < 3; ++k) o.dvl_misalign_deg[k] = u(r.dvl_misalign_deg);
  o.dvl_slow_std = u(r.dvl_slow_std);
  o.dvl_slow_tau_s = u(r.dvl_slow_tau_s);
  // Drawn last, so that every option above is what it was before the current was added.
  o.world_current_mps =
      std::min(u(r.world_current_mps), 0.5 * (o.speed_mps - o.current_mps - o.surge_amplitude_mps));
  o.world_current_dir_deg = std::uniform_real_distribution<double>(0.0, 360.0)(rng);
  o.world_current_turn_dps = u(r.world_current_turn_dps);
  o.seed = vehicle_sim_seed(seed, id);
  return o;
}

}  // namespace dvlinit::sim
