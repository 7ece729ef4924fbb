#include "dvlinit/pipeline/install.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "dvlinit/core/json.hpp"
#include "dvlinit/core/protocol.hpp"
#include "dvlinit/core/so3.hpp"

namespace dvlinit::pipeline {

namespace {

/// Catmull-Rom value of column series s at fractional index x (clamped).
Vec3 sample_at(const Series3& s, double x) {
  const Eigen::Index n = s.rows();
  if (x <= 0) return s.row(0).transpose();
  if (x >= n - 1) return s.row(n - 1).transpose();
  const auto i = static_cast<Eigen::Index>(std::floor(x));
  const double u = x - i;
  auto at = [&](Eigen::Index k) -> Vec3 {
    return s.row(std::clamp<Eigen::Index>(k, 0, n - 1)).transpose();
  };
  const Vec3 p0 = at(i - 1), p1 = at(i), p2 = at(i + 1), p3 = at(i + 2);
  return 0.5 * ((2 * p1) + (-p0 + p2) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u * u +
                (-p0 + 3 * p1 - 3 * p2 + p3) * u * u * u);
}

struct Fit {
  double rss = 0.0;
  int rows = 0;
  Eigen::Matrix<double, 6, 1> x =
      Eigen::Matrix<double, 6, 1>::Zero();  ///< l_b (3), dtheta (3, rad)
  Eigen::Matrix<double, 6, 6> AtA = Eigen::Matrix<double, 6, 6>::Zero();
  std::vector<double> residual;  ///< per row, in sample order
};

/// Linear fit of (l_b, dtheta) for one dt over all trajectories.
Fit fit_at(const std::vector<Trajectory>& trajs, const std::vector<Series3>& rates, double dt,
           double prior_rad) {
  Fit f;
  Eigen::Matrix<double, 6, 1> Atb = Eigen::Matrix<double, 6, 1>::Zero();
  struct Row {
    Eigen::Matrix<double, 3, 6> A;
    Vec3 b;
  };
  std::vector<Row> rows;
  for (std::size_t k = 0; k < trajs.size(); ++k) {
    const Trajectory& t = trajs[k];
    const double shift = dt * t.rate_hz;
    for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(t.size()); ++i) {
      const double x = i + shift;
      if (x < 1 || x > static_cast<double>(t.size()) - 2) continue;  // no extrapolation
      const Vec3 v = sample_at(t.v_b_gt, x), w = sample_at(rates[k], x);
      Row r;
      r.A.block<3, 3>(0, 0) = skew(w);   // omega x l
      r.A.block<3, 3>(0, 3) = -skew(v);  // dtheta x v
      r.b = t.v_b_dvl.row(i).transpose() - v;
      f.AtA += r.A.transpose() * r.A;
      Atb += r.A.transpose() * r.b;
      rows.push_back(r);
    }
  }
  Eigen::Matrix<double, 6, 6> M = f.AtA;
  // Weak Gaussian prior on dtheta relative to a nominal 0.05 m/s residual: it
  // only decides the rotation about the velocity, which a straight run leaves free.
  M.diagonal().tail<3>().array() += (0.05 / prior_rad) * (0.05 / prior_rad);
  f.x = M.ldlt().solve(Atb);
  for (const Row& r : rows) {
    const Vec3 e = r.b - r.A * f.x;
    for (int c = 0; c < 3; ++c) f.residual.push_back(e[c]);
    f.rss += e.squaredNorm();
  }
  f.rows = static_cast<int>(3 * rows.size());
  return f;
}

/// The lag-1 autocorrelation of the fit's residuals, pooled over the three axes (interleaved
/// x, y, z: sample i against i + 3) and uncentred, unlike uncertainty.hpp's per-series one:
/// the residuals of all trajectories share one variance in this fit, and the committed
/// installation sigmas are computed this way.
double pooled_lag1_autocorrelation(const std::vector<double>& e) {
  double num = 0, den = 0;
  for (std::size_t i = 0; i + 3 < e.size(); ++i) num += e[i] * e[i + 3];
  for (double v : e) den += v * v;
  return den > 0 ? std::clamp(num / den, 0.0, 0.95) : 0.0;
}

/// The best dt of the grid search, refined by a parabola, with the fit there and the profile's
/// curvature (d2 RSS / d dt2; <= 0: no minimum).
struct DtSearch {
  double dt = 0.0, curvature = 0.0;
  Fit fit;
};

DtSearch search_dt(const std::vector<Trajectory>& trajs, const std::vector<Series3>& rates,
                   const InstallOptions& opt, double prior) {
  // Grid search on dt, then a parabola through the best point and its neighbours.
  const int steps = static_cast<int>(std::round(opt.max_dt_s / opt.grid_step_s));
  std::vector<double> grid, rss;
  for (int k = -steps; k <= steps; ++k) {
    grid.push_back(k * opt.grid_step_s);
    rss.push_back(fit_at(trajs, rates, grid.back(), prior).rss);
  }
  std::size_t best = std::min_element(rss.begin(), rss.end()) - rss.begin();
  best = std::clamp<std::size_t>(best, 1, grid.size() - 2);
  const double h = opt.grid_step_s, r0 = rss[best - 1], r1 = rss[best], r2 = rss[best + 1];
  DtSearch out;
  out.curvature = (r0 - 2 * r1 + r2) / (h * h);
  out.dt = grid[best];
  if (out.curvature > 0) out.dt += 0.5 * h * (r0 - r2) / (r0 - 2 * r1 + r2);
  out.fit = fit_at(trajs, rates, out.dt, prior);
  return out;
}

/// Time blocks per log of the jackknife.
constexpr int kJackknifeBlocks = 10;

struct Jackknife {
  double dt_sigma_s = 0.0;
  Vec3 lever_sigma_m = Vec3::Zero();
};

/// Delete-a-block jackknife: the estimate again without each of kJackknifeBlocks time blocks of
/// each log (the rest of that log as two pieces, their body rates those of the whole log), and
/// sigma^2 = (m - 1) / m * sum (theta_k - mean)^2 over the m replicates.
Jackknife jackknife(const std::vector<Trajectory>& trajs, const std::vector<Series3>& rates,
                    const InstallOptions& opt, double prior) {
  std::vector<double> dts;
  std::vector<Vec3> levers;
  for (std::size_t k = 0; k < trajs.size(); ++k) {
    const std::size_t n = trajs[k].size(), block = n / kJackknifeBlocks;
    if (block < 4) continue;
    for (int b = 0; b < kJackknifeBlocks; ++b) {
      std::vector<Trajectory> ts;
      std::vector<Series3> ws;
      for (std::size_t j = 0; j < trajs.size(); ++j) {
        if (j != k) {
          ts.push_back(trajs[j]);
          ws.push_back(rates[j]);
          continue;
        }
        const std::size_t a = b * block, e = b + 1 == kJackknifeBlocks ? n : a + block;
        for (const auto& [from, count] : {std::pair<std::size_t, std::size_t>{0, a}, {e, n - e}})
          if (count >= 8) {
            ts.push_back(trajs[j].slice(from, count));
            ws.push_back(rates[j].middleRows(static_cast<Eigen::Index>(from),
                                             static_cast<Eigen::Index>(count)));
          }
      }
      const DtSearch r = search_dt(ts, ws, opt, prior);
      dts.push_back(r.dt);
      levers.push_back(r.fit.x.head<3>());
    }
  }
  Jackknife out;
  const auto m = static_cast<double>(dts.size());
  if (m < 2) return out;
  double dt_mean = 0;
  Vec3 l_mean = Vec3::Zero();
  for (std::size_t i = 0; i < dts.size(); ++i) dt_mean += dts[i] / m, l_mean += levers[i] / m;
  double dt_ss = 0;
  Vec3 l_ss = Vec3::Zero();
  for (std::size_t i = 0; i < dts.size(); ++i) {
    dt_ss += (dts[i] - dt_mean) * (dts[i] - dt_mean);
    l_ss += (levers[i] - l_mean).cwiseAbs2();
  }
  out.dt_sigma_s = std::sqrt((m - 1) / m * dt_ss);
  out.lever_sigma_m = ((m - 1) / m * l_ss).cwiseSqrt();
  return out;
}

}  // namespace

InstallTerms estimate_install(const std::vector<Trajectory>& trajs, const InstallOptions& opt) {
  if (trajs.empty())
    throw std::runtime_error("installation calibration: expected at least one log");
  std::vector<Series3> rates;
  InstallTerms terms;
  double yaw_ss = 0, raw_ss = 0;
  std::size_t samples = 0;
  for (const auto& t : trajs) {
    rates.push_back(body_rates(t));
    const double yaw_rms = std::sqrt(rates.back().col(2).squaredNorm() / t.size()) * kRadToDeg;
    if (yaw_rms < opt.min_yaw_rate_dps) {
      std::ostringstream m;
      m.precision(3);
      m << t.source << ": not observable: the yaw rate is " << yaw_rms
        << " deg/s RMS; estimating a time offset "
        << "and a lever arm needs turns (at least " << opt.min_yaw_rate_dps
        << " deg/s RMS of yaw rate): use a log with manoeuvres, not a straight line";
      throw std::runtime_error(m.str());
    }
    yaw_ss += rates.back().col(2).squaredNorm();
    raw_ss += (t.v_b_dvl - t.v_b_gt).squaredNorm();
    samples += t.size();
    terms.trajectories.push_back(t.id);
  }
  terms.yaw_rate_rms_dps = std::sqrt(yaw_ss / samples) * kRadToDeg;
  terms.raw_rms_mps = std::sqrt(raw_ss / samples);
  const double prior = opt.rotation_prior_deg * kDegToRad;
  const DtSearch best = search_dt(trajs, rates, opt, prior);
  const Fit& f = best.fit;

  const int dof = std::max(1, f.rows - 7);
  const double sigma2 = f.rss / dof;
  const double rho = pooled_lag1_autocorrelation(f.residual);
  const double inflate = std::sqrt((1 + rho) / (1 - rho));
  const Eigen::Matrix<double, 6, 6> cov =
      sigma2 * f.AtA.ldlt().solve(Eigen::Matrix<double, 6, 6>::Identity());
  terms.dt_s = best.dt;
  terms.dt_sigma_s =
      best.curvature > 0 ? inflate * std::sqrt(2 * sigma2 / best.curvature) : INFINITY;
  terms.lever_arm_m = f.x.head<3>();
  terms.rotation_deg = f.x.tail<3>() * kRadToDeg;
  for (int i = 0; i < 3; ++i) {
    terms.lever_arm_sigma_m[i] = inflate * std::sqrt(std::max(0.0, cov(i, i)));
    terms.rotation_sigma_deg[i] = inflate * std::sqrt(std::max(0.0, cov(3 + i, 3 + i))) * kRadToDeg;
  }
  // The model's own sigmas hold only where its errors are the residuals' noise; where the log
  // barely determines dt, slow errors the model does not know move the estimate far more. A
  // delete-a-block jackknife over the logs' time blocks measures that spread: each sigma is the
  // larger of the two.
  {
    const Jackknife jk = jackknife(trajs, rates, opt, prior);
    terms.dt_sigma_s = std::max(terms.dt_sigma_s, jk.dt_sigma_s);
    for (int i = 0; i < 3; ++i)
      terms.lever_arm_sigma_m[i] = std::max(terms.lever_arm_sigma_m[i], jk.lever_sigma_m[i]);
  }
  terms.residual_rms_mps = std::sqrt(f.rss / (f.rows / 3));
  return terms;
}

Series3 shift_series(const Series3& v, double rate_hz, double dt_s) {
  Series3 out(v.rows(), 3);
  for (Eigen::Index i = 0; i < v.rows(); ++i)
    out.row(i) = sample_at(v, i - dt_s * rate_hz).transpose();
  return out;
}

Series3 remove_lever_arm(const Series3& v_b, const Series3& omega_b, const InstallTerms& terms,
                         ResidualRotation rotation) {
  const Mat3 R = rotation == ResidualRotation::undo ? exp_so3(terms.rotation_deg * kDegToRad)
                                                    : Mat3::Identity();
  Series3 out(v_b.rows(), 3);
  for (Eigen::Index i = 0; i < v_b.rows(); ++i) {
    const Vec3 w = omega_b.row(i).transpose();
    out.row(i) = (R.transpose() * v_b.row(i).transpose() - w.cross(terms.lever_arm_m)).transpose();
  }
  return out;
}

Series3 recorded_dvl_without_install(const Trajectory& traj, const InstallTerms& terms) {
  return remove_lever_arm(shift_series(traj.v_b_dvl, traj.rate_hz, terms.dt_s), body_rates(traj),
                          terms, ResidualRotation::undo);
}

Series3 install_dvl_from_gt(const Trajectory& traj, const InstallTerms& terms) {
  // shift_series(x, dt) gives x(t - dt): shifting by -dt samples at t + dt.
  const Series3 v = shift_series(traj.v_b_gt, traj.rate_hz, -terms.dt_s);
  const Series3 w = shift_series(body_rates(traj), traj.rate_hz, -terms.dt_s);
  const Mat3 R = exp_so3(terms.rotation_deg * kDegToRad);
  Series3 out(v.rows(), 3);
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    const Vec3 wi = w.row(i).transpose();
    out.row(i) = (R * (v.row(i).transpose() + wi.cross(terms.lever_arm_m))).transpose();
  }
  return out;
}

nlohmann::ordered_json InstallTerms::to_json() const {
  const auto& v = vec_json;
  return {{"protocol", kProtocol},
          {"model", "v_dvl(t) = R (v_b(t + dt) + omega_b(t + dt) x l_b), R = exp([rotation]x)"},
          {"dt_s", dt_s},
          {"dt_sigma_s", dt_sigma_s},
          {"lever_arm_m", v(lever_arm_m)},
          {"lever_arm_sigma_m", v(lever_arm_sigma_m)},
          {"rotation_deg", v(rotation_deg)},
          {"rotation_sigma_deg", v(rotation_sigma_deg)},
          {"residual_rms_mps", residual_rms_mps},
          {"raw_rms_mps", raw_rms_mps},
          {"yaw_rate_rms_dps", yaw_rate_rms_dps},
          {"trajectories", trajectories}};
}

}  // namespace dvlinit::pipeline
