// dvl_calibrate_install: estimates the installation terms (DVL time offset, lever
// arm, residual rotation) from logs with a body rate and some turning (A-KIT trajectories with
// their GT attitude, or any log read_log reads with odometry's angular twist or --imu-topic, its
// reference standing for the truth); writes install.json for dvl_infer --install and
// dvl_benchmark --install. With --per-log, each log on its own as --install auto estimates it
// (with changes of the time offset, judged against the sensor profile's prior): one entry per log.
#include <spdlog/spdlog.h>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/app/trajectories.hpp"
#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/protocol.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"

using namespace dvlinit;

int main(int argc, char** argv) {
  ConfigBinder cfg(
      "dvl_calibrate_install: DVL time offset, lever arm and residual rotation from logs with "
      "turns");
  const char* env = std::getenv("DVLINIT_AKIT_DIR");
  std::string trajectories = "1", out = "install.json", sensor;
  bool per_log = false;
  pipeline::AutoInstallOptions auto_opt;
  double log_rate_hz = 0.0;
  LogFlags log;
  log.data = env ? env : "";
  pipeline::InstallOptions opt;
  bind_log_flags(
      cfg, log, "data folder in the A-KIT layout, for trajectory ids (default: $DVLINIT_AKIT_DIR)");
  cfg.bind("trajectories", trajectories,
           "logs to estimate from: trajectory ids of --data (1 or 1,3) or logs of any format (ROS "
           "1 bag, MCAP, db3, CSV) with a body rate");
  cfg.bind("log_rate_hz", log_rate_hz,
           "rate the logs are resampled at (default: each log's own, or its DVL's median)");
  cfg.bind("out", out, "output file (install.json)");
  cfg.bind("max_dt_s", opt.max_dt_s, "search the time offset in [-max, max] [s]");
  cfg.bind("grid_step_s", opt.grid_step_s, "grid step of the time-offset search [s]");
  cfg.bind("min_yaw_rate_dps", opt.min_yaw_rate_dps,
           "observability: RMS yaw rate the logs need [deg/s]");
  cfg.bind("rotation_prior_deg", opt.rotation_prior_deg,
           "weak prior STD on the residual rotation [deg]");
  cfg.bind("per_log", per_log,
           "estimate each log on its own as --install auto does (changes of the time offset "
           "found, each term judged against --sensor's [installation] prior); writes one entry "
           "per log, not an install.json for --install");
  cfg.bind("sensor", sensor,
           "--per-log: sensor profile (a name of configs/sensors or a file; default: the one the "
           "log names, else generic)");
  cfg.bind("jumps", auto_opt.jumps, "--per-log: look for changes of the time offset");
  cfg.bind("min_segment_s", auto_opt.min_segment_s,
           "--per-log: shortest segment with a time offset of its own [s]");
  return run_tool(cfg, argc, argv, [&] {
    cfg.apply();
    auto_opt.fit = opt;
    if (!(opt.max_dt_s > 0 && opt.grid_step_s > 0 && opt.grid_step_s < opt.max_dt_s))
      throw ConfigError(
          fmt::format("--max-dt-s / --grid-step-s: expected 0 < grid step < max, got grid step "
                      "{:g} s, max {:g} s",
                      opt.grid_step_s, opt.max_dt_s));
    TrajectoryList list(log.options(), log_rate_hz);
    std::vector<Trajectory> trajs;
    for (const int id : list.ids(trajectories, "--trajectories")) {
      const logs::LogTrajectory& t = list.get(id);
      if (!t.has_body_rates)
        throw ConfigError("--trajectories: " + t.trajectory.source +
                          " has no body rate (odometry's angular twist, --imu-topic), which the "
                          "lever arm and the time offset in turns need");
      spdlog::info("{} as trajectory {}: {}", t.trajectory.source, id, t.description);
      trajs.push_back(t.trajectory);
    }
    if (per_log) {
      nlohmann::ordered_json j{{"protocol", kProtocol}, {"logs", nlohmann::ordered_json::array()}};
      for (const Trajectory& t : trajs) {
        const auto chosen = pipeline::choose_profile(sensor, list.get(t.id).sensor, t.source);
        pipeline::require_install_prior(chosen.profile, "--per-log");
        const Series3 w = body_rates(t);
        const auto a =
            pipeline::estimate_install_auto(t.v_b_dvl, t.v_b_gt, &w, t.rate_hz, t.time_s.front(),
                                            chosen.profile.installation, auto_opt, t.source);
        nlohmann::ordered_json e = a.to_json();
        e["trajectory"] = t.id;
        e["sensor"] = chosen.profile.name;
        j["logs"].push_back(e);
        spdlog::info("{}: dt {:.3f} +- {:.3f} s, {} jumps, lever arm [{:.3f}, {:.3f}, {:.3f}] m",
                     t.source, a.estimate.dt_s, a.estimate.dt_sigma_s, a.estimate.jumps.size(),
                     a.estimate.lever_arm_m[0], a.estimate.lever_arm_m[1],
                     a.estimate.lever_arm_m[2]);
      }
      write_text_atomic(out, j.dump(2) + "\n");
      spdlog::info("wrote {}", out);
      return;
    }
    const auto terms = pipeline::estimate_install(trajs, opt);
    write_text_atomic(out, terms.to_json().dump(2) + "\n");
    spdlog::info(
        "dt = {:.3f} +- {:.3f} s; lever arm = [{:.3f}, {:.3f}, {:.3f}] +- [{:.3f}, {:.3f}, {:.3f}] "
        "m; "
        "rotation = [{:.3f}, {:.3f}, {:.3f}] deg; residual {:.4f} m/s RMS (raw {:.4f}); wrote {}",
        terms.dt_s, terms.dt_sigma_s, terms.lever_arm_m[0], terms.lever_arm_m[1],
        terms.lever_arm_m[2], terms.lever_arm_sigma_m[0], terms.lever_arm_sigma_m[1],
        terms.lever_arm_sigma_m[2], terms.rotation_deg[0], terms.rotation_deg[1],
        terms.rotation_deg[2], terms.residual_rms_mps, terms.raw_rms_mps, out);
  });
}
