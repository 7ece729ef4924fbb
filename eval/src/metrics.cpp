#include "dvlinit/eval/metrics.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>

#include "dvlinit/core/so3.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/pipeline/baseline.hpp"

namespace dvlinit::eval {

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

using pipeline::align_svd;
using pipeline::Correction;
using pipeline::rotate;

double vrmse(const Series3& v_b_gt, const Series3& v_hat) {
  if (v_b_gt.rows() != v_hat.rows() || v_b_gt.rows() == 0)
    throw std::invalid_argument("vrmse: expected two series of equal, non-zero length");
  return std::sqrt((v_b_gt - v_hat).rowwise().squaredNorm().mean());
}

Correction oracle_correction(const noise::Etc& etc) {
  Correction corr;
  corr.method = "oracle";
  const Mat3 T = etc.T_d_to_b();
  corr.A = T * (Vec3::Ones() + etc.k()).cwiseInverse().asDiagonal();
  corr.c = -corr.A * (noise::janus_pinv() * etc.bias_beam);
  corr.T_d_to_b = T;
  const noise::TrueTerms t = noise::true_terms(etc);
  corr.k = t.k;
  corr.b = t.b;
  corr.has_covariance = true;  // exact: sigma 0
  return corr;
}

Correction hindsight_correction(const Series3& v_b_gt, const Series3& v_d_meas) {
  const Eigen::Index n = v_d_meas.rows();
  // x = [dtheta (3), k (3), b (3)], model m_i = T exp([dtheta]x) ((1 + k) .* v_i) + b (the
  // correction model of the terms: the scale per DVL axis).
  auto cost = [&](const Mat3& T, const Vec3& k, const Vec3& b) {
    Series3 m = rotate(T, v_d_meas * (Vec3::Ones() + k).asDiagonal());
    m.rowwise() += b.transpose();
    return (v_b_gt - m).squaredNorm();
  };
  // Start: SVD rotation, then the per-axis linear fit (k, b) of the rotated DVL.
  Mat3 T = align_svd(v_b_gt, v_d_meas);
  Vec3 k = Vec3::Zero(), b = Vec3::Zero();
  {
    const Series3 u = rotate(T, v_d_meas);
    for (int a = 0; a < 3; ++a) {
      Eigen::Matrix2d M;
      M << u.col(a).squaredNorm(), u.col(a).sum(), u.col(a).sum(), static_cast<double>(n);
      const Eigen::Vector2d y(u.col(a).dot(v_b_gt.col(a)), v_b_gt.col(a).sum());
      const Eigen::Vector2d sol = M.ldlt().solve(y);
      if (sol.allFinite()) {
        k[a] = sol[0] - 1.0;
        b[a] = sol[1];
      }
    }
  }
  // Levenberg-Marquardt: a step is taken only when it lowers the cost, so the
  // result is never worse than the start (it is a least-squares fit by definition).
  double c0 = cost(T, k, b), lambda = 1e-6;
  for (int iter = 0; iter < 50; ++iter) {
    Eigen::Matrix<double, 9, 9> JtJ = Eigen::Matrix<double, 9, 9>::Zero();
    Eigen::Matrix<double, 9, 1> Jtr = Eigen::Matrix<double, 9, 1>::Zero();
    for (Eigen::Index i = 0; i < n; ++i) {
      const Vec3 v = v_d_meas.row(i).transpose();
      const Vec3 s = (Vec3::Ones() + k).cwiseProduct(v);
      const Vec3 r = v_b_gt.row(i).transpose() - (T * s + b);
      Eigen::Matrix<double, 3, 9> J;  // d(model)/dx at x = 0
      J.block<3, 3>(0, 0) = -(T * skew(s));
      J.block<3, 3>(0, 3) = T * v.asDiagonal();
      J.block<3, 3>(0, 6) = Mat3::Identity();
      JtJ += J.transpose() * J;
      Jtr += J.transpose() * r;
    }
    bool improved = false;
    for (int tries = 0; tries < 20 && !improved; ++tries) {
      Eigen::Matrix<double, 9, 9> A = JtJ;
      A.diagonal() += lambda * JtJ.diagonal().cwiseMax(1e-12);
      const Eigen::Matrix<double, 9, 1> dx = A.ldlt().solve(Jtr);
      if (!dx.allFinite()) break;
      const Mat3 T1 = project_to_so3(T * exp_so3(dx.head<3>()));
      const Vec3 k1 = k + dx.segment<3>(3), b1 = b + dx.tail<3>();
      const double c1 = cost(T1, k1, b1);
      if (c1 < c0) {
        improved = c0 - c1 > 1e-15 * c0;
        T = T1, k = k1, b = b1;
        c0 = c1;
        lambda = std::max(lambda / 10, 1e-12);
        if (!improved) break;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  return Correction::from_terms("hindsight", T, k, b);
}

Vec3 euler_error_deg(const Vec3& est, const Vec3& truth) {
  return Vec3(wrap_deg(est[0] - truth[0]), wrap_deg(est[1] - truth[1]),
              wrap_deg(est[2] - truth[2]));
}

}  // namespace dvlinit::eval
