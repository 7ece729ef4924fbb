// dvl_infer: initializes a DVL from a calibration window of one log (alignment,
// then calibration; neural by default, or the baseline) and applies the result
// to any number of logs. Writes estimate.json and one corrected CSV per log.
#include <spdlog/spdlog.h>

#include <algorithm>

#include <nlohmann/json.hpp>

#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/cli_config.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/json.hpp"
#include "dvlinit/core/progress.hpp"
#include "dvlinit/core/tool.hpp"
#include "dvlinit/pipeline/baseline.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/benchmark.hpp"
#include "dvlinit/pipeline/logs.hpp"
#include "dvlinit/pipeline/metrics.hpp"
#include "dvlinit/pipeline/neural.hpp"

#include <torch/torch.h>

using namespace dvlinit;


int main(int argc, char** argv) {
  CLI::App app{"dvl_infer: DVL alignment and calibration from a calibration window, applied to logs"};
  ConfigBinder cfg(app);
  std::string method = "neural", resalign = std::string(DVLINIT_PRETRAINED_DIR) + "/resalignnet.pt",
              dcnet = std::string(DVLINIT_PRETRAINED_DIR) + "/dcnet.pt", calib, data, out;
  std::vector<std::string> apply;
  double calib_start_s = 0.0, calib_window_s = 25.0;
  int threads = default_threads();
  std::string install;
  cfg.bind("install", install, "install.json from dvl_calibrate_install: shift by its time offset before the "
                               "initialization, remove its lever arm after the correction");
  cfg.bind("method", method,
           "neural (ResAlignNet + DCNet with the window) | resalign (alignment only) | physics "
           "(the window posterior "
           "with the stated priors, no network) | baseline (SVD + scalar scale)");
  std::string priors_file = DVLINIT_DEFAULT_PRIORS;
  bool dcnet_prior = false;
  cfg.bind("priors", priors_file,
           "stated priors and base-sensor floor (TOML, configs/priors.toml)");
  cfg.bind("dcnet_prior", dcnet_prior,
           "neural: DCNet's terms as the prior of the terms the window leaves undetermined");
  cfg.bind("resalign", resalign, "ResAlignNet TorchScript file");
  cfg.bind("dcnet", dcnet, "DCNet TorchScript file");
  cfg.bind("calib", calib, "calibration log: TrajectoryN folder, trajectory id (with --data) or CSV log with reference columns");
  cfg.bind("calib_start_s", calib_start_s, "start of the calibration window [s]");
  cfg.bind("calib_window_s", calib_window_s, "length of the calibration window [s]");
  cfg.bind("apply", apply, "logs to correct (folders, ids or CSV logs), comma-separated or repeated");
  cfg.bind("data", data, "data folder for trajectory ids");
  cfg.bind("out", out, "output folder: estimate.json and <log>_corrected.csv");
  cfg.bind("threads", threads, "intra-op threads (default: all cores)");
  return run_tool(app, argc, argv, [&] {
    cfg.apply();
    if (calib.empty()) throw ConfigError("--calib: expected a calibration log");
    if (out.empty()) throw ConfigError("--out: expected an output folder");
    if (method != "neural" && method != "resalign" && method != "baseline" && method != "physics")
      throw ConfigError("--method: expected neural, resalign, physics or baseline, got '" + method +
                        "'");
    const pipeline::StatedPriors priors = pipeline::StatedPriors::load(priors_file);
    if (threads < 1) throw ConfigError("--threads: expected at least 1");
    torch::set_num_threads(threads);

    // Everything is read and checked before anything is written.
    const pipeline::VehicleLog cal = pipeline::read_log(calib, data);
    if (!cal.v_b_ref)
      throw DataError(cal.source, 1, 0, "calibration log: expected reference columns ref_x, ref_y, ref_z");
    const auto [start, count] = pipeline::window_samples(cal.source, cal.size(), cal.rate_hz, calib_start_s, calib_window_s);
    std::optional<pipeline::InstallTerms> terms;
    if (!install.empty()) terms = pipeline::InstallTerms::load(install);
    auto needs_rates = [&](const pipeline::VehicleLog& log) {
      if (terms && !log.omega_b)
        throw DataError(log.source, 0, 0, "--install: expected attitude (for the body rates of the lever arm); "
                                          "give the log in the A-KIT layout");
    };
    const Series3 cal_dvl = terms ? pipeline::shift_series(cal.v_d_meas, cal.rate_hz, terms->dt_s) : cal.v_d_meas;
    const Series3 ref_w = cal.v_b_ref->middleRows(start, count), dvl_w = cal_dvl.middleRows(start, count);
    std::optional<pipeline::NeuralInitializer> net;
    if (method == "neural" || method == "resalign") {
      net.emplace(resalign, dcnet, pipeline::NeuralOptions{priors, dcnet_prior});
      net->check_rate(cal.rate_hz, cal.source);
      if (static_cast<int>(count) != net->window())
        throw ConfigError(fmt::format("--calib-window-s: {:g} s is {} samples at {:g} Hz; the models ({}) take {} samples",
                                      calib_window_s, count, cal.rate_hz, resalign, net->window()));
    }
    check_output_dir(out);  // the OutputSet below creates it (and removes it again on a failure)

    const pipeline::Correction corr =
        method == "baseline"   ? pipeline::baseline_correction(ref_w, dvl_w, priors.floor)
        : method == "physics"  ? pipeline::physics_correction(ref_w, dvl_w, priors)
        : method == "resalign" ? net->align(ref_w, dvl_w)
                               : net->full(ref_w, dvl_w);
    const auto obs = pipeline::observability(ref_w, dvl_w);
    if (!obs.rotation_observable) spdlog::warn("calibration window: {}", obs.message);

    nlohmann::ordered_json est;
    est["protocol"] = "dvlinit-akit-v1";
    est["method"] = method;
    est["calibration"] = {{"log", cal.source}, {"start_s", calib_start_s}, {"window_s", calib_window_s},
                          {"samples", count}, {"rate_hz", cal.rate_hz}};
    const Mat3 T = corr.T_d_to_b.value_or(Mat3::Identity());
    est["euler_deg"] = vec_json(matrix_to_euler_deg(T));
    est["euler_sigma_deg"] = vec_json(corr.euler_sigma_deg());
    est["T_d_to_b"] = mat_json(T);
    est["k"] = vec_json(corr.k);
    est["k_sigma"] = vec_json(corr.k_sigma());
    est["b"] = vec_json(corr.b);
    est["b_sigma"] = vec_json(corr.b_sigma());
    est["uncertainty"] = pipeline::uncertainty_json(corr, priors);
    est["correction"] = {{"A", mat_json(corr.A)}, {"c", vec_json(corr.c)},
                         {"formula", "v_b = A v_d_meas + c"}};
    if (terms) est["install"] = terms->to_json();
    est["observability"] = {{"singular_values", vec_json(obs.singular_values)}, {"ratio_21", obs.ratio_21},
                            {"rotation_observable", obs.rotation_observable}, {"message", obs.message}};
    est["priors"] = priors.to_json();
    est["priors"]["file"] = priors_file;
    if (net) {
      for (const auto* m : {&net->resalign_info(), &net->dcnet_info()})
        est["models"][m->kind] = {{"file", m->file},
                                  {"sha256", m->sha256},
                                  {"uncertainty", m->uncertainty},
                                  {"metadata", m->metadata}};
      // What the networks said before the window's posterior: the prior of the estimate.
      auto list = [](const Eigen::VectorXd& v) {
        return std::vector<double>(v.data(), v.data() + v.size());
      };
      const auto ra = net->resalign_output(ref_w, dvl_w);
      est["networks"]["resalignnet"] = {{"euler_deg", list(ra.mean)},
                                        {"euler_sigma_deg", list(ra.sigma)}};
      if (method == "neural") {
        const auto dc = net->dcnet_output(T, ref_w, dvl_w);
        est["networks"]["dcnet"] = {{"terms", list(dc.mean)},
                                    {"terms_sigma", list(dc.sigma)},
                                    {"order", {"k_x", "k_y", "k_z", "b_x", "b_y", "b_z"}},
                                    {"used_as_prior", dcnet_prior && dc.sigma.size() == 6}};
      }
    }
    est["applied"] = nlohmann::ordered_json::array();
    // All or nothing: logs are read and corrected one at a time (never all in
    // memory) into unnamed files in --out; only when every one succeeded are they
    // given their names, so a failure or a kill (even SIGKILL) leaves the previous results.
    OutputSet outputs;
    Progress bar("applying", apply.size(), "logs");
    for (const auto& spec : apply) {
      const pipeline::VehicleLog log = pipeline::read_log(spec, data);
      needs_rates(log);
      const Series3 v_hat =
          terms ? pipeline::remove_lever_arm(corr.apply(pipeline::shift_series(log.v_d_meas, log.rate_hz, terms->dt_s)),
                                             *log.omega_b, *terms, pipeline::ResidualRotation::absorbed_by_method)
                : corr.apply(log.v_d_meas);
      const std::filesystem::path file = std::filesystem::path(out) / (log.name + "_corrected.csv");
      if (outputs.contains(file))
        throw ConfigError("--apply: two logs would both be written to " + file.string());
      outputs.add(file, [&](std::ostream& o) { pipeline::write_corrected_csv(o, log.time_s, v_hat); });
      nlohmann::ordered_json a{{"log", log.source}, {"output", file.string()}, {"samples", log.size()}};
      if (log.v_b_ref) a["vrmse_vs_reference"] = pipeline::vrmse(*log.v_b_ref, v_hat);
      est["applied"].push_back(a);
      bar.tick();
    }
    bar.finish();
    outputs.add(std::filesystem::path(out) / "estimate.json", [&](std::ostream& o) { o << est.dump(2) << "\n"; });
    outputs.commit();
    const Vec3 e = matrix_to_euler_deg(T), es = corr.euler_sigma_deg(), ks = corr.k_sigma(),
               bs = corr.b_sigma();
    spdlog::info(
        "{}: euler [{:.3f}, {:.3f}, {:.3f}] +- [{:.3f}, {:.3f}, {:.3f}] deg, k [{:.4f}, {:.4f}, "
        "{:.4f}] "
        "+- [{:.4f}, {:.4f}, {:.4f}] %, b [{:.2f}, {:.2f}, {:.2f}] +- [{:.2f}, {:.2f}, {:.2f}] "
        "mm/s (1-sigma); "
        "wrote {}/estimate.json and {} corrected logs",
        method, e[0], e[1], e[2], es[0], es[1], es[2], 100 * corr.k[0], 100 * corr.k[1],
        100 * corr.k[2], 100 * ks[0], 100 * ks[1], 100 * ks[2], 1000 * corr.b[0], 1000 * corr.b[1],
        1000 * corr.b[2], 1000 * bs[0], 1000 * bs[1], 1000 * bs[2], out, apply.size());
    const auto& at_prior = est["uncertainty"]["at_prior"];
    if (!at_prior.empty())
      spdlog::info(
          "the calibration window does not determine {}: reported at their prior with its sigma",
          at_prior.dump());
  });
}
