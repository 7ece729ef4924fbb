#include "dvlinit/pipeline/benchmark.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <set>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/seed.hpp"
#include "dvlinit/pipeline/metrics.hpp"

namespace dvlinit::pipeline {

namespace {
constexpr const char* kOracle = "oracle";
constexpr const char* kHindsight = "hindsight";
constexpr const char* kInstall = "+install";

/// "full+install" -> "full"; "full" -> "full".
std::string base_method(const std::string& m, bool* with_install) {
  const std::size_t n = std::char_traits<char>::length(kInstall);
  *with_install = m.size() > n && m.compare(m.size() - n, n, kInstall) == 0;
  return *with_install ? m.substr(0, m.size() - n) : m;
}
}  // namespace

bool BenchmarkOptions::is_valid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(window_s > 0)) return fail("window_s: expected a positive length in seconds");
  if (!(calib_start_s >= 0)) return fail("calib_start_s: expected a non-negative start in seconds");
  if (repeats < 1) return fail("repeats: expected at least 1");
  if (eval_ids.empty()) return fail("eval: expected at least one evaluation trajectory");
  if (methods.empty()) return fail("methods: expected at least one method");
  std::set<int> seen;
  for (int id : eval_ids)
    if (!seen.insert(id).second) return fail("eval: trajectory " + std::to_string(id) + " is listed twice");
  return true;
}

std::uint64_t repeat_seed(std::uint64_t run_seed, int repeat) {
  return splitmix64(run_seed + kSplitMixGamma * static_cast<std::uint64_t>(repeat));
}

std::pair<std::size_t, std::size_t> window_samples(const std::string& source, std::size_t samples,
                                                   double rate_hz, double start_s, double window_s) {
  const auto start = static_cast<std::size_t>(std::llround(start_s * rate_hz));
  const auto count = static_cast<std::size_t>(std::llround(window_s * rate_hz));
  if (count < 3 || start + count > samples) {
    char span[128];  // "25 s from 0 s at 0.9975 Hz", not std::to_string's "25.000000"
    std::snprintf(span, sizeof span, "%g s from %g s at %g Hz", window_s, start_s, rate_hz);
    throw DataError(source, 0, 0,
                    "calibration window: expected " + std::to_string(count) + " samples from sample " +
                        std::to_string(start) + " (" + span + ", at least 3), the trajectory has " +
                        std::to_string(samples));
  }
  return {start, count};
}

std::pair<std::size_t, std::size_t> window_samples(const Trajectory& traj, double start_s,
                                                   double window_s) {
  return window_samples(traj.source, traj.size(), traj.rate_hz, start_s, window_s);
}

Benchmark::Benchmark(const StatedPriors& priors) {
  estimators_["baseline"] = [floor = priors.floor](const Series3& r, const Series3& d) {
    return baseline_correction(r, d, floor);
  };
  estimators_["physics"] = [priors](const Series3& r, const Series3& d) {
    return physics_correction(r, d, priors);
  };
}

void Benchmark::add_estimator(const std::string& name, Estimator estimator) {
  estimators_[name] = std::move(estimator);
}

std::vector<std::string> Benchmark::available() const {
  std::vector<std::string> names{kOracle, kHindsight};
  for (const auto& [name, _] : estimators_) names.push_back(name);
  return names;
}

std::pair<double, double> mean_std(const std::vector<double>& v) {
  if (v.empty()) return {NAN, NAN};
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  double ss = 0;
  for (double x : v) ss += (x - mean) * (x - mean);
  return {mean, v.size() > 1 ? std::sqrt(ss / (v.size() - 1)) : 0.0};
}

BenchmarkResult Benchmark::run(const BenchmarkOptions& opt, const std::vector<noise::Etc>& etcs,
                               const std::map<int, Trajectory>& trajectories) const {
  std::string why;
  if (!opt.is_valid(&why)) throw ConfigError("benchmark options: " + why);
  for (const auto& name : opt.methods) {
    bool inst = false;
    const std::string m = base_method(name, &inst);
    if (inst && !opt.install)
      throw ConfigError("methods: '" + name + "' needs installation terms (--install install.json)");
    if (inst && m == kHindsight) throw ConfigError("methods: 'hindsight+install' is not a row (hindsight fits its own terms)");
    if (m != kOracle && m != kHindsight && !estimators_.count(m) && !estimators_.count(name)) {
      std::string names;
      for (const auto& n : available()) names += (names.empty() ? "" : ", ") + n;
      throw ConfigError("methods: unknown method '" + name + "'; expected one of: " + names +
                        " (each but hindsight also as <name>+install)");
    }
  }
  auto get = [&](int id) -> const Trajectory& {
    const auto it = trajectories.find(id);
    if (it == trajectories.end())
      throw ConfigError("trajectory " + std::to_string(id) + " was not loaded");
    return it->second;
  };
  const Trajectory& calib = get(opt.calib_id);
  const auto [start, count] = window_samples(calib, opt.calib_start_s, opt.window_s);

  BenchmarkResult result;
  result.options = opt;
  result.window = static_cast<int>(count);
  result.rate_hz = calib.rate_hz;
  for (const auto& etc : etcs) {
    EtcResult er;
    er.etc = etc;
    const Mat3 T_true = etc.T_d_to_b();
    for (int r = 0; r < opt.repeats; ++r) {
      const std::uint64_t rs = repeat_seed(opt.seed, r);
      const noise::NoisedInputs cal = noise::apply_etc(
          calib, etc, noise::derive_seed(rs, etc.name, calib.id, noise::Role::calib), opt.base);
      const Series3 ref_w = cal.v_b_ref.middleRows(start, count);
      const Series3 dvl_w = cal.v_d_meas.middleRows(start, count);
      if (r == 0) er.calib_observability = observability(ref_w, dvl_w);
      // The install rows see the DVL shifted by the installation's time offset.
      Series3 dvl_shift_w;
      if (opt.install)
        dvl_shift_w = shift_series(cal.v_d_meas, calib.rate_hz, opt.install->dt_s).middleRows(start, count);
      std::map<std::string, Correction> fixed;  // corrections from the calibration window
      for (const auto& name : opt.methods) {
        bool inst = false;
        const std::string m = base_method(name, &inst);
        if (m == kOracle) fixed[name] = oracle_correction(etc);
        else if (m != kHindsight) {
          // An install row may have its own estimator (networks trained without the installation terms).
          const auto own = estimators_.find(name);
          const Estimator& est = own != estimators_.end() ? own->second : estimators_.at(m);
          fixed[name] = est(ref_w, inst ? dvl_shift_w : dvl_w);
        }
        if (m != kHindsight) fixed[name].method = name;
      }
      std::map<std::string, double> sum;
      std::map<std::string, Correction> hindsight_first;
      double hindsight_align = 0.0;
      Vec3 hindsight_euler = Vec3::Zero();
      for (int id : opt.eval_ids) {
        const Trajectory& ev = get(id);
        const noise::NoisedInputs noised = noise::apply_etc(
            ev, etc, noise::derive_seed(rs, etc.name, id, noise::Role::eval), opt.base);
        Series3 shifted, omega_b;
        if (opt.install) {
          shifted = shift_series(noised.v_d_meas, ev.rate_hz, opt.install->dt_s);
          omega_b = body_rates(ev);
        }
        for (const auto& m : opt.methods) {
          bool inst = false;
          const bool is_oracle = base_method(m, &inst) == kOracle;
          Correction corr = m == kHindsight ? hindsight_correction(ev.v_b_gt, noised.v_d_meas) : fixed.at(m);
          const Series3 v_hat =
              inst ? remove_lever_arm(corr.apply(shifted), omega_b, *opt.install,
                                      is_oracle ? ResidualRotation::undo : ResidualRotation::absorbed_by_method)
                   : corr.apply(noised.v_d_meas);
          const double e = vrmse(ev.v_b_gt, v_hat);
          if (r == 0 && id == opt.eval_ids.front()) {
            const Eigen::VectorXd err = (ev.v_b_gt - v_hat).rowwise().norm();
            er.error_series[m].assign(err.data(), err.data() + err.size());
            er.error_time_s = ev.time_s;
          }
          er.methods[m].per_traj[id].push_back(e);
          sum[m] += e;
          if (m == kHindsight) {
            if (!hindsight_first.count(m)) hindsight_first[m] = corr;
            hindsight_align += geodesic_angle_deg(*corr.T_d_to_b, T_true) / opt.eval_ids.size();
            hindsight_euler += euler_error_deg(matrix_to_euler_deg(*corr.T_d_to_b), etc.euler_deg).cwiseAbs() /
                               static_cast<double>(opt.eval_ids.size());
          }
        }
      }
      for (const auto& m : opt.methods) {
        MethodResult& mr = er.methods[m];
        mr.vrmse.push_back(sum[m] / opt.eval_ids.size());
        const Correction& corr = m == kHindsight ? hindsight_first.at(m) : fixed.at(m);
        mr.corrections.push_back(corr);
        if (m == kHindsight) {
          mr.align_err_deg.push_back(hindsight_align);
          mr.euler_err_deg.push_back(hindsight_euler);
        } else if (corr.T_d_to_b) {
          mr.align_err_deg.push_back(geodesic_angle_deg(*corr.T_d_to_b, T_true));
          mr.euler_err_deg.push_back(euler_error_deg(matrix_to_euler_deg(*corr.T_d_to_b), etc.euler_deg));
        }
      }
    }
    result.etcs.push_back(std::move(er));
  }
  return result;
}

}  // namespace dvlinit::pipeline
