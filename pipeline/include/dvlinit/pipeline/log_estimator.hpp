#pragma once
/// The estimate of a log's calibration window, as the tools that take a log make it (dvl_infer,
/// dvl_watch): the sensor profile (centred on the mounting the log states, --mounting auto), the
/// networks where the method uses them, the installation mode (--install auto | none | FILE), the
/// window read from the log and checked against the prior, and its estimate; and that estimate
/// for the vectors as the log gives them (PROTOCOL section 1).
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/logs/vehicle_log.hpp"
#include "dvlinit/pipeline/apply_log.hpp"
#include "dvlinit/pipeline/neural.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"
#include "dvlinit/pipeline/watch.hpp"

namespace dvlinit::pipeline {

struct LogEstimatorOptions {
  std::string method = "full";  ///< window_method's names (checked by the tool)
  std::string sensor;           ///< --sensor ("": the one the log names, else generic)
  std::string resalign, dcnet;  ///< TorchScript files (the networks' methods)
  std::string install = "auto", mounting = "auto";
  bool dcnet_prior = false;
  double rate_hz = 0.0;    ///< 0: the models' rate, or the log's own without models
  double max_gap_s = 0.0;  ///< 0: 2.5 median steps
};

/// One calibration window's estimate (FRD, the DVL's axes as read).
struct LogEstimate {
  logs::StreamWindow window;
  Correction correction;
  /// The calibration log's own installation, where the method models none (the baseline with
  /// --install auto): the window was estimated again on the DVL it shifts.
  std::optional<AutoInstall> auto_install;
};

class LogEstimator {
 public:
  /// The profile, networks and installation terms for the calibration log `cal` (kept by
  /// reference: it must outlive the estimator). Throws ConfigError / std::runtime_error naming
  /// the flag or file.
  LogEstimator(const logs::VehicleLog& cal, LogEstimatorOptions options);

  const ChosenProfile& sensor() const { return sensor_; }
  const std::optional<NeuralInitializer>& networks() const { return net_; }
  /// --install FILE's terms (nullopt for auto and none).
  const std::optional<InstallTerms>& install_terms() const { return terms_; }
  bool auto_install() const { return auto_install_; }
  double rate_hz() const { return rate_hz_; }
  const LogEstimatorOptions& options() const { return options_; }
  const logs::VehicleLog& log() const { return *cal_; }

  /// The window [start_s, start_s + window_s) of the log's valid data (after --install FILE's
  /// time offset), checked against the networks' rate and length (ConfigError naming
  /// --calib-window-s) and against the profile's prior (DataError naming --dvl-frame where they
  /// disagree; the agreement's message is logged where log_agreement).
  logs::StreamWindow window(double start_s, double window_s, bool log_agreement = true) const;
  /// The same window read, unchecked: DataError where the log holds no such window (not that
  /// long, a gap, no reference there).
  logs::StreamWindow read_window(double start_s, double window_s) const;
  /// The checks of window(): the networks' rate and length, then the prior.
  void check_window(const logs::StreamWindow& window, double window_s, bool log_agreement) const;
  /// Another version of the same log (a file that has grown: dvl_watch --follow), read with the
  /// same options; the profile and the networks stay.
  void set_log(const logs::VehicleLog& cal);
  /// The estimate of a window from window(): estimate_window, and for a method without
  /// installation terms under --install auto the log's own terms, then the window again.
  LogEstimate estimate(logs::StreamWindow window, double start_s, double window_s) const;

 private:
  logs::ResampleOptions resample() const;  ///< the windows' resampling (--max-gap-s)
  const logs::VehicleLog* cal_;
  LogEstimatorOptions options_;
  ChosenProfile sensor_;
  std::optional<NeuralInitializer> net_;
  std::optional<InstallTerms> terms_;
  std::optional<logs::VehicleLog> shifted_;  ///< cal_ moved by terms_' time offset
  bool auto_install_ = false;
  double rate_hz_ = 0.0;
};

/// The estimate as the data arrives (dvl_watch, dvlinit.watch): reports at window lengths
/// first_s, first_s + every_s, ... from start_s.
/// The shortest window a watch reports on without networks [samples].
inline constexpr int kMinWatchSamples = 10;

struct WatchOptions {
  double start_s = 0.0;
  /// 0: the first multiple of every_s where the networks' window (without them,
  /// kMinWatchSamples) fits
  double first_s = 0.0;
  double every_s = 5.0;
  double max_s = 0.0;  ///< 0: until the log ends
  bool stop_when_complete = false;
};
/// The reports of a watch (one JSON object each, PROTOCOL section 6: t_s, samples, sigma, terms,
/// events) and its tracker.
struct WatchRun {
  std::vector<nlohmann::ordered_json> reports;
  TargetTracker tracker;
  double first_s = 0.0;
  /// watch.json: the log, method, targets with the time each was met, complete, the reports.
  nlohmann::ordered_json summary(const LogEstimator& estimator, const WatchOptions& o) const;
};
/// Runs a watch: each window from next_window(t) (nullopt: the log ends before t; default: the
/// estimator's read_window, nullopt where the log holds no such window) checked and estimated
/// as dvl_infer does, read as this log's terms (read_terms of its as_logged form), its events;
/// on_report is called with each report and its events as they are made.
using WindowSource = std::function<std::optional<logs::StreamWindow>(double t_s)>;
using ReportSink =
    std::function<void(const nlohmann::ordered_json& report, const std::vector<WatchEvent>&)>;
WatchRun watch_log(const LogEstimator& estimator, const WatchOptions& o, const TermTargets& targets,
                   const WindowSource& next_window = {}, const ReportSink& on_report = {});

/// The profile with its nominal mounting replaced by the one the log states (mounting "auto"),
/// with a warning where the two differ by more than the profile's prior range.
ChosenProfile with_stated_mounting(ChosenProfile sensor, const logs::VehicleLog& cal,
                                   const std::string& mounting);

/// An estimate (FRD, the DVL's axes as read) for the vectors as the log gives them: the body in
/// its convention, the DVL in its axes as logged (in_body_frame with the log's dvl_axes).
Correction as_logged(const Correction& frd, const logs::VehicleLog& log);

/// The calibration window as the estimator takes it: the window's series, with the body rate where
/// the log has one and the installation is modelled.
CalibrationData window_data(const logs::StreamWindow& w, bool install);

}  // namespace dvlinit::pipeline
