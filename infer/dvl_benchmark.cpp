// dvl_benchmark: the evaluation procedure of PROTOCOL section 5 on a data folder
// (A-KIT or simulated) or logs of any format (their reference standing for the truth) and an
// ETC table; writes report.md/json/csv and prints
// the Markdown table with the seed paper's figures beside ours.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <iostream>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/app/trajectories.hpp"
#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/data_dir.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/threads.hpp"
#include "dvlinit/eval/benchmark.hpp"
#include "dvlinit/eval/consistency_run.hpp"
#include "dvlinit/eval/report.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"
#ifdef DVLINIT_WITH_NEURAL
#include "dvlinit/pipeline/neural.hpp"
#endif

using namespace dvlinit;

namespace {

struct Options {
  std::string calib = "7", etcs = shipped_default(kPaperEtcs), eval = "2,8,9,10", methods,
              out = "report", base = "dvl", models_dir = shipped_default(kPretrainedModels),
              seed_models, sensor, install = "none", targets = "yaw=0.1,pitch=0.1,roll=0.5,k_x=0.1";
  eval::BenchmarkOptions run;
  int seed = 1, threads = default_threads(), consistency_draws = 0, consistency_repeats = 2;
  std::vector<double> sweep_windows;
  bool quiet = false, dcnet_prior = false;
  double log_rate_hz = 0.0;
  LogFlags log;  // --data and the flags of logs of any format
};

void bind(ConfigBinder& cfg, Options& o) {
  if (const char* env = std::getenv("DVLINIT_AKIT_DIR")) o.log.data = env;
  bind_log_flags(
      cfg, o.log,
      "data folder in the A-KIT layout, for trajectory ids (default: $DVLINIT_AKIT_DIR)");
  cfg.bind("log_rate_hz", o.log_rate_hz,
           "rate the logs are resampled at (default: each log's own, or its DVL's median)");
  cfg.bind("etcs", o.etcs,
           "ETC table (TOML, PROTOCOL section 3; default: the shipped configs/etc_paper.toml)");
  cfg.bind("calib", o.calib,
           "calibration trajectory: an id of --data or a log of any format (ROS 1 bag, MCAP, db3, "
           "CSV; its reference stands for the truth)");
  cfg.bind("eval", o.eval, "evaluation trajectories: ids of --data (2,8,9,10 or 1-10) and logs");
  cfg.bind("window_s", o.run.window_s, "calibration window length [s]");
  cfg.bind("calib_start_s", o.run.calib_start_s, "start of the calibration window [s]");
  cfg.bind("repeats", o.run.repeats, "noise realisations per ETC");
  cfg.bind("seed", o.seed, "run seed (non-negative)");
  cfg.bind("methods", o.methods,
           "comma-separated rows: baseline, physics, resalign, full, seed_resalign, seed_full, "
           "seed_baseline, oracle, hindsight, resalignnet (default: all that can run but "
           "seed_baseline and resalignnet); every row follows --install");
  cfg.bind("models", o.models_dir,
           "folder with resalignnet.pt and dcnet.pt (TorchScript) for resalign and full "
           "(default: the shipped models/pretrained; without them the default rows have none); "
           "a subfolder window_<W>s holds the networks of a W-second window (--sweep-window-s)");
  cfg.bind("seed_models", o.seed_models,
           "models trained as the seed paper is (configs/train_seed_*.toml) for the seed_resalign "
           "and seed_full rows (default: <models>/seed; without them those rows are left out)");
  cfg.bind("base", o.base, "noising base velocity: dvl (recorded DVL, as the seed) or gt");
  cfg.bind("out", o.out, "output folder for report.md, report.json, report.csv");
  cfg.bind("threads", o.threads, "threads (default: all cores)");
  cfg.bind("sensor", o.sensor,
           "sensor profile: a name of configs/sensors (akit, simulated, generic) or a file; "
           "default: the one the data names (SIM_trajectoryN.json, DATA/SENSOR), else generic");
  cfg.bind("install", o.install,
           "installation terms (the DVL's time offset and lever arm) of every row: none (default: "
           "the seed paper's protocol, which the published reports follow: no installation terms "
           "anywhere), auto (physics and full estimate them with the other terms on the "
           "calibration window, the "
           "installation posterior; every row is applied to each evaluation log with that log's "
           "own terms, judged against the sensor profile's [installation] prior), or an "
           "install.json from "
           "dvl_calibrate_install (one installation for every log)");
  cfg.bind("dcnet_prior", o.dcnet_prior,
           "full: DCNet's terms (with its sigmas) as the prior of the terms the window leaves "
           "undetermined");
  cfg.bind("consistency_draws", o.consistency_draws,
           "also draw this many true terms from the sensor profile's ranges and judge every row's "
           "sigmas on the calibration window (consistency.json, .md, records.csv; the report "
           "carries the summary; 0: off)");
  cfg.bind("consistency_repeats", o.consistency_repeats, "noise realisations per drawn term");
  cfg.option("--sweep-window-s", o.sweep_windows,
             "also run every method at these calibration window lengths [s] (sweep.md, "
             "sweep.json)");
  cfg.bind("targets", o.targets,
           "--sweep-window-s: the time to target of each method (sweep_targets.json, sweep.md), "
           "NAME=SIGMA comma-separated as dvl_watch's: roll, pitch, yaw [deg], k_x, k_y, k_z [%], "
           "b_x, b_y, b_z [mm/s]");
  cfg.flag("--quiet", o.quiet, "do not print the table");
}

bool has_install(const Options& o) { return !o.install.empty() && o.install != "none"; }

bool has_file(const std::string& dir, const char* name) {
  return !dir.empty() && std::filesystem::exists(std::filesystem::path(dir) / name);
}

/// The rows: the ones asked for, or all that can run (the networks' rows where their files are).
std::vector<std::string> rows_of(Options& o, const ConfigBinder& cfg) {
#ifdef DVLINIT_WITH_NEURAL
  if (!cfg.given("seed_models") && !o.models_dir.empty())
    o.seed_models = (std::filesystem::path(o.models_dir) / "seed").string();
  const bool with_networks = has_file(o.models_dir, "resalignnet.pt"),
             with_seed = has_file(o.seed_models, "resalignnet.pt"),
             with_seed_full = with_seed && has_file(o.seed_models, "dcnet.pt");
  if (!with_networks && o.methods.empty())
    spdlog::warn("--models: {}: the rows resalign and full are left out",
                 o.models_dir.empty()
                     ? "no data folder with the shipped models (set DVLINIT_DATA_DIR)"
                     : "no resalignnet.pt in " + o.models_dir);
#else
  (void)cfg;
  const bool with_networks = false, with_seed = false, with_seed_full = false;
#endif
  if (!o.methods.empty()) return split_list(o.methods);
  std::string rows = with_networks ? "baseline,physics,resalign,full," : "baseline,physics,";
  if (with_seed) rows += with_seed_full ? "seed_resalign,seed_full," : "seed_resalign,";
  rows += "oracle,hindsight";
  return split_list(rows);
}

bool is_neural(const std::string& row) {
  return row.rfind("resalign", 0) == 0 || row.rfind("full", 0) == 0 ||
         (row.rfind("seed_", 0) == 0 && row != "seed_baseline");
}

#ifdef DVLINIT_WITH_NEURAL
/// The neural rows as methods for a calibration window of window_s seconds, with the networks of
/// that window (pipeline::models_for_window): "resalign", "full"; with seed models,
/// "seed_resalign" and "seed_full".
/// The models' files and checksums go into `models` (replacing rows of the same names).
void add_neural_methods(eval::Benchmark& bench, const Options& o,
                        const pipeline::SensorProfile& profile, const Trajectory& calib,
                        double window_s, nlohmann::ordered_json& models) {
  auto load = [&](const std::string& dir, const char* key) {
    const auto folder = pipeline::models_for_window(dir, window_s);
    const auto dcnet = folder / "dcnet.pt";
    auto net = std::make_shared<pipeline::NeuralInitializer>(
        folder / "resalignnet.pt", std::filesystem::exists(dcnet) ? dcnet : std::filesystem::path(),
        pipeline::NeuralOptions{profile, o.dcnet_prior && std::string(key) != "seed_models",
                                o.run.install_auto});
    net->check_rate(calib.rate_hz, calib.source);
    for (const auto* m : {&net->resalign_info(), &net->dcnet_info()})
      if (!m->file.empty())
        models[key][m->kind] = {
            {"file", m->file}, {"sha256", m->sha256}, {"uncertainty", m->uncertainty}};
    return net;
  };
  for (auto& m : pipeline::neural_methods(load(o.models_dir, "models"))) bench.add(std::move(m));
  if (has_file(o.seed_models, "resalignnet.pt"))
    for (auto& m : pipeline::seed_methods(load(o.seed_models, "seed_models")))
      bench.add(std::move(m));
}

/// The networks' rows of the main run (the shipped models unless --models); a row asked for
/// without its files is an error naming the folder.
void register_networks(eval::Benchmark& bench, Options& o, const ConfigBinder& cfg,
                       const pipeline::SensorProfile& profile, const Trajectory& calib,
                       nlohmann::ordered_json& extra) {
  pipeline::set_torch_threads(o.threads);
  if (!cfg.given("models")) o.models_dir = shipped_path(kPretrainedModels, "--models").string();
  if (!cfg.given("seed_models"))
    o.seed_models = (std::filesystem::path(o.models_dir) / "seed").string();
  add_neural_methods(bench, o, profile, calib, o.run.window_s, extra);
  for (const auto& row : o.run.methods)
    if (is_neural(row) && !bench.method(row))
      throw ConfigError("--methods: " + row + ": no model for it (" +
                        (row.rfind("seed_", 0) == 0
                             ? "--seed-models " + o.seed_models +
                                   " needs resalignnet.pt, and dcnet.pt for seed_full"
                             : "--models " + o.models_dir) +
                        ")");
}
#endif

/// The sweep of calibration-window lengths: every row that can run at each length, the neural
/// ones with the networks of that length where the model folders have them (window_<W>s).
std::vector<eval::SweepPoint> run_sweep(const eval::Benchmark& main_bench, const Options& o,
                                        const pipeline::SensorProfile& profile,
                                        const std::vector<noise::Etc>& table,
                                        const std::map<int, Trajectory>& trajs) {
  std::vector<eval::SweepPoint> sweep;
  const Trajectory& calib = trajs.at(o.run.calib_id);
  for (double w : o.sweep_windows) {
    eval::Benchmark bench = main_bench;
    nlohmann::ordered_json models = nlohmann::ordered_json::object();
#ifdef DVLINIT_WITH_NEURAL
    if (std::any_of(o.run.methods.begin(), o.run.methods.end(), is_neural))
      add_neural_methods(bench, o, profile, calib, w, models);
#else
    (void)profile;
#endif
    eval::BenchmarkOptions run = o.run;
    run.window_s = w;
    run.methods.clear();
    const long samples = std::lround(w * calib.rate_hz);
    for (const auto& m : o.run.methods)
      if (samples >= bench.min_window(m)) run.methods.push_back(m);
    spdlog::info("sweep: calibration window {} s ({} samples)", w, samples);
    sweep.push_back({w, bench.run(run, table, trajs), models});
  }
  return sweep;
}

/// The consistency check of the rows that state sigmas (PROTOCOL section 5a) on the calibration
/// window, the truth drawn from the profile's ranges: its files added to outputs, its summary
/// into the report's extra (JSON) and the returned Markdown.
std::string run_consistency_check(const eval::Benchmark& bench, const Options& o,
                                  const pipeline::SensorProfile& profile, const Trajectory& calib,
                                  OutputSet& outputs, nlohmann::ordered_json& extra) {
  std::vector<pipeline::MethodPtr> methods;
  // The rows that are methods of a window (oracle and hindsight are not).
  for (const auto& row : o.run.methods)
    if (auto m = bench.method(row)) methods.push_back(m);
  const std::vector<eval::ConsistencyWindow> windows{
      eval::calibration_window(calib, o.run.calib_start_s, o.run.window_s)};
  eval::ConsistencyRunOptions ro;
  ro.repeats = o.consistency_repeats;
  ro.seed = static_cast<std::uint64_t>(o.seed);
  ro.base = o.run.base;
  spdlog::info("consistency: {} drawn terms x {} repeats, {} rows", o.consistency_draws, ro.repeats,
               methods.size());
  const auto check =
      eval::check_consistency(methods, windows, profile, profile, o.consistency_draws, ro);
  const auto& stats = check.stats;
  const nlohmann::ordered_json meta{{"title", "Consistency on " + windows.front().name},
                                    {"profile", profile.name},
                                    {"drawn_from", profile.name},
                                    {"draws", o.consistency_draws},
                                    {"repeats", o.consistency_repeats},
                                    {"window", windows.front().name},
                                    {"window_s", o.run.window_s},
                                    {"seed", o.seed}};
  eval::write_consistency(outputs, o.out, check, meta, "consistency_records.csv");
  extra["consistency"] = eval::consistency_summary_json(stats, meta);
  return eval::consistency_summary_markdown(stats, meta);
}

/// The calibration and evaluation trajectories; with --install FILE, each needs its body rates
/// (--install auto estimates no lever arm on a log without them: it stays at its prior).
std::map<int, Trajectory> read_trajectories(const Options& o, TrajectoryList& list) {
  std::vector<int> all_ids{o.run.calib_id};
  all_ids.insert(all_ids.end(), o.run.eval_ids.begin(), o.run.eval_ids.end());
  std::map<int, Trajectory> trajs = list.trajectories(all_ids);
  if (o.run.install)
    for (const int id : all_ids)
      if (!list.get(id).has_body_rates)
        throw ConfigError("--install: " + trajs.at(id).source +
                          " has no body rate (odometry's angular twist, --imu-topic), which "
                          "removing the lever arm needs");
  return trajs;
}

}  // namespace

int main(int argc, char** argv) {
  ConfigBinder cfg("dvl_benchmark: VRMSE of DVL initialization methods (PROTOCOL section 5)");
  Options o;
  bind(cfg, o);
  return run_tool(cfg, argc, argv, [&] {
    cfg.apply();
    pipeline::parse_targets(o.targets, "--targets");  // a bad --targets fails before the run
    if (o.seed < 0)
      throw ConfigError("--seed: expected a non-negative integer, got " + std::to_string(o.seed));
    if (o.threads < 1) throw ConfigError("--threads: expected at least 1");
    if (o.consistency_draws < 0 || o.consistency_repeats < 1)
      throw ConfigError(
          "--consistency-draws, --consistency-repeats: expected >= 0 draws and >= 1 repeat");
    o.run.seed = static_cast<std::uint64_t>(o.seed);
    o.run.base = noise::parse_base_velocity(o.base, "--base");
    TrajectoryList list(o.log.options(), o.log_rate_hz);
    o.run.calib_id = list.single_id(o.calib, "--calib");
    o.run.eval_ids = list.ids(o.eval, "--eval");
    o.run.methods = rows_of(o, cfg);
    o.run.install_auto = o.install == "auto";
    if (has_install(o) && !o.run.install_auto) o.run.install = pipeline::load_install(o.install);
    if (const Validity bad = o.run.check()) throw cfg.error(*bad);
    if (!cfg.given("etcs")) o.etcs = shipped_path(kPaperEtcs, "--etcs").string();
    spdlog::info("resolved options: {}", cfg.resolved().dump());
    const auto table = noise::load_etc_table(o.etcs);
    const std::map<int, Trajectory> trajs = read_trajectories(o, list);
    check_output_dir(o.out);  // fail before the run; write_report creates it

    const std::string calib_source = trajs.at(o.run.calib_id).source;
    const auto [profile, why, mounting] = pipeline::choose_profile(
        o.sensor, list.get(o.run.calib_id).sensor, calib_source + " (the calibration log)");
    spdlog::info("sensor profile {}: {}", profile.name, why);
    if (o.sensor.empty() && profile.name == pipeline::kSensorGeneric)
      spdlog::warn(
          "{}: no sensor profile given or named: the conservative generic one is used "
          "(--sensor akit for the A-KIT recordings)",
          calib_source);
    if (o.run.install_auto) o.run.install_auto = pipeline::install_auto(profile, o.install);
    eval::Benchmark bench(profile, o.run.install_auto);
    nlohmann::ordered_json extra;
    if (std::any_of(o.run.methods.begin(), o.run.methods.end(), is_neural)) {
#ifdef DVLINIT_WITH_NEURAL
      register_networks(bench, o, cfg, profile, trajs.at(o.run.calib_id), extra);
#else
      throw ConfigError("--methods: resalign and full need a build with LibTorch");
#endif
    }
    extra["sensor"] = profile.to_json();
    extra["sensor"]["chosen"] = why;
    extra["dcnet_prior"] = o.dcnet_prior;
    auto result = bench.run(o.run, table, trajs);
    // The data folder where ids of it were read; the logs by their numbers.
    result.data_dir = list.uses_data_dir() ? o.log.data : std::string("(logs)");
    if (!list.logs_json().empty()) extra["logs"] = list.logs_json();
    result.etc_file = o.etcs;
    extra["command"] = command_line(argc, argv);
    // Report and sweep are published together at the end: a kill during the sweep leaves the
    // previous report and sweep, never a new report beside an old sweep.
    OutputSet outputs;
    const std::string consistency_md =
        o.consistency_draws > 0
            ? run_consistency_check(bench, o, profile, trajs.at(o.run.calib_id), outputs, extra)
            : std::string();
    eval::write_report(outputs, o.out, result, extra, consistency_md);
    std::string sweep_md;
    if (!o.sweep_windows.empty()) {
      const auto sweep = run_sweep(bench, o, profile, table, trajs);
      eval::write_sweep(outputs, o.out, sweep, o.run.methods,
                        pipeline::parse_targets(o.targets, "--targets"));
      sweep_md = eval::sweep_markdown(sweep, o.run.methods);
    }
    outputs.commit();
    for (const auto& e : result.etcs)
      if (!e.calib_observability.rotation_observable)
        spdlog::warn("{}: calibration window: {}", e.etc.name, e.calib_observability.message);
    if (!o.quiet)
      std::cout << eval::report_markdown(result)
                << (consistency_md.empty() ? "" : "\n" + consistency_md)
                << (sweep_md.empty() ? "" : "\n" + sweep_md);
    spdlog::info("wrote {}/report.md, report.json, report.csv", o.out);
  });
}
