// dvl_benchmark: the evaluation procedure of PROTOCOL section 5 on a data folder
// (A-KIT or simulated) and an ETC table; writes report.md/json/csv and prints
// the Markdown table with the seed paper's figures beside ours.
#include <spdlog/spdlog.h>

#include <iostream>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/cli_config.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/tool.hpp"
#include "dvlinit/pipeline/benchmark.hpp"
#include "dvlinit/pipeline/report.hpp"

using namespace dvlinit;

int main(int argc, char** argv) {
  CLI::App app{"dvl_benchmark: VRMSE of DVL initialization methods (PROTOCOL section 5)"};
  ConfigBinder cfg(app);
  const char* env_data = std::getenv("DVLINIT_AKIT_DIR");
  std::string data = env_data ? env_data : "";
  std::string etcs = DVLINIT_DEFAULT_ETCS;
  std::string eval = "2,8,9,10", methods = "baseline,oracle,hindsight", out = "report", base = "dvl";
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
  cfg.bind("methods", methods, "comma-separated rows: baseline, oracle, hindsight");
  cfg.bind("base", base, "noising base velocity: dvl (recorded DVL, as the seed) or gt");
  cfg.bind("out", out, "output folder for report.md, report.json, report.csv");
  cfg.bind("threads", threads, "threads (default: all cores)");
  bool quiet = false;
  app.add_flag("--quiet", quiet, "do not print the table");

  return run_tool(app, argc, argv, [&] {
    cfg.apply();
    if (data.empty()) throw ConfigError("--data: expected a data folder (or set DVLINIT_AKIT_DIR)");
    if (seed < 0) throw ConfigError("--seed: expected a non-negative integer, got " + std::to_string(seed));
    if (base != "dvl" && base != "gt") throw ConfigError("--base: expected dvl or gt, got '" + base + "'");
    if (threads < 1) throw ConfigError("--threads: expected at least 1");
    opt.seed = static_cast<std::uint64_t>(seed);
    opt.base = base == "gt" ? noise::BaseVelocity::gt : noise::BaseVelocity::recorded_dvl;
    opt.eval_ids = parse_id_list(eval, "--eval");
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
    ensure_writable_dir(out);

    pipeline::Benchmark bench;
    auto result = bench.run(opt, table, trajs);
    result.data_dir = data;
    result.etc_file = etcs;
    nlohmann::ordered_json extra;
    extra["command"] = [&] {
      std::string c;
      for (int i = 0; i < argc; ++i) c += (i ? " " : "") + std::string(argv[i]);
      return c;
    }();
    pipeline::write_report(out, result, extra);
    for (const auto& e : result.etcs)
      if (!e.calib_observability.rotation_observable)
        spdlog::warn("{}: calibration window: {}", e.etc.name, e.calib_observability.message);
    if (!quiet) std::cout << pipeline::report_markdown(result);
    spdlog::info("wrote {}/report.md, report.json, report.csv", out);
  });
}
