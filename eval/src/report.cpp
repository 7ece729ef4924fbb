#include "dvlinit/eval/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <sstream>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/json.hpp"
#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/protocol.hpp"
#include "dvlinit/eval/metrics.hpp"

namespace dvlinit::eval {

using namespace pipeline;  // the estimator's types, which this room judges

namespace {

std::string fmt(double v, int digits = 4) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

/// Per-repeat average over ETCs of a method (so that the average row has a STD over repeats).
std::vector<double> averaged_over_etcs(const BenchmarkResult& r, const std::string& m,
                                       std::vector<double> MethodResult::*field) {
  std::vector<double> out;
  if (r.etcs.empty()) return out;
  const std::size_t reps = (r.etcs.front().methods.at(m).*field).size();
  for (const auto& e : r.etcs)
    if ((e.methods.at(m).*field).size() != reps)
      throw std::logic_error("report: " + m + " has a different number of repeats per ETC");
  for (std::size_t k = 0; k < reps; ++k) {
    double s = 0;
    for (const auto& e : r.etcs) s += (e.methods.at(m).*field)[k];
    out.push_back(s / r.etcs.size());
  }
  return out;
}

bool has(const BenchmarkResult& r, const std::string& m) {
  for (const auto& x : r.options.methods)
    if (x == m) return true;
  return false;
}

double improvement(double baseline, double method) {
  return 100.0 * (baseline - method) / baseline;
}

using json = nlohmann::ordered_json;

/// One estimate against the truth: [euler (deg), k, b (m/s)] estimate, error, 1-sigma.
struct TermDraw {
  Vec9 estimate = Vec9::Zero(), error = Vec9::Zero(), sigma = Vec9::Zero();
  bool has_sigma = false;
  std::array<bool, 3> estimated{true, true, true};  ///< rotation, k, b blocks
};

TermDraw term_draw(const Correction& c, const noise::TrueTerms& t) {
  TermDraw d;
  d.estimate << c.euler_deg(), c.k, c.b;
  d.error << euler_error_deg(c.euler_deg(), t.euler_deg), c.k - t.k, c.b - t.b;
  d.sigma << c.euler_sigma_deg(), c.k_sigma(), c.b_sigma();
  d.has_sigma = c.has_covariance;
  d.estimated = {c.T_d_to_b.has_value(), c.estimates_k, c.estimates_b};
  return d;
}

json estimate_json(const Correction& c) {
  json e{{"euler_deg", vec_json(c.euler_deg())},
         {"euler_sigma_deg", nullptr},
         {"k", vec_json(c.k)},
         {"k_sigma", nullptr},
         {"b", vec_json(c.b)},
         {"b_sigma", nullptr}};
  if (!c.T_d_to_b) e["euler_deg"] = nullptr;  // no rotation (seed_baseline's reflections)
  if (c.A.determinant() < 0) e["reflection"] = true;
  if (c.has_covariance) {
    e["euler_sigma_deg"] = vec_json(c.euler_sigma_deg());
    e["k_sigma"] = vec_json(c.k_sigma());
    e["b_sigma"] = vec_json(c.b_sigma());
  }
  if (c.estimates_install) {  // the installation posterior's terms (PROTOCOL section 4c)
    e["dt_s"] = c.dt_s;
    e["dt_sigma_s"] = c.dt_sigma_s();
    e["lever_arm_m"] = vec_json(c.lever_arm_m);
    e["lever_arm_sigma_m"] = vec_json(c.lever_arm_sigma_m());
  }
  if (c.this_log) {  // sigma (a): this log's installation
    Correction a = Correction::from_terms(c.method, c.this_log->T_d_to_b, c.this_log->k,
                                          c.this_log->b, c.scale_axes);
    a.covariance = c.this_log->covariance.topLeftCorner<9, 9>();
    a.has_covariance = true;
    e["this_log"] = {{"euler_deg", vec_json(a.euler_deg())},
                     {"euler_sigma_deg", vec_json(a.euler_sigma_deg())},
                     {"k_sigma", vec_json(a.k_sigma())},
                     {"b_sigma", vec_json(a.b_sigma())}};
  }
  return e;
}

/// A term is covered when its error is within 2 sigma (with a rounding allowance, so that the
/// oracle's exact terms with sigma 0 count as covered).
bool covered(double error, double sigma) { return std::abs(error) <= 2.0 * sigma + 1e-9; }

/// Term errors and 2-sigma coverage over draws (PROTOCOL section 5): per term the mean absolute
/// error, the fraction covered, the median sigma; the fraction of draws with every estimated term
/// covered; the largest |k| and |b| estimated. Blocks a method does not estimate are null.
json term_summary(const std::vector<TermDraw>& draws) {
  json j;
  j["draws"] = draws.size();
  if (draws.empty()) return j;
  const char* blocks[3] = {"euler_deg", "k", "b"};
  json mae = json::object(), cov = json::object(), med = json::object();
  const bool sig =
      std::all_of(draws.begin(), draws.end(), [](const TermDraw& d) { return d.has_sigma; });
  std::size_t all_covered = 0;
  for (const TermDraw& d : draws) {
    bool ok = sig;
    for (int i = 0; i < 9; ++i)
      if (d.estimated[i / 3]) ok = ok && covered(d.error[i], d.sigma[i]);
    all_covered += ok;
  }
  double max_k = 0, max_b = 0;
  for (int blk = 0; blk < 3; ++blk) {
    if (!draws.front().estimated[blk]) {
      mae[blocks[blk]] = cov[blocks[blk]] = med[blocks[blk]] = nullptr;
      continue;
    }
    json m = json::array(), c = json::array(), s = json::array();
    for (int a = 0; a < 3; ++a) {
      const int i = 3 * blk + a;
      double e = 0, n_cov = 0;
      std::vector<double> sigmas;
      for (const TermDraw& d : draws) {
        e += std::abs(d.error[i]);
        n_cov += covered(d.error[i], d.sigma[i]);
        sigmas.push_back(d.sigma[i]);
        if (blk == 1) max_k = std::max(max_k, std::abs(d.estimate[i]));
        if (blk == 2) max_b = std::max(max_b, std::abs(d.estimate[i]));
      }
      m.push_back(e / draws.size());
      c.push_back(sig ? json(n_cov / draws.size()) : json(nullptr));
      s.push_back(sig ? json(median(sigmas)) : json(nullptr));
    }
    mae[blocks[blk]] = m;
    cov[blocks[blk]] = c;
    med[blocks[blk]] = s;
  }
  j["abs_err_mean"] = mae;
  j["coverage_2sigma"] = cov;
  j["median_sigma"] = med;
  j["all_terms_covered"] =
      sig ? json(static_cast<double>(all_covered) / draws.size()) : json(nullptr);
  j["max_abs_estimate"] = {{"k", draws.front().estimated[1] ? json(max_k) : json(nullptr)},
                           {"b", draws.front().estimated[2] ? json(max_b) : json(nullptr)}};
  return j;
}

/// The methods whose terms are judged: every row estimated from the calibration window.
bool judged(const std::string& m) { return m != "hindsight"; }

}  // namespace

const SeedFigures& seed_figures() {
  static const SeedFigures f{{{"ETC1", 0.2018},
                              {"ETC2", 0.5933},
                              {"ETC3", 0.9843},
                              {"ETC4", 0.5791},
                              {"ETC5", 0.5253},
                              {"average", 0.5768}},
                             {{"ETC1", 0.1687},
                              {"ETC2", 0.1866},
                              {"ETC3", 0.1623},
                              {"ETC4", 0.1831},
                              {"ETC5", 0.2008},
                              {"average", 0.1803}},
                             {{"ETC1", 0.1740},
                              {"ETC2", 0.1870},
                              {"ETC3", 0.1528},
                              {"ETC4", 0.1976},
                              {"ETC5", 0.2103},
                              {"average", 0.1843}}};
  return f;
}

namespace {

/// Mean |roll|, |pitch|, |yaw| error over the repeats that have angles [deg].
Vec3 mean_abs_euler_error(const MethodResult& mr) {
  Vec3 sum = Vec3::Zero();
  int n = 0;
  for (const auto& v : mr.euler_err_deg)
    if (v.allFinite()) sum += v.cwiseAbs(), ++n;
  return sum / std::max(1, n);
}

/// --install auto: the first repeat's terms of each log in full, the applied terms of every repeat.
json install_json(const MethodResult& mr) {
  json out{
      {"calibration", mr.install_calib.empty() ? json() : json(mr.install_calib.front().to_json())},
      {"logs", json::object()},
      {"applied_per_repeat", json::object()}};
  for (const auto& [id, v] : mr.install_per_traj) {
    out["logs"][std::to_string(id)] = v.front().to_json();
    json reps = json::array();
    for (const auto& a : v)
      reps.push_back({{"dt_s", a.applied.dt_s},
                      {"jumps", a.applied.jumps.size()},
                      {"lever_arm_m", vec_json(a.applied.lever_arm_m)}});
    out["applied_per_repeat"][std::to_string(id)] = reps;
  }
  return out;
}

/// --install auto: the terms of each log under the first ETC and repeat, per "+install" row.
std::string install_markdown(const BenchmarkResult& r) {
  if (r.etcs.empty()) return "";
  std::ostringstream md;
  const EtcResult& e = r.etcs.front();
  for (const auto& m : r.options.methods) {
    const MethodResult& mr = e.methods.at(m);
    if (mr.install_per_traj.empty()) continue;
    if (md.tellp() == 0)
      md << "\n## Installation of each log (--install auto; ETC " << e.etc.name << ", repeat 1)\n\n"
         << "Estimated on each log from its own manoeuvres, the row's correction applied; "
            "source: log (determined: posterior sigma below half the profile's), none or prior "
            "(not determined: the profile's value), refused (it made the log's fit worse). "
            "Sigmas are 1-sigma; ratio: posterior over prior sigma.\n\n"
         << "| row | log | dt [s] | ratio | source | jumps | lever arm [m] | ratio | source | "
            "RMS vs reference [m/s] |\n|---|---|---|---|---|---|---|---|---|---|\n";
    auto line = [&](const std::string& which, const pipeline::AutoInstall& a) {
      const auto& t = a.applied;
      std::string src = a.dt_source.front(), ratios = fmt(a.dt_ratio.front(), 3);
      std::string jumps = t.jumps.empty() ? "-" : "";
      for (const auto& j : t.jumps)
        jumps += (jumps.empty() ? "" : "; ") + fmt(j.dt_s, 3) + " from " + fmt(j.at_s, 1) + " s";
      md << "| " << m << " | " << which << " | " << fmt(t.dt_s, 3) << " ± " << fmt(t.dt_sigma_s, 3)
         << " | " << ratios << " | " << src << " | " << jumps << " | [" << fmt(t.lever_arm_m[0], 3)
         << ", " << fmt(t.lever_arm_m[1], 3) << ", " << fmt(t.lever_arm_m[2], 3) << "] ± ["
         << fmt(t.lever_arm_sigma_m[0], 3) << ", " << fmt(t.lever_arm_sigma_m[1], 3) << ", "
         << fmt(t.lever_arm_sigma_m[2], 3) << "] | " << fmt(a.lever_ratio[0], 2) << ", "
         << fmt(a.lever_ratio[1], 2) << ", " << fmt(a.lever_ratio[2], 2) << " | "
         << a.lever_source[0] << ", " << a.lever_source[1] << ", " << a.lever_source[2] << " | "
         << fmt(a.rms_before_mps) << " -> " << fmt(a.rms_after_mps) << " |\n";
    };
    if (!mr.install_calib.empty())
      line("calibration " + std::to_string(r.options.calib_id), mr.install_calib.front());
    for (const auto& [id, v] : mr.install_per_traj) line(std::to_string(id), v.front());
  }
  return md.str();
}

}  // namespace

nlohmann::ordered_json report_json(const BenchmarkResult& r) {
  const auto& o = r.options;
  std::map<std::string, std::vector<TermDraw>> all_draws;  // over ETCs and repeats, per method
  json j;
  j["protocol"] = kProtocol;
  j["window_s"] = o.window_s;
  j["window"] = r.window;
  j["calib_start_s"] = o.calib_start_s;
  j["rate_hz"] = r.rate_hz;
  j["repeats"] = o.repeats;
  j["seed"] = o.seed;
  j["calibration"] = json::array({o.calib_id});
  j["evaluation"] = o.eval_ids;
  j["methods"] = o.methods;
  j["base_velocity"] = noise::base_velocity_name(o.base);
  j["data"] = r.data_dir;
  j["etc_file"] = r.etc_file;
  j["etcs"] = json::array();
  for (const auto& e : r.etcs) {
    json je;
    je["name"] = e.etc.name;
    je["euler_deg"] = {e.etc.euler_deg[0], e.etc.euler_deg[1], e.etc.euler_deg[2]};
    const noise::TrueTerms truth = noise::true_terms(e.etc);
    je["true_terms"] = {{"euler_deg", vec_json(truth.euler_deg)},
                        {"k", vec_json(truth.k)},
                        {"b", vec_json(truth.b)}};
    je["calib_observability"] = {
        {"singular_values",
         {e.calib_observability.singular_values[0], e.calib_observability.singular_values[1],
          e.calib_observability.singular_values[2]}},
        {"ratio_21", e.calib_observability.ratio_21},
        {"rotation_observable", e.calib_observability.rotation_observable}};
    json jm = json::object();
    for (const auto& m : o.methods) {
      const MethodResult& mr = e.methods.at(m);
      const auto [mean, sd] = mean_std(mr.vrmse);
      json x;
      x["vrmse_mean"] = mean;
      x["vrmse_std"] = sd;
      x["vrmse_per_repeat"] = mr.vrmse;
      if (!mr.align_err_deg.empty()) {
        x["align_err_deg"] = mean_std(mr.align_err_deg).first;
        x["euler_abs_err_deg"] = vec_json(mean_abs_euler_error(mr));
      }
      json pt = json::object();
      for (const auto& [id, v] : mr.per_traj) pt[std::to_string(id)] = mean_std(v).first;
      x["per_trajectory"] = pt;
      const Correction& c0 = mr.corrections.front();
      x["first_estimate"] = {{"k", {c0.k[0], c0.k[1], c0.k[2]}},
                             {"b", {c0.b[0], c0.b[1], c0.b[2]}}};
      if (c0.T_d_to_b) {
        const Vec3 eu = matrix_to_euler_deg(*c0.T_d_to_b);
        x["first_estimate"]["euler_deg"] = {eu[0], eu[1], eu[2]};
      }
      if (judged(m)) {
        json est = json::array();
        std::vector<TermDraw> draws;
        for (const Correction& c : mr.corrections) {
          est.push_back(estimate_json(c));
          draws.push_back(term_draw(c, truth));
          all_draws[m].push_back(draws.back());
        }
        x["estimates"] = est;
        x["terms"] = term_summary(draws);
      }
      if (!mr.install_per_traj.empty()) x["install"] = install_json(mr);
      jm[m] = x;
    }
    je["methods"] = jm;
    j["etcs"].push_back(je);
  }
  json avg = json::object();
  for (const auto& m : o.methods) {
    const auto [mean, sd] = mean_std(averaged_over_etcs(r, m, &MethodResult::vrmse));
    json x{{"vrmse_mean", mean}, {"vrmse_std", sd}};
    if (!r.etcs.empty() && !r.etcs.front().methods.at(m).align_err_deg.empty())
      x["align_err_deg"] = mean_std(averaged_over_etcs(r, m, &MethodResult::align_err_deg)).first;
    if (judged(m)) x["terms"] = term_summary(all_draws[m]);
    avg[m] = x;
  }
  j["average"] = avg;
  if (has(r, "baseline") && has(r, "full")) {
    json imp;
    imp["average"] = improvement(avg["baseline"]["vrmse_mean"], avg["full"]["vrmse_mean"]);
    for (const auto& e : r.etcs)
      imp[e.etc.name] = improvement(mean_std(e.methods.at("baseline").vrmse).first,
                                    mean_std(e.methods.at("full").vrmse).first);
    j["improvement_pct"] = imp;
  }
  const auto& s = seed_figures();
  j["seed_paper"] = {{"baseline", s.baseline},
                     {"full", s.full},
                     {"resalign", s.resalign},
                     {"improvement_pct_average", 68.7}};
  return j;
}

namespace {

/// The term tables of report.md from report.json's average.terms.
std::string terms_markdown(const json& j, const std::vector<std::string>& methods) {
  std::ostringstream md;
  std::vector<std::string> rows;
  for (const auto& m : methods)
    if (j["average"][m].contains("terms")) rows.push_back(m);
  if (rows.empty()) return "";
  const std::size_t draws = j["average"][rows.front()]["terms"]["draws"].get<std::size_t>();
  md << "\n## Terms against the truth (PROTOCOL section 5): " << draws
     << " draws (ETC x repeat)\n\n"
     << "The true terms undo each ETC to first order in `v_hat = (1 + k) .* (T v_d_meas) + b`. "
        "Mean absolute "
        "error per term (angles [deg], k [%], b [mm/s]); `-` where the method fixes the term at 0 "
        "and does not "
        "estimate it.\n\n"
     << "| method | roll | pitch | yaw | k_x | k_y | k_z | b_x | b_y | b_z "
        "|\n|---|---|---|---|---|---|---|---|---|---|\n";
  const char* blocks[3] = {"euler_deg", "k", "b"};
  const double unit[3] = {1.0, 100.0, 1000.0};
  const int digits[3] = {2, 3, 2};
  auto cells = [&](const json& t, const char* key, bool scaled, int fixed_digits) {
    std::string out;
    for (int blk = 0; blk < 3; ++blk) {
      const auto& v = t[key][blocks[blk]];
      for (int a = 0; a < 3; ++a)
        out +=
            " " +
            (v.is_null() || v[a].is_null() ? std::string("-")
                                           : fmt(v[a].get<double>() * (scaled ? unit[blk] : 1.0),
                                                 fixed_digits < 0 ? digits[blk] : fixed_digits)) +
            " |";
    }
    return out;
  };
  for (const auto& m : rows)
    md << "| " << m << " |" << cells(j["average"][m]["terms"], "abs_err_mean", true, -1) << "\n";
  md << "\nFraction of draws with the term within 2 sigma of the truth, and of draws with every "
        "estimated term "
        "within 2 sigma (target for `full`: at least 0.90 per term):\n\n"
     << "| method | roll | pitch | yaw | k_x | k_y | k_z | b_x | b_y | b_z | all |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& m : rows) {
    const auto& t = j["average"][m]["terms"];
    md << "| " << m << " |" << cells(t, "coverage_2sigma", false, 2) << ' '
       << (t["all_terms_covered"].is_null() ? std::string("-")
                                            : fmt(t["all_terms_covered"].get<double>(), 2))
       << " |\n";
  }
  md << "\nMedian 1-sigma (angles [deg], k [%], b [mm/s]) and the largest |k| [%] and |b| [mm/s] "
        "estimated:\n\n"
     << "| method | roll | pitch | yaw | k_x | k_y | k_z | b_x | b_y | b_z | max abs k | max abs b "
        "|\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& m : rows) {
    const auto& t = j["average"][m]["terms"];
    const auto& mx = t["max_abs_estimate"];
    md << "| " << m << " |" << cells(t, "median_sigma", true, -1) << ' '
       << (mx["k"].is_null() ? std::string("-") : fmt(100 * mx["k"].get<double>(), 3)) << " | "
       << (mx["b"].is_null() ? std::string("-") : fmt(1000 * mx["b"].get<double>(), 2)) << " |\n";
  }
  return md.str();
}

}  // namespace

std::string report_markdown(const BenchmarkResult& r) {
  const auto j = report_json(r);
  const auto& o = r.options;
  const auto& s = seed_figures();
  std::ostringstream md;
  auto seed_of = [](const std::map<std::string, double>& m, const std::string& k) {
    const auto it = m.find(k);
    return it == m.end() ? std::string("-") : fmt(it->second);
  };
  md << "# dvlinit benchmark report\n\n";
  md << "Protocol `" << kProtocol << "`; calibration trajectory " << o.calib_id << " ("
     << o.window_s << " s = " << r.window << " samples from " << o.calib_start_s
     << " s); evaluation trajectories ";
  for (std::size_t i = 0; i < o.eval_ids.size(); ++i) md << (i ? ", " : "") << o.eval_ids[i];
  md << "; " << o.repeats << " repeats, seed " << o.seed << "; noise base "
     << (o.base == noise::BaseVelocity::gt ? "GT body velocity" : "recorded DVL") << ".\n";
  md << "Data: `" << r.data_dir << "`; ETCs: `" << r.etc_file << "`.\n\n";

  md << "## VRMSE [m/s] per ETC (mean ± STD over repeats), as the seed's Table II\n\n";
  md << "| ETC |";
  for (const auto& m : o.methods) md << ' ' << m << " |";
  if (has(r, "baseline") && has(r, "full")) md << " improvement [%] |";
  md << " paper baseline | paper full |\n|---|";
  for (std::size_t i = 0; i < o.methods.size(); ++i) md << "---|";
  if (has(r, "baseline") && has(r, "full")) md << "---|";
  md << "---|---|\n";
  auto row = [&](const std::string& name, const nlohmann::ordered_json& methods) {
    md << "| " << name << " |";
    for (const auto& m : o.methods)
      md << ' ' << fmt(methods[m]["vrmse_mean"].get<double>()) << " ± "
         << fmt(methods[m]["vrmse_std"].get<double>()) << " |";
    if (j.contains("improvement_pct"))
      md << " **" << fmt(j["improvement_pct"][name].get<double>(), 1) << "** |";
    md << ' ' << seed_of(s.baseline, name) << " | " << seed_of(s.full, name) << " |\n";
  };
  for (const auto& e : j["etcs"]) row(e["name"].get<std::string>(), e["methods"]);
  row("average", j["average"]);
  md << "\nThe seed paper's improvement of `full` over `baseline`: 68.7 %.\n";

  if (has(r, "resalign") && has(r, "full")) {
    // The seed's own rows beside ours where they ran (ResAlignNet only; ResAlignNet + DCNet).
    std::vector<std::string> cols{"resalign", "full"};
    for (const char* m : {"seed_resalign", "seed_full"})
      if (has(r, m)) cols.push_back(m);
    md << "\n## Ablation (the seed's Table III): VRMSE [m/s]\n\n| ETC |";
    for (const auto& c : cols) md << ' ' << c << " |";
    md << " paper ResAlignNet only | paper full |\n|---|";
    for (std::size_t i = 0; i < cols.size() + 2; ++i) md << "---|";
    md << '\n';
    auto ablation_row = [&](const std::string& n, const nlohmann::ordered_json& methods) {
      md << "| " << n << " |";
      for (const auto& c : cols) md << ' ' << fmt(methods[c]["vrmse_mean"].get<double>()) << " |";
      md << ' ' << seed_of(s.resalign, n) << " | " << seed_of(s.full, n) << " |\n";
    };
    for (const auto& e : j["etcs"]) ablation_row(e["name"].get<std::string>(), e["methods"]);
    ablation_row("average", j["average"]);
  }

  md << "\n## Alignment error [deg]: geodesic angle of T_d^b (mean over repeats); |roll|, |pitch|, "
        "|yaw| errors\n\n";
  md << "| ETC | s2/s1 of calib window |";
  std::vector<std::string> rot;
  for (const auto& m : o.methods)
    if (!r.etcs.empty() && !r.etcs.front().methods.at(m).align_err_deg.empty()) rot.push_back(m);
  for (const auto& m : rot) md << ' ' << m << " |";
  md << "\n|---|---|";
  for (std::size_t i = 0; i < rot.size(); ++i) md << "---|";
  md << '\n';
  for (const auto& e : j["etcs"]) {
    md << "| " << e["name"].get<std::string>() << " | "
       << fmt(e["calib_observability"]["ratio_21"].get<double>(), 5) << " |";
    for (const auto& m : rot) {
      const auto& x = e["methods"][m];
      md << ' ' << fmt(x["align_err_deg"].get<double>(), 2) << " ("
         << fmt(x["euler_abs_err_deg"][0].get<double>(), 2) << ", "
         << fmt(x["euler_abs_err_deg"][1].get<double>(), 2) << ", "
         << fmt(x["euler_abs_err_deg"][2].get<double>(), 2) << ") |";
    }
    md << '\n';
  }
  md << terms_markdown(j, o.methods);
  md << install_markdown(r);
  md << "\n`hindsight` is fitted on each evaluation trajectory: its alignment error is the mean "
        "over the "
        "evaluation trajectories of its rotation against the ETC's, and shows how far the recorded "
        "DVL itself sits "
        "from the GT. `oracle` uses the true terms (error 0 by construction).\n";
  return md.str();
}

std::string report_csv(const BenchmarkResult& r) {
  const auto j = report_json(r);
  std::ostringstream csv;
  csv << "etc,method,vrmse_mean,vrmse_std,align_err_deg";
  for (int id : r.options.eval_ids) csv << ",vrmse_traj" << id;
  csv << '\n';
  auto put = [&](const std::string& etc, const std::string& m, const nlohmann::ordered_json& x) {
    csv << etc << ',' << m << ',' << fmt(x["vrmse_mean"].get<double>(), 6) << ','
        << fmt(x["vrmse_std"].get<double>(), 6) << ','
        << (x.contains("align_err_deg") ? fmt(x["align_err_deg"].get<double>(), 6) : "");
    for (int id : r.options.eval_ids) {
      const auto key = std::to_string(id);
      csv << ','
          << (x.contains("per_trajectory") ? fmt(x["per_trajectory"][key].get<double>(), 6) : "");
    }
    csv << '\n';
  };
  for (const auto& e : j["etcs"])
    for (const auto& m : r.options.methods) put(e["name"], m, e["methods"][m]);
  for (const auto& m : r.options.methods) put("average", m, j["average"][m]);
  return csv.str();
}

void write_report(OutputSet& outputs, const std::filesystem::path& dir,
                  const BenchmarkResult& result, const nlohmann::ordered_json& extra,
                  const std::string& markdown_appendix) {
  check_output_dir(dir);  // the OutputSet below creates it
  auto j = report_json(result);
  for (const auto& [k, v] : extra.items()) j[k] = v;
  auto add = [&outputs](const std::filesystem::path& file, const std::string& text) {
    outputs.add(file, [&text](std::ostream& out) { out << text; });
  };
  add(dir / "report.json", j.dump(2) + "\n");
  const std::string md =
      report_markdown(result) + (markdown_appendix.empty() ? "" : "\n" + markdown_appendix);
  add(dir / "report.md", md);
  add(dir / "report.csv", report_csv(result));
  if (!result.etcs.empty() && !result.etcs.front().error_time_s.empty()) {
    const EtcResult& e = result.etcs.front();
    std::ostringstream ts;
    ts << "# |v_b_gt - v_hat| [m/s] on trajectory " << result.options.eval_ids.front() << ", "
       << e.etc.name << ", first repeat\ntime_s";
    for (const auto& m : result.options.methods) ts << ',' << m;
    ts << '\n';
    for (std::size_t i = 0; i < e.error_time_s.size(); ++i) {
      ts << fmt(e.error_time_s[i], 4);
      for (const auto& m : result.options.methods) ts << ',' << fmt(e.error_series.at(m)[i], 6);
      ts << '\n';
    }
    add(dir / "timeseries.csv", ts.str());
  }
}

namespace {

/// The median 1-sigma of each term of a method over every ETC and repeat of a run: null for a
/// term it fixes or a method that states no sigma.
nlohmann::ordered_json median_sigmas(const BenchmarkResult& r, const std::string& method) {
  static const char* names[9] = {"roll_deg", "pitch_deg", "yaw_deg", "k_x",    "k_y",
                                 "k_z",      "b_x_mps",   "b_y_mps", "b_z_mps"};
  std::vector<std::vector<double>> values(9);
  for (const auto& e : r.etcs) {
    const auto it = e.methods.find(method);
    if (it == e.methods.end()) continue;
    for (const auto& c : it->second.corrections) {
      if (!c.has_covariance || !c.T_d_to_b) continue;
      Eigen::Matrix<double, 9, 1> s;
      s << c.euler_sigma_deg(), c.k_sigma(), c.b_sigma();
      for (int t = 0; t < 9; ++t)
        if ((t < 3) || (t < 6 ? c.estimates_k : c.estimates_b)) values[t].push_back(s[t]);
    }
  }
  nlohmann::ordered_json j;
  for (int t = 0; t < 9; ++t)
    j[names[t]] = values[t].empty() ? nlohmann::ordered_json(nullptr)
                                    : nlohmann::ordered_json(median(values[t]));
  return j;
}

}  // namespace

nlohmann::ordered_json sweep_json(const std::vector<SweepPoint>& sweep) {
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  for (const auto& p : sweep) {
    const auto r = report_json(p.result);
    nlohmann::ordered_json sigma = nlohmann::ordered_json::object(),
                           per_etc = nlohmann::ordered_json::object();
    for (const auto& m : p.result.options.methods) sigma[m] = median_sigmas(p.result, m);
    for (const auto& e : r["etcs"])
      for (const auto& [m, v] : e["methods"].items())
        per_etc[e["name"].get<std::string>()][m] = v["vrmse_mean"];
    j.push_back({{"window_s", p.window_s},
                 {"window", p.result.window},
                 {"average", r["average"]},
                 {"vrmse_per_etc", per_etc},
                 {"median_sigma", sigma},
                 {"models", p.models}});
  }
  return j;
}

namespace {

/// One sweep table: a row per window length, a column per method; cell gives a method's text at
/// a point, empty for `-`.
void sweep_table(
    std::ostringstream& md, const nlohmann::ordered_json& sweep,
    const std::vector<std::string>& methods,
    const std::function<std::string(const nlohmann::ordered_json&, const std::string&)>& cell) {
  md << "| window [s] |";
  for (const auto& m : methods) md << ' ' << m << " |";
  md << "\n|---|";
  for (std::size_t i = 0; i < methods.size(); ++i) md << "---|";
  md << '\n';
  for (const auto& p : sweep) {
    md << "| " << p["window_s"].get<double>() << " |";
    for (const auto& m : methods) {
      const std::string c = cell(p, m);
      md << ' ' << (c.empty() ? "-" : c) << " |";
    }
    md << '\n';
  }
}

}  // namespace

std::string sweep_markdown(const std::vector<SweepPoint>& sweep,
                           const std::vector<std::string>& methods) {
  const auto j = sweep_json(sweep);
  std::ostringstream md;
  md << "## VRMSE [m/s] and alignment error [deg] against the calibration window length\n\n"
     << "Averaged over the ETCs; `-` where a method cannot run (the networks need at least their "
        "window).\n\n";
  sweep_table(md, j, methods, [](const nlohmann::ordered_json& p, const std::string& m) {
    if (!p["average"].contains(m)) return std::string();
    const auto& a = p["average"][m];
    std::string c = fmt(a["vrmse_mean"].get<double>());
    if (a.contains("align_err_deg")) c += " (" + fmt(a["align_err_deg"].get<double>(), 2) + " deg)";
    return c;
  });
  md << "\n## Median 1-sigma roll / pitch / yaw [deg] against the calibration window length\n\n"
     << "Over the ETCs and repeats; the time a method takes to reach a given sigma. `-`: the "
        "method cannot run there or states no sigma.\n\n";
  sweep_table(md, j, methods, [](const nlohmann::ordered_json& p, const std::string& m) {
    const auto& s = p["median_sigma"].value(m, nlohmann::ordered_json());
    if (s.is_null() || s["yaw_deg"].is_null()) return std::string();
    return fmt(s["roll_deg"].get<double>(), 2) + " / " + fmt(s["pitch_deg"].get<double>(), 2) +
           " / " + fmt(s["yaw_deg"].get<double>(), 2);
  });
  return md.str();
}

nlohmann::ordered_json sweep_targets_json(const std::vector<SweepPoint>& sweep,
                                          const std::vector<std::string>& methods,
                                          const pipeline::TermTargets& targets) {
  // watch term index -> median_sigmas' key and the factor to the watch's unit.
  static const char* keys[9] = {"roll_deg", "pitch_deg", "yaw_deg", "k_x",    "k_y",
                                "k_z",      "b_x_mps",   "b_y_mps", "b_z_mps"};
  static const double scale[9] = {1, 1, 1, 100, 100, 100, 1000, 1000, 1000};
  const auto& names = pipeline::watch_term_names();
  const auto& units = pipeline::watch_term_units();
  nlohmann::ordered_json j;
  j["targets"] = nlohmann::ordered_json::array();
  for (const auto& [i, sigma] : targets.targets)
    if (i < 9)
      j["targets"].push_back({{"term", names[static_cast<std::size_t>(i)]},
                              {"sigma", sigma},
                              {"unit", units[static_cast<std::size_t>(i)]}});
  double longest = 0.0;
  for (const auto& p : sweep) longest = std::max(longest, p.window_s);
  j["longest_s"] = longest;
  j["sigma"] = "median over the ETCs and repeats of sigma (b), the estimate's own";
  std::vector<SweepPoint const*> by_length;
  for (const auto& p : sweep) by_length.push_back(&p);
  std::sort(by_length.begin(), by_length.end(),
            [](const SweepPoint* a, const SweepPoint* b) { return a->window_s < b->window_s; });
  for (const auto& m : methods) {
    nlohmann::ordered_json row = nlohmann::ordered_json::object();
    bool truth = false;
    std::vector<nlohmann::ordered_json> medians;  // per window, shortest first
    for (const SweepPoint* p : by_length) medians.push_back(median_sigmas(p->result, m));
    for (const auto& [i, target] : targets.targets) {
      if (i >= 9) continue;
      nlohmann::ordered_json first = "no sigma";  // until a window states one
      for (std::size_t w = 0; w < by_length.size(); ++w) {
        const SweepPoint* p = by_length[w];
        const auto& s = medians[w][keys[i]];
        if (s.is_null()) continue;
        if (first.is_string()) first = nullptr;
        if (s.get<double>() == 0.0) truth = true;
        if (scale[i] * s.get<double>() <= target) {
          first = p->window_s;
          break;
        }
      }
      row[names[static_cast<std::size_t>(i)]] = first;
    }
    // A row that knows the truth (the oracle) states a sigma of 0: no time to target to judge.
    j["methods"][m] = truth ? nlohmann::ordered_json("sigma 0: the truth") : row;
  }
  return j;
}

namespace {

/// The Markdown table of sweep_targets_json.
std::string sweep_targets_markdown(const nlohmann::ordered_json& t,
                                   const std::vector<std::string>& methods) {
  std::ostringstream md;
  md << "\n## Time to target [s]\n\nThe shortest window whose median sigma (b) is within the "
        "target; `not within the sweep` where none of its windows (up to "
     << t["longest_s"].get<double>() << " s) is.\n\n| method |";
  for (const auto& x : t["targets"])
    md << ' ' << x["term"].get<std::string>() << " " << x["sigma"].get<double>() << ' '
       << x["unit"].get<std::string>() << " |";
  md << "\n|---|";
  for (std::size_t k = 0; k < t["targets"].size(); ++k) md << "---|";
  md << '\n';
  for (const auto& m : methods) {
    md << "| " << m << " |";
    if (t["methods"][m].is_string()) {
      md << " " << t["methods"][m].get<std::string>() << " |";
      for (std::size_t k = 1; k < t["targets"].size(); ++k) md << " |";
      md << '\n';
      continue;
    }
    for (const auto& x : t["targets"]) {
      const auto& v = t["methods"][m][x["term"].get<std::string>()];
      md << ' '
         << (v.is_null()     ? std::string("not within the sweep")
             : v.is_string() ? v.get<std::string>()
                             : fmt(v.get<double>(), 0))
         << " |";
    }
    md << '\n';
  }
  return md.str();
}

}  // namespace

void write_sweep(OutputSet& outputs, const std::filesystem::path& dir,
                 const std::vector<SweepPoint>& sweep, const std::vector<std::string>& methods,
                 const pipeline::TermTargets& targets) {
  check_output_dir(dir);
  const auto to_target = sweep_targets_json(sweep, methods, targets);
  const std::string json_text = sweep_json(sweep).dump(2) + "\n",
                    targets_text = to_target.dump(2) + "\n",
                    md =
                        sweep_markdown(sweep, methods) + sweep_targets_markdown(to_target, methods);
  outputs.add(dir / "sweep.json", [&](std::ostream& out) { out << json_text; });
  outputs.add(dir / "sweep_targets.json", [&](std::ostream& out) { out << targets_text; });
  outputs.add(dir / "sweep.md", [&](std::ostream& out) { out << md; });
}

}  // namespace dvlinit::eval
