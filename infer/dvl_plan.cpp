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

std::string sigma_text(double s) { return std::isfinite(s) ? fmt::format("{:.3g}", s) : "-"; }

/// Fastest to every target first; then those meeting more targets, then the smaller sum of
/// log(sigma / target) over the targets missed.
void rank(std::vector<pipeline::PlanPrediction>& plans, const pipeline::TermTargets& targets) {
  auto score = [&](const pipeline::PlanPrediction& p) {
    double miss = 0;
    int met = 0;
    for (std::size_t j = 0; j < targets.targets.size(); ++j) {
      const auto [i, t] = targets.targets[j];
      if (p.target_met_s[j])
        ++met;
      else if (std::isfinite(p.after.sigma[i]))
        miss += std::log(p.after.sigma[i] / t);
    }
    return std::make_tuple(p.all_met_s.value_or(1e300), -met, miss);
  };
  std::stable_sort(plans.begin(), plans.end(),
                   [&](const auto& a, const auto& b) { return score(a) < score(b); });
}

/// The ranking printed as a table (and what no candidate reaches), and plan.json.
nlohmann::ordered_json report(const Options& o, const logs::VehicleLog& cal,
                              const pipeline::PlanVehicle& vehicle,
                              const pipeline::TermReading& now,
                              const std::vector<pipeline::PlanPrediction>& plans,
                              const pipeline::TermTargets& targets) {
  const auto& names = pipeline::watch_term_names();
  std::printf("%s: %g s from %g s; speed %.2f m/s, current across the track %.2f m/s\n",
              cal.source.c_str(), o.calib_window_s, o.calib_start_s, vehicle.speed_mps,
              vehicle.current_b.y());
  std::string head = "| rank | manoeuvre | length [s] | all targets at [s] |";
  for (const auto& [i, t] : targets.targets)
    head += fmt::format(" {} ({:g} {}) |", names[static_cast<std::size_t>(i)], t,
                        pipeline::watch_term_units()[static_cast<std::size_t>(i)]);
  std::printf("%s\n| now | - | - | - |", head.c_str());
  for (const auto& [i, t] : targets.targets) std::printf(" %s |", sigma_text(now.sigma[i]).c_str());
  std::printf("\n");
  nlohmann::ordered_json j;
  j["protocol"] = kProtocol;
  j["log"] = cal.source;
  j["window"] = {{"start_s", o.calib_start_s}, {"window_s", o.calib_window_s}};
  j["vehicle"] = {
      {"speed_mps", vehicle.speed_mps},
      {"current_b_mps", {vehicle.current_b.x(), vehicle.current_b.y()}},
      {"turn_rate_dps", vehicle.turn_rate_dps},
      {"residual_sd_mps",
       {vehicle.residual_sd_mps.x(), vehicle.residual_sd_mps.y(), vehicle.residual_sd_mps.z()}},
      {"residual_factor",
       {vehicle.residual_factor.x(), vehicle.residual_factor.y(), vehicle.residual_factor.z()}}};
  auto sigmas = [&](const pipeline::TermReading& r) {
    nlohmann::ordered_json s;
    for (int i = 0; i < pipeline::kTerms13; ++i)
      s[names[static_cast<std::size_t>(i)]] =
          std::isfinite(r.sigma[i]) ? nlohmann::json(r.sigma[i]) : nullptr;
    return s;
  };
  j["now"] = sigmas(now);
  for (std::size_t r = 0; r < plans.size(); ++r) {
    const auto& p = plans[r];
    std::printf("| %zu | %s | %.0f | %s |", r + 1, p.manoeuvre.text().c_str(), p.duration_s,
                p.all_met_s ? fmt::format("{:.0f}", *p.all_met_s).c_str() : "not all");
    nlohmann::ordered_json met;
    for (std::size_t k = 0; k < targets.targets.size(); ++k) {
      const auto [i, t] = targets.targets[k];
      std::printf(
          " %s%s |", sigma_text(p.after.sigma[i]).c_str(),
          p.target_met_s[k] ? fmt::format(" (at {:.0f} s)", *p.target_met_s[k]).c_str() : "");
      met[names[static_cast<std::size_t>(i)]] =
          p.target_met_s[k] ? nlohmann::json(*p.target_met_s[k]) : nullptr;
    }
    std::printf("\n");
    j["ranking"].push_back({{"manoeuvre", p.manoeuvre.kind},
                            {"amount", p.manoeuvre.amount},
                            {"text", p.manoeuvre.text()},
                            {"duration_s", p.duration_s},
                            {"all_met_s", p.all_met_s ? nlohmann::json(*p.all_met_s) : nullptr},
                            {"target_met_s", met},
                            {"sigma_after", sigmas(p.after)}});
  }
  // What no candidate reaches, plainly.
  j["not_reached"] = nlohmann::ordered_json::array();
  for (std::size_t k = 0; k < targets.targets.size(); ++k) {
    const auto [i, t] = targets.targets[k];
    double best = now.sigma[i];
    bool any = false;
    for (const auto& p : plans) {
      any = any || p.target_met_s[k].has_value();
      if (std::isfinite(p.after.sigma[i])) best = std::min(best, p.after.sigma[i]);
    }
    if (any) continue;
    const std::string name = names[static_cast<std::size_t>(i)];
    const std::string unit = pipeline::watch_term_units()[static_cast<std::size_t>(i)];
    const std::string text = fmt::format(
        "{}: no candidate manoeuvre of this vehicle reaches {:g} {}; the best leaves "
        "it at {} {} (now {} {})",
        name, t, unit, sigma_text(best), unit, sigma_text(now.sigma[i]), unit);
    std::printf("%s\n", text.c_str());
    j["not_reached"].push_back(text);
  }
  return j;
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
    std::vector<pipeline::PlanPrediction> plans;
    for (const auto& m : candidates)
      plans.push_back(pipeline::predict(fit.correction, vehicle, m, targets, shown));
    rank(plans, targets);
    const nlohmann::ordered_json j =
        report(o, cal, vehicle, pipeline::read_terms(shown(fit.correction)), plans, targets);
    if (!o.out.empty()) {
      OutputSet outputs;
      outputs.add(std::filesystem::path(o.out) / "plan.json",
                  [&](std::ostream& f) { f << j.dump(1) << "\n"; });
      outputs.commit();
      spdlog::info("wrote {}/plan.json", o.out);
    }
  });
}
