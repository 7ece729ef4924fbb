/// The window posterior and its vocabulary (uncertainty.hpp). Data flows: prior (T0, x0, P) ->
/// Gauss-Newton steps on SO(3) x R^6 with per-axis weights from the residual noise -> the noise
/// re-estimated from the residuals at the new solution -> ... -> covariance (J^T W J + P^-1)^-1
/// in the left-perturbation coordinates of the final rotation.
#include "dvlinit/pipeline/uncertainty.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/json.hpp"
#include "dvlinit/core/so3.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/pipeline/install_posterior.hpp"

namespace dvlinit::pipeline {

double lag1_autocorrelation(const Eigen::VectorXd& e, double max_rho) {
  if (e.size() < 3) return 0.0;
  const Eigen::VectorXd c = e.array() - e.mean();
  const double den = c.squaredNorm();
  if (!(den > 0)) return 0.0;
  const double num = c.head(c.size() - 1).dot(c.tail(c.size() - 1));
  return std::clamp(num / den, 0.0, max_rho);
}

double ar1_mean_variance_factor(double rho, std::size_t n) {
  if (n < 2 || !(rho > 0)) return 1.0;
  const double N = static_cast<double>(n);
  const double f =
      (1 + rho) / (1 - rho) - 2 * rho * (1 - std::pow(rho, N)) / (N * (1 - rho) * (1 - rho));
  return std::clamp(f, 1.0, N);
}

Vec3 ResidualNoise::weights(double min_sigma_mps) const {
  Vec3 w;
  for (int a = 0; a < 3; ++a) {
    const double s = std::max(sigma_mps[a], min_sigma_mps);
    w[a] = 1.0 / (s * s * mean_factor[a] * t_factor[a]);
  }
  return w;
}

double student_t_variance_factor(double n_eff, int params) {
  const double nu = n_eff - params;
  // Below 3 degrees of freedom the t's variance is unbounded: the window has too few independent
  // samples to estimate its own noise; 3 (nu = 3) caps the factor.
  return nu > 3.0 ? nu / (nu - 2.0) : 3.0;
}

ResidualNoise residual_noise(const Series3& r, int params_per_axis, bool white) {
  ResidualNoise n;
  const auto N = static_cast<std::size_t>(r.rows());
  const double dof = std::max<double>(1.0, static_cast<double>(N) - params_per_axis);
  for (int a = 0; a < 3; ++a) {
    n.sigma_mps[a] = std::sqrt(r.col(a).squaredNorm() / dof);
    n.rho[a] = white ? 0.0 : lag1_autocorrelation(r.col(a));
    n.mean_factor[a] = ar1_mean_variance_factor(n.rho[a], N);
    n.t_factor[a] =
        student_t_variance_factor(static_cast<double>(N) / n.mean_factor[a], params_per_axis);
  }
  return n;
}

Mat3 rotation_information_without_noise(const Mat3& info, std::size_t n, double dvl_var,
                                        const Vec3& w, const Vec3& one_plus_k) {
  const Vec3 m = one_plus_k.cwiseAbs2().cwiseProduct(w);
  Mat3 bias =
      (m.sum() * Mat3::Identity() - Mat3(m.asDiagonal())) * (static_cast<double>(n) * dvl_var);
  Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (info - bias + (info - bias).transpose()));
  return es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).asDiagonal() *
         es.eigenvectors().transpose();
}

double dvl_noise_variance(const ResidualNoise& noise) { return noise.sigma_mps.cwiseAbs2().mean(); }

// ---- the profile's priors ------------------------------------------------------------------

Mat3 rotation_covariance_from_euler(const Mat3& T0, const Vec3& euler_sigma_deg) {
  const Mat3 J = euler_jacobian_deg(T0);  // d euler_deg / d theta
  const Mat3 Ji = J.inverse();
  return Ji * euler_sigma_deg.cwiseAbs2().asDiagonal() * Ji.transpose();
}

TermPrior profile_prior(const SensorProfile& profile) {
  TermPrior p;
  p.T0 = profile.nominal_T_d_to_b();
  p.covariance.topLeftCorner<3, 3>() =
      rotation_covariance_from_euler(p.T0, profile.euler_sigma_deg());
  p.covariance.block<3, 3>(3, 3) = profile.k_sigma().cwiseAbs2().asDiagonal();
  // b = -T pinv(H) bias with independent beam biases: cov = s^2 T (H^T H)^-1 T^T, anisotropic
  // (the beams see the DVL's z far better than x and y), so the unknown mounting T mixes it: its
  // expectation over T's prior, by the six sigma points T = exp(+-sqrt(3) sigma_j e_j) T_nom of
  // the unscented transform (exact to second order in the angles).
  const auto& H = noise::janus_H();
  const double s = profile.bias_beam_sigma_mps();
  const Mat3 C_d = s * s * (H.transpose() * H).inverse();
  const Eigen::SelfAdjointEigenSolver<Mat3> es(p.covariance.topLeftCorner<3, 3>());
  Mat3 C_b = Mat3::Zero();
  for (int j = 0; j < 3; ++j)
    for (const double sign : {-1.0, 1.0}) {
      const Vec3 theta =
          sign * std::sqrt(3.0 * std::max(0.0, es.eigenvalues()[j])) * es.eigenvectors().col(j);
      const Mat3 T = exp_so3(theta) * p.T0;
      C_b += T * C_d * T.transpose() / 6.0;
    }
  p.covariance.block<3, 3>(6, 6) = 0.5 * (C_b + C_b.transpose());
  return p;
}

SystematicPrior systematic_prior(const SensorProfile& profile) {
  const SystematicTerms& f = profile.systematic;
  SystematicPrior s;
  s.mean.head<3>() = f.rotation_mean_deg * kDegToRad;
  s.mean.segment<3>(3) = f.k_mean;
  s.covariance.topLeftCorner<3, 3>() = (f.rotation_sd_deg * kDegToRad).cwiseAbs2().asDiagonal();
  s.covariance.block<3, 3>(3, 3) = f.k_sd.cwiseAbs2().asDiagonal();
  s.covariance.block<3, 3>(6, 6) = profile.floor_velocity_sd_mps.cwiseAbs2().asDiagonal();
  return s;
}

// ---- the window posterior ----------------------------------------------------------------

WindowPosterior window_posterior(std::string method, const Series3& ref, const Series3& d,
                                 const TermPrior& etc_prior, const PosteriorOptions& opt,
                                 const SystematicPrior& systematic, const Mat3* start) {
  // The installation posterior of 9 terms (install_posterior.hpp): no dt, no lever arm.
  if (ref.rows() != d.rows() || ref.rows() < 3)
    throw std::invalid_argument(
        "window_posterior: expected two windows of equal length >= 3, got " +
        std::to_string(ref.rows()) + " and " + std::to_string(d.rows()) + " samples");
  const CalibrationData data{ref, d, 0, static_cast<std::size_t>(ref.rows()), 1.0};
  TermPrior13 p13;
  p13.T0 = etc_prior.T0;
  p13.mean.head<9>() = etc_prior.mean;
  p13.covariance.topLeftCorner<9, 9>() = etc_prior.covariance;
  SystematicPrior13 s13;
  s13.mean.head<9>() = systematic.mean;
  s13.covariance.topLeftCorner<9, 9>() = systematic.covariance;
  InstallPosteriorOptions o;
  o.fit_terms = opt.fit_terms;
  o.install = false;
  o.white_noise = opt.white_noise;
  o.noise_iterations = opt.noise_iterations;
  o.gauss_newton_steps = opt.gauss_newton_steps;
  o.min_sigma_mps = opt.min_sigma_mps;
  const InstallPosterior r = install_posterior(std::move(method), data, p13, o, s13, start);
  WindowPosterior out;
  out.correction = r.correction;
  out.noise = r.noise;
  out.information = r.information.topLeftCorner<9, 9>();
  for (int i = 0; i < 9; ++i) out.prior_sigma[i] = std::sqrt(etc_prior.covariance(i, i));
  return out;
}

Mat3 corrected_velocity_covariance(const Correction& c, const Vec3& v, const Mat3* input) {
  Mat3 out = input ? Mat3(c.A * *input * c.A.transpose()) : Mat3::Zero();
  if (!c.has_covariance) return out;
  const Mat3 T = c.T_d_to_b.value_or(Mat3::Identity());
  Eigen::Matrix<double, 3, 9> J;
  if (c.scale_axes == ScaleAxes::dvl) {
    J.leftCols<3>() = -skew(T * (Vec3::Ones() + c.k).cwiseProduct(v));
    J.block<3, 3>(0, 3) = T * v.asDiagonal();
  } else {
    const Vec3 u = T * v;
    J.leftCols<3>() = -((Vec3::Ones() + c.k).asDiagonal() * skew(u));
    J.block<3, 3>(0, 3) = u.asDiagonal();
  }
  J.rightCols<3>() = Mat3::Identity();
  return out + J * c.covariance * J.transpose();
}

const std::vector<std::string>& term_names() {
  static const std::vector<std::string> names{"theta_x", "theta_y", "theta_z", "k_x", "k_y",
                                              "k_z",     "b_x",     "b_y",     "b_z"};
  return names;
}

nlohmann::ordered_json uncertainty_json(const Correction& c, const SensorProfile& profile) {
  using json = nlohmann::ordered_json;
  json j;
  j["stated"] = c.has_covariance;
  if (!c.has_covariance) return j;
  auto rows = [](const auto& m) {
    json out = json::array();
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      json row = json::array();
      for (Eigen::Index k = 0; k < m.cols(); ++k) row.push_back(m(r, k));
      out.push_back(row);
    }
    return out;
  };
  j["covariance"] = {
      {"order", term_names()},
      {"units",
       "theta: rotation error vector in the body frame [rad], T_true = exp([theta]x) T; "
       "k [fraction]; b [m/s]"},
      {"matrix", rows(c.covariance)}};
  j["euler_covariance_deg2"] = rows(c.euler_covariance_deg2());
  if (c.estimates_install)
    j["covariance13"] = {{"order",
                          {"theta_x", "theta_y", "theta_z", "k_x", "k_y", "k_z", "b_x", "b_y",
                           "b_z", "dt", "l_x", "l_y", "l_z"}},
                         {"units", "as covariance, then dt [s] and the lever arm l_b [m]"},
                         {"matrix", rows(c.covariance13)}};
  // Each term's sigma over the sigma the stated prior gives it at this rotation.
  const TermPrior p = profile_prior(profile);
  const Vec3 es = c.euler_sigma_deg(), ks = c.k_sigma(), bs = c.b_sigma(),
             ls = c.lever_arm_sigma_m();
  const char* names[13] = {"roll", "pitch", "yaw", "k_x", "k_y", "k_z", "b_x",
                           "b_y",  "b_z",   "dt",  "l_x", "l_y", "l_z"};
  const InstallPrior& ip = profile.installation;
  // Which terms the window determines: the posterior's own ratio (of the apparent terms), or
  // without a prior (the baseline) each reported sigma over the stated one. A term is at its
  // prior only where the data moved neither its sigma (ratio >= kDeterminedRatio) nor its mean
  // (by more than kPriorShift of its prior sigma).
  json ratio = json::object(), shift = json::object(), at_prior = json::array();
  for (int i = 0; i < 13; ++i) {
    const bool fixed = (i >= 3 && i < 6 && !c.estimates_k) || (i >= 6 && i < 9 && !c.estimates_b) ||
                       (i < 3 && !c.T_d_to_b) || (i >= 9 && !c.estimates_install);
    if (fixed) continue;
    const double s = i < 3    ? es[i]
                     : i < 6  ? ks[i - 3]
                     : i < 9  ? bs[i - 6]
                     : i == 9 ? c.dt_sigma_s()
                              : ls[i - 10];
    const double prior = i < 3    ? profile.euler_sigma_deg()[i]
                         : i < 9  ? std::sqrt(p.covariance(i, i))
                         : i == 9 ? ip.dt_sd_s
                                  : ip.lever_arm_sd_m[i - 10];
    const double r = c.prior_ratio ? (*c.prior_ratio)[i] : s / prior;
    const double m = c.prior_shift ? (*c.prior_shift)[i] : 0.0;
    ratio[names[i]] = r;
    if (c.prior_shift) shift[names[i]] = m;
    if (r >= kDeterminedRatio && m <= kPriorShift) at_prior.push_back(names[i]);
  }
  j["window_sigma_over_prior"] = ratio;
  if (c.prior_shift) j["mean_shift_over_prior_sigma"] = shift;
  j["at_prior"] = at_prior;
  return j;
}

namespace {

/// Per term, the estimates of the windows that determine it, of one recording.
using TermSamples = std::array<std::vector<double>, 9>;

/// The straight windows of one trajectory, each fitted with the installation the identity.
TermSamples straight_window_terms(const logs::VehicleLog& log, const SensorProfile& profile,
                                  double window_s, double stride_s, double max_std_mps,
                                  int* windows) {
  SensorProfile bare = profile;
  bare.nominal_euler_deg.setZero();  // the recorded DVL is in the body frame
  bare.systematic = {};
  bare.floor_velocity_sd_mps.setZero();
  // The sensor's own roll is not measurable on straight runs, and left free it leaks into pitch:
  // a window determines the rotation perpendicular to its velocity, so a vehicle that crabs by a
  // few degrees turns a prior-driven roll into pitch. The own roll is held at 0 (1e-3 deg) so
  // that pitch and yaw are the rotation the window determines.
  bare.misalignment_range_deg[0] = 1e-3;
  const TermPrior prior = profile_prior(bare);
  TermSamples out;
  if (!log.ref)
    throw DataError(log.source, 0, 0,
                    "systematic terms: expected a log with a reference (GT) velocity");
  const double duration = log.dvl.t_s.back() - log.dvl.t_s.front();
  double last_t0 = -std::numeric_limits<double>::infinity();
  // Starts on whole samples of the log's rate (a regular log's windows are its own samples).
  const double step_s = std::max(1.0, std::round(stride_s * log.rate_hz)) / log.rate_hz;
  for (int k = 0; k * step_s <= duration; ++k) {
    logs::StreamWindow w;
    try {
      w = logs::log_calibration_window(log, log.rate_hz, k * step_s, window_s);
    } catch (const DataError&) {
      break;  // no window of valid data from here on (past the end)
    }
    if (w.time_s.empty() || !(w.time_s.front() > last_t0)) continue;  // started in a gap: seen
    last_t0 = w.time_s.front();
    const Series3 centred = w.ref.rowwise() - w.ref.colwise().mean();
    const Vec3 sd = (centred.colwise().squaredNorm() / static_cast<double>(w.ref.rows() - 1))
                        .cwiseSqrt()
                        .transpose();
    if (sd.maxCoeff() >= max_std_mps) continue;
    const WindowPosterior post = window_posterior("systematic", w.ref, w.dvl, prior);
    Vec9 est;
    est << log_so3(*post.correction.T_d_to_b), post.correction.k, post.correction.b;
    const Vec9 ratio = post.correction.prior_ratio->head<9>();
    for (int i = 0; i < 9; ++i)
      if (ratio[i] < kDeterminedRatio) out[static_cast<std::size_t>(i)].push_back(est[i]);
    ++*windows;
  }
  return out;
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

/// Mean and predictive spread of a new window of a term measured on several recordings:
/// recordings weigh equally; the spread is the between-recording variance of their means times
/// (1 + 1/n) and the t factor of n - 1 degrees of freedom, plus the mean within-recording variance.
std::pair<double, double> predictive(const std::vector<std::vector<double>>& per_recording) {
  std::vector<double> means, within;
  for (const auto& v : per_recording) {
    if (v.empty()) continue;
    const double m = mean_of(v);
    means.push_back(m);
    double ss = 0;
    for (double x : v) ss += (x - m) * (x - m);
    within.push_back(v.size() > 1 ? ss / static_cast<double>(v.size() - 1) : 0.0);
  }
  const auto n = static_cast<double>(means.size());
  if (means.empty()) return {0.0, 0.0};
  const double grand = mean_of(means);
  double between = 0;
  for (double m : means) between += (m - grand) * (m - grand);
  between = n > 1 ? between / (n - 1) : 0.0;
  const double t = n > 3 ? (n - 1) / (n - 3) : 3.0;
  const double var = between * (1 + 1 / n) * t + mean_of(within);
  return {grand, std::sqrt(var)};
}

}  // namespace

SystematicTerms measure_systematic(const std::vector<logs::VehicleLog>& trajs,
                                   const SensorProfile& profile, double window_s, double stride_s,
                                   double max_std_mps) {
  SystematicTerms f;
  std::array<std::vector<std::vector<double>>, 9> per_term;
  for (const logs::VehicleLog& t : trajs) {
    int windows = 0;
    const TermSamples s =
        straight_window_terms(t, profile, window_s, stride_s, max_std_mps, &windows);
    f.windows += windows;
    if (windows > 0) ++f.recordings;
    for (std::size_t i = 0; i < 9; ++i) per_term[i].push_back(s[i]);
  }
  if (f.windows == 0)
    throw DataError(trajs.empty() ? std::string("(no trajectories)") : trajs.front().source, 0, 0,
                    "systematic terms: expected at least one window of " + format_double(window_s) +
                        " s whose GT body velocity varies by less than " +
                        format_double(max_std_mps) +
                        " m/s per axis (a nearly constant-velocity run)");
  for (int a = 0; a < 3; ++a) {
    const auto [rm, rs] = predictive(per_term[static_cast<std::size_t>(a)]);
    f.rotation_mean_deg[a] = rm * kRadToDeg;
    f.rotation_sd_deg[a] = rs * kRadToDeg;
    const auto [km, ks] = predictive(per_term[static_cast<std::size_t>(3 + a)]);
    f.k_mean[a] = km;
    f.k_sd[a] = ks;
  }
  for (std::size_t i = 0; i < trajs.size(); ++i) f.source += (i ? ", " : "") + trajs[i].source;
  return f;
}

}  // namespace dvlinit::pipeline
