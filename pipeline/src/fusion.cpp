/// Fusion of a source into a posterior (fusion.hpp). Data flows: the source's terms in the
/// posterior's coordinates (the rotation as log(T_s T^T)) -> the information it may add on its
/// subset S (all of its own, or the top-up over the posterior's) -> a Kalman step with
/// pseudo-measurements of unit noise, y = L^T x_S (Delta I = L L^T) -> the corrected terms.
#include "dvlinit/pipeline/fusion.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <stdexcept>
#include <vector>

#include "dvlinit/core/so3.hpp"

namespace dvlinit::pipeline {

namespace {

/// The information a source may add on S (file comment of fusion.hpp), as L with Delta I = L L^T.
Eigen::MatrixXd added_information(const Eigen::MatrixXd& C_post, const Eigen::MatrixXd& C_src,
                                  Dependence dependence) {
  const Eigen::Index m = C_src.rows();
  const Eigen::MatrixXd I_src = C_src.ldlt().solve(Eigen::MatrixXd::Identity(m, m));
  Eigen::MatrixXd delta;
  if (dependence == Dependence::independent) {
    delta = I_src;
  } else {
    // I_post v = mu I_src v with V^T I_src V = I: in those coordinates both informations are
    // diagonal (I_src = I, I_post = diag(mu)); the top-up is diag(max(0, 1 - mu)).
    const Eigen::MatrixXd I_post = C_post.ldlt().solve(Eigen::MatrixXd::Identity(m, m));
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(
        0.5 * (I_post + I_post.transpose()), 0.5 * (I_src + I_src.transpose()));
    if (es.info() != Eigen::Success)
      throw std::runtime_error("fuse: the source's covariance is not positive definite");
    const Eigen::MatrixXd& V = es.eigenvectors();
    const Eigen::VectorXd top_up = (1.0 - es.eigenvalues().array()).cwiseMax(0.0).matrix();
    // Delta I = V^-T diag(top_up) V^-1 = (I_src V) diag(top_up) (I_src V)^T, since V^-1 = V^T
    // I_src.
    const Eigen::MatrixXd W = I_src * V;
    delta = W * top_up.asDiagonal() * W.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> d(0.5 * (delta + delta.transpose()));
  std::vector<Eigen::Index> keep;
  const double tol = 1e-12 * std::max(1.0, d.eigenvalues().cwiseAbs().maxCoeff());
  for (Eigen::Index i = 0; i < m; ++i)
    if (d.eigenvalues()[i] > tol) keep.push_back(i);
  Eigen::MatrixXd L(m, static_cast<Eigen::Index>(keep.size()));
  for (std::size_t j = 0; j < keep.size(); ++j)
    L.col(static_cast<Eigen::Index>(j)) =
        d.eigenvectors().col(keep[j]) * std::sqrt(d.eigenvalues()[keep[j]]);
  return L;
}

/// The terms of one answer being fused: a rotation, k, b, dt, l_b and the covariance of x
/// (9 or 13 terms).
struct Terms {
  Mat3 T;
  Vec3 k, b, l;
  double dt;
  Eigen::MatrixXd C;
};

/// The Kalman step of the file comment on one answer; false where the source adds nothing.
bool fuse_terms(Terms& t, const TermSource& src, Dependence dependence) {
  const auto n = t.C.rows();
  // The subset S: the source's terms that the posterior estimates (variance > 0).
  std::vector<int> S;
  for (int i = 0; i < 9; ++i)
    if (src.informs[static_cast<std::size_t>(i)] && t.C(i, i) > 0) S.push_back(i);
  if (S.empty()) return false;
  Vec9 x_src;
  x_src << log_so3(src.T_d_to_b * t.T.transpose()), src.k - t.k, src.b - t.b;
  const auto m = static_cast<Eigen::Index>(S.size());
  Eigen::MatrixXd C_post_S(m, m), C_src_S(m, m);
  Eigen::VectorXd z(m);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m, n);
  for (Eigen::Index r = 0; r < m; ++r) {
    const int a = S[static_cast<std::size_t>(r)];
    z[r] = x_src[a];
    H(r, a) = 1.0;
    for (Eigen::Index c = 0; c < m; ++c) {
      C_post_S(r, c) = t.C(a, S[static_cast<std::size_t>(c)]);
      C_src_S(r, c) = src.covariance(a, S[static_cast<std::size_t>(c)]);
    }
  }
  const Eigen::MatrixXd L = added_information(C_post_S, C_src_S, dependence);
  if (L.cols() == 0) return false;
  // Pseudo-measurements y = L^T H dx of unit noise, observed at y = L^T z.
  const Eigen::MatrixXd Hy = L.transpose() * H;
  const Eigen::MatrixXd Sy =
      Hy * t.C * Hy.transpose() + Eigen::MatrixXd::Identity(Hy.rows(), Hy.rows());
  const Eigen::MatrixXd K =
      t.C * Hy.transpose() * Sy.ldlt().solve(Eigen::MatrixXd::Identity(Sy.rows(), Sy.rows()));
  const Eigen::VectorXd dx = K * (L.transpose() * z);
  Eigen::MatrixXd C_new = t.C - K * Hy * t.C;
  t.C = 0.5 * (C_new + C_new.transpose());
  t.T = project_to_so3(exp_so3(dx.head<3>()) * t.T);
  t.k += dx.segment<3>(3);
  t.b += dx.segment<3>(6);
  if (n == 13) {
    t.dt += dx[9];
    t.l += dx.tail<3>();
  }
  return true;
}

}  // namespace

Correction fuse(const Correction& post, const TermSource& src, Dependence dependence) {
  if (!post.has_covariance) throw std::invalid_argument("fuse: the posterior states no covariance");
  Terms t{post.T_d_to_b.value_or(Mat3::Identity()),
          post.k,
          post.b,
          post.lever_arm_m,
          post.dt_s,
          post.estimates_install ? Eigen::MatrixXd(post.covariance13)
                                 : Eigen::MatrixXd(post.covariance)};
  if (!fuse_terms(t, src, dependence)) return post;
  Correction out =
      post.T_d_to_b ? Correction::from_terms(post.method, t.T, t.k, t.b, post.scale_axes) : post;
  out.covariance = t.C.topLeftCorner<9, 9>();
  out.has_covariance = true;
  out.estimates_k = post.estimates_k;
  out.estimates_b = post.estimates_b;
  out.prior_ratio = post.prior_ratio;
  out.prior_shift = post.prior_shift;
  out.estimates_install = post.estimates_install;
  if (post.estimates_install) {
    out.dt_s = t.dt;
    out.lever_arm_m = t.l;
    out.covariance13 = t.C;
  }
  // Sigma (a) takes the same source by the same rule.
  if (post.this_log) {
    const ThisLogEstimate& a = *post.this_log;
    Terms ta{a.T_d_to_b, a.k, a.b, a.lever_arm_m, a.dt_s, Eigen::MatrixXd(a.covariance)};
    if (!post.estimates_install) ta.C = ta.C.topLeftCorner(9, 9).eval();
    fuse_terms(ta, src, dependence);
    ThisLogEstimate fused = a;
    fused.T_d_to_b = ta.T;
    fused.k = ta.k;
    fused.b = ta.b;
    fused.dt_s = ta.dt;
    fused.lever_arm_m = ta.l;
    fused.covariance.setZero();
    fused.covariance.topLeftCorner(ta.C.rows(), ta.C.cols()) = ta.C;
    out.this_log = fused;
  }
  return out;
}

}  // namespace dvlinit::pipeline
