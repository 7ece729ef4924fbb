#include "dvlinit/pipeline/plan.hpp"

#include <spdlog/fmt/fmt.h>

#include <Eigen/Dense>
#include <cmath>
#include <sstream>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/geometry.hpp"
#include "dvlinit/core/simulate.hpp"
#include "dvlinit/core/so3.hpp"

namespace dvlinit::pipeline {

namespace {

const std::vector<std::string>& kinds() {
  static const std::vector<std::string> k{"straight", "turn", "speed", "depth", "zigzag"};
  return k;
}

using sim::ramp;  // the simulator's raised-cosine step, so that a plan turns as it flies

/// The manoeuvre's profile at tau: speed through the water, vertical speed, heading rate.
struct Profile {
  double duration_s = 0.0;
  std::function<void(double tau, double& u, double& w, double& psi_rate)> at;
};

Profile profile_of(const Manoeuvre& m, const PlanVehicle& v) {
  const double r = v.turn_rate_dps * kDegToRad, len = v.ramp_s, U = v.speed_mps;
  Profile p;
  if (m.kind == "straight") {
    p.duration_s = m.amount;
    p.at = [U](double, double& u, double& w, double& pr) { u = U, w = 0, pr = 0; };
  } else if (m.kind == "turn") {
    const double hold = std::abs(m.amount) * kDegToRad / r, sign = m.amount < 0 ? -1.0 : 1.0;
    p.duration_s = hold + len;
    p.at = [=](double t, double& u, double& w, double& pr) {
      u = U, w = 0, pr = sign * r * (ramp(t, len) - ramp(t - hold, len));
    };
  } else if (m.kind == "speed") {
    const double t_acc = std::max(len, std::abs(m.amount) / v.accel_mps2);
    p.duration_s = t_acc + 30.0;  // the change, then 30 s at the new speed
    p.at = [=](double t, double& u, double& w, double& pr) {
      u = U + m.amount * ramp(t, t_acc), w = 0, pr = 0;
    };
  } else if (m.kind == "depth") {
    const double hold = std::abs(m.amount) / v.depth_rate_mps, sign = m.amount < 0 ? -1.0 : 1.0;
    p.duration_s = hold + len;
    p.at = [=](double t, double& u, double& w, double& pr) {
      u = U, w = sign * v.depth_rate_mps * (ramp(t, len) - ramp(t - hold, len)), pr = 0;
    };
  } else {  // zigzag: psi = A sin(2 pi t / P), its largest rate the turn rate
    const double A = std::abs(m.amount) * kDegToRad, period = 2 * kPi * A / r;
    p.duration_s = 3 * period;
    p.at = [=](double t, double& u, double& w, double& pr) {
      u = U, w = 0, pr = A * 2 * kPi / period * std::cos(2 * kPi * t / period);
    };
  }
  return p;
}

}  // namespace

std::string Manoeuvre::text() const {
  if (kind == "straight") return fmt::format("straight on for {:g} s", amount);
  if (kind == "turn") return fmt::format("turn by {:g} deg", amount);
  if (kind == "speed") return fmt::format("change speed by {:+g} m/s", amount);
  if (kind == "depth") return fmt::format("change depth by {:+g} m", amount);
  return fmt::format("zig-zag by +-{:g} deg (3 cycles)", amount);
}

std::vector<Manoeuvre> parse_manoeuvres(const std::string& text, const std::string& flag) {
  std::vector<Manoeuvre> out;
  std::stringstream in(text);
  std::string entry;
  while (std::getline(in, entry, ',')) {
    if (entry.empty()) continue;
    const auto colon = entry.find(':');
    Manoeuvre m;
    m.kind = entry.substr(0, colon);
    bool ok = colon != std::string::npos &&
              std::find(kinds().begin(), kinds().end(), m.kind) != kinds().end();
    if (ok) {
      try {
        std::size_t used = 0;
        m.amount = std::stod(entry.substr(colon + 1), &used);
        ok = used == entry.size() - colon - 1 && std::isfinite(m.amount) && m.amount != 0 &&
             (m.kind != "straight" || m.amount > 0);
      } catch (const std::exception&) {
        ok = false;
      }
    }
    if (!ok)
      throw ConfigError(flag + ": '" + entry +
                        "': expected KIND:AMOUNT, KIND one of straight (s), turn (deg), speed "
                        "(m/s), depth (m), zigzag (deg), AMOUNT non-zero");
    out.push_back(m);
  }
  if (out.empty()) throw ConfigError(flag + ": expected at least one KIND:AMOUNT");
  return out;
}

PlanVehicle plan_vehicle(const logs::StreamWindow& w, const Correction& frd,
                         double current_along_mps, double turn_rate_dps) {
  PlanVehicle v;
  v.rate_hz = w.rate_hz;
  v.turn_rate_dps = turn_rate_dps;
  const Eigen::Index n = w.ref.rows();
  const Eigen::Index tail =
      std::min<Eigen::Index>(n, std::max<Eigen::Index>(1, std::llround(10 * w.rate_hz)));
  const Vec3 mean = w.ref.bottomRows(tail).colwise().mean().transpose();
  v.speed_mps = std::max(0.1, mean.x() - current_along_mps);
  v.current_b = Vec3(current_along_mps, mean.y(), 0.0);
  // The residuals of this log's terms (sigma (a)'s estimate) on the window.
  const ThisLogEstimate a = this_log_or_own(frd);
  Series3 r(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Vec3 d = w.dvl.row(i).transpose();
    Vec3 h = a.T_d_to_b * (Vec3::Ones() + a.k).cwiseProduct(d) + a.b;
    if (w.omega) h -= Vec3(w.omega->row(i).transpose()).cross(a.lever_arm_m);
    r.row(i) = (w.ref.row(i).transpose() - h).transpose();
  }
  const Eigen::Index m = std::min<Eigen::Index>(n, std::llround(60 * w.rate_hz));
  const Vec3 v_mean = w.ref.bottomRows(m).colwise().mean().transpose();
  const Vec3 w_mean =
      w.omega ? Vec3(w.omega->bottomRows(m).colwise().mean().transpose()) : Vec3::Zero();
  // Averaged over +-3 s, so that the reference's own noise does not pass for motion (its
  // differences would give dt information the window does not hold).
  const Eigen::Index half = std::max<Eigen::Index>(1, std::llround(3 * w.rate_hz));
  for (Eigen::Index i = n - m; i < n; ++i) {
    const Eigen::Index a0 = std::max<Eigen::Index>(n - m, i - half),
                       a1 = std::min<Eigen::Index>(n - 1, i + half);
    v.motion_v.push_back(w.ref.middleRows(a0, a1 - a0 + 1).colwise().mean().transpose() - v_mean);
    v.motion_omega.push_back(
        w.omega ? Vec3(w.omega->middleRows(a0, a1 - a0 + 1).colwise().mean().transpose() - w_mean)
                : Vec3::Zero());
  }
  for (int c = 0; c < 3; ++c) {
    const Eigen::VectorXd x = r.col(c).array() - r.col(c).mean();
    const double var = x.squaredNorm() / std::max<Eigen::Index>(1, n - 1);
    v.residual_sd_mps[c] = std::sqrt(std::max(var, 1e-10));
    const double rho =
        n > 2 ? x.head(n - 1).dot(x.tail(n - 1)) / std::max(1e-30, x.squaredNorm()) : 0.0;
    v.residual_factor[c] = std::clamp((1 + rho) / (1 - std::min(rho, 0.98)), 1.0, 50.0);
  }
  return v;
}

ManoeuvreSamples synthesise(const Manoeuvre& m, const PlanVehicle& v) {
  const Profile p = profile_of(m, v);
  const double dt = 1.0 / v.rate_hz;
  const int sub = 20;  // heading integrated at dt / sub
  ManoeuvreSamples s;
  double psi = 0.0, tau = 0.0;
  auto state = [&](double t, double heading, Vec3& vb, Vec3& w) {
    double u, wz, pr;
    p.at(t, u, wz, pr);
    const Mat3 R = euler_to_matrix(Vec3(0, 0, heading));
    vb = Vec3(u, 0, wz) + R.transpose() * v.current_b;
    w = Vec3(0, 0, pr);
  };
  const auto n = static_cast<long>(std::floor(p.duration_s * v.rate_hz + 1e-9));
  for (long i = 1; i <= n; ++i) {
    for (int j = 0; j < sub; ++j) {  // midpoint rule on the heading rate
      double u, wz, pr;
      p.at(tau + (j + 0.5) * dt / sub, u, wz, pr);
      psi += pr * dt / sub;
    }
    tau = i * dt;
    Vec3 vb, w, vp, wp, vm, wm;
    state(tau, psi, vb, w);
    const double h = 1e-3;
    state(tau + h, psi + w.z() * h, vp, wp);
    state(tau - h, psi - w.z() * h, vm, wm);
    s.t_s.push_back(tau);
    s.v_b.push_back(vb);
    s.a_b.push_back((vp - vm) / (2 * h));
    s.omega_b.push_back(w);
  }
  // The vehicle's own motions on top, repeated from the window's end. Not in a_b, dt's
  // regressor: where the excitation is that small the posterior holds dt at its prior unless the
  // data beat it (install_posterior.hpp), which a Fisher prediction does not follow (counting it
  // made dt's predicted sigma a fifth too small on straight runs, scripts/plan_check.py).
  const std::size_t k = v.motion_v.size();
  if (k >= 3)
    for (std::size_t i = 0; i < s.t_s.size(); ++i) {
      s.v_b[i] += v.motion_v[i % k];
      s.omega_b[i] += v.motion_omega[i % k];
    }
  return s;
}

PlanPrediction predict(const Correction& frd, const PlanVehicle& vehicle, const Manoeuvre& m,
                       const TermTargets& targets,
                       const std::function<Correction(const Correction&)>& shown) {
  const ThisLogEstimate a = this_log_or_own(frd);
  const Mat13& C0 = a.covariance;
  const Mat3& T = a.T_d_to_b;
  const Vec3 &k = a.k, &b = a.b, &l = a.lever_arm_m;
  // The terms the posterior models (a variance > 0); the others stay fixed.
  std::vector<int> free;
  for (int i = 0; i < kTerms13; ++i)
    if (C0(i, i) > 1e-20) free.push_back(i);
  const auto nf = static_cast<Eigen::Index>(free.size());
  Eigen::MatrixXd C(nf, nf);
  for (Eigen::Index r = 0; r < nf; ++r)
    for (Eigen::Index c = 0; c < nf; ++c) C(r, c) = C0(free[r], free[c]);
  const Eigen::MatrixXd I0 = C.completeOrthogonalDecomposition().pseudoInverse();
  Eigen::MatrixXd info = Eigen::MatrixXd::Zero(nf, nf);
  const Vec3 W = (vehicle.residual_sd_mps.array().square() * vehicle.residual_factor.array())
                     .inverse()
                     .matrix();

  PlanPrediction out;
  out.manoeuvre = m;
  out.target_met_s.assign(targets.targets.size(), std::nullopt);
  const ManoeuvreSamples s = synthesise(m, vehicle);
  out.duration_s = s.t_s.empty() ? 0.0 : s.t_s.back();
  auto reading_of = [&](const Eigen::MatrixXd& P) {
    Correction pc = frd;
    ThisLogEstimate t = a;
    t.covariance.setZero();
    for (Eigen::Index r = 0; r < nf; ++r)
      for (Eigen::Index c = 0; c < nf; ++c) t.covariance(free[r], free[c]) = P(r, c);
    pc.this_log = t;
    return read_terms(shown(pc));
  };
  out.after = reading_of(C);
  auto mark = [&](double t) {
    for (std::size_t j = 0; j < targets.targets.size(); ++j) {
      const auto [term, target] = targets.targets[j];
      const double sig = out.after.sigma[term];
      if (!out.target_met_s[j] && std::isfinite(sig) && sig <= target) out.target_met_s[j] = t;
    }
  };
  mark(0.0);  // met already
  for (std::size_t i = 0; i < s.t_s.size(); ++i) {
    const Vec3& v = s.v_b[i];
    const Vec3& w = s.omega_b[i];
    const Vec3 u = v + w.cross(l) - b;  // T ((1 + k) .* v_d)
    const Vec3 v_d = (T.transpose() * u).cwiseQuotient(Vec3::Ones() + k);
    Eigen::Matrix<double, 3, kTerms13> J;
    J.block<3, 3>(0, 0) = -skew(u);
    J.block<3, 3>(0, 3) = T * v_d.asDiagonal();
    J.block<3, 3>(0, 6) = Mat3::Identity();
    J.col(9) = -s.a_b[i];
    J.block<3, 3>(0, 10) = -skew(w);
    Eigen::MatrixXd Jf(3, nf);
    for (Eigen::Index c = 0; c < nf; ++c) Jf.col(c) = J.col(free[c]);
    info += Jf.transpose() * W.asDiagonal() * Jf;
    const Eigen::MatrixXd P = (I0 + info).ldlt().solve(Eigen::MatrixXd::Identity(nf, nf));
    out.after = reading_of(P);
    mark(s.t_s[i]);
  }
  bool all = true;
  double last = 0.0;
  for (const auto& t : out.target_met_s) {
    all = all && t.has_value();
    if (t) last = std::max(last, *t);
  }
  if (all) out.all_met_s = last;
  return out;
}

std::vector<PlanPrediction> plan_manoeuvres(
    const Correction& frd, const PlanVehicle& vehicle, const std::vector<Manoeuvre>& candidates,
    const TermTargets& targets, const std::function<Correction(const Correction&)>& shown) {
  std::vector<PlanPrediction> plans;
  for (const auto& m : candidates) plans.push_back(predict(frd, vehicle, m, targets, shown));
  // Fastest to every target first; then those meeting more targets, then the smaller sum of
  // log(sigma / target) over the targets missed.
  auto score = [&](const PlanPrediction& p) {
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
  return plans;
}

nlohmann::ordered_json plan_json(const PlanVehicle& vehicle, const TermReading& now,
                                 const std::vector<PlanPrediction>& plans,
                                 const TermTargets& targets) {
  const auto& names = watch_term_names();
  auto text = [](double v) { return std::isfinite(v) ? fmt::format("{:.3g}", v) : "-"; };
  nlohmann::ordered_json j;
  j["vehicle"] = {
      {"speed_mps", vehicle.speed_mps},
      {"current_b_mps", {vehicle.current_b.x(), vehicle.current_b.y()}},
      {"turn_rate_dps", vehicle.turn_rate_dps},
      {"residual_sd_mps",
       {vehicle.residual_sd_mps.x(), vehicle.residual_sd_mps.y(), vehicle.residual_sd_mps.z()}},
      {"residual_factor",
       {vehicle.residual_factor.x(), vehicle.residual_factor.y(), vehicle.residual_factor.z()}}};
  j["now"] = terms_json(now, false);
  j["ranking"] = nlohmann::ordered_json::array();
  for (const auto& p : plans) {
    nlohmann::ordered_json met;
    for (std::size_t k = 0; k < targets.targets.size(); ++k)
      met[names[static_cast<std::size_t>(targets.targets[k].first)]] =
          p.target_met_s[k] ? nlohmann::json(*p.target_met_s[k]) : nullptr;
    j["ranking"].push_back({{"manoeuvre", p.manoeuvre.kind},
                            {"amount", p.manoeuvre.amount},
                            {"text", p.manoeuvre.text()},
                            {"duration_s", p.duration_s},
                            {"all_met_s", p.all_met_s ? nlohmann::json(*p.all_met_s) : nullptr},
                            {"target_met_s", met},
                            {"sigma_after", terms_json(p.after, false)}});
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
    const std::string unit = watch_term_units()[static_cast<std::size_t>(i)];
    j["not_reached"].push_back(
        fmt::format("{}: no candidate manoeuvre of this vehicle reaches {:g} {}; the best leaves "
                    "it at {} {} (now {} {})",
                    name, t, unit, text(best), unit, text(now.sigma[i]), unit));
  }
  return j;
}

nlohmann::ordered_json advice_json(const Correction& frd, const logs::StreamWindow& window,
                                   const std::function<Correction(const Correction&)>& shown) {
  if (!frd.this_log) return nullptr;
  const TermTargets targets = parse_targets("yaw=0.1,pitch=0.1,roll=0.5,k_x=0.1", "targets");
  const auto candidates =
      parse_manoeuvres("straight:60,turn:90,turn:180,speed:0.5,depth:10,zigzag:20", "manoeuvres");
  const PlanVehicle vehicle = plan_vehicle(window, frd, 0.0, 3.0);
  const TermReading now = read_terms(shown(frd));
  int weakest = -1;
  double worst = 0.0, target = 0.0;
  for (const auto& [i, t] : targets.targets)
    if (std::isfinite(now.sigma[i]) && now.sigma[i] / t > worst)
      worst = now.sigma[i] / t, weakest = i, target = t;
  if (weakest < 0) return nullptr;
  std::optional<PlanPrediction> best;
  for (auto& p : plan_manoeuvres(frd, vehicle, candidates, targets, shown))
    if (!best || p.after.sigma[weakest] < best->after.sigma[weakest]) best = std::move(p);
  const auto name = watch_term_names()[static_cast<std::size_t>(weakest)];
  const auto unit = watch_term_units()[static_cast<std::size_t>(weakest)];
  return {{"weakest_term", name},
          {"sigma_now", now.sigma[weakest]},
          {"target", target},
          {"unit", unit},
          {"manoeuvre", best->manoeuvre.text()},
          {"duration_s", best->duration_s},
          {"sigma_after", best->after.sigma[weakest]},
          {"text", fmt::format("{}: {:.3g} {} against a target of {:g} {}; {} ({:.0f} s) would "
                               "bring it to {:.3g} {}",
                               name, now.sigma[weakest], unit, target, unit, best->manoeuvre.text(),
                               best->duration_s, best->after.sigma[weakest], unit)},
          {"assumes",
           "a turn rate of 3 deg/s and no current along the track; dvl_plan predicts others "
           "(sigma (a), from the installation posterior's Fisher information)"}};
}

}  // namespace dvlinit::pipeline
