// dvl_priors: a sensor profile (configs/sensors/*.toml, PROTOCOL section 4a) from a DVL's logs
// with GT (any log read_log reads: A-KIT ids with --data, CSV, ROS 1 bags, MCAP, db3): the base
// sensor's own systematic terms (a mean and the predictive spread of a new window, over recordings)
// measured on the logs' straight windows, with the prior ranges, noise and floor of a base profile
// (--sensor). Measure on training logs only: the profile is part of what an evaluation is judged
// against.
#include <spdlog/spdlog.h>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/logs/read.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

using namespace dvlinit;

namespace {

struct Options {
  std::string trajectories = "1,3,4,5,6", out = "sensor.toml", base = "generic", name, description;
  LogFlags log;
  double window_s = 25.0, stride_s = 5.0, max_std_mps = 0.03;
  std::vector<double> floor_mps;
};

void bind(ConfigBinder& cfg, Options& o) {
  if (const char* env = std::getenv("DVLINIT_AKIT_DIR")) o.log.data = env;
  bind_log_flags(cfg, o.log, "data folder of trajectory ids (default: $DVLINIT_AKIT_DIR)");
  cfg.bind("trajectories", o.trajectories,
           "logs with GT to measure the systematic terms on (the training split): trajectory ids "
           "(with --data) or logs (folders, CSV, bags, MCAP, db3), e.g. 1,3,4,5,6");
  cfg.bind("sensor", o.base,
           "the profile whose prior ranges, noise and floor the new one keeps (a name of "
           "configs/sensors or a file; default generic)");
  cfg.bind("name", o.name, "name of the new profile (default: the output file's stem)");
  cfg.bind("description", o.description, "the sensor and installation it describes");
  cfg.bind("floor_velocity_sd_mps", o.floor_mps,
           "unmodelled velocity error per body axis [m/s] (3 values; default: the base profile's)");
  cfg.bind("window_s", o.window_s, "window length [s], as the calibration window");
  cfg.bind("stride_s", o.stride_s, "step between windows [s]");
  cfg.bind("max_std_mps", o.max_std_mps,
           "a window counts when its GT body velocity varies by less than this per axis [m/s]");
  cfg.bind("out", o.out, "output file (a sensor profile, TOML)");
}

}  // namespace

int main(int argc, char** argv) {
  ConfigBinder cfg("dvl_priors: a sensor profile (its systematic terms) from logs with GT");
  Options o;
  bind(cfg, o);
  return run_tool(cfg, argc, argv, [&] {
    cfg.apply();
    if (!(o.window_s > 0 && o.stride_s > 0 && o.max_std_mps > 0))
      throw ConfigError("--window-s, --stride-s, --max-std-mps: expected positive values");
    if (!o.floor_mps.empty() && o.floor_mps.size() != 3)
      throw ConfigError("--floor-velocity-sd-mps: expected 3 values, got " +
                        std::to_string(o.floor_mps.size()));
    pipeline::SensorProfile profile = pipeline::find_profile(o.base, "--sensor");
    const logs::LogOptions lo = o.log.options();
    std::vector<logs::VehicleLog> logs;
    for (const std::string& spec : split_list(o.trajectories)) {
      logs.push_back(logs::read_log(spec, lo));
      for (const auto& w : logs.back().warnings) spdlog::warn("{}", w);  // each names its file
    }
    if (logs.empty()) throw ConfigError("--trajectories: expected at least one log");
    profile.systematic =
        pipeline::measure_systematic(logs, profile, o.window_s, o.stride_s, o.max_std_mps);
    profile.systematic.source =
        "dvl_priors --sensor " + o.base +
        (o.log.data.empty() ? std::string() : " --data " + o.log.data) + " --trajectories " +
        o.trajectories;  // the base profile too: its ranges shape every window's posterior
    profile.name = o.name.empty() ? std::filesystem::path(o.out).stem().string() : o.name;
    if (!o.description.empty()) profile.description = o.description;
    if (!o.floor_mps.empty())
      profile.floor_velocity_sd_mps = Vec3(o.floor_mps[0], o.floor_mps[1], o.floor_mps[2]);
    if (std::string why; !profile.is_valid(&why)) throw ConfigError(why);
    write_text_atomic(o.out, pipeline::profile_toml(profile));
    const auto& f = profile.systematic;
    spdlog::info(
        "systematic terms over {} windows of {} recordings: rotation mean [{:.3f}, {:.3f}, {:.3f}] "
        "sd [{:.3f}, {:.3f}, {:.3f}] deg, scale mean [{:.3f}, {:.3f}, {:.3f}] sd [{:.3f}, {:.3f}, "
        "{:.3f}] %; wrote {}",
        f.windows, f.recordings, f.rotation_mean_deg[0], f.rotation_mean_deg[1],
        f.rotation_mean_deg[2], f.rotation_sd_deg[0], f.rotation_sd_deg[1], f.rotation_sd_deg[2],
        100 * f.k_mean[0], 100 * f.k_mean[1], 100 * f.k_mean[2], 100 * f.k_sd[0], 100 * f.k_sd[1],
        100 * f.k_sd[2], o.out);
  });
}
