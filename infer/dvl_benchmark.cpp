// dvl_benchmark: the evaluation procedure of PROTOCOL section 5 on a data folder
// (A-KIT or simulated) and an ETC table; writes report.md/json/csv and prints
// the Markdown table with the seed paper's figures beside ours.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <iostream>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/cli_config.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/tool.hpp"
#include "dvlinit/pipeline/benchmark.hpp"
#include "dvlinit/pipeline/report.hpp"
#ifdef DVLINIT_WITH_NEURAL
#include <torch/torch.h>

#include "dvlinit/pipeline/neural.hpp"
#endif

using namespace dvlinit;

int main(int argc, char** argv) {
  CLI::App app{"dvl_benchmark: VRMSE of DVL initialization methods (PROTOCOL section 5)"};
  ConfigBinder cfg(app);
  const char* env_data = std::getenv("DVLINIT_AKIT_DIR");
  std::string data = env_data ? env_data : "";
  std::string etcs = DVLINIT_DEFAULT_ETCS;
  std::string eval = "2,8,9,10", methods = "", out = "report", base = "dvl";
  pipeline::BenchmarkOptions opt;
  int seed = 1, threads = default_threads();
  cfg.bind("data", data, "data folder in the A-KIT layout (default: $DVLINIT_AKIT_DIR)");
  cfg.bind("etcs", etcs, "ETC table (TOML, PROTOCOL section 3)");
  cfg.bind("calib", opt.calib_id, "calibration trajectory id");
  cfg.bind("eval", eval, "evaluation trajectory ids, e.g. 2,8,9,10 or 1-10");
  cfg.bind("window_s", opt.window_s, "calibration window length [s]");
  cfg.bind("calib_start_s", opt.calib_start_s, "start of the calibration window [s]");
  cfg.bind("repeats", opt.repeats, "noise realisations per ETC");
  cfg.bind("seed", seed, "run seed (non-negative)");
  std::string models_dir = DVLINIT_PRETRAINED_DIR;
  cfg.bind("methods", methods,
           "comma-separated rows: baseline, physics, resalign, full, oracle, hindsight (default: "
           "all that can run)");
  cfg.bind("models", models_dir, "folder with resalignnet.pt and dcnet.pt (TorchScript) for resalign and full");
  std::string install_models = std::string(DVLINIT_PRETRAINED_DIR) + "/install";
  cfg.bind("install_models", install_models,
           "models for the resalign+install and full+install rows, trained on data with the installation terms "
           "removed (dvl_pack --install); if the folder has none, --models is used");
  cfg.bind("base", base, "noising base velocity: dvl (recorded DVL, as the seed) or gt");
  cfg.bind("out", out, "output folder for report.md, report.json, report.csv");
  cfg.bind("threads", threads, "threads (default: all cores)");
  std::string priors_file = DVLINIT_DEFAULT_PRIORS;
  cfg.bind(
      "priors", priors_file,
      "stated priors and base-sensor floor of the window posterior (TOML, configs/priors.toml)");
  std::string install;
  cfg.bind("install", install,
           "install.json from dvl_calibrate_install: adds the rows baseline+install, full+install, oracle+install");
  std::vector<double> sweep_windows;
  app.add_option("--sweep-window-s", sweep_windows,
                 "also run every method at these calibration window lengths [s] (sweep.md, sweep.json)")
      ->delimiter(',');
  bool quiet = false, dcnet_prior = false;
  app.add_flag("--quiet", quiet, "do not print the table");
  cfg.bind("dcnet_prior", dcnet_prior,
           "full: DCNet's terms (with its sigmas) as the prior of the terms the window leaves "
           "undetermined");

  return run_tool(app, argc, argv, [&] {
    cfg.apply();
    if (data.empty()) throw ConfigError("--data: expected a data folder (or set DVLINIT_AKIT_DIR)");
    if (seed < 0) throw ConfigError("--seed: expected a non-negative integer, got " + std::to_string(seed));
    if (base != "dvl" && base != "gt") throw ConfigError("--base: expected dvl or gt, got '" + base + "'");
    if (threads < 1) throw ConfigError("--threads: expected at least 1");
    opt.seed = static_cast<std::uint64_t>(seed);
    opt.base = base == "gt" ? noise::BaseVelocity::gt : noise::BaseVelocity::recorded_dvl;
    opt.eval_ids = parse_id_list(eval, "--eval");
    const bool neural_default = std::filesystem::exists(std::filesystem::path(models_dir) / "resalignnet.pt");
#ifndef DVLINIT_WITH_NEURAL
    const bool have_neural = false;
#else
    const bool have_neural = true;
#endif
    if (methods.empty()) {
      methods = (have_neural && neural_default) ? "baseline,physics,resalign,full,oracle,hindsight"
                                                : "baseline,physics,oracle,hindsight";
      if (!install.empty())
        methods += (have_neural && neural_default) ? ",baseline+install,full+install,oracle+install"
                                                   : ",baseline+install,oracle+install";
    }
    if (!install.empty()) opt.install = pipeline::InstallTerms::load(install);
    opt.methods.clear();
    for (std::size_t p = 0; p <= methods.size();) {
      const auto c = methods.find(',', p);
      opt.methods.push_back(methods.substr(p, c == std::string::npos ? std::string::npos : c - p));
      if (c == std::string::npos) break;
      p = c + 1;
    }
    spdlog::info("resolved options: {}", cfg.resolved().dump());
    const auto table = noise::load_etc_table(etcs);
    std::map<int, Trajectory> trajs;
    trajs[opt.calib_id] = read_akit(data, opt.calib_id);
    for (int id : opt.eval_ids) trajs.try_emplace(id, read_akit(data, id));
    check_output_dir(out);  // fail before the run; write_report creates it

    const pipeline::StatedPriors priors = pipeline::StatedPriors::load(priors_file);
    pipeline::Benchmark bench(priors);
    nlohmann::ordered_json extra;
    const bool wants_neural = std::any_of(opt.methods.begin(), opt.methods.end(), [](const std::string& m) {
      return m.rfind("resalign", 0) == 0 || m.rfind("full", 0) == 0;
    });
#ifdef DVLINIT_WITH_NEURAL
    std::shared_ptr<pipeline::NeuralInitializer> net;
    if (wants_neural) {
      torch::set_num_threads(threads);
      const pipeline::NeuralOptions nopt{priors, dcnet_prior};
      net = std::make_shared<pipeline::NeuralInitializer>(
          std::filesystem::path(models_dir) / "resalignnet.pt",
          std::filesystem::path(models_dir) / "dcnet.pt", nopt);
      net->check_rate(trajs.at(opt.calib_id).rate_hz, trajs.at(opt.calib_id).source);
      bench.add_estimator("resalign", [net](const Series3& r, const Series3& d) { return net->align(r, d); });
      bench.add_estimator("full", [net](const Series3& r, const Series3& d) { return net->full(r, d); });
      for (const auto* m : {&net->resalign_info(), &net->dcnet_info()})
        extra["models"][m->kind] = {
            {"file", m->file}, {"sha256", m->sha256}, {"uncertainty", m->uncertainty}};
      if (opt.install && std::filesystem::exists(std::filesystem::path(install_models) / "resalignnet.pt")) {
        auto inet = std::make_shared<pipeline::NeuralInitializer>(
            std::filesystem::path(install_models) / "resalignnet.pt",
            std::filesystem::path(install_models) / "dcnet.pt", nopt);
        bench.add_estimator("resalign+install", [inet](const Series3& r, const Series3& d) { return inet->align(r, d); });
        bench.add_estimator("full+install", [inet](const Series3& r, const Series3& d) { return inet->full(r, d); });
        for (const auto* m : {&inet->resalign_info(), &inet->dcnet_info()})
          extra["install_models"][m->kind] = {{"file", m->file}, {"sha256", m->sha256}};
      }
    }
#else
    if (wants_neural) throw ConfigError("--methods: resalign and full need a build with LibTorch");
#endif
    extra["priors"] = priors.to_json();
    extra["priors"]["file"] = priors_file;
    extra["dcnet_prior"] = dcnet_prior;
    auto result = bench.run(opt, table, trajs);
    result.data_dir = data;
    result.etc_file = etcs;
    extra["command"] = [&] {
      std::string c;
      for (int i = 0; i < argc; ++i) c += (i ? " " : "") + std::string(argv[i]);
      return c;
    }();
    // Report and sweep are published together at the end: a kill during the
    // sweep leaves the previous report and sweep, never a new report beside an old sweep.
    OutputSet outputs;
    pipeline::write_report(outputs, out, result, extra);
    std::string sweep_md;
    if (!sweep_windows.empty()) {
      std::vector<pipeline::SweepPoint> sweep;
      for (double w : sweep_windows) {
        pipeline::BenchmarkOptions o = opt;
        o.window_s = w;
        o.methods.clear();
        const long samples = std::lround(w * trajs.at(opt.calib_id).rate_hz);
        for (const auto& m : opt.methods) {
#ifdef DVLINIT_WITH_NEURAL
          if ((m.rfind("resalign", 0) == 0 || m.rfind("full", 0) == 0) && net && samples < net->window()) continue;
#endif
          o.methods.push_back(m);
        }
        spdlog::info("sweep: calibration window {} s ({} samples)", w, samples);
        sweep.push_back({w, bench.run(o, table, trajs)});
      }
      pipeline::write_sweep(outputs, out, sweep, opt.methods);
      sweep_md = pipeline::sweep_markdown(sweep, opt.methods);
    }
    outputs.commit();
    for (const auto& e : result.etcs)
      if (!e.calib_observability.rotation_observable)
        spdlog::warn("{}: calibration window: {}", e.etc.name, e.calib_observability.message);
    if (!quiet) std::cout << pipeline::report_markdown(result) << (sweep_md.empty() ? "" : "\n" + sweep_md);
    spdlog::info("wrote {}/report.md, report.json, report.csv", out);
  });
}
