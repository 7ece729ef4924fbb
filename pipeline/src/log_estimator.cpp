#include "dvlinit/pipeline/log_estimator.hpp"

#include <spdlog/spdlog.h>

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

logs::StreamWindow LogEstimator::read_window(double start_s, double window_s) const {
  logs::ResampleOptions ro;
  ro.dvl_max_gap_s = options_.max_gap_s;
  return logs::log_calibration_window(shifted_ ? *shifted_ : *cal_, rate_hz_, start_s, window_s,
                                      ro);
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
    logs::ResampleOptions ro;
    ro.dvl_max_gap_s = options_.max_gap_s;
    win = logs::log_calibration_window(with_time_offset(*cal_, out.auto_install->applied), rate_hz_,
                                       start_s, window_s, ro);
    out.correction =
        estimate_window(options_.method, window_data(win, false), sensor_.profile, net, false);
  }
  out.window = std::move(win);
  return out;
}

}  // namespace dvlinit::pipeline
