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
#include <sstream>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/json.hpp"
#include "dvlinit/core/so3.hpp"
#include "dvlinit/core/toml_reader.hpp"
#include "dvlinit/noise/noise_model.hpp"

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
    w[a] = 1.0 / (s * s * mean_factor[a]);
  }
  return w;
}

ResidualNoise residual_noise(const Series3& r, int params_per_axis) {
  ResidualNoise n;
  const auto N = static_cast<std::size_t>(r.rows());
  const double dof = std::max<double>(1.0, static_cast<double>(N) - params_per_axis);
  for (int a = 0; a < 3; ++a) {
    n.sigma_mps[a] = std::sqrt(r.col(a).squaredNorm() / dof);
    n.rho[a] = lag1_autocorrelation(r.col(a));
    n.mean_factor[a] = ar1_mean_variance_factor(n.rho[a], N);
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

double dvl_noise_variance(const ResidualNoise& noise) {
  return 0.5 * noise.sigma_mps.cwiseAbs2().mean();
}

// ---- stated priors -------------------------------------------------------------------------

StatedPriors StatedPriors::from_ranges(const noise::EtcRanges& r) {
  // A uniform [lo, hi] has the variance (hi - lo)^2 / 12; its mean is assumed to be 0 (the ranges
  // are symmetric; an asymmetric range is refused by is_valid of the priors it makes).
  auto sd = [](const std::vector<double>& lohi) { return (lohi[1] - lohi[0]) / std::sqrt(12.0); };
  StatedPriors p;
  p.euler_sigma_deg = Vec3::Constant(sd(r.euler_deg));
  p.k_sigma = Vec3::Constant(sd(r.scale_pct) / 100.0);
  p.bias_beam_sigma_mps = sd(r.bias_beam);
  return p;
}

bool StatedPriors::is_valid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  for (int a = 0; a < 3; ++a) {
    if (!(euler_sigma_deg[a] > 0 && euler_sigma_deg[a] < 180))
      return fail("euler_sigma_deg: expected sigmas in (0, 180) deg, got " +
                  format_double(euler_sigma_deg[a]));
    if (!(k_sigma[a] > 0 && k_sigma[a] < 1))
      return fail("k_sigma_pct: expected sigmas in (0, 100) %, got " +
                  format_double(100 * k_sigma[a]));
    if (!(floor.rotation_deg[a] >= 0 && floor.rotation_deg[a] < 180))
      return fail("floor.rotation_deg: expected sigmas in [0, 180) deg, got " +
                  format_double(floor.rotation_deg[a]));
    if (!(floor.k[a] >= 0 && floor.k[a] < 1))
      return fail("floor.k_pct: expected sigmas in [0, 100) %, got " +
                  format_double(100 * floor.k[a]));
  }
  if (!(bias_beam_sigma_mps > 0 && std::isfinite(bias_beam_sigma_mps)))
    return fail("bias_beam_sigma_mps: expected a sigma > 0 m/s, got " +
                format_double(bias_beam_sigma_mps));
  return true;
}

nlohmann::ordered_json StatedPriors::to_json() const {
  return {{"euler_sigma_deg", vec_json(euler_sigma_deg)},
          {"k_sigma", vec_json(k_sigma)},
          {"bias_beam_sigma_mps", bias_beam_sigma_mps},
          {"floor",
           {{"rotation_deg", vec_json(floor.rotation_deg)},
            {"k", vec_json(floor.k)},
            {"windows", floor.windows},
            {"source", floor.source}}}};
}

Mat3 rotation_covariance_from_euler(const Mat3& T0, const Vec3& euler_sigma_deg) {
  const Mat3 J = euler_jacobian_deg(T0);  // d euler_deg / d theta
  const Mat3 Ji = J.inverse();
  return Ji * euler_sigma_deg.cwiseAbs2().asDiagonal() * Ji.transpose();
}

TermPrior stated_prior(const StatedPriors& s, const Mat3& T0) {
  TermPrior p;
  p.T0 = T0;
  p.covariance.topLeftCorner<3, 3>() = rotation_covariance_from_euler(T0, s.euler_sigma_deg);
  p.covariance.block<3, 3>(3, 3) = s.k_sigma.cwiseAbs2().asDiagonal();
  // b = -T pinv(H) bias with independent beam biases: cov = s^2 T (H^T H)^-1 T^T.
  const auto& H = noise::janus_H();
  const Mat3 HtH_inv = (H.transpose() * H).inverse();
  p.covariance.block<3, 3>(6, 6) =
      s.bias_beam_sigma_mps * s.bias_beam_sigma_mps * T0 * HtH_inv * T0.transpose();
  return p;
}

// ---- the window posterior --------------------------------------------------------------------

namespace {

struct Normal {
  Mat9 JtWJ = Mat9::Zero();
  Vec9 JtWr = Vec9::Zero();
};

/// Normal equations of the data at (T, k, b) in left-perturbation coordinates of T.
Normal data_normal(const Series3& ref, const Series3& d, const Mat3& T, const Vec3& k,
                   const Vec3& b, const Vec3& w) {
  Normal n;
  const Eigen::DiagonalMatrix<double, 3> D(Vec3::Ones() + k);
  for (Eigen::Index i = 0; i < ref.rows(); ++i) {
    const Vec3 u = T * d.row(i).transpose();
    const Vec3 r = ref.row(i).transpose() - (D * u + b);
    Eigen::Matrix<double, 3, 9> J;
    J.block<3, 3>(0, 0) = -(D * skew(u));  // d/d e of D exp([e]x) u = -D [u]x
    J.block<3, 3>(0, 3) = u.asDiagonal();
    J.block<3, 3>(0, 6) = Mat3::Identity();
    const Eigen::Matrix<double, 9, 3> JtW = J.transpose() * w.asDiagonal();
    n.JtWJ += JtW * J;
    n.JtWr += JtW * r;
  }
  return n;
}

Series3 residuals(const Series3& ref, const Series3& d, const Mat3& T, const Vec3& k,
                  const Vec3& b) {
  Series3 m = rotate(T, d) * (Vec3::Ones() + k).asDiagonal();
  m.rowwise() += b.transpose();
  return ref - m;
}

}  // namespace

WindowPosterior window_posterior(std::string method, const Series3& ref, const Series3& d,
                                 const TermPrior& etc_prior, const PosteriorOptions& opt,
                                 const BaseFloor& floor) {
  // The apparent terms' prior: the ETC's plus the floor (file comment).
  const Mat9 F = floor_covariance(floor);
  TermPrior prior = etc_prior;
  prior.covariance += F;
  if (ref.rows() != d.rows() || ref.rows() < 3)
    throw std::invalid_argument(
        "window_posterior: expected two windows of equal length >= 3, got " +
        std::to_string(ref.rows()) + " and " + std::to_string(d.rows()) + " samples");
  if (!ref.allFinite() || !d.allFinite())
    throw std::invalid_argument("window_posterior: the window holds a non-finite velocity");
  const int n = opt.fit_terms ? 9 : 3;  // the active parameters are the first n
  const Eigen::MatrixXd P = prior.covariance.topLeftCorner(n, n);
  const Eigen::LLT<Eigen::MatrixXd> P_llt(P);
  if (P_llt.info() != Eigen::Success)
    throw std::invalid_argument("window_posterior: the prior covariance is not positive definite");
  const Eigen::MatrixXd P_inv = P_llt.solve(Eigen::MatrixXd::Identity(n, n));

  Mat3 T = prior.T0;
  Vec3 k = prior.mean.segment<3>(3), b = prior.mean.segment<3>(6);
  if (!opt.fit_terms) k = b = Vec3::Zero();
  ResidualNoise noise;
  noise.sigma_mps = Vec3::Constant(0.01);  // a start; re-estimated from the residuals below
  Eigen::MatrixXd A;
  Normal data;
  for (int outer = 0; outer <= opt.noise_iterations; ++outer) {
    const Vec3 w = noise.weights(opt.min_sigma_mps);
    const int steps = outer == opt.noise_iterations ? 1 : opt.gauss_newton_steps;
    for (int step = 0; step < steps; ++step) {
      data = data_normal(ref, d, T, k, b, w);
      data.JtWJ.topLeftCorner<3, 3>() = rotation_information_without_noise(
          data.JtWJ.topLeftCorner<3, 3>(), static_cast<std::size_t>(ref.rows()),
          outer == 0 ? 0.0 : dvl_noise_variance(noise), w, Vec3::Ones() + k);
      // The prior's residual at the current estimate, and its Jacobian in the new coordinates.
      const Vec3 theta = log_so3(T * prior.T0.transpose());
      Vec9 x = Vec9::Zero();
      x << theta, k, b;
      Mat9 Jp = Mat9::Identity();
      Jp.topLeftCorner<3, 3>() = left_jacobian_inverse(theta);
      const Eigen::MatrixXd Jpn = Jp.topLeftCorner(n, n);
      A = data.JtWJ.topLeftCorner(n, n) + Jpn.transpose() * P_inv * Jpn;
      const Eigen::VectorXd g =
          data.JtWr.head(n) - Jpn.transpose() * P_inv * (x - prior.mean).head(n);
      if (outer == opt.noise_iterations) break;  // the last pass only evaluates A at the solution
      const Eigen::VectorXd dx = A.ldlt().solve(g);
      if (!dx.allFinite())
        throw std::runtime_error("window_posterior: the normal equations are singular");
      T = project_to_so3(exp_so3(dx.head<3>()) * T);
      if (opt.fit_terms) {
        k += dx.segment<3>(3);
        b += dx.segment<3>(6);
      }
    }
    noise = residual_noise(residuals(ref, d, T, k, b), opt.fit_terms ? 3 : 1);
  }

  // The apparent terms x_app (theta about T0) and their covariance in T0's coordinates.
  const Vec3 theta_app = log_so3(T * prior.T0.transpose());
  Vec9 x_app = Vec9::Zero();
  x_app << theta_app, k, b;
  const Eigen::MatrixXd C_eps = A.ldlt().solve(Eigen::MatrixXd::Identity(n, n));
  Mat9 Jt = Mat9::Identity();  // d theta(T0 coords) / d eps(at T)
  Jt.topLeftCorner<3, 3>() = left_jacobian_inverse(theta_app);
  const Eigen::MatrixXd C_app = Jt.topLeftCorner(n, n) * C_eps * Jt.topLeftCorner(n, n).transpose();
  // The ETC's terms: G = P (P + F)^-1, x = x0 + G (x_app - x0), C = P - G P + G C_app G^T.
  const Eigen::MatrixXd Pn = etc_prior.covariance.topLeftCorner(n, n);
  const Eigen::MatrixXd G =
      (prior.covariance.topLeftCorner(n, n).transpose().ldlt().solve(Pn.transpose())).transpose();
  Vec9 x = Vec9::Zero();
  x.head(n) = etc_prior.mean.head(n) + G * (x_app - etc_prior.mean).head(n);
  Eigen::MatrixXd C = Pn - G * Pn + G * C_app * G.transpose();
  C = 0.5 * (C + C.transpose());
  const Mat3 T_hat = project_to_so3(exp_so3(x.head<3>()) * prior.T0);
  Mat9 Je = Mat9::Identity();  // back to left perturbations at T_hat
  Je.topLeftCorner<3, 3>() = left_jacobian(x.head<3>());
  const Eigen::MatrixXd C_out = Je.topLeftCorner(n, n) * C * Je.topLeftCorner(n, n).transpose();

  WindowPosterior out;
  out.correction = opt.fit_terms ? Correction::from_terms(std::move(method), T_hat, x.segment<3>(3),
                                                          x.segment<3>(6))
                                 : Correction::rotation_only(std::move(method), T_hat);
  out.correction.covariance.setZero();
  out.correction.covariance.topLeftCorner(n, n) = C_out;
  out.correction.has_covariance = true;
  Vec9 ratio = Vec9::Zero();
  for (int i = 0; i < n; ++i)
    ratio[i] = std::sqrt(std::max(0.0, C_app(i, i)) / prior.covariance(i, i));
  out.correction.prior_ratio = ratio;
  out.noise = noise;
  out.information = data.JtWJ;
  for (int i = 0; i < n; ++i) out.prior_sigma[i] = std::sqrt(etc_prior.covariance(i, i));
  return out;
}

Mat9 floor_covariance(const BaseFloor& floor) {
  Mat9 F = Mat9::Zero();
  F.topLeftCorner<3, 3>() = (floor.rotation_deg * kDegToRad).cwiseAbs2().asDiagonal();
  F.block<3, 3>(3, 3) = floor.k.cwiseAbs2().asDiagonal();
  return F;
}

void add_floor(Correction& c, const BaseFloor& floor, bool scale_terms) {
  if (!c.has_covariance) return;
  const Mat9 F = floor_covariance(floor);
  c.covariance.topLeftCorner<3, 3>() += F.topLeftCorner<3, 3>();
  if (scale_terms) c.covariance.block<3, 3>(3, 3) += F.block<3, 3>(3, 3);
}

Mat3 corrected_velocity_covariance(const Correction& c, const Vec3& v, const Mat3* input) {
  Mat3 out = input ? Mat3(c.A * *input * c.A.transpose()) : Mat3::Zero();
  if (!c.has_covariance) return out;
  const Vec3 u = c.T_d_to_b.value_or(Mat3::Identity()) * v;
  Eigen::Matrix<double, 3, 9> J;
  J.leftCols<3>() = -((Vec3::Ones() + c.k).asDiagonal() * skew(u));
  J.block<3, 3>(0, 3) = u.asDiagonal();
  J.rightCols<3>() = Mat3::Identity();
  return out + J * c.covariance * J.transpose();
}

const std::vector<std::string>& term_names() {
  static const std::vector<std::string> names{"theta_x", "theta_y", "theta_z", "k_x", "k_y",
                                              "k_z",     "b_x",     "b_y",     "b_z"};
  return names;
}

nlohmann::ordered_json uncertainty_json(const Correction& c, const StatedPriors& priors) {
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
  // Each term's sigma over the sigma the stated prior gives it at this rotation.
  const Mat3 T = c.T_d_to_b.value_or(Mat3::Identity());
  const TermPrior p = stated_prior(priors, T);
  const Vec3 es = c.euler_sigma_deg(), ks = c.k_sigma(), bs = c.b_sigma();
  const char* names[9] = {"roll", "pitch", "yaw", "k_x", "k_y", "k_z", "b_x", "b_y", "b_z"};
  // Which terms the window determines: the posterior's own ratio (of the apparent terms), or
  // without a prior (the baseline) each reported sigma over the stated one.
  json ratio = json::object(), at_prior = json::array();
  for (int i = 0; i < 9; ++i) {
    const bool fixed =
        (i >= 3 && i < 6 && !c.estimates_k) || (i >= 6 && !c.estimates_b) || (i < 3 && !c.T_d_to_b);
    if (fixed) continue;
    const double s = i < 3 ? es[i] : i < 6 ? ks[i - 3] : bs[i - 6];
    const double prior = i < 3 ? priors.euler_sigma_deg[i] : std::sqrt(p.covariance(i, i));
    const double r = c.prior_ratio ? (*c.prior_ratio)[i] : s / prior;
    ratio[names[i]] = r;
    if (r >= kDeterminedRatio) at_prior.push_back(names[i]);
  }
  j["window_sigma_over_prior"] = ratio;
  j["at_prior"] = at_prior;
  return j;
}

BaseFloor measure_base_floor(const std::vector<Trajectory>& trajs, double window_s, double stride_s,
                             double max_std_mps) {
  // The priors only decide the undetermined terms here; the defaults are the training ranges.
  const StatedPriors priors;
  Vec9 sum_sq = Vec9::Zero(), sum_var = Vec9::Zero();
  Eigen::Matrix<int, 9, 1> count = Eigen::Matrix<int, 9, 1>::Zero();
  BaseFloor floor;
  for (const Trajectory& t : trajs) {
    const auto W = static_cast<Eigen::Index>(std::lround(window_s * t.rate_hz));
    const auto step =
        std::max<Eigen::Index>(1, static_cast<Eigen::Index>(std::lround(stride_s * t.rate_hz)));
    for (Eigen::Index s = 0; s + W <= static_cast<Eigen::Index>(t.size()); s += step) {
      const Series3 gt = t.v_b_gt.middleRows(s, W), dvl = t.v_b_dvl.middleRows(s, W);
      const Series3 centred = gt.rowwise() - gt.colwise().mean();
      const Vec3 sd =
          (centred.colwise().squaredNorm() / static_cast<double>(W - 1)).cwiseSqrt().transpose();
      if (sd.maxCoeff() >= max_std_mps) continue;
      const WindowPosterior post = window_posterior(
          "floor", gt, dvl, stated_prior(priors, Mat3::Identity()), PosteriorOptions{});
      Vec9 est;
      est << log_so3(*post.correction.T_d_to_b), post.correction.k, post.correction.b;
      const Vec9 ratio = *post.correction.prior_ratio;
      for (int i = 0; i < 9; ++i) {
        if (ratio[i] >= kDeterminedRatio) continue;  // a term this window does not determine
        sum_sq[i] += est[i] * est[i];
        sum_var[i] += post.correction.covariance(i, i);
        ++count[i];
      }
      ++floor.windows;
    }
  }
  if (floor.windows == 0)
    throw DataError(trajs.empty() ? std::string("(no trajectories)") : trajs.front().source, 0, 0,
                    "base floor: expected at least one window of " + format_double(window_s) +
                        " s whose GT body velocity varies by less than " +
                        format_double(max_std_mps) +
                        " m/s per axis (a nearly constant-velocity run)");
  Vec9 f = Vec9::Zero();
  for (int i = 0; i < 9; ++i)
    if (count[i] > 0) f[i] = std::sqrt(std::max(0.0, (sum_sq[i] - sum_var[i]) / count[i]));
  floor.rotation_deg = f.head<3>() * kRadToDeg;
  floor.k = f.segment<3>(3);
  for (std::size_t i = 0; i < trajs.size(); ++i) floor.source += (i ? ", " : "") + trajs[i].source;
  return floor;
}

}  // namespace dvlinit::pipeline
