/// The installation posterior (install_posterior.hpp). Data flows: prior (T0, x0, P) and the
/// window -> the start (the prior's rotation and terms; dt the mode of its grid, the other terms
/// fitted at each) -> Gauss-Newton steps on SO(3) x R^10 with per-axis weights from the residuals
/// and the errors-in-variables correction -> the noise (weights, and the DVL's and the reference's
/// from the residuals' differences) re-estimated at the new solution -> ... -> the sandwich
/// covariance in the prior's coordinates: the apparent terms (sigma (a)) -> by the systematic
/// step, the installation's (sigma (b)).
#include "dvlinit/pipeline/install_posterior.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include "dvlinit/core/so3.hpp"
#include "dvlinit/noise/noise_model.hpp"

namespace dvlinit::pipeline {

TermPrior13 profile_prior13(const SensorProfile& profile) {
  const TermPrior p = profile_prior(profile);
  TermPrior13 out;
  out.T0 = p.T0;
  out.mean.head<9>() = p.mean;
  out.covariance.topLeftCorner<9, 9>() = p.covariance;
  if (profile.installation.stated) {
    const InstallPrior& i = profile.installation;
    out.mean[9] = i.dt_s;
    out.mean.tail<3>() = i.lever_arm_m;
    out.covariance(9, 9) = i.dt_sd_s * i.dt_sd_s;
    out.covariance.bottomRightCorner<3, 3>() = i.lever_arm_sd_m.cwiseAbs2().asDiagonal();
  }
  return out;
}

SystematicPrior13 systematic_prior13(const SensorProfile& profile) {
  const SystematicPrior s = systematic_prior(profile);
  SystematicPrior13 out;
  out.mean.head<9>() = s.mean;
  out.covariance.topLeftCorner<9, 9>() = s.covariance;
  return out;
}

InstallPosteriorOptions posterior_options(const SensorProfile& profile) {
  InstallPosteriorOptions o;
  o.white_noise = profile.white_noise;
  o.install = profile.installation.stated;
  return o;
}

InstallTerms install_terms_of(const Correction& c) {
  InstallTerms t;
  if (!c.estimates_install) return t;
  t.dt_s = c.dt_s;
  t.dt_sigma_s = c.dt_sigma_s();
  t.lever_arm_m = c.lever_arm_m;
  t.lever_arm_sigma_m = c.lever_arm_sigma_m();
  return t;
}

namespace {

using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;

/// The DVL's series at a fractional sample x of a series of n: a Lanczos kernel (a windowed sinc)
/// of 2 x 8 taps, normalised to a unit sum so that a constant passes unchanged; within 8 samples
/// of an end, of as many as fit (at least 2 x 2; none: taps = 0). Unlike a short interpolator
/// (Catmull-Rom keeps 64 % of white noise's variance half-way between samples), it is nearly
/// all-pass: the DVL's white noise keeps its variance at every shift (within 3 %), so that the
/// objective over dt has no ripple of one sample's period from the noise alone, which on a window
/// with little excitation would make a wrong dt look sure.
constexpr int kMaxHalfTaps = 8;
struct Shift {
  Eigen::Index first = 0;
  int taps = 0;
  std::array<double, 2 * kMaxHalfTaps> w{};
};
Shift shift_kernel(double x, Eigen::Index n) {
  const double fl = std::floor(x);
  const auto i = static_cast<Eigen::Index>(fl);
  const auto a = static_cast<int>(std::min<Eigen::Index>({kMaxHalfTaps, i + 1, n - 1 - i}));
  Shift out;
  if (a < 2) return out;
  out.taps = 2 * a;
  out.first = i - (a - 1);
  const double f = x - fl;
  if (f < 1e-12) {  // on a sample
    out.w[static_cast<std::size_t>(a - 1)] = 1.0;
    return out;
  }
  double sum = 0.0;
  for (int m = 0; m < out.taps; ++m) {
    const double pu = kPi * (f + (a - 1) - m);  // pi (x - (first + m))
    const double w = a * std::sin(pu) * std::sin(pu / a) / (pu * pu);
    out.w[static_cast<std::size_t>(m)] = w;
    sum += w;
  }
  for (int m = 0; m < out.taps; ++m) out.w[static_cast<std::size_t>(m)] /= sum;
  return out;
}

/// The terms being estimated and their values.
struct State {
  Mat3 T = Mat3::Identity();
  Vec3 k = Vec3::Zero(), b = Vec3::Zero(), l = Vec3::Zero();
  double dt = 0.0;
  /// x13 in the prior's coordinates (theta = log(T T0^T)).
  Vec13 x(const Mat3& T0) const {
    Vec13 v;
    v << log_so3(T * T0.transpose()), k, b, dt, l;
    return v;
  }
  void step(const Vec13& dx, double max_dt) {
    T = project_to_so3(exp_so3(dx.head<3>()) * T);
    k += dx.segment<3>(3);
    b += dx.segment<3>(6);
    dt = std::clamp(dt + dx[9], -max_dt, max_dt);
    l += dx.tail<3>();
  }
};

/// What one pass over the window gives at a state.
struct Pass {
  Mat13 JtWJ = Mat13::Zero();
  Vec13 JtWr = Vec13::Zero();
  double rWr = 0.0;
  Series3 residuals;               ///< of the samples used, in order
  std::vector<Eigen::Index> used;  ///< their indices in the whole series
  double g0_sum = 0.0;             ///< sum of the interpolation's squared weights
  double g1_mean = 0.0;            ///< its mean lag-1 difference factor
  double slope_noise = 0.0;        ///< sum of the dt regressor's noise factors (pass())
};

/// The half-width of dt's regressor at sample g: about 1 s, at least 2 samples, within the series.
int slope_half_width(Eigen::Index g, Eigen::Index n, double rate_hz) {
  const auto h = std::max<Eigen::Index>(2, std::lround(rate_hz));
  return static_cast<int>(std::min({h, g, n - 1 - g}));
}

/// The least-squares slope of a series over samples g - h .. g + h [per s].
Vec3 slope(const Series3& v, Eigen::Index g, int h, double rate_hz) {
  Vec3 num = Vec3::Zero();
  double den = 0.0;
  for (int j = 1; j <= h; ++j) {
    num += j * (v.row(g + j) - v.row(g - j)).transpose();
    den += 2.0 * j * j;
  }
  return num * (rate_hz / den);
}

/// The window's data and what stays fixed while it is fitted.
struct Problem {
  const CalibrationData& data;
  const InstallPosteriorOptions& opt;
  std::vector<int> active;  ///< the terms fitted, in x13's order
  bool lever = false;       ///< the body rate is there: l_b acts

  Pass pass(const State& s, const Vec3& w, bool jacobian) const {
    Pass p;
    const Eigen::Index n_all = data.v_d_meas.rows();
    const double rate = data.rate_hz;
    std::vector<Vec3> rows;
    const Vec3 one_k = Vec3::Ones() + s.k;
    for (std::size_t j = 0; j < data.count; ++j) {
      const auto g = static_cast<Eigen::Index>(data.start + j);
      const Shift sh = shift_kernel(static_cast<double>(g) - s.dt * rate, n_all);
      if (sh.taps == 0 || g < 1 || g + 1 >= n_all) continue;
      Vec3 d = Vec3::Zero();
      double g0 = 0.0, c1 = 0.0;
      for (int m = 0; m < sh.taps; ++m) {
        const auto wm = sh.w[static_cast<std::size_t>(m)];
        d += wm * data.v_d_meas.row(sh.first + m).transpose();
        g0 += wm * wm;
        if (m > 0) c1 += wm * sh.w[static_cast<std::size_t>(m - 1)];
      }
      const Vec3 u = s.T * one_k.cwiseProduct(d);
      const Vec3 omega = lever ? Vec3(data.omega_b->row(g).transpose()) : Vec3::Zero();
      const Vec3 r = data.v_b_ref.row(g).transpose() - (u + s.b - omega.cross(s.l));
      rows.push_back(r);
      p.used.push_back(g);
      p.g0_sum += g0;
      p.g1_mean += 2.0 * (g0 - c1);
      p.rWr += r.cwiseProduct(w).dot(r);
      if (!jacobian) continue;
      Eigen::Matrix<double, 3, 13> J;
      J.block<3, 3>(0, 0) = -skew(u);  // d/d e of exp([e]x) u = -[u]x
      J.block<3, 3>(0, 3) = s.T * d.asDiagonal();
      J.block<3, 3>(0, 6) = Mat3::Identity();
      // dt's regressor: the rate of change of the velocity the DVL sees, v(t) + omega x l_b, from
      // the reference and the body rate (a local slope: its noise is not the residual's at this
      // sample, and over 2 h + 1 samples it carries 3 / (h (h + 1) (2 h + 1)) of the reference
      // noise's variance per rate^2, which build() takes off), not from the DVL's own samples,
      // whose noise would be in the regressor.
      const int h = slope_half_width(g, n_all, rate);
      const Vec3 omega_rate = lever ? slope(*data.omega_b, g, h, rate) : Vec3::Zero();
      J.col(9) = -(slope(data.v_b_ref, g, h, rate) + omega_rate.cross(s.l));
      p.slope_noise += 3.0 / (h * (h + 1.0) * (2.0 * h + 1.0));
      J.block<3, 3>(0, 10) = -skew(omega);  // d/dl of -omega x l
      const Eigen::Matrix<double, 13, 3> JtW = J.transpose() * w.asDiagonal();
      p.JtWJ += JtW * J;
      p.JtWr += JtW * r;
    }
    p.residuals.resize(static_cast<Eigen::Index>(rows.size()), 3);
    for (std::size_t i = 0; i < rows.size(); ++i)
      p.residuals.row(static_cast<Eigen::Index>(i)) = rows[i].transpose();
    if (!rows.empty()) p.g1_mean /= static_cast<double>(rows.size());
    return p;
  }
};

/// tr(W exp([e]x) T D S D T^T exp([e]x)^T), S the DVL noise's covariance in its own frame, with
/// its gradient and Hessian over (e, k) at e = 0, by central differences (a smooth function of six
/// variables, quadratic in k).
struct Trace {
  double value = 0.0;
  Eigen::Matrix<double, 6, 1> grad = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 6> hess = Eigen::Matrix<double, 6, 6>::Zero();
};
Trace noise_trace(const Mat3& T, const Vec3& k, const Vec3& w, const Mat3& S_dvl) {
  auto f = [&](const Eigen::Matrix<double, 6, 1>& z) {
    const Mat3 R = exp_so3(z.head<3>()) * T;
    const Mat3 D = (Vec3::Ones() + k + z.tail<3>()).asDiagonal();
    const Mat3 K = R * D * S_dvl * D * R.transpose();
    return w.dot(K.diagonal());
  };
  constexpr double h = 1e-3;
  Trace t;
  const Eigen::Matrix<double, 6, 1> z0 = Eigen::Matrix<double, 6, 1>::Zero();
  t.value = f(z0);
  for (int i = 0; i < 6; ++i) {
    Eigen::Matrix<double, 6, 1> ei = z0;
    ei[i] = h;
    t.grad[i] = (f(ei) - f(-ei)) / (2 * h);
    t.hess(i, i) = (f(ei) - 2 * t.value + f(-ei)) / (h * h);
    for (int j = 0; j < i; ++j) {
      Eigen::Matrix<double, 6, 1> ej = z0;
      ej[j] = h;
      t.hess(i, j) = t.hess(j, i) =
          (f(ei + ej) - f(ei - ej) - f(ej - ei) + f(-ei - ej)) / (4 * h * h);
    }
  }
  return t;
}

/// The DVL's white noise measured on the window, whatever its shape (beam level, per axis): over
/// consecutive samples, the residual's difference dr = dn_ref - A dn_dvl and the model's
/// da = dv + A dn_dvl share only the DVL's noise, so E[dr da^T] = -g1 A S A^T (the signal dv
/// cancels in expectation; g1 the interpolation's lag-1 factor). S (the DVL frame) is that, turned
/// back by A = T D, kept positive semi-definite; rel_var the relative variance of its scale (the
/// spread of the per-pair products over their count, 1.5 for the correlation of consecutive
/// differences).
struct DvlNoise {
  Mat3 S = Mat3::Zero();
  double rel_var = 0.0;
  Mat3 S_ref =
      Mat3::Zero();  ///< the reference's white noise (body frame): (E[dr dr^T] - g1 A S A^T) / 2
};
DvlNoise dvl_noise(const Pass& p, const CalibrationData& data, const State& s) {
  DvlNoise out;
  Mat3 M = Mat3::Zero();
  std::vector<double> products;
  for (std::size_t i = 1; i < p.used.size(); ++i) {
    if (p.used[i] != p.used[i - 1] + 1) continue;
    const auto a = static_cast<Eigen::Index>(i), b = static_cast<Eigen::Index>(i - 1);
    const Vec3 dr = (p.residuals.row(a) - p.residuals.row(b)).transpose();
    const Vec3 dref = (data.v_b_ref.row(p.used[i]) - data.v_b_ref.row(p.used[i - 1])).transpose();
    const Vec3 da = dref - dr;
    M += dr * da.transpose();
    products.push_back(-dr.dot(da));
  }
  const auto n = static_cast<double>(products.size());
  if (n < 4 || !(p.g1_mean > 0)) return out;
  M /= n;
  const Mat3 S_body = -0.5 * (M + M.transpose()) / p.g1_mean;
  Eigen::SelfAdjointEigenSolver<Mat3> es(S_body);
  const Mat3 S_psd = es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).asDiagonal() *
                     es.eigenvectors().transpose();
  const Mat3 A = s.T * (Vec3::Ones() + s.k).asDiagonal();
  const Mat3 A_inv = A.inverse();
  out.S = A_inv * S_psd * A_inv.transpose();
  Mat3 R = Mat3::Zero();
  for (std::size_t i = 1; i < p.used.size(); ++i) {
    if (p.used[i] != p.used[i - 1] + 1) continue;
    const Vec3 dr = (p.residuals.row(static_cast<Eigen::Index>(i)) -
                     p.residuals.row(static_cast<Eigen::Index>(i - 1)))
                        .transpose();
    R += dr * dr.transpose();
  }
  R = 0.5 * (R / n - p.g1_mean * S_psd);
  Eigen::SelfAdjointEigenSolver<Mat3> er(0.5 * (R + R.transpose()));
  out.S_ref = er.eigenvectors() * er.eigenvalues().cwiseMax(0.0).asDiagonal() *
              er.eigenvectors().transpose();
  double mean = 0, ss = 0;
  for (double x : products) mean += x / n;
  for (double x : products) ss += (x - mean) * (x - mean);
  const double var_mean = 1.5 * ss / (n - 1) / n;
  out.rel_var = mean > 0 ? var_mean / (mean * mean) : 0.0;
  return out;
}

/// The linear system of a Gauss-Newton step at s over the active terms.
struct System {
  Mat A, B;    ///< Hessian of the corrected objective, and the score's variance (naive information)
  Vec g;       ///< its negative gradient
  Vec c_grad;  ///< d(step)/d(scale of S_dvl) in the step's coordinates (its uncertainty)
  double objective = 0.0;
};
System build(const Problem& pr, const Pass& p, const State& s, const Vec3& w, const DvlNoise& dn,
             const TermPrior13& prior, const Mat& P_inv) {
  const Mat3& S_dvl = dn.S;
  const auto n = static_cast<Eigen::Index>(pr.active.size());
  const Vec13 x = s.x(prior.T0);
  Mat13 Jp = Mat13::Identity();
  Jp.topLeftCorner<3, 3>() = left_jacobian_inverse(x.head<3>());
  Mat13 H = p.JtWJ, Hc = Mat13::Zero();
  Vec13 gc = Vec13::Zero();
  double corr = 0.0;
  if (pr.opt.eiv && S_dvl.trace() > 0) {
    const Trace t = noise_trace(s.T, s.k, w, S_dvl);
    corr = 0.5 * p.g0_sum * t.value;
    const int m = pr.opt.fit_terms ? 6 : 3;
    Hc.topLeftCorner(m, m) = 0.5 * p.g0_sum * t.hess.topLeftCorner(m, m);
    gc.head(m) = 0.5 * p.g0_sum * t.grad.head(m);  // per unit scale of S_dvl
  }
  // The reference's noise in dt's regressor (pass()): its expected information taken off.
  const double rate = pr.data.rate_hz;
  Hc(9, 9) = p.slope_noise * rate * rate * w.dot(dn.S_ref.diagonal());
  System sys;
  Mat Hn(n, n), Hcn(n, n), Jpn = Mat::Zero(n, n);
  Vec gn(n), gcn(n), dxp(n);
  const Vec13 dprior = x - prior.mean;
  for (Eigen::Index i = 0; i < n; ++i) {
    const int a = pr.active[static_cast<std::size_t>(i)];
    gn[i] = p.JtWr[a];
    gcn[i] = gc[a];
    dxp[i] = dprior[a];
    for (Eigen::Index j = 0; j < n; ++j) {
      const int c = pr.active[static_cast<std::size_t>(j)];
      Hn(i, j) = H(a, c);
      Hcn(i, j) = Hc(a, c);
      Jpn(i, j) = Jp(a, c);
    }
  }
  // The data's corrected information, kept positive semi-definite (a sample can leave less than
  // the noise's expectation).
  Eigen::SelfAdjointEigenSolver<Mat> es(0.5 * (Hn - Hcn + (Hn - Hcn).transpose()));
  const Mat data_info = es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).asDiagonal() *
                        es.eigenvectors().transpose();
  const Mat prior_info = Jpn.transpose() * P_inv * Jpn;
  sys.A = data_info + prior_info;
  sys.B = Hn + prior_info;
  sys.g = gn + gcn - Jpn.transpose() * P_inv * dxp;
  sys.c_grad = gcn;
  // Per window sample, so that a dt which leaves edge samples out is not favoured for it.
  const double per_window = static_cast<double>(pr.data.count) / static_cast<double>(p.used.size());
  sys.objective = (0.5 * p.rWr - corr) * per_window + 0.5 * dxp.dot(P_inv * dxp);
  return sys;
}

/// The active terms of x13.
std::vector<int> active_terms(const InstallPosteriorOptions& opt, bool lever) {
  std::vector<int> a{0, 1, 2};
  if (opt.fit_terms)
    for (int i = 3; i < 9; ++i) a.push_back(i);
  if (opt.install) {
    a.push_back(9);
    if (lever)
      for (int i = 10; i < 13; ++i) a.push_back(i);
  }
  return a;
}

/// Gauss-Newton from s (steps iterations) with fixed weights; the last system.
System descend(const Problem& pr, State& s, const Vec3& w, const DvlNoise& dn,
               const TermPrior13& prior, const Mat& P_inv, int steps) {
  System sys;
  for (int it = 0; it <= steps; ++it) {
    const Pass p = pr.pass(s, w, true);
    if (p.used.size() < 3)
      throw std::invalid_argument("install_posterior: fewer than 3 samples of the window fit");
    sys = build(pr, p, s, w, dn, prior, P_inv);
    if (it == steps) break;
    const Vec dx = sys.A.ldlt().solve(sys.g);
    if (!dx.allFinite())
      throw std::runtime_error("install_posterior: the normal equations are singular");
    Vec13 d13 = Vec13::Zero();
    for (std::size_t i = 0; i < pr.active.size(); ++i)
      d13[pr.active[i]] = dx[static_cast<Eigen::Index>(i)];
    s.step(d13, pr.opt.max_dt_s);
  }
  return sys;
}

/// M's block over the terms idx.
Mat block(const Mat13& M, const std::vector<int>& idx) {
  const auto n = static_cast<Eigen::Index>(idx.size());
  Mat out(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j)
      out(i, j) = M(idx[static_cast<std::size_t>(i)], idx[static_cast<std::size_t>(j)]);
  return out;
}

/// The prior's information over the terms idx; throws where the prior is not positive definite.
Mat prior_information(const TermPrior13& prior, const std::vector<int>& idx) {
  const Mat P = block(prior.covariance, idx);
  const Eigen::LLT<Mat> llt(P);
  if (llt.info() != Eigen::Success)
    throw std::invalid_argument("install_posterior: the prior covariance is not positive definite");
  return llt.solve(Mat::Identity(P.rows(), P.cols()));
}

/// The state of x13 (the prior's coordinates).
State state_of(const Vec13& x, const Mat3& T0) {
  State s;
  s.T = project_to_so3(exp_so3(x.head<3>()) * T0);
  s.k = x.segment<3>(3);
  s.b = x.segment<3>(6);
  s.dt = x[9];
  s.l = x.tail<3>();
  return s;
}

/// The posterior at one state (at one dt of the grid: the other terms' conditional posterior).
struct AtState {
  double objective = 0.0;   ///< -log of the posterior density, up to a constant
  Vec13 x = Vec13::Zero();  ///< the conditional mode, in the prior's coordinates
  Mat13 C = Mat13::Zero();  ///< its covariance (the sandwich), in the prior's coordinates
};

/// The posterior at s, from the last system of descend() there: the sandwich, plus
/// the uncertainty of the DVL noise's scale, turned from the left perturbation at s.T into the
/// prior's coordinates.
AtState posterior_at(const Problem& fit, const System& sys, const DvlNoise& dn, const State& s,
                     const TermPrior13& prior) {
  const auto n = sys.A.rows();
  const Mat A_inv = sys.A.ldlt().solve(Mat::Identity(n, n));
  Mat C_eps = A_inv * sys.B * A_inv;
  if (fit.opt.eiv && dn.S.trace() > 0) {
    const Vec sens = A_inv * sys.c_grad;
    C_eps += sens * sens.transpose() * dn.rel_var;
  }
  Mat13 C13 = Mat13::Zero();
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j)
      C13(fit.active[static_cast<std::size_t>(i)], fit.active[static_cast<std::size_t>(j)]) =
          C_eps(i, j);
  AtState g;
  g.x = s.x(prior.T0);
  Mat13 Jt = Mat13::Identity();  // d theta(T0's coordinates) / d eps(at s.T)
  Jt.topLeftCorner<3, 3>() = left_jacobian_inverse(g.x.head<3>());
  g.C = Jt * C13 * Jt.transpose();
  g.objective = sys.objective;
  if (fit.opt.install && !std::count(fit.active.begin(), fit.active.end(), 9)) {  // dt held
    const double z = (s.dt - prior.mean[9]) / std::sqrt(prior.covariance(9, 9));
    g.objective += 0.5 * z * z;
  }
  return g;
}

/// dt over the prior's +- 3 sigma (within +- max_dt_s), every quarter sample; at each, the other
/// terms refitted from `from` (steps Gauss-Newton steps).
std::vector<AtState> dt_grid(const Problem& fit, const State& from, const Vec3& w,
                             const DvlNoise& dn, const TermPrior13& prior, const Mat& P_inv,
                             int steps) {
  const double sd = std::sqrt(prior.covariance(9, 9));
  const double lo = std::max(-fit.opt.max_dt_s, prior.mean[9] - 3 * sd),
               hi = std::min(fit.opt.max_dt_s, prior.mean[9] + 3 * sd);
  const double cell = 0.25 / fit.data.rate_hz;
  const auto count = static_cast<int>(std::floor((hi - lo) / cell + 1e-9)) + 1;
  std::vector<AtState> grid;
  for (int i = 0; i < count; ++i) {
    State c = from;
    c.dt = lo + i * cell;
    if (fit.pass(c, w, false).used.size() < 3) continue;  // a dt that reads outside the series
    const System sys = descend(fit, c, w, dn, prior, P_inv, steps);
    grid.push_back(posterior_at(fit, sys, dn, c, prior));
  }
  if (grid.empty())
    throw std::invalid_argument(
        "install_posterior: at no time offset of the prior's +- 3 sigma do "
        "3 samples of the window fit inside the series");
  return grid;
}

/// The grid's point of least objective.
const AtState& grid_mode(const std::vector<AtState>& grid) {
  return *std::min_element(grid.begin(), grid.end(), [](const AtState& a, const AtState& b) {
    return a.objective < b.objective;
  });
}

/// The installation's terms (sigma (b)) from the apparent ones over the modelled terms:
/// G = P (P + F)^-1, x = x0 + G (x_app - m - x0), C = P - G P + G C_app G^T (uncertainty.hpp).
std::pair<Vec13, Mat13> installation_of(const Vec13& x_app, const Mat13& C_app,
                                        const std::vector<int>& modelled,
                                        const TermPrior13& etc_prior, const TermPrior13& prior,
                                        const SystematicPrior13& systematic,
                                        const InstallPosteriorOptions& opt) {
  const auto m = static_cast<Eigen::Index>(modelled.size());
  const Mat Pm = block(etc_prior.covariance, modelled), PFm = block(prior.covariance, modelled),
            Cm = block(C_app, modelled);
  const Mat G = PFm.transpose().ldlt().solve(Pm.transpose()).transpose();
  Vec dm(m);
  for (Eigen::Index i = 0; i < m; ++i) {
    const int a = modelled[static_cast<std::size_t>(i)];
    dm[i] = x_app[a] - systematic.mean[a] - etc_prior.mean[a];
  }
  Vec13 x = etc_prior.mean;
  if (!opt.fit_terms) x.segment<6>(3).setZero();
  if (!opt.install) x.tail<4>().setZero();
  const Vec gx = G * dm;
  Mat C = Pm - G * Pm + G * Cm * G.transpose();
  C = 0.5 * (C + C.transpose());
  Mat13 C13 = Mat13::Zero();
  for (Eigen::Index i = 0; i < m; ++i) {
    x[modelled[static_cast<std::size_t>(i)]] += gx[i];
    for (Eigen::Index j = 0; j < m; ++j)
      C13(modelled[static_cast<std::size_t>(i)], modelled[static_cast<std::size_t>(j)]) = C(i, j);
  }
  return {x, C13};
}

/// Cov, given in the prior's coordinates, in the left perturbation at exp(theta) T0.
Mat13 at_rotation(const Mat13& Cov, const Vec3& theta) {
  Mat13 Je = Mat13::Identity();
  Je.topLeftCorner<3, 3>() = left_jacobian(theta);
  return Je * Cov * Je.transpose();
}

/// The fitted terms' posterior, dt held at s.dt: Gauss-Newton with the noise re-estimated
/// noise_iterations times. Updates s, w, the residual noise and the DVL's.
System fit_with_noise(const Problem& fit, State& s, Vec3& w, ResidualNoise& noise, DvlNoise& dn,
                      const TermPrior13& prior, const Mat& P_inv, int params) {
  const InstallPosteriorOptions& opt = fit.opt;
  System sys;
  for (int outer = 0; outer <= opt.noise_iterations; ++outer) {
    sys = descend(fit, s, w, dn, prior, P_inv,
                  outer == opt.noise_iterations ? 0 : opt.gauss_newton_steps);
    const Pass p = fit.pass(s, w, false);
    noise = residual_noise(p.residuals, params, opt.white_noise);
    if (outer == opt.noise_iterations) break;
    w = noise.weights(opt.min_sigma_mps);
    if (opt.eiv) dn = dvl_noise(p, fit.data, s);
  }
  return sys;
}

/// dt held at its prior where the window would leave it less certain than the prior (the noise of
/// its regressor dominating its signal: a step on that noise is worse than none): the other terms
/// fitted at the prior's dt, and the prior's spread of dt carried into them through their
/// sensitivity to it (the conditional modes at the prior's dt +- half its sigma).
AtState held_at_prior(const Problem& fit, State s, Vec3 w, const DvlNoise& dn,
                      const TermPrior13& prior, const Mat& P_inv) {
  const double var = prior.covariance(9, 9), h = 0.5 * std::sqrt(var);
  const int steps = fit.opt.gauss_newton_steps;
  auto mode_at = [&](double dt) {
    State c = s;
    c.dt = dt;
    const System sys = descend(fit, c, w, dn, prior, P_inv, steps);
    return posterior_at(fit, sys, dn, c, prior);
  };
  AtState out = mode_at(prior.mean[9]);
  Vec13 sens = (mode_at(prior.mean[9] + h).x - mode_at(prior.mean[9] - h).x) / (2 * h);
  sens[9] = 1.0;
  out.C += sens * sens.transpose() * var;
  return out;
}

/// The start of dt: the mode of its grid, with weights and the DVL's noise (whose interpolation at
/// a fraction of a sample smooths it, g0 < 1, which alone would make every half-sample shift look
/// better than a whole one; the correction's g0 takes that out) from a fit at the prior's dt.
void start_dt(const Problem& fit, State& s, Vec3& w, const TermPrior13& prior, const Mat& P_inv,
              int params) {
  const InstallPosteriorOptions& opt = fit.opt;
  descend(fit, s, w, DvlNoise{}, prior, P_inv, opt.gauss_newton_steps);
  const Pass p0 = fit.pass(s, w, false);
  w = residual_noise(p0.residuals, params, opt.white_noise).weights(opt.min_sigma_mps);
  const DvlNoise dn0 = opt.eiv ? dvl_noise(p0, fit.data, s) : DvlNoise{};
  s = state_of(grid_mode(dt_grid(fit, s, w, dn0, prior, P_inv, 2)).x, prior.T0);
}

}  // namespace

InstallPosterior install_posterior(std::string method, const CalibrationData& data,
                                   const TermPrior13& etc_prior, const InstallPosteriorOptions& opt,
                                   const SystematicPrior13& systematic, const Mat3* start) {
  if (data.v_b_ref.rows() != data.v_d_meas.rows() || data.count < 3 ||
      data.start + data.count > static_cast<std::size_t>(data.v_b_ref.rows()))
    throw std::invalid_argument(
        "install_posterior: expected a window of at least 3 samples inside "
        "two series of equal length");
  if (!data.v_b_ref.allFinite() || !data.v_d_meas.allFinite())
    throw std::invalid_argument("install_posterior: the series hold a non-finite velocity");
  const bool lever = opt.install && data.omega_b != nullptr && data.omega_b->allFinite() &&
                     data.omega_b->rows() == data.v_b_ref.rows();
  // The apparent terms' prior: the installation's plus the systematic terms (uncertainty.hpp).
  TermPrior13 prior = etc_prior;
  prior.mean += systematic.mean;
  prior.covariance += systematic.covariance;
  // The start of dt from a grid with dt held (fit), then Gauss-Newton on every active term (all).
  const std::vector<int> active = active_terms(opt, lever);
  std::vector<int> held = active;
  held.erase(std::remove(held.begin(), held.end(), 9), held.end());
  const Problem fit{data, opt, held, lever}, all{data, opt, active, lever};
  const Mat P_inv_fit = prior_information(prior, held), P_inv = prior_information(prior, active);

  State s;
  s.T = start ? *start : exp_so3(prior.mean.head<3>()) * prior.T0;
  if (opt.fit_terms) s.k = prior.mean.segment<3>(3), s.b = prior.mean.segment<3>(6);
  if (opt.install) s.dt = prior.mean[9], s.l = prior.mean.tail<3>();
  const int params = static_cast<int>((static_cast<Eigen::Index>(active.size()) + 2) / 3);
  ResidualNoise noise;
  noise.sigma_mps = Vec3::Constant(0.01);  // a start; re-estimated from the residuals
  Vec3 w = noise.weights(opt.min_sigma_mps);
  if (opt.install) start_dt(fit, s, w, prior, P_inv_fit, params);
  DvlNoise dn;
  const System sys = fit_with_noise(all, s, w, noise, dn, prior, P_inv, params);
  // The apparent terms' posterior (sigma (a)), in the prior's coordinates.
  AtState post = posterior_at(all, sys, dn, s, prior);
  if (opt.install && post.C(9, 9) > prior.covariance(9, 9))
    post = held_at_prior(fit, s, w, dn, prior, P_inv_fit);
  const Vec13& x_app = post.x;
  Mat13 C_app = post.C;
  // The modelled terms: the active ones, and l_b where it has no body rate (at its prior).
  std::vector<int> modelled = active;
  if (opt.install && !lever) {
    for (int i = 10; i < 13; ++i) modelled.push_back(i);
    C_app.bottomRightCorner<3, 3>() = prior.covariance.bottomRightCorner<3, 3>();
  }
  const auto [x, C13] = installation_of(x_app, C_app, modelled, etc_prior, prior, systematic, opt);
  const Mat3 T_hat = project_to_so3(exp_so3(x.head<3>()) * prior.T0);
  const Mat13 C_out = at_rotation(C13, x.head<3>());

  InstallPosterior out;
  Correction& c = out.correction;
  c = opt.fit_terms
          ? Correction::from_terms(std::move(method), T_hat, x.segment<3>(3), x.segment<3>(6))
          : Correction::rotation_only(std::move(method), T_hat);
  c.covariance = C_out.topLeftCorner<9, 9>();
  c.has_covariance = true;
  c.estimates_install = opt.install;
  if (opt.install) {
    c.dt_s = x[9];
    c.lever_arm_m = x.tail<3>();
    c.covariance13 = C_out;
  }
  const State a_state = state_of(x_app, prior.T0);
  ThisLogEstimate a;
  a.T_d_to_b = a_state.T;
  a.k = opt.fit_terms ? a_state.k : Vec3::Zero();
  a.b = opt.fit_terms ? a_state.b : Vec3::Zero();
  a.dt_s = opt.install ? a_state.dt : 0.0;
  a.lever_arm_m = opt.install ? a_state.l : Vec3::Zero();
  a.covariance = at_rotation(C_app, x_app.head<3>());
  c.this_log = a;
  Vec13 ratio = Vec13::Ones(), shift = Vec13::Zero();
  for (int i : modelled) {
    const double prior_var = prior.covariance(i, i);
    if (!(prior_var > 0)) continue;
    ratio[i] = std::sqrt(std::max(0.0, C_app(i, i)) / prior_var);
    shift[i] = std::abs(x_app[i] - prior.mean[i]) / std::sqrt(prior_var);
  }
  c.prior_ratio = ratio;
  c.prior_shift = shift;
  out.noise = noise;
  out.dvl_noise_mps = dn.S.diagonal().cwiseMax(0.0).cwiseSqrt();
  const Pass fin = all.pass(s, w, true);
  out.samples = fin.used.size();
  out.information = fin.JtWJ;
  return out;
}

}  // namespace dvlinit::pipeline
