// dvl_calibrate_install: estimates the installation terms (DVL time offset, lever
// arm, residual rotation) from logs with GT attitude and some turning; writes
// install.json for dvl_infer --install and dvl_benchmark --install.
#include <spdlog/spdlog.h>

#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/pipeline/install.hpp"

using namespace dvlinit;

int main(int argc, char** argv) {
  CLI::App app{
      "dvl_calibrate_install: DVL time offset, lever arm and residual rotation from logs with "
      "turns"};
  ConfigBinder cfg(app);
  const char* env = std::getenv("DVLINIT_AKIT_DIR");
  std::string data = env ? env : "", trajectories = "1", out = "install.json";
  pipeline::InstallOptions opt;
  cfg.bind("data", data, "data folder in the A-KIT layout (default: $DVLINIT_AKIT_DIR)");
  cfg.bind("trajectories", trajectories, "logs to estimate from, e.g. 1 or 1,3");
  cfg.bind("out", out, "output file (install.json)");
  cfg.bind("max_dt_s", opt.max_dt_s, "search the time offset in [-max, max] [s]");
  cfg.bind("grid_step_s", opt.grid_step_s, "grid step of the time-offset search [s]");
  cfg.bind("min_yaw_rate_dps", opt.min_yaw_rate_dps,
           "observability: RMS yaw rate the logs need [deg/s]");
  cfg.bind("rotation_prior_deg", opt.rotation_prior_deg,
           "weak prior STD on the residual rotation [deg]");
  return run_tool(app, argc, argv, [&] {
    cfg.apply();
    if (data.empty()) throw ConfigError("--data: expected a data folder (or set DVLINIT_AKIT_DIR)");
    if (!(opt.max_dt_s > 0 && opt.grid_step_s > 0 && opt.grid_step_s < opt.max_dt_s))
      throw ConfigError(
          fmt::format("--max-dt-s / --grid-step-s: expected 0 < grid step < max, got grid step "
                      "{:g} s, max {:g} s",
                      opt.grid_step_s, opt.max_dt_s));
    std::vector<Trajectory> trajs;
    for (int id : parse_id_list(trajectories, "--trajectories"))
      trajs.push_back(logs::read_akit(data, id));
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
