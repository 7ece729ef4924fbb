#pragma once
/// Fusing a second source of some of the terms x = [theta, k, b] into a window posterior
/// (PROTOCOL section 4a, "The network counted once").
///
/// A source states a Gaussian N(x_s, C_s) over a subset S of the terms. How it combines depends on
/// where its information comes from:
///   - independent (another sensor, another window, a survey of the mounting): the information
///     form, C^-1 <- C^-1 + C_s^-1 on S, the mean weighted by the two informations;
///   - same_data (a network run on the very window the posterior was computed from): a
///     deterministic function of the window carries no information about the terms that the
///     window does not already hold, so it may not be added to it. It may only stand in where
///     the window's posterior is weaker than the network's own error. In the basis that
///     diagonalises both informations on S (I_post v = mu I_s v, V^T I_s V = I), the source adds
///     max(0, 1 - mu) in each direction: the fused information there is max(mu, 1), never
///     mu + 1. The same information fed twice leaves the posterior as it was; along a direction
///     the window does not see (mu = 0), the fused sigma is the source's.
/// Either way the update is a Kalman step on the whole x with the pseudo-measurement x_s of S, so
/// that the terms correlated with S (b with a rotation, say) follow.
#include <array>
#include <string>

#include "dvlinit/pipeline/correction.hpp"

namespace dvlinit::pipeline {

/// How a source's errors relate to the window posterior's.
enum class Dependence { independent, same_data };

/// A Gaussian estimate of some terms. The rotation part is a rotation T_d^b; its covariance is
/// over the rotation vector about it (body frame, left perturbation, as Correction's).
struct TermSource {
  std::string name;                  ///< for reports: "resalignnet", "dcnet"
  Mat3 T_d_to_b = Mat3::Identity();  ///< when it states the rotation
  Vec3 k = Vec3::Zero(), b = Vec3::Zero();
  Mat9 covariance = Mat9::Zero();  ///< over x; only the rows/columns of `informs` are read
  std::array<bool, 9> informs{};   ///< the terms it states
};

/// The posterior with the source fused in (file comment). The posterior must have a covariance;
/// terms the posterior holds fixed (zero variance) stay as they are.
Correction fuse(const Correction& posterior, const TermSource& source, Dependence dependence);

}  // namespace dvlinit::pipeline
