/// dvl_simulate: writes synthetic trajectories in the A-KIT layout, plus
/// TrajectoryN/SIM_trajectoryN.json with the options used (the truth: lever arm,
/// time offset, noise), so that later stages can be checked against it.
#include <spdlog/spdlog.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/protocol.hpp"
#include "dvlinit/core/simulate.hpp"
#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/akit.hpp"

namespace {

nlohmann::json options_json(const dvlinit::sim::SimOptions& o) {
  return {
      {"protocol", dvlinit::kProtocol},
      {"scenario", dvlinit::sim::scenario_name(o.scenario)},
      {"id", o.id},
      {"speed_mps", o.speed_mps},
      {"rate_hz", o.rate_hz},
      {"duration_s", o.duration_s},
      {"samples", dvlinit::sim::sample_count(o)},
      {"turn_rate_dps", o.turn_rate_dps},
      {"leg_s", o.leg_s},
      {"depth_rate_mps", o.depth_rate_mps},
      {"attitude_osc_deg", o.attitude_osc_deg},
      {"osc_period_s", o.osc_period_s},
      {"turn_ramp_s", o.turn_ramp_s},
      {"current_mps", o.current_mps},
      {"world_current_mps", o.world_current_mps},
      {"world_current_dir_deg", o.world_current_dir_deg},
      {"world_current_turn_dps", o.world_current_turn_dps},
      {"lever_arm_m", {o.lever_arm_m[0], o.lever_arm_m[1], o.lever_arm_m[2]}},
      {"dvl_time_offset_s", o.dvl_time_offset_s},
      {"dvl_time_offset_jump_s", o.dvl_time_offset_jump_s},
      {"dvl_time_offset_jump_at_s", o.dvl_time_offset_jump_at_s},
      {"dvl_noise_std", o.dvl_noise_std},
      {"surge_amplitude_mps", o.surge_amplitude_mps},
      {"surge_period_s", o.surge_period_s},
      {"dvl_scale_pct", {o.dvl_scale_pct[0], o.dvl_scale_pct[1], o.dvl_scale_pct[2]}},
      {"dvl_misalign_deg", {o.dvl_misalign_deg[0], o.dvl_misalign_deg[1], o.dvl_misalign_deg[2]}},
      {"dvl_slow_std", o.dvl_slow_std},
      {"dvl_slow_tau_s", o.dvl_slow_tau_s},
      {"seed", o.seed},
      // The recorded DVL of the defaults has no terms of its own: the shipped "simulated" sensor
      // profile describes it (logs::named_sensor); any own term and it names none.
      {"sensor", o.dvl_scale_pct.isZero() && o.dvl_misalign_deg.isZero() && o.dvl_slow_std == 0 &&
                         o.dvl_noise_std == 0
                     ? "simulated"
                     : ""}};
}

void write_one(dvlinit::OutputSet& outputs, const std::filesystem::path& out_dir,
               const dvlinit::sim::SimOptions& o) {
  const dvlinit::Trajectory traj = dvlinit::sim::simulate(o);
  dvlinit::logs::write_akit(out_dir, traj, &outputs);
  const auto dir = dvlinit::logs::trajectory_dir(out_dir, o.id);
  const auto meta = dir / ("SIM_trajectory" + std::to_string(o.id) + ".json");
  const std::string text = options_json(o).dump(2) + "\n";
  outputs.add(meta, [&](std::ostream& f) { f << text; });
  spdlog::info(
      "wrote {} ({}, {} samples at {} Hz, seed {}, lever arm [{}, {}, {}] m, DVL offset {} s)",
      dir.string(), dvlinit::sim::scenario_name(o.scenario), traj.size(), o.rate_hz, o.seed,
      o.lever_arm_m[0], o.lever_arm_m[1], o.lever_arm_m[2], o.dvl_time_offset_s);
}

/// The options of the vehicle's motion, bound straight into the simulator's options.
void bind_motion(dvlinit::ConfigBinder& binder, dvlinit::sim::SimOptions& opt) {
  binder.bind("speed_mps", opt.speed_mps, "forward speed through the water [m/s]");
  binder.bind("rate_hz", opt.rate_hz, "sample rate [Hz]");
  binder.bind("duration_s", opt.duration_s, "length [s]");
  binder.bind("turn_rate_dps", opt.turn_rate_dps, "heading rate in turns [deg/s]");
  binder.bind("leg_s", opt.leg_s, "straight leg length of lawnmower and square [s]");
  binder.bind("depth_rate_mps", opt.depth_rate_mps, "vertical speed of dive_and_turn [m/s]");
  binder.bind("attitude_osc_deg", opt.attitude_osc_deg,
              "roll/pitch/yaw oscillation amplitude [deg]");
  binder.bind("osc_period_s", opt.osc_period_s, "period of the attitude oscillation [s]");
  binder.bind("turn_ramp_s", opt.turn_ramp_s,
              "ramp time of heading-rate and depth-rate changes [s]");
  binder.bind("current_mps", opt.current_mps,
              "amplitude of the slow sway/heave drift, fixed in the body frame [m/s]");
  binder.bind("world_current_mps", opt.world_current_mps,
              "speed of a current fixed in the world (horizontal): turning in it moves the "
              "body-frame ground velocity, as on a real log [m/s]");
  binder.bind("world_current_dir_deg", opt.world_current_dir_deg,
              "direction the world current flows towards, from north, clockwise [deg]");
  binder.bind("world_current_turn_dps", opt.world_current_turn_dps,
              "slow turn of the world current's direction [deg/s]");
}

}  // namespace

int main(int argc, char** argv) {
  dvlinit::ConfigBinder binder(
      "Simulate AUV trajectories with a DVL (lever arm, time offset, noise) in the A-KIT layout");
  dvlinit::sim::SimOptions opt;
  std::string scenario = dvlinit::sim::scenario_name(opt.scenario);
  std::vector<double> lever_arm{0.0, 0.0, 0.0}, dvl_scale{0.0, 0.0, 0.0},
      dvl_misalign{0.0, 0.0, 0.0};
  int fleet = 0;
  int seed = static_cast<int>(opt.seed);
  std::string out_dir;
  bool all_scenarios = false;

  binder.bind("scenario", scenario, "straight, lawnmower, long_turn, square or dive_and_turn");
  binder.bind("id", opt.id, "trajectory number N of the TrajectoryN folder written");
  bind_motion(binder, opt);
  binder.bind("lever_arm_m", lever_arm, "DVL position in the body frame, 3 values x,y,z [m]");
  binder.bind("dvl_time_offset_s", opt.dvl_time_offset_s, "the DVL reports v_b(t + dt) [s]");
  binder.bind("dvl_time_offset_jump_s", opt.dvl_time_offset_jump_s,
              "a change of the time offset, as after a logger restart (0: none) [s]");
  binder.bind("dvl_time_offset_jump_at_s", opt.dvl_time_offset_jump_at_s,
              "the time from which the offset is dt + the jump [s]");
  binder.bind("dvl_noise_std", opt.dvl_noise_std, "white noise on the DVL, per axis [m/s]");
  binder.bind("surge_amplitude_mps", opt.surge_amplitude_mps,
              "amplitude of a sinusoidal change of the forward speed [m/s]");
  binder.bind("surge_period_s", opt.surge_period_s, "period of that change [s]");
  binder.bind("dvl_scale_pct", dvl_scale,
              "the recorded DVL's own scale error per body axis, 3 values [%]");
  binder.bind("dvl_misalign_deg", dvl_misalign,
              "the recorded DVL's own misalignment, 3 Euler angles [deg]");
  binder.bind("dvl_slow_std", opt.dvl_slow_std,
              "STD of the DVL's slow (Gauss-Markov) error per axis [m/s]");
  binder.bind("dvl_slow_tau_s", opt.dvl_slow_tau_s, "correlation time of that error [s]");
  binder.bind("seed", seed, "random seed (initial heading, phases, noise); >= 0");
  binder.option("--out", out_dir, "output data folder (TrajectoryN subfolders are written into it)",
                true);
  binder.flag("--all-scenarios", all_scenarios,
              "write Trajectory1..5, one per scenario (ids 1-5, seed + id)");
  binder.option("--fleet", fleet,
                "write Trajectory1..N, N vehicles with every option drawn at random "
                "(sim::VehicleRanges, seeded by "
                "--seed; --duration-s and --rate-hz as given), for training on many vehicles");

  return dvlinit::run_tool(binder, argc, argv, [&] {
    binder.apply();
    spdlog::info("options: {}", binder.resolved().dump());
    for (const auto& [name, v] :
         {std::pair<const char*, const std::vector<double>*>{"lever_arm_m", &lever_arm},
          {"dvl_scale_pct", &dvl_scale},
          {"dvl_misalign_deg", &dvl_misalign}})
      if (v->size() != 3)
        throw dvlinit::ConfigError(std::string(name) + ": expected 3 values x,y,z, got " +
                                   std::to_string(v->size()));
    if (fleet < 0) throw dvlinit::ConfigError("--fleet: expected a number of vehicles >= 1");
    if (fleet > 0 && all_scenarios)
      throw dvlinit::ConfigError("--fleet and --all-scenarios: give one of them");
    if (seed < 0)
      throw dvlinit::ConfigError("seed: expected an integer >= 0, got " + std::to_string(seed));
    opt.scenario = dvlinit::sim::parse_scenario(scenario);
    opt.lever_arm_m = dvlinit::Vec3(lever_arm[0], lever_arm[1], lever_arm[2]);
    opt.dvl_scale_pct = dvlinit::Vec3(dvl_scale[0], dvl_scale[1], dvl_scale[2]);
    opt.dvl_misalign_deg = dvlinit::Vec3(dvl_misalign[0], dvl_misalign[1], dvl_misalign[2]);
    opt.seed = static_cast<std::uint64_t>(seed);
    std::string why;
    if (!opt.is_valid(&why)) throw dvlinit::ConfigError("simulator options: " + why);
    dvlinit::check_output_dir(out_dir);  // the OutputSet below creates it
    // All or nothing: the files are named together at the end (a full disk leaves none).
    dvlinit::OutputSet outputs;
    if (fleet > 0) {
      for (int id = 1; id <= fleet; ++id)
        write_one(outputs, out_dir,
                  dvlinit::sim::draw_vehicle(opt.seed, id, opt.duration_s, opt.rate_hz));
      outputs.commit();
      return;
    }
    if (!all_scenarios) {
      write_one(outputs, out_dir, opt);
      outputs.commit();
      return;
    }
    const auto& scenarios = dvlinit::sim::all_scenarios();
    for (std::size_t k = 0; k < scenarios.size(); ++k) {
      dvlinit::sim::SimOptions o = opt;
      o.scenario = scenarios[k];
      o.id = static_cast<int>(k + 1);
      o.seed = opt.seed + static_cast<std::uint64_t>(o.id);
      write_one(outputs, out_dir, o);
    }
    outputs.commit();
  });
}
