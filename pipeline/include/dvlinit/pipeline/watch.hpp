#pragma once
/// The estimate as the data arrives (dvl_watch): each term's value and sigma read from an estimate
/// in the units an operator sets targets in, the targets ("yaw=0.1,pitch=0.1,roll=0.5,k_x=0.1"),
/// and the events of a run of estimates over a growing window: a term reaching its target, one
/// falling back above it, and the calibration complete when every target is met at once.
/// Units: roll, pitch, yaw [deg]; k_x, k_y, k_z [%]; b_x, b_y, b_z [mm/s]; dt [s]; l_x, l_y, l_z
/// [m].
#include <array>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/pipeline/correction.hpp"

namespace dvlinit::pipeline {

/// The 13 terms' names (x13's order, the Euler angles for theta) and their units.
const std::array<const char*, kTerms13>& watch_term_names();
const std::array<const char*, kTerms13>& watch_term_units();

/// One estimate's terms in those units. sigma: sigma (a), this log's installation, where the
/// estimate gives it (the installation posterior's this_log: what a filter started on this log
/// needs, and what more data shrinks), else its own; NaN for a term it does not estimate.
struct TermReading {
  Vec13 value = Vec13::Zero(), sigma = Vec13::Zero();
  bool this_log = false;  ///< sigma is sigma (a)
};
TermReading read_terms(const Correction& shown);
/// The terms by name: {value, sigma} each (with_values), or the sigma alone; null where not a
/// number (PROTOCOL section 6: watch.jsonl's terms, plan.json's sigmas).
nlohmann::ordered_json terms_json(const TermReading& r, bool with_values);

/// Target sigmas by term index (units above).
struct TermTargets {
  std::vector<std::pair<int, double>> targets;
};
/// "name=sigma,name=sigma" (the names of watch_term_names); ConfigError naming `flag`, the entry
/// and the accepted names otherwise. The default of dvl_watch:
/// "yaw=0.1,pitch=0.1,roll=0.5,k_x=0.1".
TermTargets parse_targets(const std::string& text, const std::string& flag);

struct WatchEvent {
  double t_s = 0.0;  ///< window length at the event [s]
  std::string term;  ///< a term's name, or "complete"
  std::string kind;  ///< "reached", "lost" (above its target again), "complete"
  double sigma = 0.0, target = 0.0;
  std::string text;  ///< "yaw reached 0.1 deg at 41 s (sigma 0.098 deg)"
};

/// Follows the readings of a growing window and says when each target is met.
class TargetTracker {
 public:
  explicit TargetTracker(TermTargets targets);
  /// The events the reading at window length t_s brings.
  std::vector<WatchEvent> update(double t_s, const TermReading& reading);
  bool complete() const;
  /// Per target, the first window length at which it was met (nullopt: not yet).
  const std::vector<std::optional<double>>& first_met_s() const { return first_; }
  const TermTargets& targets() const { return targets_; }

 private:
  TermTargets targets_;
  std::vector<std::optional<double>> first_;
  std::vector<bool> met_;
  bool complete_ = false;
};

}  // namespace dvlinit::pipeline
