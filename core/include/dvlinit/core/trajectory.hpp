#pragma once
/// One recorded or simulated trajectory in memory (PROTOCOL section 2): the A-KIT layout's
/// columns on the same time stamps at a fixed rate, with the GT body velocity
/// v_b_gt = (C_b^n)^T v_n_gt. Its files are read and written by logs/akit.hpp.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "dvlinit/core/geometry.hpp"

namespace dvlinit {

/// Samples x 3, one row per time stamp.
using Series3 = Eigen::Matrix<double, Eigen::Dynamic, 3>;

struct Trajectory {
  int id = 0;                  ///< trajectory number N of TrajectoryN
  std::string source;          ///< folder it was read from (for messages)
  double rate_hz = 0.0;        ///< sample rate [Hz], from the mean time step
  std::vector<double> time_s;  ///< time stamps [s], strictly increasing
  Series3 pos_llh;             ///< longitude [rad], latitude [rad], altitude [m]
  Series3 v_n_gt;              ///< GT velocity in NED [m/s]
  Series3 rpy_rad;             ///< GT attitude [roll, pitch, yaw] of C_b^n [rad]
  Series3 v_b_gt;              ///< GT body velocity (C_b^n)^T v_n_gt [m/s]
  Series3 v_b_dvl;             ///< recorded DVL velocity, body frame [m/s]

  std::size_t size() const { return time_s.size(); }
  /// Copy of samples [start, start + count).
  Trajectory slice(std::size_t start, std::size_t count) const;
  /// Recomputes v_b_gt from v_n_gt and rpy_rad.
  void update_body_velocity();
};

/// Body angular rate from the attitude series (central differences, one-sided at the ends) [rad/s].
Series3 body_rates(const Trajectory& traj);

}  // namespace dvlinit
