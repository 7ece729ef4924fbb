// dvl_plan: which manoeuvre next. From a log's calibration window (dvl_infer's estimate, sigma
// (a): this log's installation) and the vehicle it shows (speed, the current across its track,
// the residuals' noise), each candidate manoeuvre's predicted sigma per term and the time it
// takes to meet --targets, from the installation posterior's Fisher information
// (pipeline/plan.hpp), ranked by that time. Says which targets no candidate reaches. Prints the
// ranking; --out writes plan.json.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/core/data_dir.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/protocol.hpp"
#include "dvlinit/core/threads.hpp"
#include "dvlinit/logs/read.hpp"
#include "dvlinit/pipeline/initialize.hpp"
#include "dvlinit/pipeline/log_estimator.hpp"
#include "dvlinit/pipeline/plan.hpp"
#include "estimator_flags.hpp"

using namespace dvlinit;

namespace {

struct Options {
  std::string calib, out, targets = "yaw=0.1,pitch=0.1,roll=0.5,k_x=0.1",
                          manoeuvres = "straight:60,turn:90,turn:180,speed:0.5,depth:10,zigzag:20";
  double calib_start_s = 0.0, calib_window_s = 100.0, turn_rate_dps = 3.0, depth_rate_mps = 0.2,
         accel_mps2 = 0.1, current_along_mps = 0.0;
  EstimatorFlags estimator;  // method, install, sensor, mounting, networks, threads
  LogFlags log;
};

void bind(ConfigBinder& cfg, Options& o) {
  cfg.bind("calib", o.calib,
           "the log so far: TrajectoryN folder, trajectory id (with --data), CSV log with a "
           "reference, ROS 1 bag or ROS 2 log");
  cfg.bind("calib_start_s", o.calib_start_s, "start of the window, after the first DVL stamp [s]");
  cfg.bind("calib_window_s", o.calib_window_s, "length of the window so far [s]");
  cfg.bind("manoeuvres", o.manoeuvres,
           "candidates, KIND:AMOUNT comma-separated: straight (s), turn (deg), speed (m/s), "
           "depth (m, down positive), zigzag (deg of heading, 3 cycles)");
  cfg.bind("targets", o.targets, "target sigmas, NAME=SIGMA as dvl_watch's");
  cfg.bind("turn_rate_dps", o.turn_rate_dps, "the vehicle's turn rate [deg/s]");
  cfg.bind("depth_rate_mps", o.depth_rate_mps, "its vertical speed in a depth change [m/s]");
  cfg.bind("accel_mps2", o.accel_mps2, "its acceleration in a speed change [m/s^2]");
  cfg.bind("current_along_mps", o.current_along_mps,
           "the current along the track at the window's end [m/s] (a straight window cannot tell "
           "it from the speed; its part across the track is the window's own)");
  cfg.bind("out", o.out, "output folder: plan.json (none: the table only)");
  o.estimator.bind(cfg);
  bind_log_flags(cfg, o.log, "data folder for trajectory ids");
}

/// plan.json's ranking as a table, and what no candidate reaches.
void print_table(const nlohmann::ordered_json& j, const pipeline::TermTargets& targets) {
  const auto& names = pipeline::watch_term_names();
  auto text = [](const nlohmann::json& v) {
    return v.is_null() ? std::string("-") : fmt::format("{:.3g}", v.get<double>());
  };
  std::printf("%s: %g s from %g s; speed %.2f m/s, current across the track %.2f m/s\n",
              j["log"].get<std::string>().c_str(), j["window"]["window_s"].get<double>(),
              j["window"]["start_s"].get<double>(), j["vehicle"]["speed_mps"].get<double>(),
              j["vehicle"]["current_b_mps"][1].get<double>());
  std::string head = "| rank | manoeuvre | length [s] | all targets at [s] |";
  for (const auto& [i, t] : targets.targets)
    head += fmt::format(" {} ({:g} {}) |", names[static_cast<std::size_t>(i)], t,
                        pipeline::watch_term_units()[static_cast<std::size_t>(i)]);
  std::printf("%s\n| now | - | - | - |", head.c_str());
  for (const auto& [i, t] : targets.targets)
    std::printf(" %s |", text(j["now"][names[static_cast<std::size_t>(i)]]).c_str());
  std::printf("\n");
  int rank = 0;
  for (const auto& r : j["ranking"]) {
    std::printf("| %d | %s | %.0f | %s |", ++rank, r["text"].get<std::string>().c_str(),
                r["duration_s"].get<double>(),
                r["all_met_s"].is_null()
                    ? "not all"
                    : fmt::format("{:.0f}", r["all_met_s"].get<double>()).c_str());
    for (const auto& [i, t] : targets.targets) {
      const std::string n = names[static_cast<std::size_t>(i)];
      const auto& met = r["target_met_s"][n];
      std::printf(" %s%s |", text(r["sigma_after"][n]).c_str(),
                  met.is_null() ? "" : fmt::format(" (at {:.0f} s)", met.get<double>()).c_str());
    }
    std::printf("\n");
  }
  for (const auto& t : j["not_reached"]) std::printf("%s\n", t.get<std::string>().c_str());
}

}  // namespace

int main(int argc, char** argv) {
  ConfigBinder cfg(
      "dvl_plan: each candidate manoeuvre's predicted sigmas and time to target, "
      "from the calibration so far");
  Options o;
  bind(cfg, o);
  return run_tool(cfg, argc, argv, [&] {
    cfg.apply();
    if (o.calib.empty()) throw ConfigError("--calib: expected the log so far");
    if (!(o.turn_rate_dps > 0) || !(o.depth_rate_mps > 0) || !(o.accel_mps2 > 0))
      throw ConfigError("--turn-rate-dps, --depth-rate-mps, --accel-mps2: expected values > 0");
    const auto targets = pipeline::parse_targets(o.targets, "--targets");
    const auto candidates = pipeline::parse_manoeuvres(o.manoeuvres, "--manoeuvres");
    const pipeline::LogEstimatorOptions eo = o.estimator.options(cfg);
    const logs::VehicleLog cal = logs::read_log(o.calib, o.log.options());
    const pipeline::LogEstimator estimator(cal, eo);
    const auto fit = estimator.estimate(estimator.window(o.calib_start_s, o.calib_window_s),
                                        o.calib_start_s, o.calib_window_s);
    pipeline::PlanVehicle vehicle =
        pipeline::plan_vehicle(fit.window, fit.correction, o.current_along_mps, o.turn_rate_dps);
    vehicle.depth_rate_mps = o.depth_rate_mps;
    vehicle.accel_mps2 = o.accel_mps2;
    auto shown = [&](const pipeline::Correction& c) { return pipeline::as_logged(c, cal); };
    const auto plans =
        pipeline::plan_manoeuvres(fit.correction, vehicle, candidates, targets, shown);
    nlohmann::ordered_json j;
    j["protocol"] = kProtocol;
    j["log"] = cal.source;
    j["window"] = {{"start_s", o.calib_start_s}, {"window_s", o.calib_window_s}};
    j.update(
        pipeline::plan_json(vehicle, pipeline::read_terms(shown(fit.correction)), plans, targets));
    print_table(j, targets);
    if (!o.out.empty()) {
      OutputSet outputs;
      outputs.add(std::filesystem::path(o.out) / "plan.json",
                  [&](std::ostream& f) { f << j.dump(1) << "\n"; });
      outputs.commit();
      spdlog::info("wrote {}/plan.json", o.out);
    }
  });
}
