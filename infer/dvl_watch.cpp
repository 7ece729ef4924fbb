// dvl_watch: the estimate as the data arrives. Runs dvl_infer's estimate (pipeline::LogEstimator:
// the installation posterior by default, with the networks fused in) over a log's calibration
// window as it grows, every --every-s of data, and says per term the estimate and its sigma against
// time, and when each term reaches its target (--targets): one line per event on stderr ("yaw
// reached 0.1 deg at 41 s"), then "calibration complete"; one JSON line per report on stdout, for
// a program to read; and in --out, watch.jsonl (those lines) and watch.json (the targets, the time
// each was met, the series; scripts/plot_watch.py draws watch.png from it). The log may be a
// file still being written (--follow: read again until it stops growing), and may be played back
// at its own pace (--pace 1) or as fast as it reads (the default). Each report is the offline
// estimate of the window ending there (the same code as dvl_infer --calib-window-s), computed
// again from the window's data: not an update in information form.
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <thread>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/core/data_dir.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/json.hpp"
#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/protocol.hpp"
#include "dvlinit/core/threads.hpp"
#include "dvlinit/logs/read.hpp"
#include "dvlinit/pipeline/initialize.hpp"
#include "dvlinit/pipeline/log_estimator.hpp"
#include "dvlinit/pipeline/watch.hpp"
#include "estimator_flags.hpp"

using namespace dvlinit;

namespace {

struct Options {
  std::string calib, out, targets = "yaw=0.1,pitch=0.1,roll=0.5,k_x=0.1";
  double calib_start_s = 0.0, first_s = 0.0, every_s = 5.0, max_s = 0.0, pace = 0.0, poll_s = 1.0,
         idle_s = 10.0, rate_hz = 0.0, max_gap_s = 0.0;
  bool follow = false, stop_when_complete = false;
  EstimatorFlags estimator;  // method, install, sensor, mounting, networks, threads
  LogFlags log;
};

void bind(ConfigBinder& cfg, Options& o) {
  cfg.bind("calib", o.calib,
           "the log to watch: TrajectoryN folder, trajectory id (with --data), CSV log with a "
           "reference, ROS 1 bag or ROS 2 log (MCAP, .db3, rosbag2 folder)");
  cfg.bind("out", o.out, "output folder: watch.jsonl and watch.json (none: stdout only)");
  cfg.bind("targets", o.targets,
           "target sigmas, NAME=SIGMA comma-separated: roll, pitch, yaw [deg], k_x, k_y, k_z [%], "
           "b_x, b_y, b_z [mm/s], dt [s], l_x, l_y, l_z [m]");
  cfg.bind("calib_start_s", o.calib_start_s,
           "start of the growing window, after the log's first DVL stamp [s]");
  cfg.bind("first_s", o.first_s,
           "length of the first window [s] (default: the first multiple of --every-s that holds "
           "the networks' window, or without them 10 samples)");
  cfg.bind("every_s", o.every_s, "a report every this much data [s]");
  cfg.bind("max_s", o.max_s, "stop at a window this long [s] (0: the whole log)");
  cfg.bind("stop_when_complete", o.stop_when_complete, "stop once every target is met");
  cfg.bind("follow", o.follow,
           "the log is still being written: read it again every --poll-s until it has not grown "
           "for --idle-s");
  cfg.bind("poll_s", o.poll_s, "--follow: read the log again after this long [s]");
  cfg.bind("idle_s", o.idle_s, "--follow: stop when the log has not grown for this long [s]");
  cfg.bind("pace", o.pace,
           "play the log back at this multiple of its own pace (1: real time; 0: as fast as it "
           "reads)");
  cfg.bind("rate_hz", o.rate_hz, "rate the window is resampled at (default: the models')");
  cfg.bind("max_gap_s", o.max_gap_s, "a longer step between DVL messages splits a span [s]");
  o.estimator.bind(cfg);
  bind_log_flags(cfg, o.log, "data folder for trajectory ids");
}

void check_options(Options& o) {
  if (o.calib.empty()) throw ConfigError("--calib: expected the log to watch");
  if (!(o.every_s > 0)) throw ConfigError("--every-s: expected a value > 0");
  if (o.first_s < 0 || o.max_s < 0 || o.pace < 0 || !(o.poll_s > 0) || o.idle_s < 0)
    throw ConfigError("--first-s, --max-s, --pace, --idle-s: expected values >= 0; --poll-s: > 0");
}

/// The log read again (--follow), or nullopt where it cannot be read as it is now.
std::optional<logs::VehicleLog> reread(const Options& o, const logs::LogOptions& lo) {
  try {
    return logs::read_log(o.calib, lo);
  } catch (const DataError& e) {
    spdlog::debug("--follow: {} not readable yet: {}", o.calib, e.what());
    return std::nullopt;
  }
}

/// The log as it is now; with --follow, read again every --poll-s until it can be read, for at
/// most --idle-s (then its error).
std::optional<logs::VehicleLog> first_read(const Options& o, const logs::LogOptions& lo,
                                           std::chrono::steady_clock::time_point began) {
  if (!o.follow) return logs::read_log(o.calib, lo);
  for (;;) {
    if (auto log = reread(o, lo)) return log;
    if (std::chrono::steady_clock::now() - began > std::chrono::duration<double>(o.idle_s))
      return logs::read_log(o.calib, lo);  // its error names what is wrong
    std::this_thread::sleep_for(std::chrono::duration<double>(o.poll_s));
  }
}

/// The growing window: the log read again (--follow) until it holds the next window, or has not
/// grown for --idle-s.
struct Follower {
  const Options& o;
  const logs::LogOptions& lo;
  std::optional<logs::VehicleLog>& cal;
  pipeline::LogEstimator& estimator;
  std::chrono::steady_clock::time_point last_growth;
  std::size_t last_size = 0;

  /// The window of length t from --calib-start-s; nullopt where the log ends before it.
  std::optional<logs::StreamWindow> window(double t) {
    for (;;) {
      try {
        return estimator.read_window(o.calib_start_s, t);
      } catch (const DataError& e) {
        if (!o.follow || std::chrono::steady_clock::now() - last_growth >
                             std::chrono::duration<double>(o.idle_s)) {
          spdlog::info("{}: no window of {:g} s ({}): the watch ends at {:g} s", cal->source, t,
                       e.what(), t - o.every_s);
          return std::nullopt;
        }
      }
      std::this_thread::sleep_for(std::chrono::duration<double>(o.poll_s));
      if (auto again = reread(o, lo); again && again->size() != last_size) {
        last_size = again->size();
        last_growth = std::chrono::steady_clock::now();
        cal = std::move(again);
        estimator.set_log(*cal);
      }
    }
  }
};

}  // namespace

int main(int argc, char** argv) {
  ConfigBinder cfg(
      "dvl_watch: the DVL's estimate and sigmas as a log's data arrive, and when "
      "each term reaches its target");
  Options o;
  bind(cfg, o);
  return run_tool(cfg, argc, argv, [&] {
    cfg.apply();
    check_options(o);
    const pipeline::TermTargets targets = pipeline::parse_targets(o.targets, "--targets");
    pipeline::LogEstimatorOptions eo = o.estimator.options(cfg);
    eo.rate_hz = o.rate_hz;
    eo.max_gap_s = o.max_gap_s;
    const logs::LogOptions lo = o.log.options();
    const auto began = std::chrono::steady_clock::now();
    std::optional<logs::VehicleLog> cal = first_read(o, lo, began);
    pipeline::LogEstimator estimator(*cal, eo);
    pipeline::WatchOptions wo;
    wo.start_s = o.calib_start_s, wo.first_s = o.first_s, wo.every_s = o.every_s;
    wo.max_s = o.max_s, wo.stop_when_complete = o.stop_when_complete;
    spdlog::info("{}: watching from {:g} s, a report every {:g} s of data; targets {}", cal->source,
                 o.calib_start_s, o.every_s, o.targets);
    Follower follower{o, lo, cal, estimator, began, cal->size()};
    const auto run = pipeline::watch_log(
        estimator, wo, targets,
        [&](double t) {
          auto win = follower.window(t);
          if (win && o.pace > 0)  // the data of t seconds is there t / pace seconds after the start
            std::this_thread::sleep_until(began +
                                          std::chrono::duration_cast<std::chrono::nanoseconds>(
                                              std::chrono::duration<double>(t / o.pace)));
          return win;
        },
        [](const nlohmann::ordered_json& report, const std::vector<pipeline::WatchEvent>& events) {
          for (const auto& e : events) spdlog::info("{}", e.text);
          std::printf("%s\n", report.dump().c_str());
          std::fflush(stdout);
        });
    const auto& reports = run.reports;
    if (reports.empty())
      throw DataError(cal->source, 0, 0,
                      fmt::format("expected a window of at least {:g} s from {:g} s, the log holds "
                                  "none",
                                  run.first_s, o.calib_start_s));
    for (std::size_t j = 0; j < targets.targets.size(); ++j)
      if (!run.tracker.first_met_s()[j])
        spdlog::info(
            "{}: not reached within the log ({:g} s)",
            pipeline::watch_term_names()[static_cast<std::size_t>(targets.targets[j].first)],
            reports.back()["t_s"].get<double>());
    if (!o.out.empty()) {
      OutputSet outputs;
      outputs.add(std::filesystem::path(o.out) / "watch.jsonl", [&](std::ostream& f) {
        for (const auto& r : reports) f << r.dump() << "\n";
      });
      auto summary = run.summary(estimator, wo);
      summary["protocol"] = kProtocol;
      outputs.add(std::filesystem::path(o.out) / "watch.json",
                  [&](std::ostream& f) { f << summary.dump(1) << "\n"; });
      outputs.commit();
      spdlog::info("wrote {}/watch.json and watch.jsonl ({} reports)", o.out, reports.size());
    }
  });
}
