// dvl_consistency: are the stated sigmas right? Draws the true terms from a sensor profile's prior
// ranges (seeded), runs every method on each draw's noised calibration windows and reports, per
// method and term, mean z and mean z^2 (z = error / sigma), the fractions within 1, 2 and 3 sigma,
// what the data moved (sigma / prior sigma), the ANEES of the angles and of all terms against the
// chi-square 95 % interval, the SBC rank histograms and pitch and yaw against their Cramer-Rao
// bound (eval/consistency.hpp). Writes consistency.json, consistency.md and records.csv (every
// record, for numpy);
// scripts/plot_consistency.py draws the histograms. Several window lengths (--window-s 25,100,300)
// are each judged on their own (len_<W>s/) and summed up over the lengths (lengths.json,
// lengths.md: per method and term mean z, mean z^2, median sigma, RMS error, the ANEES and pitch
// and yaw against the Cramer-Rao bound). --install auto (default) estimates the installation with
// the other terms (the installation posterior), --draw-install draws each draw's time offset and
// lever arm from the profile's [installation] prior into the DVL (from the GT: for simulated data,
// whose recorded DVL is its GT), and each method's sigma (a), this log's installation, is judged as
// a row "<method> (a)".
#include <spdlog/spdlog.h>

#include <iostream>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/data_dir.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/threads.hpp"
#include "dvlinit/eval/benchmark.hpp"
#include "dvlinit/eval/consistency_run.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/pipeline/neural.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"

using namespace dvlinit;

namespace {

struct Options {
  std::string data, windows = "1", sensor, draw_sensor, methods = "baseline,physics,resalign,full",
                    models_dir = shipped_default(kPretrainedModels), base = "dvl", out, title,
                    install = "auto";
  std::vector<double> window_s{25.0};
  double calib_start_s = 0.0;
  int draws = 100, repeats = 2, seed = 1, threads = default_threads();
  bool dcnet_prior = false, quiet = false, draw_install = false, this_log = true;
};

void bind(ConfigBinder& cfg, Options& o) {
  if (const char* env = std::getenv("DVLINIT_AKIT_DIR")) o.data = env;
  cfg.bind("data", o.data, "data folder in the A-KIT layout (default: $DVLINIT_AKIT_DIR)");
  cfg.bind("windows", o.windows,
           "trajectories whose calibration window is judged, e.g. 2,7,10 (each from "
           "--calib-start-s)");
  cfg.bind("window_s", o.window_s,
           "calibration window lengths [s]; several (25,100,300): each judged on its own "
           "(len_<W>s/) and a table over them (lengths.json, lengths.md)");
  cfg.bind("install", o.install,
           "auto (default: physics and full estimate the DVL's time offset and lever arm with "
           "the other terms, the installation posterior) or none (the 9 terms alone)");
  cfg.bind("draw_install", o.draw_install,
           "also draw each draw's time offset and lever arm from the profile's [installation] "
           "prior and record them into the DVL, from the GT (simulated data), and judge them");
  cfg.bind("this_log", o.this_log,
           "also judge each method's sigma (a), this log's installation, as a row '<method> (a)'");
  cfg.bind("calib_start_s", o.calib_start_s, "start of each window [s]");
  cfg.bind("sensor", o.sensor,
           "the sensor profile the methods assume (a name of configs/sensors or a file; default: "
           "the one the data names, else generic)");
  cfg.bind("draw_sensor", o.draw_sensor,
           "the profile whose prior ranges the true terms are drawn from (default: --sensor's)");
  cfg.bind("draws", o.draws, "true terms (ETCs) drawn");
  cfg.bind("repeats", o.repeats, "noise realisations per draw");
  cfg.bind("seed", o.seed, "seed of the draws and of the noise (non-negative)");
  cfg.bind("methods", o.methods,
           "comma-separated: baseline, physics, resalignnet (the network alone), resalign, full");
  cfg.bind("models", o.models_dir, "folder with resalignnet.pt and dcnet.pt (resalign, full)");
  cfg.bind("dcnet_prior", o.dcnet_prior, "full: DCNet's terms fused in (fusion.hpp)");
  cfg.bind("base", o.base, "noising base velocity: dvl (recorded DVL) or gt");
  cfg.bind("threads", o.threads, "threads (default: all cores)");
  cfg.bind("title", o.title, "a title for the report (default: the data and windows)");
  cfg.bind("out", o.out, "output folder: consistency.json, consistency.md");
  cfg.flag("--quiet", o.quiet, "do not print the report");
}

/// The methods asked for, from the benchmark's registry (the neural ones from --models).
std::vector<pipeline::MethodPtr> methods_of(const Options& o, const pipeline::SensorProfile& p,
                                            double rate_hz, const std::string& source) {
  const bool install = o.install == "auto";
  eval::Benchmark registry(p, install);
  const auto names = split_list(o.methods);
  const bool neural = std::any_of(names.begin(), names.end(), [](const std::string& n) {
    return n == "resalign" || n == "full" || n == "resalignnet";
  });
  if (neural) {
    auto net = std::make_shared<pipeline::NeuralInitializer>(
        std::filesystem::path(o.models_dir) / "resalignnet.pt",
        std::filesystem::path(o.models_dir) / "dcnet.pt",
        pipeline::NeuralOptions{p, o.dcnet_prior, install});
    net->check_rate(rate_hz, source);
    for (auto& m : pipeline::neural_methods(net)) registry.add(std::move(m));
  }
  std::vector<pipeline::MethodPtr> out;
  for (const auto& n : names) {
    auto m = registry.method(n);
    if (!m)
      throw ConfigError("--methods: unknown method '" + n +
                        "'; expected baseline, physics, resalignnet, resalign or full");
    out.push_back(m);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  ConfigBinder cfg(
      "dvl_consistency: mean (error / sigma)^2 per term, with the truth drawn from the prior");
  Options o;
  bind(cfg, o);
  return run_tool(cfg, argc, argv, [&] {
    cfg.apply();
    if (o.data.empty())
      throw ConfigError("--data: expected a data folder (or set DVLINIT_AKIT_DIR)");
    if (o.out.empty()) throw ConfigError("--out: expected an output folder");
    if (o.draws < 1 || o.repeats < 1) throw ConfigError("--draws, --repeats: expected at least 1");
    if (o.seed < 0) throw ConfigError("--seed: expected a non-negative integer");
    if (o.threads < 1) throw ConfigError("--threads: expected at least 1");
    pipeline::set_torch_threads(o.threads);
    if (!cfg.given("models")) o.models_dir = shipped_path(kPretrainedModels, "--models").string();
    const auto ids = parse_id_list(o.windows, "--windows");
    std::map<int, Trajectory> trajs;
    for (int id : ids) trajs.try_emplace(id, logs::read_akit(o.data, id));
    const auto [assumed, why, mounting] =
        pipeline::choose_profile(o.sensor, logs::named_sensor(o.data, ids.front()), o.data);
    const pipeline::SensorProfile drawn =
        o.draw_sensor.empty() ? assumed : pipeline::find_profile(o.draw_sensor, "--draw-sensor");
    spdlog::info("sensor profile {} ({}); truth drawn from {}'s ranges", assumed.name, why,
                 drawn.name);
    check_output_dir(o.out);
    if (o.install != "auto" && o.install != "none")
      throw ConfigError("--install: expected auto or none, got '" + o.install + "'");
    if (o.window_s.empty()) throw ConfigError("--window-s: expected at least one length");
    const Trajectory& first = trajs.at(ids.front());
    const auto methods = methods_of(o, assumed, first.rate_hz, first.source);
    eval::ConsistencyRunOptions ro;
    ro.repeats = o.repeats;
    ro.seed = static_cast<std::uint64_t>(o.seed);
    ro.base = noise::parse_base_velocity(o.base, "--base");
    ro.draw_install = o.draw_install;
    ro.this_log = o.this_log;
    if (o.draw_install) pipeline::require_install_prior(assumed, "--draw-install");
    OutputSet outputs;
    std::vector<std::pair<double, eval::ConsistencyCheck>> by_length;
    std::string printed;
    for (const double w_s : o.window_s) {
      std::vector<eval::ConsistencyWindow> windows;
      for (int id : ids)
        windows.push_back(eval::calibration_window(trajs.at(id), o.calib_start_s, w_s));
      spdlog::info("consistency: {} s windows of {} trajectories, {} draws x {} repeats", w_s,
                   ids.size(), o.draws, o.repeats);
      auto check = eval::check_consistency(methods, windows, drawn, assumed, o.draws, ro);
      const nlohmann::ordered_json meta{
          {"title", (o.title.empty() ? o.data + ", windows " + o.windows : o.title) +
                        (o.window_s.size() > 1 ? ", " + format_double(w_s) + " s" : "")},
          {"profile", assumed.name},
          {"profile_chosen", why},
          {"drawn_from", drawn.name},
          {"draws", o.draws},
          {"repeats", o.repeats},
          {"windows", o.windows},
          {"window_s", w_s},
          {"install", o.install},
          {"draw_install", o.draw_install},
          {"seed", o.seed},
          {"data", o.data},
          {"sensor", assumed.to_json()},
          {"command", command_line(argc, argv)}};
      const std::filesystem::path dir =
          o.window_s.size() > 1 ? std::filesystem::path(o.out) / ("len_" + format_double(w_s) + "s")
                                : std::filesystem::path(o.out);
      eval::write_consistency(outputs, dir, check, meta, "records.csv");
      printed += eval::consistency_markdown(check.stats, meta);
      spdlog::info("{} s: {} records", w_s, check.records.size());
      by_length.emplace_back(w_s, std::move(check));
    }
    if (o.window_s.size() > 1) {
      const auto json = eval::lengths_json(by_length);
      outputs.add(std::filesystem::path(o.out) / "lengths.json",
                  [&](std::ostream& f) { f << json.dump(2) << "\n"; });
      const std::string md = eval::lengths_markdown(by_length, o.title.empty() ? o.data : o.title);
      outputs.add(std::filesystem::path(o.out) / "lengths.md", [&](std::ostream& f) { f << md; });
      printed += "\n" + md;
    }
    outputs.commit();
    if (!o.quiet) std::cout << printed;
    spdlog::info("wrote {} ({} window lengths)", o.out, o.window_s.size());
  });
}
