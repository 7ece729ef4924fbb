// dvl_infer: initializes a DVL from a calibration window of one log (alignment, then
// calibration; neural by default, or physics or the baseline) and applies the result to any
// number of logs. A log is an A-KIT folder or id, a CSV (plain, or any layout through --csv-map)
// or a ROS 1 bag (--dvl-topic, --ref-topic). Writes estimate.json (in the input's body frame, with
// every term's sigma, and the ROS static transform for bags) and one corrected log per input
// (<log>_corrected.csv, or <log>_corrected.bag for bags), all or nothing.
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/core/data_dir.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/json.hpp"
#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/progress.hpp"
#include "dvlinit/core/protocol.hpp"
#include "dvlinit/core/so3.hpp"
#include "dvlinit/core/threads.hpp"
#include "dvlinit/logs/read.hpp"
#include "dvlinit/logs/streams.hpp"
#include "dvlinit/pipeline/apply_log.hpp"
#include "dvlinit/pipeline/baseline.hpp"
#include "dvlinit/pipeline/initialize.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/log_estimator.hpp"
#include "dvlinit/pipeline/neural.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"
#include "dvlinit/pipeline/plan.hpp"
#include "estimator_flags.hpp"

using namespace dvlinit;

namespace {

struct Options {
  std::string method = "full",
              resalign = shipped_default(std::string(kPretrainedModels) + "/resalignnet.pt"),
              dcnet = shipped_default(std::string(kPretrainedModels) + "/dcnet.pt"), calib, data,
              out, install = "auto", sensor, corrected_topic, output_format = "auto",
              mounting = "auto";
  std::vector<std::string> apply;
  double calib_start_s = 0.0, calib_window_s = 25.0, rate_hz = 0.0, max_gap_s = 0.0;
  int threads = default_threads();
  bool dcnet_prior = false;
  LogFlags log;  // data, csv_map, topics, body_frame, dvl_frame
};

void bind(ConfigBinder& cfg, Options& o) {
  cfg.bind("install", o.install,
           "installation terms (the DVL's time offset and lever arm): auto (default: estimated "
           "with the other terms on the calibration window, the installation posterior; each "
           "applied log with a reference gets its own, judged against the sensor profile's "
           "[installation] prior), an install.json from dvl_calibrate_install (one installation "
           "for every log: shift by its time offset before the initialization, remove its lever "
           "arm after the correction), or none (the seed paper's protocol)");
  cfg.bind("method", o.method,
           "full (the window posterior with ResAlignNet fused in; also 'neural') | resalign (its "
           "rotation alone) | physics (the window posterior with the sensor profile's prior, no "
           "network) | baseline (SVD + scalar scale)");
  cfg.bind("sensor", o.sensor,
           "sensor profile: a name of configs/sensors (akit, simulated, generic) or a file; "
           "default: the one the calibration log names, else generic");
  cfg.bind("dcnet_prior", o.dcnet_prior,
           "neural: DCNet's terms as the prior of the terms the window leaves undetermined");
  cfg.bind("resalign", o.resalign,
           "ResAlignNet TorchScript file (default: the shipped models/pretrained)");
  cfg.bind("dcnet", o.dcnet, "DCNet TorchScript file (default: the shipped models/pretrained)");
  cfg.bind("calib", o.calib,
           "calibration log: TrajectoryN folder, trajectory id (with --data), CSV log with a "
           "reference, ROS 1 bag, or ROS 2 log (MCAP, .db3, rosbag2 folder)");
  cfg.bind("calib_start_s", o.calib_start_s,
           "start of the calibration window, after the log's first DVL stamp [s]");
  cfg.bind("calib_window_s", o.calib_window_s, "length of the calibration window [s]");
  cfg.bind("apply", o.apply,
           "logs to correct (folders, ids, CSV logs or bags), comma-separated or repeated");
  cfg.bind("out", o.out,
           "output folder: estimate.json and <log>_corrected.csv, .bag, .mcap or (db3) a rosbag2 "
           "folder <log>_corrected/");
  cfg.bind("mounting", o.mounting,
           "the nominal mounting the prior is centred on: auto (what the log states, ROS 2 "
           "/tf_static from the DVL's frame to the body's, else the sensor profile's) or profile");
  cfg.bind("output_format", o.output_format,
           "form of the corrected logs: auto (the input's: a bag gives a bag, MCAP gives MCAP, db3 "
           "a db3 folder, CSV and A-KIT folders CSV), csv, bag, mcap or db3");
  cfg.bind("threads", o.threads, "intra-op threads (default: all cores)");
  bind_log_flags(cfg, o.log, "data folder for trajectory ids");
  cfg.bind("corrected_topic", o.corrected_topic,
           "ROS outputs: the topic of the corrected velocity (default: <dvl-topic>_corrected)");
  cfg.bind("rate_hz", o.rate_hz,
           "rate the calibration window is resampled at when the log's own differs or is irregular "
           "(default: the "
           "models' rate, or the DVL's median rate without models) [Hz]");
  cfg.bind(
      "max_gap_s", o.max_gap_s,
      "a step between DVL messages longer than this splits a span (default: 2.5 median steps) [s]");
}

/// The ROS forms of a mounting: the arguments of tf2_ros' static_transform_publisher and a URDF
/// joint, parent the body frame, child the DVL frame; the rotation T maps the DVL's vectors as
/// logged (the child frame's axes) into the body's (FLU), so that tf2 turns the raw DVL topic
/// right (p_parent = T p_child); translation the lever arm (FLU).
nlohmann::ordered_json ros_transform(const Mat3& T, const Vec3& lever_flu, std::string parent,
                                     std::string child, bool lever_known) {
  if (parent.empty()) parent = "base_link";
  if (child.empty() || child == parent) child = "dvl_link";
  const Vec3 e = matrix_to_euler(T);  // [roll, pitch, yaw] rad: R = Rz(yaw) Ry(pitch) Rx(roll)
  const std::string xyz =
      fmt::format("{:.6f} {:.6f} {:.6f}", lever_flu[0], lever_flu[1], lever_flu[2]);
  return {{"parent_frame", parent},
          {"child_frame", child},
          {"static_transform_publisher",
           fmt::format("rosrun tf2_ros static_transform_publisher {} {:.9f} {:.9f} {:.9f} {} {}",
                       xyz, e[2], e[1], e[0], parent, child)},
          {"urdf_joint",
           fmt::format(
               "<joint name=\"{}_joint\" type=\"fixed\"><parent link=\"{}\"/><child link=\"{}\"/>"
               "<origin xyz=\"{}\" rpy=\"{:.9f} {:.9f} {:.9f}\"/></joint>",
               child, parent, child, xyz, e[0], e[1], e[2])},
          {"translation", lever_known ? "the lever arm of --install"
                                      : "0: the lever arm is not known (give --install auto or "
                                        "a file)"}};
}

/// The estimate as estimate.json gives it: in the calibration log's body frame (FRD internally,
/// PROTOCOL section 1), with its uncertainty, the ROS transform for an FLU body, the profile, the
/// models and what the networks said.
nlohmann::ordered_json estimate_json(const Options& o, const logs::VehicleLog& cal,
                                     const logs::StreamWindow& win,
                                     const pipeline::Correction& corr,
                                     const pipeline::ChosenProfile& sensor,
                                     const std::optional<pipeline::NeuralInitializer>& net,
                                     const std::optional<pipeline::InstallTerms>& terms,
                                     const std::optional<pipeline::AutoInstall>& auto_cal) {
  const pipeline::Correction shown = pipeline::as_logged(corr, cal);
  const auto obs = pipeline::observability(win.ref, win.dvl);
  if (!obs.rotation_observable) spdlog::warn("calibration window: {}", obs.message);
  nlohmann::ordered_json est;
  est["protocol"] = kProtocol;
  est["method"] = o.method;
  est["body_frame"] = logs::body_frame_name(cal.body_frame);
  est["dvl_axes"] = cal.dvl_axes;  // the axes the DVL was read in (--dvl-frame)
  est["calibration"] = {{"log", cal.source},          {"format", cal.format},
                        {"start_s", o.calib_start_s}, {"window_s", o.calib_window_s},
                        {"samples", win.dvl.rows()},  {"rate_hz", win.rate_hz},
                        {"window", win.description}};
  est.update(pipeline::estimate_terms_json(shown, sensor.profile));
  if (cal.body_frame != logs::BodyFrame::frd || cal.dvl_axes != "frd")
    est["internal_frd"] = {
        {"meaning",
         "the mounting with both frames in FRD (PROTOCOL section 1: T_d^b, the form of the prior, "
         "the ETCs and ResAlignNet): the DVL's axes as read turned to FRD (dvl_axes), the body in "
         "FRD; T_d_to_b above is the same mounting for the vectors as the log gives them"},
        {"euler_deg", vec_json(corr.euler_deg())},
        {"T_d_to_b", mat_json(corr.T_d_to_b.value_or(Mat3::Identity()))},
        {"k", vec_json(corr.k)},
        {"b", vec_json(corr.b)}};
  if (auto_cal) {
    est["install"] = {{"mode", "auto"},
                      {"frame", "frd"},
                      {"calibration_log", auto_cal->to_json()},
                      {"applied_logs", "each entry of applied[] has its own"}};
  } else if (terms) {
    est["install"] = terms->to_json();
    est["install"]["frame"] = "frd (as dvl_calibrate_install writes it)";
  }
  if (cal.body_frame == logs::BodyFrame::flu) {
    const bool lever_known =
        terms.has_value() || (auto_cal && !auto_cal->applied.lever_arm_m.isZero());
    const Vec3 lever_frd = auto_cal ? auto_cal->applied.lever_arm_m
                           : terms  ? terms->lever_arm_m
                                    : Vec3::Zero();
    est["ros"] =
        ros_transform(shown.T_d_to_b.value_or(Mat3::Identity()), logs::flu_frd() * lever_frd,
                      cal.body_frame_id, cal.dvl_frame_id, lever_known);
  }
  est["advice"] = pipeline::advice_json(
      corr, win, [&](const pipeline::Correction& c) { return pipeline::as_logged(c, cal); });
  est["observability"] = {{"singular_values", vec_json(obs.singular_values)},
                          {"ratio_21", obs.ratio_21},
                          {"rotation_observable", obs.rotation_observable},
                          {"message", obs.message}};
  est["sensor"] = sensor.profile.to_json();
  est["sensor"]["chosen"] = sensor.reason;
  est["nominal_mounting"] = {{"euler_deg", vec_json(sensor.profile.nominal_euler_deg)},
                             {"source", sensor.mounting_source}};
  if (cal.stated_mounting)
    est["nominal_mounting"]["stated_lever_arm_m"] = vec_json(cal.stated_mounting->lever_arm_m);
  if (net) {
    for (const auto* m : {&net->resalign_info(), &net->dcnet_info()})
      est["models"][m->kind] = {{"file", m->file},
                                {"sha256", m->sha256},
                                {"uncertainty", m->uncertainty},
                                {"metadata", m->metadata}};
    // What the networks said before the window's posterior (FRD): the prior of the estimate.
    auto list = [](const Eigen::VectorXd& v) {
      return std::vector<double>(v.data(), v.data() + v.size());
    };
    const auto ra = net->resalign_output(win.ref, win.dvl);
    est["networks"]["resalignnet"] = {{"euler_deg", list(ra.mean)},
                                      {"euler_sigma_deg", list(ra.sigma)}};
    if (o.method == "full") {
      const auto dc = net->dcnet_output(*corr.T_d_to_b, win.ref, win.dvl);
      est["networks"]["dcnet"] = {{"terms", list(dc.mean)},
                                  {"terms_sigma", list(dc.sigma)},
                                  {"order", {"k_x", "k_y", "k_z", "b_x", "b_y", "b_z"}},
                                  {"used_as_prior", o.dcnet_prior && dc.sigma.size() == 6}};
    }
  }
  est["applied"] = nlohmann::ordered_json::array();
  return est;
}

/// One applied log corrected into outputs (logs::write_corrected_log: in the log's own form and
/// body frame); its entry of estimate.json.
nlohmann::ordered_json apply_log(OutputSet& outputs, const Options& o, const logs::VehicleLog& log,
                                 const pipeline::Correction& corr,
                                 const std::optional<pipeline::InstallTerms>& terms,
                                 const std::string& estimate) {
  const logs::CorrectedLog c = pipeline::correct_log(log, corr, terms ? &*terms : nullptr);
  const std::filesystem::path file = logs::corrected_log_path(o.out, log, o.output_format);
  if (outputs.contains(file) || outputs.contains(file / "metadata.yaml"))
    throw ConfigError("--apply: two logs would both be written to " + file.string());
  logs::write_corrected_log(outputs, file, log, c, {o.output_format, o.corrected_topic, estimate});
  nlohmann::ordered_json a{{"log", log.source},           {"output", file.string()},
                           {"messages", c.time_s.size()}, {"dvl_messages", log.size()},
                           {"invalid", c.invalid},        {"skipped", c.skipped}};
  if (log.ref) {
    // Against the log's reference at the corrected stamps (where it has one).
    double sum = 0;
    std::size_t n = 0;
    const double gap = logs::default_max_gap_s(*log.ref);
    for (std::size_t i = 0; i < c.time_s.size(); ++i) {
      const auto r = log.regular
                         ? std::optional<Vec3>(
                               log.ref->v.row(static_cast<Eigen::Index>(c.sample[i])).transpose())
                         : logs::sample_at(*log.ref, c.time_s[i], 1e9, gap);
      if (!r) continue;
      sum += (c.v_b.row(static_cast<Eigen::Index>(i)).transpose() - *r).squaredNorm();
      ++n;
    }
    if (n > 0) a["vrmse_vs_reference"] = std::sqrt(sum / n);
  }
  return a;
}

/// One line per log of what --install auto did.
void log_auto_install(const pipeline::AutoInstall& a) {
  const auto& t = a.applied;
  std::string jumps;
  for (const auto& j : t.jumps) jumps += fmt::format("; from {:.1f} s: {:.3f} s", j.at_s, j.dt_s);
  spdlog::info(
      "{}: installation (--install auto): dt {:.3f} +- {:.3f} s ({}){}, lever arm [{:.3f}, {:.3f}, "
      "{:.3f}] +- [{:.3f}, {:.3f}, {:.3f}] m ({}, {}, {}); RMS against the reference {:.4f} -> "
      "{:.4f} m/s",
      a.log, t.dt_s, t.dt_sigma_s, fmt::join(a.dt_source, ", "), jumps, t.lever_arm_m[0],
      t.lever_arm_m[1], t.lever_arm_m[2], t.lever_arm_sigma_m[0], t.lever_arm_sigma_m[1],
      t.lever_arm_sigma_m[2], a.lever_source[0], a.lever_source[1], a.lever_source[2],
      a.rms_before_mps, a.rms_after_mps);
  if (!a.has_body_rates)
    spdlog::warn(
        "{}: no body rate (odometry's angular twist, --imu-topic): the lever arm is not "
        "estimated",
        a.log);
}

void log_estimate(const Options& o, const pipeline::Correction& shown, logs::BodyFrame frame,
                  const nlohmann::ordered_json& est) {
  const Vec3 e = shown.euler_deg(), es = shown.euler_sigma_deg(), ks = shown.k_sigma(),
             bs = shown.b_sigma();
  const std::string b =
      shown.estimates_b ? fmt::format("b [{:.2f}, {:.2f}, {:.2f}] +- [{:.2f}, {:.2f}, {:.2f}] mm/s",
                                      1000 * shown.b[0], 1000 * shown.b[1], 1000 * shown.b[2],
                                      1000 * bs[0], 1000 * bs[1], 1000 * bs[2])
                        : std::string("b fixed at 0 (not estimated)");
  spdlog::info(
      "{} ({} body frame): euler [{:.3f}, {:.3f}, {:.3f}] +- [{:.3f}, {:.3f}, {:.3f}] deg, k "
      "[{:.4f}, {:.4f}, {:.4f}] +- [{:.4f}, {:.4f}, {:.4f}] %, {} (1-sigma); wrote "
      "{}/estimate.json and {} corrected logs",
      o.method, logs::body_frame_name(frame), e[0], e[1], e[2], es[0], es[1], es[2],
      100 * shown.k[0], 100 * shown.k[1], 100 * shown.k[2], 100 * ks[0], 100 * ks[1], 100 * ks[2],
      b, o.out, o.apply.size());
  const auto& at_prior = est["uncertainty"]["at_prior"];
  if (!at_prior.empty())
    spdlog::info(
        "the calibration window does not determine {}: reported at their prior with its sigma",
        at_prior.dump());
}

/// A log's warnings: each already starts with the file it concerns (VehicleLog::warnings), which
/// for a column map's stream may be another file than the log's.
void warn_all(const std::vector<std::string>& warnings) {
  for (const auto& w : warnings) spdlog::warn("{}", w);
}

}  // namespace

/// What the estimator takes of the options.
pipeline::LogEstimatorOptions estimator_options(const Options& o) {
  pipeline::LogEstimatorOptions e;
  e.method = o.method;
  e.sensor = o.sensor;
  e.resalign = o.resalign;
  e.dcnet = o.dcnet;
  e.install = o.install;
  e.mounting = o.mounting;
  e.dcnet_prior = o.dcnet_prior;
  e.rate_hz = o.rate_hz;
  e.max_gap_s = o.max_gap_s;
  return e;
}

/// The options' values checked (ConfigError naming the flag); --method resolved.
void check_options(Options& o) {
  if (o.calib.empty()) throw ConfigError("--calib: expected a calibration log");
  if (o.out.empty()) throw ConfigError("--out: expected an output folder");
  o.method = pipeline::window_method(o.method, "--method");
  if (o.threads < 1) throw ConfigError("--threads: expected at least 1");
  if (o.mounting != "auto" && o.mounting != "profile")
    throw ConfigError("--mounting: expected auto or profile, got '" + o.mounting + "'");
  const auto& formats = logs::corrected_formats();
  if (std::find(formats.begin(), formats.end(), o.output_format) == formats.end())
    throw ConfigError("--output-format: expected auto, csv, bag, mcap or db3, got '" +
                      o.output_format + "'");
  if (o.rate_hz < 0 || o.max_gap_s < 0)
    throw ConfigError("--rate-hz, --max-gap-s: expected values >= 0");
}

int main(int argc, char** argv) {
  ConfigBinder cfg(
      "dvl_infer: DVL alignment and calibration from a calibration window, applied to logs");
  Options o;
  bind(cfg, o);
  return run_tool(cfg, argc, argv, [&] {
    cfg.apply();
    check_options(o);
    pipeline::set_torch_threads(o.threads);
    const logs::LogOptions lo = o.log.options();

    // Everything about the calibration is read and checked before anything is written.
    const logs::VehicleLog cal = logs::read_log(o.calib, lo);
    resolve_networks(cfg, o.method, o.resalign, o.dcnet);
    const pipeline::LogEstimator estimator(cal, estimator_options(o));
    const pipeline::ChosenProfile& sensor = estimator.sensor();
    const pipeline::SensorProfile& profile = sensor.profile;
    spdlog::info("sensor profile {}: {}; nominal mounting {} deg ({})", profile.name, sensor.reason,
                 euler_text(profile.nominal_euler_deg), sensor.mounting_source);
    const std::optional<pipeline::InstallTerms>& terms = estimator.install_terms();
    const bool auto_install = estimator.auto_install();
    const std::optional<pipeline::NeuralInitializer>& net = estimator.networks();
    warn_all(cal.warnings);
    logs::StreamWindow win0 = estimator.window(o.calib_start_s, o.calib_window_s);
    check_output_dir(o.out);  // the OutputSet below creates it (and removes it again on a failure)
    spdlog::info("calibration window of {}: {}", cal.source, win0.description);
    pipeline::LogEstimate fit =
        estimator.estimate(std::move(win0), o.calib_start_s, o.calib_window_s);
    const logs::StreamWindow& win = fit.window;
    const pipeline::Correction& corr = fit.correction;
    const std::optional<pipeline::AutoInstall>& auto_cal = fit.auto_install;
    if (auto_cal) log_auto_install(*auto_cal);
    nlohmann::ordered_json est = estimate_json(o, cal, win, corr, sensor, net, terms, auto_cal);
    // All or nothing: logs are read and corrected one at a time (never all in memory) into unnamed
    // files in --out; only when every one succeeded are they given their names, so a failure or a
    // kill (even SIGKILL) leaves the previous results.
    OutputSet outputs;
    Progress bar("applying", o.apply.size(), "logs");
    const std::string estimate = est.dump(2);  // into each ROS 2 output (before "applied")
    for (const auto& spec : o.apply) {
      const logs::VehicleLog log = logs::read_log(spec, lo);
      if (!auto_install) {
        est["applied"].push_back(apply_log(outputs, o, log, corr, terms, estimate));
      } else if (!log.ref) {  // no reference to estimate its own: the calibration's terms
        const pipeline::InstallTerms own = pipeline::install_terms_of(corr);
        est["applied"].push_back(apply_log(outputs, o, log, corr, own, estimate));
        est["applied"].back()["install"] = {{"source", "the calibration window's posterior"},
                                            {"applied", own.to_json()}};
      } else {  // the terms of this log
        const auto a = pipeline::estimate_log_install(log, corr, profile.installation);
        log_auto_install(a);
        est["applied"].push_back(apply_log(outputs, o, log, corr, a.applied, estimate));
        est["applied"].back()["install"] = a.to_json();
      }
      bar.tick();
    }
    bar.finish();
    outputs.add(std::filesystem::path(o.out) / "estimate.json",
                [&](std::ostream& f) { f << est.dump(2) << "\n"; });
    outputs.commit();
    log_estimate(o, pipeline::as_logged(corr, cal), cal.body_frame, est);
  });
}
