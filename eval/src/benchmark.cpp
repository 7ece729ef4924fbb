#include "dvlinit/eval/benchmark.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <numeric>
#include <set>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/seed.hpp"
#include "dvlinit/eval/metrics.hpp"
#include "dvlinit/logs/streams.hpp"

namespace dvlinit::eval {

using namespace pipeline;  // the estimator's types, which this room judges

namespace {
constexpr const char* kOracle = "oracle";
constexpr const char* kHindsight = "hindsight";
}  // namespace

Validity BenchmarkOptions::check() const {
  if (!(window_s > 0)) return InvalidValue{"window_s", "expected a positive length in seconds"};
  if (!(calib_start_s >= 0))
    return InvalidValue{"calib_start_s", "expected a non-negative start in seconds"};
  if (repeats < 1) return InvalidValue{"repeats", "expected at least 1"};
  if (eval_ids.empty()) return InvalidValue{"eval", "expected at least one evaluation trajectory"};
  if (methods.empty()) return InvalidValue{"methods", "expected at least one method"};
  std::set<int> seen;
  for (int id : eval_ids)
    if (!seen.insert(id).second)
      return InvalidValue{"eval", "trajectory " + std::to_string(id) + " is listed twice"};
  return std::nullopt;
}

Benchmark::Benchmark(const SensorProfile& profile, bool install) : profile_(profile) {
  for (auto& m : model_free_methods(profile, install)) add(std::move(m));
}

void Benchmark::add(MethodPtr method) { methods_[method->name()] = std::move(method); }

std::vector<std::string> Benchmark::available() const {
  std::vector<std::string> names{kOracle, kHindsight};
  for (const auto& [name, _] : methods_) names.push_back(name);
  return names;
}

MethodPtr Benchmark::method(const std::string& name) const {
  const auto it = methods_.find(name);
  return it == methods_.end() ? nullptr : it->second;
}

int Benchmark::min_window(const std::string& row) const {
  const auto it = methods_.find(row);
  return it == methods_.end() ? 3 : it->second->min_window();
}

std::pair<double, double> mean_std(const std::vector<double>& all) {
  std::vector<double> v;
  std::copy_if(all.begin(), all.end(), std::back_inserter(v),
               [](double x) { return !std::isnan(x); });
  if (v.empty()) return {NAN, NAN};
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  double ss = 0;
  for (double x : v) ss += (x - mean) * (x - mean);
  return {mean, v.size() > 1 ? std::sqrt(ss / (v.size() - 1)) : 0.0};
}

namespace {

/// One row of a run: a method of the window, or the oracle / hindsight.
struct Row {
  std::string name;
  MethodPtr method;  ///< null for oracle and hindsight
  bool oracle = false, hindsight = false;
};

/// The rows asked for, each resolved to a method (with --install FILE, decorated with its terms);
/// ConfigError naming a bad name.
std::vector<Row> resolve_rows(const BenchmarkOptions& opt,
                              const std::map<std::string, MethodPtr>& methods,
                              const std::vector<std::string>& available) {
  std::vector<Row> rows;
  for (const auto& name : opt.methods) {
    const std::string suffix = "+install";
    if (name.size() > suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      throw ConfigError("methods: '" + name +
                        "': rows take no +install any more; every row follows --install (auto by "
                        "default, none for the seed's protocol, or an install.json)");
    Row row;
    row.name = name;
    row.oracle = name == kOracle;
    row.hindsight = name == kHindsight;
    if (!row.oracle && !row.hindsight) {
      const auto it = methods.find(name);
      if (it == methods.end()) {
        std::string names;
        for (const auto& n : available) names += (names.empty() ? "" : ", ") + n;
        throw ConfigError("methods: unknown method '" + name + "'; expected one of: " + names);
      }
      row.method = opt.install ? with_install(name, it->second, *opt.install) : it->second;
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

/// The run's fixed inputs, shared by its parts.
struct RunContext {
  const BenchmarkOptions& opt;
  const std::vector<Row>& rows;
  const std::map<int, Trajectory>& trajs;
  const SensorProfile& profile;
  std::size_t start = 0, count = 0;
  /// --install auto: the terms of one log, the row's correction applied to its DVL.
  AutoInstall auto_install(const Trajectory& t, const Correction& corr,
                           const noise::NoisedInputs& in, const Series3& omega_b) const {
    return estimate_install_auto(corr.apply(in.v_d_meas), in.v_b_ref, &omega_b, t.rate_hz,
                                 t.time_s.front(), profile.installation, opt.install_auto_options,
                                 t.source);
  }
  const Trajectory& get(int id) const {
    const auto it = trajs.find(id);
    if (it == trajs.end())
      throw ConfigError("trajectory " + std::to_string(id) + " was not loaded");
    return it->second;
  }
};

/// The record of what an installation posterior found on the calibration window, as --install
/// auto reports a log's terms (its own and applied: the posterior's, with their sigmas).
AutoInstall posterior_install(const Correction& c, const std::string& log) {
  AutoInstall a;
  a.log = log;
  a.estimate = install_terms_of(c);
  a.applied = a.estimate;
  a.dt_source = {"posterior"};
  a.lever_source = {"posterior", "posterior", "posterior"};
  const Vec13 ratio = c.prior_ratio.value_or(Vec13::Ones());
  a.dt_ratio = {ratio[9]};
  a.lever_ratio = ratio.tail<3>();
  a.has_body_rates = c.estimates_install;
  return a;
}

/// Each row's estimate from the calibration window of one repeat (hindsight: none).
std::map<std::string, Correction> calibration_estimates(const RunContext& ctx,
                                                        const noise::Etc& etc, std::uint64_t rs,
                                                        EtcResult& er, bool first_repeat) {
  const Trajectory& calib = ctx.get(ctx.opt.calib_id);
  const noise::NoisedInputs cal = noise::apply_etc(
      calib, etc, noise::derive_seed(rs, etc.name, calib.id, noise::Role::calib), ctx.opt.base);
  const bool installed = ctx.opt.install_auto || ctx.opt.install;
  Series3 omega_b;
  if (installed) omega_b = body_rates(calib);
  const CalibrationData data{cal.v_b_ref, cal.v_d_meas,  ctx.start,
                             ctx.count,   calib.rate_hz, installed ? &omega_b : nullptr};
  if (first_repeat) er.calib_observability = observability(data.ref_window(), data.dvl_window());
  std::map<std::string, Correction> fixed;
  for (const Row& row : ctx.rows) {
    if (row.hindsight) continue;
    fixed[row.name] = row.oracle ? oracle_correction(etc) : row.method->estimate(data);
    if (ctx.opt.install_auto && !row.oracle && !fixed[row.name].estimates_install) {
      // A method that models no installation: the calibration log's own terms, then the window
      // again on its shifted DVL.
      AutoInstall a = ctx.auto_install(calib, fixed[row.name], cal, omega_b);
      const Series3 shifted =
          shift_series(cal.v_d_meas, calib.rate_hz, a.applied, calib.time_s.front());
      fixed[row.name] = row.method->estimate(
          CalibrationData{cal.v_b_ref, shifted, ctx.start, ctx.count, calib.rate_hz, &omega_b});
      er.methods[row.name].install_calib.push_back(std::move(a));
    } else if (ctx.opt.install_auto && !row.oracle) {
      er.methods[row.name].install_calib.push_back(
          posterior_install(fixed[row.name], calib.source));
    }
    fixed[row.name].method = row.name;
  }
  return fixed;
}

/// Per row, the running sums of one repeat over the evaluation trajectories.
struct RepeatSums {
  std::map<std::string, double> vrmse;
  std::optional<Correction> hindsight_first;
  double hindsight_align = 0.0;
  Vec3 hindsight_euler = Vec3::Zero();
};

/// Every row applied to one evaluation trajectory of one repeat.
void evaluate_trajectory(const RunContext& ctx, const noise::Etc& etc, std::uint64_t rs, int id,
                         const std::map<std::string, Correction>& fixed, EtcResult& er,
                         RepeatSums& sums, bool first_repeat) {
  const Trajectory& ev = ctx.get(id);
  const noise::NoisedInputs noised = noise::apply_etc(
      ev, etc, noise::derive_seed(rs, etc.name, id, noise::Role::eval), ctx.opt.base);
  Series3 omega_b;
  if (ctx.opt.install || ctx.opt.install_auto) omega_b = body_rates(ev);
  const double n_eval = static_cast<double>(ctx.opt.eval_ids.size());
  for (const Row& row : ctx.rows) {
    const Correction corr =
        row.hindsight ? hindsight_correction(ev.v_b_gt, noised.v_d_meas) : fixed.at(row.name);
    const InstallTerms* terms = ctx.opt.install && !row.hindsight ? &*ctx.opt.install : nullptr;
    std::optional<AutoInstall> own;
    if (ctx.opt.install_auto && !row.hindsight) {
      own = ctx.auto_install(ev, corr, noised, omega_b);
      terms = &own->applied;
    }
    const Series3 v_hat =
        apply_estimate(corr, noised.v_d_meas, ev.rate_hz, terms, &omega_b,
                       row.oracle ? ResidualRotation::undo : ResidualRotation::absorbed_by_method,
                       ev.time_s.front());
    if (own) er.methods[row.name].install_per_traj[id].push_back(std::move(*own));
    const double e = vrmse(ev.v_b_gt, v_hat);
    if (first_repeat && id == ctx.opt.eval_ids.front()) {
      const Eigen::VectorXd err = (ev.v_b_gt - v_hat).rowwise().norm();
      er.error_series[row.name].assign(err.data(), err.data() + err.size());
      er.error_time_s = ev.time_s;
    }
    er.methods[row.name].per_traj[id].push_back(e);
    sums.vrmse[row.name] += e;
    if (row.hindsight) {
      if (!sums.hindsight_first) sums.hindsight_first = corr;
      sums.hindsight_align += geodesic_angle_deg(*corr.T_d_to_b, etc.T_d_to_b()) / n_eval;
      sums.hindsight_euler +=
          euler_error_deg(matrix_to_euler_deg(*corr.T_d_to_b), etc.euler_deg).cwiseAbs() / n_eval;
    }
  }
}

/// A repeat's figures into the ETC's results.
void record_repeat(const RunContext& ctx, const noise::Etc& etc,
                   const std::map<std::string, Correction>& fixed, const RepeatSums& sums,
                   EtcResult& er) {
  for (const Row& row : ctx.rows) {
    MethodResult& mr = er.methods[row.name];
    mr.vrmse.push_back(sums.vrmse.at(row.name) / ctx.opt.eval_ids.size());
    const Correction& corr = row.hindsight ? *sums.hindsight_first : fixed.at(row.name);
    mr.corrections.push_back(corr);
    if (row.hindsight) {
      mr.align_err_deg.push_back(sums.hindsight_align);
      mr.euler_err_deg.push_back(sums.hindsight_euler);
    } else if (corr.T_d_to_b) {
      mr.align_err_deg.push_back(geodesic_angle_deg(*corr.T_d_to_b, etc.T_d_to_b()));
      mr.euler_err_deg.push_back(
          euler_error_deg(matrix_to_euler_deg(*corr.T_d_to_b), etc.euler_deg));
    } else if (corr.A.determinant() < 0) {  // a reflection (seed_baseline): no angle, kept as NaN
      mr.align_err_deg.push_back(NAN);
      mr.euler_err_deg.push_back(Vec3::Constant(NAN));
    }
  }
}

}  // namespace

BenchmarkResult Benchmark::run(const BenchmarkOptions& opt, const std::vector<noise::Etc>& etcs,
                               const std::map<int, Trajectory>& trajectories) const {
  if (const Validity bad = opt.check()) throw ConfigError("benchmark options: " + bad->message());
  const std::vector<Row> rows = resolve_rows(opt, methods_, available());
  RunContext ctx{opt, rows, trajectories, profile_};
  const Trajectory& calib = ctx.get(opt.calib_id);
  std::tie(ctx.start, ctx.count) = logs::window_samples(calib, opt.calib_start_s, opt.window_s);
  for (int id : opt.eval_ids) ctx.get(id);

  BenchmarkResult result;
  result.options = opt;
  result.window = static_cast<int>(ctx.count);
  result.rate_hz = calib.rate_hz;
  for (const auto& etc : etcs) {
    EtcResult er;
    er.etc = etc;
    for (int r = 0; r < opt.repeats; ++r) {
      const std::uint64_t rs = repeat_seed(opt.seed, r);
      const auto fixed = calibration_estimates(ctx, etc, rs, er, r == 0);
      RepeatSums sums;
      for (int id : opt.eval_ids) evaluate_trajectory(ctx, etc, rs, id, fixed, er, sums, r == 0);
      record_repeat(ctx, etc, fixed, sums, er);
    }
    result.etcs.push_back(std::move(er));
  }
  return result;
}

}  // namespace dvlinit::eval
