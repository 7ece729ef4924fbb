#include "dvlinit/pipeline/watch.hpp"

#include <spdlog/fmt/fmt.h>

#include <cmath>
#include <sstream>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/geometry.hpp"

namespace dvlinit::pipeline {

const std::array<const char*, kTerms13>& watch_term_names() {
  static const std::array<const char*, kTerms13> n{
      "roll", "pitch", "yaw", "k_x", "k_y", "k_z", "b_x", "b_y", "b_z", "dt", "l_x", "l_y", "l_z"};
  return n;
}

const std::array<const char*, kTerms13>& watch_term_units() {
  static const std::array<const char*, kTerms13> u{"deg",  "deg",  "deg", "%", "%", "%", "mm/s",
                                                   "mm/s", "mm/s", "s",   "m", "m", "m"};
  return u;
}

TermReading read_terms(const Correction& shown) {
  TermReading r;
  const double nan = std::nan("");
  // Sigma (a) where the estimate has it: a correction of this log's terms with their covariance.
  const Correction c = this_log_correction(shown);
  const Mat13 cov = c.full_covariance();
  r.this_log = shown.this_log.has_value();
  const Vec3 e = c.euler_deg(), es = c.euler_sigma_deg(), ks = c.k_sigma(), bs = c.b_sigma();
  for (int i = 0; i < 3; ++i) {
    r.value[i] = e[i];
    r.sigma[i] = c.has_covariance ? es[i] : nan;
    r.value[3 + i] = 100 * c.k[i];
    r.sigma[3 + i] = c.has_covariance && c.estimates_k ? 100 * ks[i] : nan;
    r.value[6 + i] = 1000 * c.b[i];
    r.sigma[6 + i] = c.has_covariance && c.estimates_b ? 1000 * bs[i] : nan;
    r.value[10 + i] = c.lever_arm_m[i];
    r.sigma[10 + i] = c.estimates_install ? std::sqrt(std::max(0.0, cov(10 + i, 10 + i))) : nan;
  }
  r.value[9] = c.dt_s;
  r.sigma[9] = c.estimates_install ? std::sqrt(std::max(0.0, cov(9, 9))) : nan;
  return r;
}

nlohmann::ordered_json terms_json(const TermReading& r, bool with_values) {
  auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nullptr; };
  nlohmann::ordered_json j;
  for (int i = 0; i < kTerms13; ++i) {
    const auto n = watch_term_names()[static_cast<std::size_t>(i)];
    j[n] = with_values ? nlohmann::ordered_json{{"value", number(r.value[i])},
                                                {"sigma", number(r.sigma[i])}}
                       : nlohmann::ordered_json(number(r.sigma[i]));
  }
  return j;
}

TermTargets parse_targets(const std::string& text, const std::string& flag) {
  TermTargets t;
  const auto& names = watch_term_names();
  std::string accepted;
  for (const char* n : names) accepted += (accepted.empty() ? "" : ", ") + std::string(n);
  std::stringstream in(text);
  std::string entry;
  while (std::getline(in, entry, ',')) {
    if (entry.empty()) continue;
    const auto eq = entry.find('=');
    const std::string name = entry.substr(0, eq);
    int index = -1;
    for (int i = 0; i < kTerms13; ++i)
      if (name == names[static_cast<std::size_t>(i)]) index = i;
    double sigma = 0.0;
    bool ok = eq != std::string::npos && index >= 0;
    if (ok) {
      try {
        std::size_t used = 0;
        sigma = std::stod(entry.substr(eq + 1), &used);
        ok = used == entry.size() - eq - 1 && sigma > 0 && std::isfinite(sigma);
      } catch (const std::exception&) {
        ok = false;
      }
    }
    if (!ok)
      throw ConfigError(flag + ": '" + entry +
                        "': expected NAME=SIGMA with SIGMA > 0 (deg for roll, pitch, yaw; % for k; "
                        "mm/s for b; s for dt; m for the lever arm) and NAME one of " +
                        accepted);
    t.targets.emplace_back(index, sigma);
  }
  if (t.targets.empty()) throw ConfigError(flag + ": expected at least one NAME=SIGMA");
  return t;
}

TargetTracker::TargetTracker(TermTargets targets)
    : targets_(std::move(targets)),
      first_(targets_.targets.size()),
      met_(targets_.targets.size(), false) {}

std::vector<WatchEvent> TargetTracker::update(double t_s, const TermReading& reading) {
  std::vector<WatchEvent> events;
  bool all = true;
  for (std::size_t j = 0; j < targets_.targets.size(); ++j) {
    const auto [i, target] = targets_.targets[j];
    const double s = reading.sigma[i];
    const bool met = std::isfinite(s) && s <= target;
    const std::string name = watch_term_names()[static_cast<std::size_t>(i)];
    const std::string unit = watch_term_units()[static_cast<std::size_t>(i)];
    if (met && !met_[j]) {
      if (!first_[j]) first_[j] = t_s;
      events.push_back({t_s, name, "reached", s, target,
                        fmt::format("{} reached {:g} {} at {:g} s (sigma {:.4g} {})", name, target,
                                    unit, t_s, s, unit)});
    } else if (!met && met_[j]) {
      events.push_back({t_s, name, "lost", s, target,
                        fmt::format("{} above its target {:g} {} again at {:g} s (sigma {:.4g} {})",
                                    name, target, unit, t_s, s, unit)});
    }
    met_[j] = met;
    all = all && met;
  }
  if (all && !complete_)
    events.push_back({t_s, "complete", "complete", 0.0, 0.0,
                      fmt::format("calibration complete at {:g} s: every target met", t_s)});
  complete_ = complete_ || all;
  return events;
}

bool TargetTracker::complete() const { return complete_; }

}  // namespace dvlinit::pipeline
