// dvl_align_eval: alignment accuracy per Euler angle of the SVD baseline, ResAlignNet alone, the
// window posterior without a network (physics) and the alignment stage of the pipeline
// (ResAlignNet's roll fused with the window, resalign), against the ETC's angles, with the 2-sigma
// coverage of the methods that state a sigma, on (a) the calibration window of the
// calibration trajectory and (b) every window (stride --stride-s) of the
// evaluation trajectories, each noised with every ETC over --repeats seeds.
// Also reports the observability diagnostic and how far the recorded DVL sits
// from the GT over each whole trajectory (a least-squares rotation per trajectory).
#include <spdlog/spdlog.h>

#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/app/trajectories.hpp"
#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/data_dir.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/protocol.hpp"
#include "dvlinit/core/seed.hpp"
#include "dvlinit/core/threads.hpp"
#include "dvlinit/eval/benchmark.hpp"
#include "dvlinit/eval/metrics.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/logs/streams.hpp"
#include "dvlinit/pipeline/baseline.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/neural.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"

using namespace dvlinit;

namespace {

struct Acc {
  Vec3 abs_sum = Vec3::Zero(), covered = Vec3::Zero();
  double geo_sum = 0.0, ratio_sum = 0.0;
  std::size_t n = 0, unobservable = 0;
  bool has_sigma = false;
  void add(const Vec3& err, const Vec3& sigma, bool with_sigma, double geo,
           const pipeline::Observability& obs) {
    abs_sum += err.cwiseAbs();
    for (int a = 0; a < 3; ++a) covered[a] += std::abs(err[a]) <= 2 * sigma[a] ? 1.0 : 0.0;
    has_sigma = with_sigma;
    geo_sum += geo;
    ratio_sum += obs.ratio_21;
    unobservable += obs.rotation_observable ? 0 : 1;
    ++n;
  }
  nlohmann::ordered_json json() const {
    const Vec3 m = abs_sum / static_cast<double>(n), c = covered / static_cast<double>(n);
    nlohmann::ordered_json j{{"mae_roll_deg", m[0]},
                             {"mae_pitch_deg", m[1]},
                             {"mae_yaw_deg", m[2]},
                             {"geodesic_deg", geo_sum / n},
                             {"windows", n}};
    if (has_sigma) j["coverage_2sigma"] = {c[0], c[1], c[2]};
    return j;
  }
  std::string coverage_cell() const {
    if (!has_sigma) return "-";
    const Vec3 c = covered / static_cast<double>(n);
    return fmt::format("{:.2f}, {:.2f}, {:.2f}", c[0], c[1], c[2]);
  }
};

const std::vector<std::string> kMethods{"svd", "resalignnet", "physics", "resalign"};

struct Options {
  std::string etcs = shipped_default(kPaperEtcs), models_dir = shipped_default(kPretrainedModels),
              calib = "7", eval = "2,8,9,10", out, sensor, install;
  int repeats = 5, seed = 1, threads = default_threads();
  double window_s = 25.0, stride_s = 5.0, log_rate_hz = 0.0;
  LogFlags log;  // --data and the flags of logs of any format
};

void bind(ConfigBinder& cfg, Options& o) {
  if (const char* env = std::getenv("DVLINIT_AKIT_DIR")) o.log.data = env;
  bind_log_flags(cfg, o.log, "data folder, for trajectory ids (default: $DVLINIT_AKIT_DIR)");
  cfg.bind("log_rate_hz", o.log_rate_hz,
           "rate the logs are resampled at (default: each log's own, or its DVL's median)");
  cfg.bind("etcs", o.etcs, "ETC table (default: the shipped configs/etc_paper.toml)");
  cfg.bind("models", o.models_dir,
           "folder with resalignnet.pt and dcnet.pt (default: the shipped models/pretrained)");
  cfg.bind("calib", o.calib,
           "calibration trajectory (its first window): an id of --data or a log of any format "
           "(ROS 1 bag, MCAP, db3, CSV; its reference stands for the truth)");
  cfg.bind("eval", o.eval,
           "evaluation trajectories (all windows): ids of --data (2,8,9,10, 1-10) "
           "and logs");
  cfg.bind("window_s", o.window_s, "window length [s]");
  cfg.bind("stride_s", o.stride_s, "stride between evaluation windows [s]");
  cfg.bind("repeats", o.repeats, "noise seeds per ETC");
  cfg.bind("seed", o.seed, "run seed");
  cfg.bind("threads", o.threads, "threads");
  cfg.bind("out", o.out, "write align_eval.md and align_eval.json into this folder");
  cfg.bind("sensor", o.sensor,
           "sensor profile: a name of configs/sensors (akit, simulated, generic) or a file; "
           "default: the one the data names, else generic");
  cfg.bind("install", o.install,
           "install.json (dvl_calibrate_install): remove the installation terms from every "
           "recorded DVL before noising, as dvl_pack --install does for the +install models (use "
           "--models with the shipped models/pretrained/install)");
}

/// [set][method][etc] accumulators; set "calibration window" or "evaluation windows".
using Accumulators = std::map<std::string, std::map<std::string, std::map<std::string, Acc>>>;

/// Every method on the windows of one noised trajectory (only its first with first_only).
void run_windows(const Options& o, const pipeline::NeuralInitializer& net,
                 const pipeline::SensorProfile& profile, const noise::Etc& etc, std::uint64_t rs,
                 const Trajectory& t, noise::Role role, const std::string& set, bool first_only,
                 Accumulators& acc) {
  const Mat3 T_true = etc.T_d_to_b();
  const auto in = noise::apply_etc(t, etc, noise::derive_seed(rs, etc.name, t.id, role));
  const auto [start0, w] = logs::window_samples(t, 0.0, o.window_s);
  const auto stride =
      std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(o.stride_s * t.rate_hz)));
  for (std::size_t s = start0; s + w <= t.size(); s += stride) {
    const Series3 ref = in.v_b_ref.middleRows(s, w), dvl = in.v_d_meas.middleRows(s, w);
    const auto obs = pipeline::observability(ref, dvl);
    const auto raw = net.resalign_output(ref, dvl);
    const std::map<std::string, pipeline::Correction> est{
        {"svd", pipeline::Correction::rotation_only("svd", pipeline::align_svd(ref, dvl))},
        {"resalignnet",
         pipeline::Correction::rotation_only(
             "resalignnet", euler_deg_to_matrix(Vec3(raw.mean[0], raw.mean[1], raw.mean[2])))},
        {"physics", pipeline::physics_correction(ref, dvl, profile)},
        {"resalign", net.align(ref, dvl)}};
    for (const auto& [name, c] : est) {
      const Mat3& T = *c.T_d_to_b;
      const Vec3 err = eval::euler_error_deg(matrix_to_euler_deg(T), etc.euler_deg);
      const bool raw_sigma = name == "resalignnet" && raw.sigma.size() == 3;
      const Vec3 sigma =
          raw_sigma ? Vec3(raw.sigma[0], raw.sigma[1], raw.sigma[2]) : c.euler_sigma_deg();
      const bool with_sigma = c.has_covariance || raw_sigma;
      acc[set][name][etc.name].add(err, sigma, with_sigma, geodesic_angle_deg(T, T_true), obs);
      acc[set][name]["all"].add(err, sigma, with_sigma, geodesic_angle_deg(T, T_true), obs);
    }
    if (first_only) break;
  }
}

/// The tables of align_eval.md, and their figures into `j`.
std::string tables_markdown(const Accumulators& acc, const std::vector<noise::Etc>& table,
                            nlohmann::ordered_json& j) {
  std::ostringstream md;
  for (const auto& [set, methods] : acc) {
    md << "## " << set
       << "\n\n| ETC | method | roll | pitch | yaw | geodesic | 2-sigma | windows | s2/s1 (mean) | "
          "not observable |\n"
       << "|---|---|---|---|---|---|---|---|---|---|\n";
    auto line = [&](const std::string& etc_cell, const std::string& name, const Acc& a) {
      const Vec3 m = a.abs_sum / static_cast<double>(a.n);
      md << "| " << etc_cell << " | " << name
         << fmt::format(" | {:.3f} | {:.3f} | {:.3f} | {:.3f} | {} | {} | {:.2e} | {:.0f} % |\n",
                        m[0], m[1], m[2], a.geo_sum / a.n, a.coverage_cell(), a.n,
                        a.ratio_sum / a.n, 100.0 * a.unobservable / a.n);
    };
    for (const auto& e : table)
      for (const auto& name : kMethods) line(e.name, name, methods.at(name).at(e.name));
    for (const auto& name : kMethods) {
      line("**all**", name, methods.at(name).at("all"));
      j[set][name] = methods.at(name).at("all").json();
      for (const auto& e : table)
        j[set][name]["per_etc"][e.name] = methods.at(name).at(e.name).json();
    }
    md << '\n';
  }
  return md.str();
}

/// The recorded DVL against the GT over each whole trajectory (SVD rotation, no ETC), and its
/// table.
std::string offsets_markdown(const std::map<int, Trajectory>& trajs, nlohmann::ordered_json& j) {
  nlohmann::ordered_json offsets;
  std::ostringstream md;
  md << "## The recorded DVL against the GT over whole trajectories (SVD rotation, no ETC) [roll, "
        "pitch, yaw] deg\n\n"
     << "| trajectory | roll | pitch | yaw |\n|---|---|---|---|\n";
  for (const auto& [id, t] : trajs) {
    const Vec3 e = matrix_to_euler_deg(pipeline::align_svd(t.v_b_gt, t.v_b_dvl));
    offsets[std::to_string(id)] = {e[0], e[1], e[2]};
    md << "| " << id << fmt::format(" | {:.3f} | {:.3f} | {:.3f} |\n", e[0], e[1], e[2]);
  }
  md << "\nThese offsets are in the data itself (the labels only know the ETC), so no method can "
        "remove them; "
        "the roll about the forward axis is barely observable on straight windows (s2/s1 well "
        "below 1e-2).\n";
  j["recorded_dvl_vs_gt_euler_deg"] = offsets;
  return md.str();
}

}  // namespace

int main(int argc, char** argv) {
  ConfigBinder cfg(
      "dvl_align_eval: per-angle alignment error of the SVD baseline, ResAlignNet and the "
      "alignment stage");
  Options o;
  bind(cfg, o);
  return run_tool(cfg, argc, argv, [&] {
    cfg.apply();
    if (!cfg.given("etcs")) o.etcs = shipped_path(kPaperEtcs, "--etcs").string();
    if (!cfg.given("models")) o.models_dir = shipped_path(kPretrainedModels, "--models").string();
    pipeline::set_torch_threads(o.threads);
    const auto table = noise::load_etc_table(o.etcs);
    TrajectoryList list(o.log.options(), o.log_rate_hz);
    const int calib = list.single_id(o.calib, "--calib");
    const std::vector<int> eval_ids = list.ids(o.eval, "--eval");
    const auto [profile, why, mounting] = pipeline::choose_profile(
        o.sensor, list.get(calib).sensor, list.get(calib).trajectory.source);
    spdlog::info("sensor profile {}: {}", profile.name, why);
    const pipeline::NeuralInitializer net(std::filesystem::path(o.models_dir) / "resalignnet.pt",
                                          std::filesystem::path(o.models_dir) / "dcnet.pt",
                                          pipeline::NeuralOptions{profile});
    std::optional<pipeline::InstallTerms> terms;
    if (!o.install.empty()) terms = pipeline::load_install(o.install);
    std::vector<int> all_ids{calib};
    all_ids.insert(all_ids.end(), eval_ids.begin(), eval_ids.end());
    std::map<int, Trajectory> trajs = list.trajectories(all_ids);
    if (terms)
      for (auto& [id, t] : trajs) {
        if (!list.get(id).has_body_rates)
          throw ConfigError("--install: " + t.source +
                            " has no body rate (odometry's angular twist, --imu-topic), which "
                            "removing the lever arm needs");
        t.v_b_dvl = pipeline::recorded_dvl_without_install(t, *terms);
      }
    net.check_rate(trajs.at(calib).rate_hz, trajs.at(calib).source);

    Accumulators acc;
    for (const auto& etc : table)
      for (int r = 0; r < o.repeats; ++r) {
        const std::uint64_t rs = dvlinit::repeat_seed(static_cast<std::uint64_t>(o.seed), r);
        run_windows(o, net, profile, etc, rs, trajs.at(calib), noise::Role::calib,
                    "calibration window", true, acc);
        for (int id : eval_ids)
          run_windows(o, net, profile, etc, rs, trajs.at(id), noise::Role::eval,
                      "evaluation windows", false, acc);
      }
    nlohmann::ordered_json j;
    j["protocol"] = kProtocol;
    j["window_s"] = o.window_s;
    j["stride_s"] = o.stride_s;
    j["repeats"] = o.repeats;
    j["seed"] = o.seed;
    j["calibration"] = calib;
    j["evaluation"] = eval_ids;
    if (!list.logs_json().empty()) j["logs"] = list.logs_json();
    j["models"] = {{"resalignnet", net.resalign_info().sha256}};
    if (terms) j["install"] = terms->to_json();
    std::ostringstream md;
    md << "# Alignment error per Euler angle [deg]\n\n"
       << "Mean absolute wrapped error against the ETC's [roll, pitch, yaw] of T_d^b; "
       << o.window_s << " s windows; " << o.repeats
       << " noise seeds per ETC; calibration window: the first window of trajectory " << calib
       << "; evaluation windows: every " << o.stride_s << " s of trajectories " << o.eval << ".\n"
       << "Methods: `svd` the baseline's SVD; `resalignnet` the network alone; `physics` the "
          "window posterior "
          "with the stated priors (no network); `resalign` the pipeline's alignment stage (the "
          "network's roll "
          "fused with the window). The 2-sigma column is the fraction of windows with each angle "
          "within 2 sigma "
          "(roll, pitch, yaw), for the methods that state a sigma.\n\n";
    if (terms)
      md << "Installation terms removed from every recorded DVL before noising (" << o.install
         << fmt::format("): dt {:.3f} s, lever arm [{:.3f}, {:.3f}, {:.3f}] m; models: {}.\n\n",
                        terms->dt_s, terms->lever_arm_m[0], terms->lever_arm_m[1],
                        terms->lever_arm_m[2], o.models_dir);
    md << tables_markdown(acc, table, j) << offsets_markdown(trajs, j);
    std::cout << md.str();
    if (!o.out.empty()) {
      OutputSet outputs;  // both or neither; creates the folder
      const std::string md_text = md.str(), json_text = j.dump(2) + "\n";
      outputs.add(std::filesystem::path(o.out) / "align_eval.md",
                  [&](std::ostream& f) { f << md_text; });
      outputs.add(std::filesystem::path(o.out) / "align_eval.json",
                  [&](std::ostream& f) { f << json_text; });
      outputs.commit();
    }
  });
}
