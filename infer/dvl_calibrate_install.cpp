// dvl_calibrate_install: estimates the installation terms (DVL time offset, lever
// arm, residual rotation) from logs with a body rate and some turning (A-KIT trajectories with
// their GT attitude, or any log read_log reads with odometry's angular twist or --imu-topic, its
// reference standing for the truth); writes install.json for dvl_infer --install and
// dvl_benchmark --install.
#include <spdlog/spdlog.h>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/app/trajectories.hpp"
#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/pipeline/install.hpp"

using namespace dvlinit;

int main(int argc, char** argv) {
  CLI::App app{
      "dvl_calibrate_install: DVL time offset, lever arm and residual rotation from logs with "
      "turns"};
  ConfigBinder cfg(app);
  const char* env = std::getenv("DVLINIT_AKIT_DIR");
  std::string trajectories = "1", out = "install.json";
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
  return run_tool(app, argc, argv, [&] {
    cfg.apply();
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
