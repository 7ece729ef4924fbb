/// dvl_pack: packs A-KIT trajectories and vehicle logs of any format (ROS 1 bags, MCAP, db3, CSV)
/// into an HDF5 file of noised training windows for ResAlignNet or DCNet (PROTOCOL section 6).
/// Thin: binds every PackConfig key to a config key and a flag, logs what it resolved, and calls
/// dvlinit::train::pack_windows, which writes the file atomically.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>
#include <string>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/app/trajectories.hpp"
#include "dvlinit/core/data_dir.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/noise/etc.hpp"
#include "dvlinit/train/pack_writer.hpp"
#ifdef DVLINIT_WITH_TORCH
#include "dvlinit/pipeline/neural.hpp"
#endif

using namespace dvlinit;

int main(int argc, char** argv) {
  ConfigBinder binder(
      "Packs noised training windows of A-KIT trajectories and vehicle logs into HDF5 (PROTOCOL "
      "section 6)");
  train::PackConfig cfg;
  cfg.exclude_etcs = shipped_default(kPaperEtcs);
  std::string trajectories = "1,3,4,5,6";
  int seed = static_cast<int>(cfg.seed);
  std::string out, align_model_file;
  binder.bind("data", cfg.data_dirs, "A-KIT data folder(s), with --trajectories");
  binder.bind("log_rate_hz", cfg.log_rate_hz,
              "rate the logs are resampled at (default: each log's own, or its DVL's median)");
  LogFlags log_flags;
  bind_log_flags(binder, log_flags, "");
  binder.bind("align_model", align_model_file,
              "dcnet packs: align each window with this ResAlignNet (TorchScript) instead of the "
              "perturbed truth");
  binder.bind(
      "trajectories", trajectories,
      "trajectory ids of --data, e.g. 1,3,4,5,6 or 3-6 (default: the public training split)");
  binder.bind("kind", cfg.kind,
              "resalign (inputs v_b_ref, v_d_meas) | dcnet (v_b_ref, T_hat v_d_meas)");
  binder.bind("window_s", cfg.window_s, "window length [s]");
  binder.bind("stride_s", cfg.stride_s, "step between window starts [s]");
  binder.bind("draws_per_trajectory", cfg.draws_per_trajectory,
              "random training ETCs per trajectory");
  binder.bind("stagger", cfg.stagger,
              "start draw j's windows at sample j mod stride (many draws at a long stride cover "
              "every start)");
  binder.bind("seed", seed, "run seed (>= 0): ETC draws, noise and alignment perturbations");
  binder.bind("base", cfg.base, "base velocity: dvl (recorded DVL) | gt (GT body velocity)");
  binder.bind("install", cfg.install,
              "install.json: remove the installation terms from each recorded DVL before noising "
              "(for +install models)");
  binder.bind("debias_recorded_dvl", cfg.debias_recorded_dvl,
              "rotate each trajectory's recorded DVL onto its GT (whole-trajectory Wahba fit) "
              "before noising");
  binder.bind("align_perturb_deg", cfg.align_perturb_deg,
              "dcnet: per-axis STD of the rotation that perturbs the true alignment [deg]");
  binder.bind("exclude_etcs", cfg.exclude_etcs,
              "ETC table whose entries are excluded from the draws (\"\" = none; default: the "
              "shipped configs/etc_paper.toml, the evaluation ETCs)");
  binder.bind("forbid_ids", cfg.forbid_ids,
              "calibration/evaluation trajectories refused without --allow-eval-trajectories");
  std::string fleet_trajectories;
  binder.bind("fleet", cfg.fleet,
              "folder of simulated vehicles (dvl_simulate --fleet) packed beside the data "
              "(trajectory 1000 + vehicle)");
  binder.bind("fleet_trajectories", fleet_trajectories,
              "vehicles of the fleet to pack, e.g. 1-40 (default: all)");
  binder.bind("fleet_draws_per_trajectory", cfg.fleet_draws_per_trajectory,
              "random training ETCs per fleet vehicle (0: draws_per_trajectory)");
  bind_etc_ranges(binder, cfg.ranges);
  binder.option("--out", out, "output HDF5 file", true);
  binder.flag("--allow-eval-trajectories", cfg.allow_eval_trajectories,
              "allow packing the calibration/evaluation trajectories (forbid_ids)");
  return run_tool(binder, argc, argv, [&] {
    binder.apply();
    // Ids of the data folders, and logs (logs/log_trajectory.hpp), in the order given.
    std::string ids;
    cfg.trajectories.clear();
    for (const std::string& entry : split_list(trajectories)) {
      if (TrajectoryList::is_id_entry(entry, trajectories, binder.where("trajectories")))
        ids += (ids.empty() ? "" : ",") + entry;
      else if (std::find(cfg.logs.begin(), cfg.logs.end(), entry) == cfg.logs.end())
        cfg.logs.push_back(entry);
    }
    if (!ids.empty()) cfg.trajectories = parse_id_list(ids, binder.where("trajectories"));
    if (!fleet_trajectories.empty())
      cfg.fleet_trajectories =
          parse_id_list(fleet_trajectories, binder.where("fleet_trajectories"));
    cfg.seed = seed;
    cfg.log_options = log_flags.options();
    if (!binder.given("exclude_etcs"))
      cfg.exclude_etcs = shipped_path(kPaperEtcs, "--exclude-etcs").string();
    spdlog::info("dvl_pack config: {}", binder.resolved().dump());
    if (const Validity bad = cfg.check()) throw binder.error(*bad);
    train::AlignModel align;
    if (!align_model_file.empty()) {
      if (cfg.kind != train::kPackDCNet)
        throw ConfigError(std::string("--align-model: only for --kind ") + train::kPackDCNet);
#ifdef DVLINIT_WITH_TORCH
      align = pipeline::resalign_aligner(align_model_file);
#else
      throw ConfigError("--align-model: this build has no LibTorch");
#endif
    }
    const train::PackSummary s = train::pack_windows(cfg, out, align);
    spdlog::info(
        "dvl_pack: {} windows x 6 x {} ({} draws, stride {} samples at {} Hz) -> {} ({} bytes)",
        s.n_windows, s.window, s.n_draws, s.stride, s.rate_hz, out, s.file_bytes);
  });
}
