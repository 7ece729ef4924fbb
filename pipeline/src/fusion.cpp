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

}  // namespace

Correction fuse(const Correction& post, const TermSource& src, Dependence dependence) {
  if (!post.has_covariance) throw std::invalid_argument("fuse: the posterior states no covariance");
  // The subset S: the source's terms that the posterior estimates (variance > 0).
  std::vector<int> S;
  for (int i = 0; i < 9; ++i)
    if (src.informs[static_cast<std::size_t>(i)] && post.covariance(i, i) > 0) S.push_back(i);
  if (S.empty()) return post;
  const Mat3 T = post.T_d_to_b.value_or(Mat3::Identity());
  Vec9 x_src;
  x_src << log_so3(src.T_d_to_b * T.transpose()), src.k - post.k, src.b - post.b;
  const auto m = static_cast<Eigen::Index>(S.size());
  Eigen::MatrixXd C_post_S(m, m), C_src_S(m, m);
  Eigen::VectorXd z(m);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m, 9);
  for (Eigen::Index r = 0; r < m; ++r) {
    z[r] = x_src[S[static_cast<std::size_t>(r)]];
    H(r, S[static_cast<std::size_t>(r)]) = 1.0;
    for (Eigen::Index c = 0; c < m; ++c) {
      C_post_S(r, c) =
          post.covariance(S[static_cast<std::size_t>(r)], S[static_cast<std::size_t>(c)]);
      C_src_S(r, c) =
          src.covariance(S[static_cast<std::size_t>(r)], S[static_cast<std::size_t>(c)]);
    }
  }
  const Eigen::MatrixXd L = added_information(C_post_S, C_src_S, dependence);
  if (L.cols() == 0) return post;
  // Pseudo-measurements y = L^T H dx of unit noise, observed at y = L^T z.
  const Eigen::MatrixXd Hy = L.transpose() * H;  // k x 9
  const Eigen::MatrixXd& C = post.covariance;
  const Eigen::MatrixXd Sy =
      Hy * C * Hy.transpose() + Eigen::MatrixXd::Identity(Hy.rows(), Hy.rows());
  const Eigen::MatrixXd K =
      C * Hy.transpose() * Sy.ldlt().solve(Eigen::MatrixXd::Identity(Sy.rows(), Sy.rows()));
  const Vec9 dx = K * (L.transpose() * z);
  Mat9 C_new = C - K * Hy * C;
  C_new = 0.5 * (C_new + C_new.transpose());

  Correction out =
      post.T_d_to_b ? Correction::from_terms(post.method, project_to_so3(exp_so3(dx.head<3>()) * T),
                                             post.k + dx.segment<3>(3), post.b + dx.segment<3>(6),
                                             post.scale_axes)
                    : post;
  out.covariance = C_new;
  out.has_covariance = true;
  out.estimates_k = post.estimates_k;
  out.estimates_b = post.estimates_b;
  out.prior_ratio = post.prior_ratio;
  return out;
}

}  // namespace dvlinit::pipeline
