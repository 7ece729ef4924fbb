#include "dvlinit/pipeline/log_estimator.hpp"

#include <spdlog/spdlog.h>

#include <cmath>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/so3.hpp"
#include "dvlinit/pipeline/initialize.hpp"

namespace dvlinit::pipeline {

ChosenProfile with_stated_mounting(ChosenProfile sensor, const logs::VehicleLog& cal,
                                   const std::string& mounting) {
  if (mounting != "auto" || !cal.stated_mounting) return sensor;
  const Vec3 stated = matrix_to_euler_deg(cal.stated_mounting->T_d_to_b);
  const double apart =
      log_so3(cal.stated_mounting->T_d_to_b * sensor.profile.nominal_T_d_to_b().transpose())
          .norm() *
      kRadToDeg;
  if (apart > sensor.profile.misalignment_range_deg.maxCoeff())
    spdlog::warn(
        "{}: {} states a mounting of {} deg, {:.1f} deg from the profile {}'s nominal {} deg "
        "(beyond its prior range): the prior is centred on the log's (--mounting profile: on "
        "the profile's)",
        cal.source, cal.stated_mounting->source, euler_text(stated), apart, sensor.profile.name,
        euler_text(sensor.profile.nominal_euler_deg));
  sensor.profile.nominal_euler_deg = stated;
  sensor.mounting_source = cal.stated_mounting->source;
  return sensor;
}

Correction as_logged(const Correction& frd, const logs::VehicleLog& log) {
  return in_body_frame(frd, log.body_frame,
                       logs::parse_dvl_axes(log.dvl_axes, log.source + ": dvl_axes"));
}

CalibrationData window_data(const logs::StreamWindow& w, bool install) {
  return {w.ref,     w.dvl,
          0,         static_cast<std::size_t>(w.dvl.rows()),
          w.rate_hz, install && w.omega ? &*w.omega : nullptr};
}

LogEstimator::LogEstimator(const logs::VehicleLog& cal, LogEstimatorOptions options)
    : cal_(&cal),
      options_(std::move(options)),
      sensor_(with_stated_mounting(choose_profile(options_.sensor, cal.sensor, cal.source), cal,
                                   options_.mounting)) {
  const SensorProfile& profile = sensor_.profile;
  auto_install_ = install_auto(profile, options_.install);
  if (!options_.install.empty() && options_.install != "none" && options_.install != "auto")
    terms_ = load_install(options_.install);
  set_log(cal);
  if (uses_networks(options_.method))
    net_.emplace(options_.resalign, options_.dcnet,
                 NeuralOptions{profile, options_.dcnet_prior, auto_install_});
  rate_hz_ = options_.rate_hz > 0 ? options_.rate_hz : net_ ? net_->rate_hz() : cal.rate_hz;
}

void LogEstimator::set_log(const logs::VehicleLog& cal) {
  cal_ = &cal;
  if (terms_) shifted_ = with_time_offset(cal, *terms_);
}

logs::ResampleOptions LogEstimator::resample() const {
  logs::ResampleOptions ro;
  ro.dvl_max_gap_s = options_.max_gap_s;
  return ro;
}

logs::StreamWindow LogEstimator::read_window(double start_s, double window_s) const {
  return logs::log_calibration_window(shifted_ ? *shifted_ : *cal_, rate_hz_, start_s, window_s,
                                      resample());
}

void LogEstimator::check_window(const logs::StreamWindow& win, double window_s,
                                bool log_agreement) const {
  if (net_) {
    net_->check_rate(win.rate_hz, cal_->source);
    // A longer window: the networks run over its model windows (counted once: fusion.hpp).
    if (win.dvl.rows() < net_->window())
      throw ConfigError(fmt::format(
          "--calib-window-s: {:g} s is {} samples at {:g} Hz; the models ({}) take at least {} "
          "samples",
          window_s, win.dvl.rows(), win.rate_hz, options_.resalign, net_->window()));
  }
  const auto agreement =
      require_prior_agreement(win.ref, win.dvl, sensor_.profile, cal_->source, cal_->dvl_axes);
  if (log_agreement) spdlog::info("{}: {}", cal_->source, agreement.message);
}

logs::StreamWindow LogEstimator::window(double start_s, double window_s, bool log_agreement) const {
  logs::StreamWindow win = read_window(start_s, window_s);
  check_window(win, window_s, log_agreement);
  return win;
}

LogEstimate LogEstimator::estimate(logs::StreamWindow win, double start_s, double window_s) const {
  const NeuralInitializer* net = net_ ? &*net_ : nullptr;
  LogEstimate out;
  out.correction = estimate_window(options_.method, window_data(win, auto_install_),
                                   sensor_.profile, net, auto_install_);
  if (auto_install_ && !out.correction.estimates_install) {
    // A method that models no installation (the baseline): the calibration log's own terms,
    // then the window again on its shifted DVL.
    out.auto_install = estimate_log_install(*cal_, out.correction, sensor_.profile.installation);
    win = logs::log_calibration_window(with_time_offset(*cal_, out.auto_install->applied), rate_hz_,
                                       start_s, window_s, resample());
    out.correction =
        estimate_window(options_.method, window_data(win, false), sensor_.profile, net, false);
  }
  out.window = std::move(win);
  return out;
}

namespace {

/// One report: the window's length and samples, each term's value and sigma, the events.
nlohmann::ordered_json report_json(double t_s, std::size_t samples, const TermReading& r,
                                   const std::vector<WatchEvent>& events) {
  nlohmann::ordered_json j{{"t_s", t_s},
                           {"samples", samples},
                           {"sigma", r.this_log ? "a (this log)" : "the estimate's"}};
  j["terms"] = terms_json(r, true);
  j["events"] = nlohmann::ordered_json::array();
  for (const auto& e : events) j["events"].push_back(e.text);
  return j;
}

}  // namespace

nlohmann::ordered_json WatchRun::summary(const LogEstimator& estimator,
                                         const WatchOptions& o) const {
  const logs::VehicleLog& cal = estimator.log();
  nlohmann::ordered_json s;
  s["log"] = cal.source;
  s["method"] = estimator.options().method;
  s["start_s"] = o.start_s;
  s["first_s"] = first_s;
  s["every_s"] = o.every_s;
  s["body_frame"] = logs::body_frame_name(cal.body_frame);
  s["dvl_axes"] = cal.dvl_axes;
  const auto& names = watch_term_names();
  const auto& units = watch_term_units();
  s["targets"] = nlohmann::ordered_json::array();
  for (std::size_t j = 0; j < tracker.targets().targets.size(); ++j) {
    const auto [i, target] = tracker.targets().targets[j];
    const auto& first = tracker.first_met_s()[j];
    s["targets"].push_back({{"term", names[static_cast<std::size_t>(i)]},
                            {"sigma", target},
                            {"unit", units[static_cast<std::size_t>(i)]},
                            {"reached_at_s", first ? nlohmann::json(*first) : nullptr}});
  }
  s["complete"] = tracker.complete();
  s["windows_s"] = reports.empty() ? 0.0 : reports.back()["t_s"].get<double>();
  s["reports"] = reports;
  return s;
}

WatchRun watch_log(const LogEstimator& estimator, const WatchOptions& o, const TermTargets& targets,
                   const WindowSource& next_window, const ReportSink& on_report) {
  WatchRun run{{}, TargetTracker(targets), 0.0};
  const auto& net = estimator.networks();
  // Reports at multiples of every_s, the first where the networks' window fits (without them,
  // where the posterior has kMinWatchSamples: it reads the DVL through an interpolation that
  // leaves out samples near the window's ends).
  const double shortest_s =
      (net ? static_cast<double>(net->window()) : kMinWatchSamples) / estimator.rate_hz();
  run.first_s = o.first_s > 0 ? o.first_s
                              : std::max(1.0, std::ceil(shortest_s / o.every_s - 1e-9)) * o.every_s;
  auto window = [&](double t) -> std::optional<logs::StreamWindow> {
    if (next_window) return next_window(t);
    try {
      return estimator.read_window(o.start_s, t);
    } catch (const DataError&) {
      return std::nullopt;
    }
  };
  for (int k = 0;; ++k) {
    const double t = run.first_s + k * o.every_s;
    if (o.max_s > 0 && t > o.max_s + 1e-9) break;
    std::optional<logs::StreamWindow> win = window(t);
    if (!win) break;
    estimator.check_window(*win, t, k == 0);
    const auto fit = estimator.estimate(std::move(*win), o.start_s, t);
    const TermReading r = read_terms(as_logged(fit.correction, estimator.log()));
    const auto events = run.tracker.update(t, r);
    run.reports.push_back(
        report_json(t, static_cast<std::size_t>(fit.window.dvl.rows()), r, events));
    if (on_report) on_report(run.reports.back(), events);
    if (o.stop_when_complete && run.tracker.complete()) break;
  }
  return run;
}

}  // namespace dvlinit::pipeline
