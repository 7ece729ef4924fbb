#include "dvlinit/eval/navigation.hpp"

#include <cmath>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/geometry.hpp"

namespace dvlinit::eval {

namespace {

constexpr double kA = 6378137.0, kE2 = 6.69437999014e-3;  // WGS-84

/// Integral of v (trapezoid) from 0 at the first stamp.
Series3 integrate(const std::vector<double>& t, const Series3& v) {
  Series3 p = Series3::Zero(v.rows(), 3);
  for (Eigen::Index i = 1; i < v.rows(); ++i)
    p.row(i) = p.row(i - 1) + 0.5 * (t[i] - t[i - 1]) * (v.row(i) + v.row(i - 1));
  return p;
}

double horizontal(const Series3& a, const Series3& b, Eigen::Index i) {
  return std::hypot(a(i, 0) - b(i, 0), a(i, 1) - b(i, 1));
}

/// The last sample of each straight leg: heading rate below 1 deg/s for 30 s or more.
std::vector<Eigen::Index> leg_ends(const Trajectory& t) {
  const Series3 w = body_rates(t);
  const auto n = static_cast<Eigen::Index>(t.size());
  std::vector<Eigen::Index> ends;
  Eigen::Index start = -1;
  for (Eigen::Index i = 0; i <= n; ++i) {
    const bool straight = i < n && std::abs(w(i, 2)) < 1.0 * kDegToRad;
    if (straight && start < 0) start = i;
    if (!straight && start >= 0) {
      if (t.time_s[i - 1] - t.time_s[start] >= 30.0) ends.push_back(i - 1);
      start = -1;
    }
  }
  return ends;
}

Drift drift(const Trajectory& t, const Series3& track, const Series3& ref,
            const std::vector<double>& distance, const std::vector<Eigen::Index>& ends) {
  Drift d;
  const Eigen::Index n = track.rows();
  d.distance_m = distance.back();
  if (!(d.distance_m > 0)) return d;
  double largest = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) largest = std::max(largest, horizontal(track, ref, i));
  d.final_pct = 100 * horizontal(track, ref, n - 1) / d.distance_m;
  d.largest_pct = 100 * largest / d.distance_m;
  for (const Eigen::Index end : ends) {
    const double at = distance[static_cast<std::size_t>(end)];
    if (at > 0)
      d.leg_ends.push_back(
          {t.time_s[end], at, horizontal(track, ref, end), 100 * horizontal(track, ref, end) / at});
  }
  return d;
}

}  // namespace

Series3 local_ned(const Series3& llh) {
  Series3 p(llh.rows(), 3);
  const double lat0 = llh(0, 1), s = std::sin(lat0), w = std::sqrt(1 - kE2 * s * s);
  const double r_m = kA * (1 - kE2) / (w * w * w), r_n = kA / w;
  for (Eigen::Index i = 0; i < llh.rows(); ++i) {
    p(i, 0) = (llh(i, 1) - lat0) * (r_m + llh(0, 2));
    p(i, 1) = (llh(i, 0) - llh(0, 0)) * (r_n + llh(0, 2)) * std::cos(lat0);
    p(i, 2) = -(llh(i, 2) - llh(0, 2));
  }
  return p;
}

DeadReckoning dead_reckon(const Trajectory& t, const Mat3& A, const Vec3& c) {
  const Eigen::Index n = static_cast<Eigen::Index>(t.size());
  if (n < 2) throw DataError(t.source, 0, 0, "dead reckoning: expected at least 2 samples");
  Series3 v_n(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Vec3 v_b = A * t.v_b_dvl.row(i).transpose() + c;
    v_n.row(i) = (euler_to_matrix(t.rpy_rad.row(i).transpose()) * v_b).transpose();
  }
  DeadReckoning r;
  r.time_s = t.time_s;
  r.position_n = integrate(t.time_s, v_n);
  r.reference_position_n = local_ned(t.pos_llh);
  r.reference_velocity_integral_n = integrate(t.time_s, t.v_n_gt);
  std::vector<double> distance(static_cast<std::size_t>(n), 0.0);
  for (Eigen::Index i = 1; i < n; ++i)
    distance[static_cast<std::size_t>(i)] =
        distance[static_cast<std::size_t>(i - 1)] +
        0.5 * (t.time_s[i] - t.time_s[i - 1]) *
            (std::hypot(t.v_n_gt(i, 0), t.v_n_gt(i, 1)) +
             std::hypot(t.v_n_gt(i - 1, 0), t.v_n_gt(i - 1, 1)));
  const std::vector<Eigen::Index> ends = leg_ends(t);
  r.against_position = drift(t, r.position_n, r.reference_position_n, distance, ends);
  r.against_velocity_integral =
      drift(t, r.position_n, r.reference_velocity_integral_n, distance, ends);
  return r;
}

}  // namespace dvlinit::eval
