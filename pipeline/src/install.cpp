#include "dvlinit/pipeline/install.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/json.hpp"
#include "dvlinit/core/protocol.hpp"
#include "dvlinit/core/so3.hpp"

namespace dvlinit::pipeline {

namespace {

/// Catmull-Rom interpolation of a regular series at fractional index x: samples first .. first + 3
/// with weights w, so that v(x) = sum w_m v[first + m]. The one interpolation of shift_series.
struct CatmullRom {
  Eigen::Index first = 0;
  std::array<double, 4> w{};
};
CatmullRom catmull_rom(double x) {
  CatmullRom cr;
  const double f = std::floor(x), u = x - f;
  cr.first = static_cast<Eigen::Index>(f) - 1;
  cr.w = {0.5 * (-u + 2 * u * u - u * u * u), 0.5 * (2 - 5 * u * u + 3 * u * u * u),
          0.5 * (u + 4 * u * u - 3 * u * u * u), 0.5 * (-u * u + u * u * u)};
  return cr;
}

/// Catmull-Rom value of column series s at fractional index x (clamped).
Vec3 sample_at(const Series3& s, double x) {
  const Eigen::Index n = s.rows();
  if (x <= 0) return s.row(0).transpose();
  if (x >= n - 1) return s.row(n - 1).transpose();
  const CatmullRom cr = catmull_rom(x);
  Vec3 v = Vec3::Zero();
  for (int m = 0; m < 4; ++m)
    v += cr.w[static_cast<std::size_t>(m)] *
         s.row(std::clamp<Eigen::Index>(cr.first + m, 0, n - 1)).transpose();
  return v;
}

/// The fraction of a white series' variance that Catmull-Rom interpolation at a fractional index
/// x removes: 1 - the sum of its squared weights (0 at whole samples, 36 % at half a sample).
/// Compared against an interpolated series, white noise looks smaller at a fractional shift:
/// added back (applied_rms), no shift is favoured for the fraction alone.
double white_variance_loss(double x) {
  const CatmullRom cr = catmull_rom(x);
  double s = 0.0;
  for (double w : cr.w) s += w * w;
  return 1 - s;
}

/// The white part of a series' noise, summed over its axes: the mean square of its second
/// differences / 6 (a smooth signal contributes little to them) [(m/s)^2].
double white_noise_variance(const Series3& v) {
  const Eigen::Index n = v.rows();
  if (n < 3) return 0.0;
  const Series3 d2 = v.topRows(n - 2) - 2 * v.middleRows(1, n - 2) + v.bottomRows(n - 2);
  return d2.squaredNorm() / static_cast<double>(n - 2) / 6.0;
}

/// The fit's linear parameters for a fixed dt: l_b (3), dtheta (3, rad).
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

/// One log of the fit: the DVL and the reference in the body frame and the body rates, on one
/// regular grid.
struct FitLog {
  const Series3* dvl;
  const Series3* ref;
  const Series3* rates;
  double rate_hz;
};

/// The rows of sample i for a time offset dt: v_dvl(i) - v_ref(i + dt) = [omega]x l - [v]x dtheta;
/// false where i + dt falls outside [1, n - 2] (no extrapolation).
bool row_at(const FitLog& g, Eigen::Index i, double dt, Eigen::Matrix<double, 3, 6>& A, Vec3& b) {
  const double x = i + dt * g.rate_hz;
  if (x < 1 || x > static_cast<double>(g.ref->rows()) - 2) return false;
  const Vec3 v = sample_at(*g.ref, x), w = sample_at(*g.rates, x);
  A.block<3, 3>(0, 0) = skew(w);   // omega x l
  A.block<3, 3>(0, 3) = -skew(v);  // dtheta x v
  b = g.dvl->row(i).transpose() - v;
  return true;
}

/// The normal equations of a set of rows: what any union of blocks sums to.
struct Sums {
  Mat6 AtA = Mat6::Zero();
  Vec6 Atb = Vec6::Zero();
  double btb = 0.0;
  int rows = 0;
  Sums& operator+=(const Sums& o) {
    AtA += o.AtA, Atb += o.Atb, btb += o.btb, rows += o.rows;
    return *this;
  }
  Sums operator-(const Sums& o) const {
    Sums d = *this;
    d.AtA -= o.AtA, d.Atb -= o.Atb, d.btb -= o.btb, d.rows -= o.rows;
    return d;
  }
};

/// A time block: samples [begin, end) of one log.
struct Block {
  std::size_t log = 0;
  Eigen::Index begin = 0, end = 0;
};

/// The (l_b, dtheta) of a set of rows with the prior's weights (prior_weight), and the data's
/// residual sum of squares there.
struct Solution {
  Vec6 x = Vec6::Zero();
  double rss = 0.0;
};
Solution solve(const Sums& s, const Vec6& prior_w) {
  Mat6 M = s.AtA;
  M.diagonal() += prior_w;
  Solution out;
  out.x = M.ldlt().solve(s.Atb);
  out.rss = std::max(0.0, s.btb - 2 * out.x.dot(s.Atb) + out.x.dot(s.AtA * out.x));
  return out;
}

/// Block ranges [first, second) of a set of blocks.
using Ranges = std::vector<std::pair<int, int>>;

/// The sums of every block at every dt of the search grid, as prefix sums over the blocks: the
/// profile of any union of blocks costs one 6x6 solve per grid point, not a pass over its data.
class Profiles {
 public:
  Profiles(const std::vector<FitLog>& logs, const std::vector<Block>& blocks,
           const InstallOptions& opt)
      : logs_(logs), blocks_(blocks) {
    const int steps = static_cast<int>(std::round(opt.max_dt_s / opt.grid_step_s));
    step_ = opt.grid_step_s;
    for (int k = -steps; k <= steps; ++k) grid_.push_back(k * opt.grid_step_s);
    prefix_.assign(grid_.size(), std::vector<Sums>(blocks.size() + 1));
    for (std::size_t g = 0; g < grid_.size(); ++g)
      for (std::size_t b = 0; b < blocks.size(); ++b) {
        prefix_[g][b + 1] = prefix_[g][b];
        prefix_[g][b + 1] += sums(blocks[b], grid_[g]);
      }
  }
  /// The rows of one block at any dt (one pass over its samples).
  Sums sums(const Block& blk, double dt) const {
    Sums s;
    Eigen::Matrix<double, 3, 6> A;
    Vec3 b;
    const FitLog& g = logs_[blk.log];
    for (Eigen::Index i = blk.begin; i < blk.end; ++i)
      if (row_at(g, i, dt, A, b)) {
        s.AtA += A.transpose() * A;
        s.Atb += A.transpose() * b;
        s.btb += b.squaredNorm();
        s.rows += 3;
      }
    return s;
  }
  Sums at(std::size_t g, const Ranges& r) const {
    Sums s;
    for (const auto& [a, b] : r) s += prefix_[g][b] - prefix_[g][a];
    return s;
  }
  const std::vector<double>& grid() const { return grid_; }
  double step() const { return step_; }
  const std::vector<Block>& blocks() const { return blocks_; }
  const std::vector<FitLog>& logs() const { return logs_; }

 private:
  const std::vector<FitLog>& logs_;
  const std::vector<Block>& blocks_;
  std::vector<double> grid_;
  double step_ = 0.0;
  std::vector<std::vector<Sums>> prefix_;  ///< [grid point][block]: sum of the blocks before
};

/// The best dt of the grid for a set of blocks, refined by a parabola through the best point and
/// its neighbours, with (l_b, dtheta) interpolated there, and the profile's curvature (d2 RSS /
/// d dt2; <= 0: no minimum).
struct DtSearch {
  double dt = 0.0, curvature = 0.0, rss = 0.0;
  Vec6 x = Vec6::Zero();
};

/// The profile averaged over one sample period in dt (trapezoid over the grid points of a period).
/// Interpolating a series at a fraction of a sample is exact at whole samples only, so the
/// profile has a ripple of one sample's period, whose minima at whole samples (refined to +-0.07 s
/// by the parabola) won where a log says little about dt. The average over a period removes any
/// such ripple and leaves a quadratic's minimum and curvature as they are.
std::vector<double> period_average(const std::vector<Solution>& sol, int per_period) {
  const int n = static_cast<int>(sol.size());
  std::vector<double> out(sol.size());
  const int h = per_period / 2;
  for (int g = 0; g < n; ++g) {
    double sum = 0, wsum = 0;
    for (int k = -h; k <= h; ++k) {
      const int j = std::clamp(g + k, 0, n - 1);
      const double w = (per_period % 2 == 0 && std::abs(k) == h) ? 0.5 : 1.0;
      sum += w * sol[static_cast<std::size_t>(j)].rss, wsum += w;
    }
    out[static_cast<std::size_t>(g)] = sum / wsum;
  }
  return out;
}

DtSearch search_dt(const Profiles& p, const Ranges& r, const Vec6& prior_w) {
  const auto& grid = p.grid();
  std::vector<Solution> sol;
  for (std::size_t g = 0; g < grid.size(); ++g) sol.push_back(solve(p.at(g, r), prior_w));
  const int per_period =
      std::max(1, static_cast<int>(std::lround(1.0 / (p.logs().front().rate_hz * p.step()))));
  const std::vector<double> rss = period_average(sol, per_period);
  std::size_t best = std::min_element(rss.begin(), rss.end()) - rss.begin();
  best = std::clamp<std::size_t>(best, 1, grid.size() - 2);
  const double h = p.step(), r0 = rss[best - 1], r1 = rss[best], r2 = rss[best + 1];
  DtSearch out;
  out.curvature = (r0 - 2 * r1 + r2) / (h * h);
  out.dt = grid[best];
  double u = 0;  // offset from the best grid point, in steps
  if (out.curvature > 0) u = std::clamp(0.5 * (r0 - r2) / (r0 - 2 * r1 + r2), -1.0, 1.0);
  out.dt += u * h;
  const Solution& nb = sol[u >= 0 ? best + 1 : best - 1];
  out.x = sol[best].x + std::abs(u) * (nb.x - sol[best].x);
  out.rss = r1 + 0.5 * out.curvature * h * h * u * u + 0.5 * (r2 - r0) * u;
  return out;
}

/// The exact fit at one dt over a set of blocks: its solution, normal matrix and residuals (in
/// sample order, x y z interleaved).
struct Fit {
  Solution sol;
  Sums sums;
  std::vector<double> residual;
};

Fit fit_blocks(const Profiles& p, const Ranges& r, double dt, const Vec6& prior_w) {
  Fit f;
  for (const auto& [a, b] : r)
    for (int k = a; k < b; ++k) f.sums += p.sums(p.blocks()[k], dt);
  f.sol = solve(f.sums, prior_w);
  Eigen::Matrix<double, 3, 6> A;
  Vec3 b;
  for (const auto& [a, e] : r)
    for (int k = a; k < e; ++k) {
      const Block& blk = p.blocks()[k];
      for (Eigen::Index i = blk.begin; i < blk.end; ++i)
        if (row_at(p.logs()[blk.log], i, dt, A, b)) {
          const Vec3 res = b - A * f.sol.x;
          for (int c = 0; c < 3; ++c) f.residual.push_back(res[c]);
        }
    }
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

/// Time blocks per log of the jackknife.
constexpr int kJackknifeBlocks = 10;
/// The shortest time block of estimate_install [s] (a log of 400 s has 10 blocks of 40 s).
constexpr double kBlockS = 30.0;

/// The prior's weights in the normal equations: on dtheta, relative to a nominal 0.05 m/s
/// residual (it only decides the rotation about the velocity, which a straight run leaves free).
Vec6 prior_weight(const InstallOptions& opt) {
  const double prior_rad = opt.rotation_prior_deg * kDegToRad;
  Vec6 w = Vec6::Zero();
  w.tail<3>().setConstant((0.05 / prior_rad) * (0.05 / prior_rad));
  return w;
}

/// The estimate of one set of blocks (a segment, or all logs) with its sigmas: the model's, each
/// of dt and l_b widened to a delete-a-group jackknife's where that is larger.
struct SegmentFit {
  double dt = 0.0, dt_sigma = 0.0, rss = 0.0, rho = 0.0;
  int rows = 0;
  Vec3 lever = Vec3::Zero(), lever_sigma = Vec3::Zero(), rot_rad = Vec3::Zero(),
       rot_sigma_rad = Vec3::Zero();
};

/// Delete-a-group jackknife: the estimate again without each group of blocks, and
/// sigma^2 = (m - 1) / m * sum (theta_k - mean)^2 over the m replicates.
void widen_by_jackknife(const Profiles& p, const Ranges& seg, const Ranges& groups,
                        const Vec6& prior_w, SegmentFit& f) {
  std::vector<double> dts;
  std::vector<Vec3> levers;
  for (const auto& [g0, g1] : groups) {
    Ranges rest;
    for (const auto& [a, b] : seg) {  // the segment without [g0, g1)
      if (a < std::min(b, g0)) rest.push_back({a, std::min(b, g0)});
      if (std::max(a, g1) < b) rest.push_back({std::max(a, g1), b});
    }
    const DtSearch r = search_dt(p, rest, prior_w);
    dts.push_back(r.dt);
    levers.push_back(r.x.head<3>());
  }
  const auto m = static_cast<double>(dts.size());
  if (m < 2) return;
  double dt_mean = 0;
  Vec3 l_mean = Vec3::Zero();
  for (std::size_t i = 0; i < dts.size(); ++i) dt_mean += dts[i] / m, l_mean += levers[i] / m;
  double dt_ss = 0;
  Vec3 l_ss = Vec3::Zero();
  for (std::size_t i = 0; i < dts.size(); ++i) {
    dt_ss += (dts[i] - dt_mean) * (dts[i] - dt_mean);
    l_ss += (levers[i] - l_mean).cwiseAbs2();
  }
  f.dt_sigma = std::max(f.dt_sigma, std::sqrt((m - 1) / m * dt_ss));
  f.lever_sigma = f.lever_sigma.cwiseMax(((m - 1) / m * l_ss).cwiseSqrt());
}

/// The model's estimate and sigmas of a set of blocks (install.hpp's file comment), without the
/// jackknife.
SegmentFit fit_segment(const Profiles& p, const Ranges& seg, const Vec6& prior_w) {
  const DtSearch best = search_dt(p, seg, prior_w);
  const Fit f = fit_blocks(p, seg, best.dt, prior_w);
  SegmentFit out;
  out.dt = best.dt;
  out.rows = f.sums.rows;
  out.rss = f.sol.rss;
  const int dof = std::max(1, f.sums.rows - 7);
  const double sigma2 = f.sol.rss / dof;
  out.rho = pooled_lag1_autocorrelation(f.residual);
  const double inflate = std::sqrt((1 + out.rho) / (1 - out.rho));
  // The data's information; a direction the rows leave free (no rotation: no lever arm) gets a
  // huge variance, not NaN.
  const Mat6 info = f.sums.AtA + 1e-12 * std::max(f.sums.AtA.trace(), 1e-30) * Mat6::Identity();
  const Mat6 cov = sigma2 * info.ldlt().solve(Mat6::Identity());
  out.dt_sigma = best.curvature > 0 ? inflate * std::sqrt(2 * sigma2 / best.curvature) : INFINITY;
  out.lever = f.sol.x.head<3>();
  out.rot_rad = f.sol.x.segment<3>(3);
  for (int i = 0; i < 3; ++i) {
    out.lever_sigma[i] = inflate * std::sqrt(std::max(0.0, cov(i, i)));
    out.rot_sigma_rad[i] = inflate * std::sqrt(std::max(0.0, cov(3 + i, 3 + i)));
  }
  return out;
}

/// The blocks of one log of n samples: kJackknifeBlocks x m of them, m the most that keeps each
/// at least block_samples long (at least 1).
void add_blocks(std::size_t log, Eigen::Index n, double block_samples, std::vector<Block>& out) {
  const int m = std::max(1, static_cast<int>(std::floor(n / (kJackknifeBlocks * block_samples))));
  const int count = kJackknifeBlocks * m;
  for (int b = 0; b < count; ++b) out.push_back({log, n * b / count, n * (b + 1) / count});
}

/// Jackknife groups of a block range: min(kJackknifeBlocks, its blocks) contiguous groups.
Ranges groups_of(int b0, int b1) {
  const int c = b1 - b0, g = std::min(kJackknifeBlocks, c);
  Ranges out;
  for (int k = 0; k < g; ++k) out.push_back({b0 + c * k / g, b0 + c * (k + 1) / g});
  return out;
}

/// A segment of one log with an offset of its own: its blocks and the sample its offset starts at.
struct Segment {
  Ranges blocks;
  Eigen::Index first_sample = 0;
};

/// The sample where a jump between fits a (before) and b (after) falls, searched over samples
/// [lo, hi): the split with the least residual, each side under its own fit.
Eigen::Index locate_jump(const Profiles& p, Eigen::Index lo, Eigen::Index hi, const DtSearch& a,
                         const DtSearch& b) {
  const FitLog& g = p.logs().front();
  Eigen::Matrix<double, 3, 6> A;
  Vec3 r;
  std::vector<double> ea, eb;  // per sample: residual^2 under each (0 where a row is missing)
  for (Eigen::Index i = lo; i < hi; ++i) {
    ea.push_back(row_at(g, i, a.dt, A, r) ? (r - A * a.x).squaredNorm() : 0.0);
    eb.push_back(row_at(g, i, b.dt, A, r) ? (r - A * b.x).squaredNorm() : 0.0);
  }
  double cost = std::accumulate(eb.begin(), eb.end(), 0.0), best = cost;
  Eigen::Index at = lo;
  for (std::size_t k = 0; k < ea.size(); ++k) {
    cost += ea[k] - eb[k];  // sample lo + k now before the jump
    if (cost < best) best = cost, at = lo + static_cast<Eigen::Index>(k) + 1;
  }
  return at;
}

/// Binary segmentation of blocks [b0, b1) of the one log of p (file comment of install.hpp):
/// the segments, in time order.
void segment_log(const Profiles& p, int b0, int b1, Eigen::Index first_sample, const Vec6& prior_w,
                 const AutoInstallOptions& opt, std::vector<Segment>& out) {
  const auto& blocks = p.blocks();
  const double rate = p.logs().front().rate_hz;
  const double block_s = (blocks.front().end - blocks.front().begin) / rate;
  const int min_blocks = std::max(3, static_cast<int>(std::ceil(opt.min_segment_s / block_s)));
  if (!opt.jumps || b1 - b0 < 2 * min_blocks) {
    out.push_back({{{b0, b1}}, first_sample});
    return;
  }
  const SegmentFit whole = fit_segment(p, {{b0, b1}}, prior_w);
  double best_gain = 0;
  int split = -1;
  DtSearch left, right;
  for (int k = b0 + min_blocks; k <= b1 - min_blocks; ++k) {
    const DtSearch l = search_dt(p, {{b0, k}}, prior_w), r = search_dt(p, {{k, b1}}, prior_w);
    const double gain = whole.rss - l.rss - r.rss;
    if (gain > best_gain) best_gain = gain, split = k, left = l, right = r;
  }
  if (split < 0) {
    out.push_back({{{b0, b1}}, first_sample});
    return;
  }
  // The split's own residuals set the scale (a jump inflates the whole log's), and each side's
  // offset has its jackknife sigma: slow errors move a segment's offset more than its residuals
  // say.
  SegmentFit fl = fit_segment(p, {{b0, split}}, prior_w),
             fr = fit_segment(p, {{split, b1}}, prior_w);
  const double rho = std::max(fl.rho, fr.rho);
  const double scale =
      (fl.rss + fr.rss) / std::max(1, fl.rows + fr.rows - 14) * (1 + rho) / (1 - rho);
  widen_by_jackknife(p, {{b0, split}}, groups_of(b0, split), prior_w, fl);
  widen_by_jackknife(p, {{split, b1}}, groups_of(split, b1), prior_w, fr);
  const double apart = std::abs(fl.dt - fr.dt) / std::hypot(fl.dt_sigma, fr.dt_sigma);
  if (best_gain < opt.jump_threshold * scale || apart < opt.jump_sigmas) {
    out.push_back({{{b0, b1}}, first_sample});
    return;
  }
  // The jump's sample, in the blocks either side of the split; the block it falls in belongs to
  // neither fit (it holds both offsets).
  const Eigen::Index at = locate_jump(p, blocks[split - 1].begin, blocks[split].end, left, right);
  int mixed = at < blocks[split].begin ? split - 1 : split;
  if (at == blocks[split].begin) mixed = -1;
  segment_log(p, b0, mixed < 0 ? split : mixed, first_sample, prior_w, opt, out);
  segment_log(p, mixed < 0 ? split : mixed + 1, b1, at, prior_w, opt, out);
}

/// The posterior of a Gaussian prior and an independent estimate: mean and sigma.
std::pair<double, double> combine(double prior, double prior_sd, double est, double est_sd) {
  if (!(est_sd > 0) || !std::isfinite(est_sd)) return {prior, prior_sd};
  const double wp = 1 / (prior_sd * prior_sd), we = 1 / (est_sd * est_sd);
  return {(wp * prior + we * est) / (wp + we), std::sqrt(1 / (wp + we))};
}

/// RMS of the corrected DVL with the terms applied against the reference [m/s], corrected for
/// the interpolation of the shift (white_variance_loss; white: white_noise_variance of v_hat).
double applied_rms(const Series3& v_hat, const Series3& v_ref, const Series3& omega, double rate_hz,
                   double t0_s, double white, const InstallTerms& terms) {
  const Series3 e = remove_lever_arm(shift_series(v_hat, rate_hz, terms, t0_s), omega, terms,
                                     ResidualRotation::absorbed_by_method) -
                    v_ref;
  const Eigen::Index n = e.rows();
  double ss = e.squaredNorm();
  for (Eigen::Index i = 0; i < n; ++i)
    ss += white * white_variance_loss(terms.dt_at(t0_s + i / rate_hz) * rate_hz);
  return std::sqrt(ss / static_cast<double>(std::max<Eigen::Index>(1, n)));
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
  std::vector<FitLog> logs;
  std::vector<Block> blocks;
  Ranges groups;
  for (std::size_t k = 0; k < trajs.size(); ++k) {
    logs.push_back({&trajs[k].v_b_dvl, &trajs[k].v_b_gt, &rates[k], trajs[k].rate_hz});
    const int b0 = static_cast<int>(blocks.size());
    add_blocks(k, static_cast<Eigen::Index>(trajs[k].size()), kBlockS * trajs[k].rate_hz, blocks);
    const Ranges g = groups_of(b0, static_cast<int>(blocks.size()));
    groups.insert(groups.end(), g.begin(), g.end());
  }
  const Vec6 prior_w = prior_weight(opt);
  const Profiles p(logs, blocks, opt);
  const Ranges all{{0, static_cast<int>(blocks.size())}};
  SegmentFit f = fit_segment(p, all, prior_w);
  // The model's own sigmas hold only where its errors are the residuals' noise; where the log
  // barely determines dt, slow errors the model does not know move the estimate far more. A
  // delete-a-block jackknife over the logs' time blocks measures that spread: each sigma is the
  // larger of the two.
  widen_by_jackknife(p, all, groups, prior_w, f);
  terms.dt_s = f.dt;
  terms.dt_sigma_s = f.dt_sigma;
  terms.lever_arm_m = f.lever;
  terms.lever_arm_sigma_m = f.lever_sigma;
  terms.rotation_deg = f.rot_rad * kRadToDeg;
  terms.rotation_sigma_deg = f.rot_sigma_rad * kRadToDeg;
  terms.residual_rms_mps = std::sqrt(f.rss / (f.rows / 3));
  return terms;
}

Series3 shift_series(const Series3& v, double rate_hz, double dt_s) {
  Series3 out(v.rows(), 3);
  for (Eigen::Index i = 0; i < v.rows(); ++i)
    out.row(i) = sample_at(v, i - dt_s * rate_hz).transpose();
  return out;
}

Series3 shift_series(const Series3& v, double rate_hz, const InstallTerms& terms, double t0_s) {
  if (terms.jumps.empty()) return shift_series(v, rate_hz, terms.dt_s);
  Series3 out(v.rows(), 3);
  for (Eigen::Index i = 0; i < v.rows(); ++i)
    out.row(i) = sample_at(v, i - terms.dt_at(t0_s + i / rate_hz) * rate_hz).transpose();
  return out;
}

double InstallTerms::dt_at(double t_s) const {
  double dt = dt_s;
  for (const auto& j : jumps)
    if (t_s >= j.at_s) dt = j.dt_s;
  return dt;
}

namespace {

/// Jumps of the time offset as JSON: [{at_s, dt_s, dt_sigma_s}, ...].
nlohmann::ordered_json jumps_json(const std::vector<TimeOffsetJump>& jumps) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const auto& j : jumps)
    out.push_back({{"at_s", j.at_s}, {"dt_s", j.dt_s}, {"dt_sigma_s", j.dt_sigma_s}});
  return out;
}

/// The terms' values for the four choices of what to apply: dt (its segments) and the lever arm,
/// each on or off; a term off is 0, its sigma the prior's about 0.
InstallTerms choose(const InstallTerms& all, const InstallPrior& prior, bool dt, bool lever) {
  InstallTerms t;
  if (dt)
    t.dt_s = all.dt_s, t.dt_sigma_s = all.dt_sigma_s, t.jumps = all.jumps;
  else
    t.dt_sigma_s = std::hypot(prior.dt_sd_s, prior.dt_s);
  if (lever)
    t.lever_arm_m = all.lever_arm_m, t.lever_arm_sigma_m = all.lever_arm_sigma_m;
  else
    t.lever_arm_sigma_m =
        (prior.lever_arm_sd_m.cwiseAbs2() + prior.lever_arm_m.cwiseAbs2()).cwiseSqrt();
  return t;
}

/// The log's own estimate, segment by segment (with jumps), the lever arm and rotation combined
/// over segments by their inverse variances.
InstallTerms estimate_segments(const Profiles& p, const std::vector<Segment>& segs, double rate_hz,
                               double t0_s, const Vec6& prior_w, std::vector<SegmentFit>& fits) {
  InstallTerms est;
  Vec3 wl = Vec3::Zero(), wr = Vec3::Zero(), sl = Vec3::Zero(), sr = Vec3::Zero();
  double rss = 0;
  int rows = 0;
  for (const Segment& seg : segs) {
    SegmentFit f = fit_segment(p, seg.blocks, prior_w);
    widen_by_jackknife(p, seg.blocks, groups_of(seg.blocks[0].first, seg.blocks[0].second), prior_w,
                       f);
    if (fits.empty())
      est.dt_s = f.dt, est.dt_sigma_s = f.dt_sigma;
    else
      est.jumps.push_back({t0_s + seg.first_sample / rate_hz, f.dt, f.dt_sigma});
    for (int i = 0; i < 3; ++i) {
      const double a = 1 / std::max(1e-12, f.lever_sigma[i] * f.lever_sigma[i]),
                   b = 1 / std::max(1e-12, f.rot_sigma_rad[i] * f.rot_sigma_rad[i]);
      wl[i] += a, sl[i] += a * f.lever[i], wr[i] += b, sr[i] += b * f.rot_rad[i];
    }
    rss += f.rss, rows += f.rows;
    fits.push_back(f);
  }
  est.lever_arm_m = sl.cwiseQuotient(wl);
  est.lever_arm_sigma_m = wl.cwiseInverse().cwiseSqrt();
  est.rotation_deg = sr.cwiseQuotient(wr) * kRadToDeg;
  est.rotation_sigma_deg = wr.cwiseInverse().cwiseSqrt() * kRadToDeg;
  est.residual_rms_mps = rows > 0 ? std::sqrt(rss / (rows / 3)) : 0.0;
  return est;
}

/// One term judged against its prior: what is applied, its sigma, the ratio and the source.
struct Judged {
  double value, sigma, ratio;
  std::string source;
};
Judged judge(double prior, double prior_sd, double est, double est_sd,
             const AutoInstallOptions& opt) {
  const auto [mean, sd] = combine(prior, prior_sd, est, est_sd);
  const double ratio = sd / prior_sd;
  // Where the log and the prior disagree, neither answers: the term is not applied.
  if (std::isfinite(est_sd) &&
      std::abs(est - prior) > opt.conflict_sigmas * std::hypot(est_sd, prior_sd))
    return {0.0, est_sd, ratio, "conflict"};
  if (ratio < opt.determined_ratio) return {mean, sd, ratio, "log"};
  return {prior, prior_sd, ratio, prior == 0 ? "none" : "prior"};
}

}  // namespace

AutoInstall estimate_install_auto(const Series3& v_hat, const Series3& v_ref,
                                  const Series3* omega_b, double rate_hz, double t0_s,
                                  const InstallPrior& prior, const AutoInstallOptions& opt,
                                  const std::string& log) {
  if (!prior.stated)
    throw ConfigError(
        "--install auto: the sensor profile states no prior of the installation's time offset and "
        "lever arm: add a table [installation] with time_offset_s, time_offset_sd_s, lever_arm_m "
        "and lever_arm_sd_m (configs/sensors/generic.toml has one)");
  AutoInstall out;
  out.log = log;
  out.has_body_rates = omega_b != nullptr;
  const Series3 zero = Series3::Zero(v_hat.rows(), 3);
  const Series3& omega = omega_b ? *omega_b : zero;
  const Eigen::Index n = v_hat.rows();
  const double block_samples = opt.block_s * rate_hz;
  InstallTerms& est = out.estimate;
  est.raw_rms_mps = std::sqrt((v_hat - v_ref).squaredNorm() / std::max<Eigen::Index>(1, n));
  est.yaw_rate_rms_dps =
      std::sqrt(omega.col(2).squaredNorm() / std::max<Eigen::Index>(1, n)) * kRadToDeg;
  std::vector<SegmentFit> fits;
  if (omega_b && n >= 2 * kJackknifeBlocks && block_samples > 0) {
    const std::vector<FitLog> logs{{&v_hat, &v_ref, omega_b, rate_hz}};
    std::vector<Block> blocks;
    add_blocks(0, n, std::min(block_samples, n / double(kJackknifeBlocks)), blocks);
    const Profiles p(logs, blocks, opt.fit);
    const Vec6 prior_w = prior_weight(opt.fit);
    std::vector<Segment> segs;
    segment_log(p, 0, static_cast<int>(blocks.size()), 0, prior_w, opt, segs);
    const InstallTerms e = estimate_segments(p, segs, rate_hz, t0_s, prior_w, fits);
    const double raw = est.raw_rms_mps, yaw = est.yaw_rate_rms_dps;
    est = e;
    est.raw_rms_mps = raw, est.yaw_rate_rms_dps = yaw;
  }
  // Each term against its prior; without a fit (no body rates, too short) nothing is determined.
  InstallTerms all;
  for (std::size_t k = 0; k < std::max<std::size_t>(1, fits.size()); ++k) {
    const bool fitted = k < fits.size();
    const Judged j = judge(prior.dt_s, prior.dt_sd_s, fitted ? fits[k].dt : 0.0,
                           fitted ? fits[k].dt_sigma : INFINITY, opt);
    out.dt_ratio.push_back(j.ratio);
    out.dt_source.push_back(j.source);
    if (k == 0)
      all.dt_s = j.value, all.dt_sigma_s = j.sigma;
    else
      all.jumps.push_back({est.jumps[k - 1].at_s, j.value, j.sigma});
  }
  for (int i = 0; i < 3; ++i) {
    const Judged j = judge(prior.lever_arm_m[i], prior.lever_arm_sd_m[i], est.lever_arm_m[i],
                           fits.empty() ? INFINITY : est.lever_arm_sigma_m[i], opt);
    out.lever_ratio[i] = j.ratio;
    out.lever_source[i] = j.source;
    all.lever_arm_m[i] = j.value, all.lever_arm_sigma_m[i] = j.sigma;
  }
  if (!omega_b) all.lever_arm_m.setZero();  // no body rate: no lever arm can be removed
  // Never worse on the log's own fit: of the four choices, the one with the least residual.
  const double white = white_noise_variance(v_hat);
  out.rms_before_mps = applied_rms(v_hat, v_ref, omega, rate_hz, t0_s, white, InstallTerms{});
  double best = out.rms_before_mps;
  bool use_dt = false, use_lever = false;
  for (const auto& [d, l] : {std::pair{true, true}, {true, false}, {false, true}}) {
    const double r =
        applied_rms(v_hat, v_ref, omega, rate_hz, t0_s, white, choose(all, prior, d, l));
    if (r < best) best = r, use_dt = d, use_lever = l;
  }
  out.applied = choose(all, prior, use_dt, use_lever);
  out.rms_after_mps = best;
  if (!use_dt)
    for (auto& s : out.dt_source)
      if (s == "log" || s == "prior") s = "refused";
  if (!use_lever)
    for (auto& s : out.lever_source)
      if (s == "log" || s == "prior") s = omega_b ? "refused" : "none";
  return out;
}

nlohmann::ordered_json AutoInstall::to_json() const {
  const auto& v = vec_json;
  const nlohmann::ordered_json jumps = jumps_json(applied.jumps);
  nlohmann::ordered_json est = estimate.to_json();
  est.erase("protocol");
  est.erase("model");
  est.erase("trajectories");
  return {{"mode", "auto"},
          {"log", log},
          {"has_body_rates", has_body_rates},
          {"applied",
           {{"dt_s", applied.dt_s},
            {"dt_sigma_s", applied.dt_sigma_s},
            {"jumps", jumps},
            {"lever_arm_m", v(applied.lever_arm_m)},
            {"lever_arm_sigma_m", v(applied.lever_arm_sigma_m)}}},
          {"source", {{"dt", dt_source}, {"lever_arm", lever_source}}},
          {"posterior_over_prior_sigma", {{"dt", dt_ratio}, {"lever_arm", v(lever_ratio)}}},
          {"rms_before_mps", rms_before_mps},
          {"rms_after_mps", rms_after_mps},
          {"estimate", est}};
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
  nlohmann::ordered_json j{
      {"protocol", kProtocol},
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
  if (!jumps.empty()) j["jumps"] = jumps_json(jumps);
  return j;
}

}  // namespace dvlinit::pipeline
