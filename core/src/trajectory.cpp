#include "dvlinit/core/trajectory.hpp"

#include <algorithm>

#include "dvlinit/core/so3.hpp"

namespace dvlinit {

Trajectory Trajectory::slice(std::size_t start, std::size_t count) const {
  Trajectory t;
  t.id = id;
  t.source = source;
  t.rate_hz = rate_hz;
  const auto n = static_cast<Eigen::Index>(count);
  const auto s = static_cast<Eigen::Index>(start);
  t.time_s.assign(time_s.begin() + s, time_s.begin() + s + n);
  t.pos_llh = pos_llh.middleRows(s, n);
  t.v_n_gt = v_n_gt.middleRows(s, n);
  t.rpy_rad = rpy_rad.middleRows(s, n);
  t.v_b_gt = v_b_gt.middleRows(s, n);
  t.v_b_dvl = v_b_dvl.middleRows(s, n);
  return t;
}

void Trajectory::update_body_velocity() {
  v_b_gt.resize(v_n_gt.rows(), 3);
  for (Eigen::Index i = 0; i < v_n_gt.rows(); ++i) {
    const Mat3 C_b_to_n = euler_to_matrix(rpy_rad.row(i).transpose());
    v_b_gt.row(i) = (C_b_to_n.transpose() * v_n_gt.row(i).transpose()).transpose();
  }
}

Series3 body_rates(const Trajectory& t) {
  const Eigen::Index n = static_cast<Eigen::Index>(t.size());
  Series3 w = Series3::Zero(n, 3);
  if (n < 2) return w;
  std::vector<Mat3> C(n);
  for (Eigen::Index i = 0; i < n; ++i) C[i] = euler_to_matrix(t.rpy_rad.row(i).transpose());
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index a = std::max<Eigen::Index>(0, i - 1),
                       b = std::min<Eigen::Index>(n - 1, i + 1);
    // C(t_b) = C(t_a) exp([w]x (t_b - t_a)): the rate in the body frame.
    w.row(i) = (log_so3(C[a].transpose() * C[b]) / (t.time_s[b] - t.time_s[a])).transpose();
  }
  return w;
}

}  // namespace dvlinit
