/// PackConfig: its check, its JSON (the "config" attribute), and what it packs: the
/// trajectories, their ETC draws (one sampler) and the text that names them.
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/logs/log_trajectory.hpp"
#include "dvlinit/train/pack_writer.hpp"
#include "pack_sources.hpp"

namespace dvlinit::train {

namespace {

std::string join_ids(const std::vector<int>& ids) {
  std::string s;
  for (const int id : ids) s += (s.empty() ? "" : ",") + std::to_string(id);
  return s;
}

}  // namespace

namespace detail {

int draws_of(const PackConfig& cfg, int pack_id) {
  const bool fleet = pack_id > PackConfig::kFleetIdOffset && !cfg.fleet.empty();
  return fleet && cfg.fleet_draws_per_trajectory > 0 ? cfg.fleet_draws_per_trajectory
                                                     : cfg.draws_per_trajectory;
}

std::vector<SourceTrajectory> source_trajectories(const PackConfig& cfg) {
  std::vector<SourceTrajectory> out;
  for (const auto& dir : cfg.data_dirs)
    for (const int id : cfg.trajectories) out.push_back({dir, id, id});
  if (!cfg.fleet.empty()) {
    const std::vector<int> ids = cfg.fleet_trajectories.empty() ? logs::list_trajectories(cfg.fleet)
                                                                : cfg.fleet_trajectories;
    if (ids.empty())
      throw ConfigError("fleet: " + cfg.fleet +
                        " holds no TrajectoryN folder (expected dvl_simulate --fleet)");
    for (const int id : ids) out.push_back({cfg.fleet, id, PackConfig::kFleetIdOffset + id});
  }
  // A TrajectoryN folder keeps its number (log_trajectory.hpp); other logs come after the offset.
  int n = 0;
  for (const std::string& log : cfg.logs) {
    const int id = logs::trajectory_folder_id(log);
    out.push_back({"", 0, id > 0 ? id : PackConfig::kLogIdOffset + ++n, log});
  }
  return out;
}

std::string source_text(const PackConfig& cfg) {
  std::string source;
  if (!cfg.data_dirs.empty()) {
    source = "data: ";
    for (std::size_t i = 0; i < cfg.data_dirs.size(); ++i)
      source += (i ? ", " : "") + cfg.data_dirs[i];
    source += "; trajectories: " + join_ids(cfg.trajectories);
  }
  if (!cfg.fleet.empty())
    source += std::string(source.empty() ? "" : "; ") + "fleet: " + cfg.fleet + " (trajectory " +
              std::to_string(PackConfig::kFleetIdOffset) + " + vehicle)";
  if (!cfg.logs.empty()) {
    source += std::string(source.empty() ? "" : "; ") +
              "logs (trajectory N of a TrajectoryN folder, else " +
              std::to_string(PackConfig::kLogIdOffset) + " + i): ";
    for (std::size_t i = 0; i < cfg.logs.size(); ++i) source += (i ? ", " : "") + cfg.logs[i];
  }
  return source;
}

}  // namespace detail

Validity PackConfig::check() const {
  if (data_dirs.empty() && logs.empty() && fleet.empty())
    return InvalidValue{
        "data",
        "no data folder given (expected at least one), nor logs (in trajectories) nor a fleet"};
  for (const auto& d : data_dirs)
    if (d.empty()) return InvalidValue{"data", "an empty folder name"};
  for (const auto& l : logs)
    if (l.empty()) return InvalidValue{"logs", "an empty log name"};
  if (!std::isfinite(log_rate_hz) || log_rate_hz < 0.0)
    return InvalidValue{"log_rate_hz", "expected a rate >= 0 Hz (0: each log's own), got " +
                                           format_double(log_rate_hz)};
  if (!data_dirs.empty() && trajectories.empty()) return InvalidValue{"trajectories", "empty list"};
  std::set<int> seen;
  for (const int id : trajectories) {
    if (id < 1) return InvalidValue{"trajectories", "ids start at 1, got " + std::to_string(id)};
    if (!seen.insert(id).second)
      return InvalidValue{"trajectories", std::to_string(id) + " is listed twice"};
  }
  if (!is_pack_kind(kind))
    return InvalidValue{"kind", std::string("expected ") + kPackResAlign + " or " + kPackDCNet +
                                    ", got '" + kind + "'"};
  if (!noise::base_velocity_of(base))
    return InvalidValue{"base", noise::base_velocity_expected(base)};
  if (!std::isfinite(window_s) || window_s <= 0.0)
    return InvalidValue{"window_s",
                        "expected a positive number of seconds, got " + format_double(window_s)};
  if (!std::isfinite(stride_s) || stride_s <= 0.0)
    return InvalidValue{"stride_s",
                        "expected a positive number of seconds, got " + format_double(stride_s)};
  if (draws_per_trajectory < 1)
    return InvalidValue{"draws_per_trajectory",
                        "expected >= 1, got " + std::to_string(draws_per_trajectory)};
  if (fleet_draws_per_trajectory < 0)
    return InvalidValue{"fleet_draws_per_trajectory",
                        "expected >= 0 (0: draws_per_trajectory), got " +
                            std::to_string(fleet_draws_per_trajectory)};
  for (const int id : fleet_trajectories)
    if (id < 1 || id >= kFleetIdOffset)
      return InvalidValue{"fleet_trajectories", "expected vehicle ids in [1, " +
                                                    std::to_string(kFleetIdOffset - 1) + "], got " +
                                                    std::to_string(id)};
  if (!fleet_trajectories.empty() && fleet.empty())
    return InvalidValue{"fleet_trajectories", "given without a fleet folder (fleet)"};
  if (seed < 0)
    return InvalidValue{"seed", "expected an integer >= 0, got " + std::to_string(seed)};
  if (!std::isfinite(align_perturb_deg) || align_perturb_deg < 0.0)
    return InvalidValue{"align_perturb_deg",
                        "expected a finite STD >= 0 deg, got " + format_double(align_perturb_deg)};
  if (Validity r = ranges.check()) return r;
  if (!allow_eval_trajectories && !data_dirs.empty()) {
    std::vector<int> bad;
    for (const int id : trajectories)
      if (std::find(forbid_ids.begin(), forbid_ids.end(), id) != forbid_ids.end())
        bad.push_back(id);
    if (!bad.empty())
      return InvalidValue{
          "trajectories",
          join_ids(bad) + (bad.size() == 1 ? " is" : " are") +
              " in the calibration/evaluation split (forbidden: " + join_ids(forbid_ids) +
              "); training on them leaks the evaluation. Pass --allow-eval-trajectories "
              "to pack them anyway"};
  }
  return std::nullopt;
}

std::string config_json(const PackConfig& cfg) {
  nlohmann::json j;
  j["data"] = cfg.data_dirs;
  j["trajectories"] = cfg.trajectories;
  j["kind"] = cfg.kind;
  j["window_s"] = cfg.window_s;
  j["stride_s"] = cfg.stride_s;
  j["draws_per_trajectory"] = cfg.draws_per_trajectory;
  j["stagger"] = cfg.stagger;
  j["etc_ranges"] = {
      {"euler_deg", cfg.ranges.euler_deg}, {"scale_pct", cfg.ranges.scale_pct},
      {"bias_beam", cfg.ranges.bias_beam}, {"dvl_std", cfg.ranges.dvl_std},
      {"gnss_std", cfg.ranges.gnss_std},   {"exclusion_deg", cfg.ranges.exclusion_deg}};
  j["exclude_etcs"] = cfg.exclude_etcs;
  j["seed"] = cfg.seed;
  j["base"] = cfg.base;
  j["debias_recorded_dvl"] = cfg.debias_recorded_dvl;
  j["install"] = cfg.install;
  j["fleet"] = cfg.fleet;
  j["fleet_trajectories"] = cfg.fleet_trajectories;
  j["fleet_draws_per_trajectory"] = cfg.fleet_draws_per_trajectory;
  j["logs"] = cfg.logs;
  j["log_rate_hz"] = cfg.log_rate_hz;
  j["align_perturb_deg"] = cfg.align_perturb_deg;
  j["forbid_ids"] = cfg.forbid_ids;
  j["allow_eval_trajectories"] = cfg.allow_eval_trajectories;
  return j.dump();
}

std::vector<noise::Etc> pack_draws(const PackConfig& cfg, std::size_t* rejected) {
  std::vector<noise::Etc> excluded;
  if (!cfg.exclude_etcs.empty()) excluded = noise::load_etc_table(cfg.exclude_etcs);
  noise::EtcSampler sampler(cfg.ranges, excluded, static_cast<std::uint64_t>(cfg.seed));
  std::vector<noise::Etc> draws;
  for (const detail::SourceTrajectory& t : detail::source_trajectories(cfg))
    for (int j = 0; j < detail::draws_of(cfg, t.pack_id); ++j)
      draws.push_back(
          sampler.draw("train" + std::to_string(t.pack_id) + "_" + std::to_string(draws.size())));
  if (rejected) *rejected = sampler.rejected();
  return draws;
}

}  // namespace dvlinit::train
