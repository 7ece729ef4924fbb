// dvl_priors: the stated priors of the window posterior (from the training ETC ranges) and the
// floor of the base sensor, measured on logs with GT (pipeline/uncertainty.hpp); writes
// priors.toml for dvl_benchmark, dvl_infer and dvl_align_eval (--priors). Measure the floor on
// training logs only: it is part of what the evaluation is judged against.
#include <spdlog/spdlog.h>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/noise/etc.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

using namespace dvlinit;

int main(int argc, char** argv) {
  CLI::App app{
      "dvl_priors: stated priors and the base sensor's floor (priors.toml) from logs with GT"};
  ConfigBinder cfg(app);
  const char* env = std::getenv("DVLINIT_AKIT_DIR");
  std::string data = env ? env : "", trajectories = "1,3,4,5,6", out = "priors.toml";
  double window_s = 25.0, stride_s = 5.0, max_std_mps = 0.03;
  noise::EtcRanges ranges;
  cfg.bind("data", data, "data folder in the A-KIT layout (default: $DVLINIT_AKIT_DIR)");
  cfg.bind("trajectories", trajectories,
           "logs with GT to measure the floor on (the training split), e.g. 1,3,4,5,6");
  cfg.bind("window_s", window_s, "window length [s], as the calibration window");
  cfg.bind("stride_s", stride_s, "step between windows [s]");
  cfg.bind("max_std_mps", max_std_mps,
           "a window counts when its GT body velocity varies by less than this per axis [m/s]");
  bind_etc_ranges(cfg, ranges);
  cfg.bind("out", out, "output file (priors.toml)");
  return run_tool(app, argc, argv, [&] {
    cfg.apply();
    if (data.empty()) throw ConfigError("--data: expected a data folder (or set DVLINIT_AKIT_DIR)");
    if (!(window_s > 0 && stride_s > 0 && max_std_mps > 0))
      throw ConfigError("--window-s, --stride-s, --max-std-mps: expected positive values");
    if (const Validity bad = ranges.check()) throw cfg.error(*bad);
    std::vector<Trajectory> trajs;
    for (int id : parse_id_list(trajectories, "--trajectories"))
      trajs.push_back(logs::read_akit(data, id));
    pipeline::StatedPriors priors = pipeline::StatedPriors::from_ranges(ranges);
    priors.floor = pipeline::measure_base_floor(trajs, window_s, stride_s, max_std_mps);
    priors.floor.source = "dvl_priors --data " + data + " --trajectories " + trajectories;
    if (std::string why; !priors.is_valid(&why)) throw ConfigError(why);
    write_text_atomic(out, pipeline::priors_toml(priors));
    const auto& f = priors.floor;
    spdlog::info(
        "floor on {} windows: rotation [{:.3f}, {:.3f}, {:.3f}] deg, k [{:.3f}, {:.3f}, {:.3f}] %; "
        "wrote {}",
        f.windows, f.rotation_deg[0], f.rotation_deg[1], f.rotation_deg[2], 100 * f.k[0],
        100 * f.k[1], 100 * f.k[2], out);
  });
}
