#include "dvlinit/pipeline/apply_log.hpp"

#include "dvlinit/core/errors.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

namespace dvlinit::pipeline {

using logs::CorrectedLog;
using logs::Stream;
using logs::VehicleLog;

VehicleLog with_time_offset(const VehicleLog& log, double dt_s) {
  VehicleLog out = log;
  if (log.regular)
    out.dvl.v = shift_series(log.dvl.v, log.rate_hz, dt_s);
  else
    for (double& t : out.dvl.t_s) t += dt_s;
  return out;
}

CorrectedLog correct_log(const VehicleLog& log, const Correction& corr,
                         const InstallTerms* install) {
  if (install && !log.omega)
    throw DataError(log.source, 0, 0,
                    "--install: expected the body's angular rate (for the lever arm): GT attitude "
                    "(A-KIT layout), an "
                    "odometry or IMU topic, or the [angular_rate] of a column map");
  CorrectedLog out;
  const Stream& d = log.dvl;
  std::vector<Vec3> rows;
  auto push = [&](std::size_t i, const Vec3& v_in, const Vec3& v_hat) {
    out.time_s.push_back(d.t_s[i]);
    rows.push_back(v_hat);
    out.covariance.push_back(corrected_velocity_covariance(
        corr, v_in, log.dvl_covariance.empty() ? nullptr : &log.dvl_covariance[i]));
    out.sample.push_back(i);
  };
  if (log.regular) {
    // Every sample, as the benchmark corrects them (the shift by Catmull-Rom on the regular grid).
    const Series3 v_in = install ? shift_series(d.v, log.rate_hz, install->dt_s) : d.v;
    Series3 v_hat = corr.apply(v_in);
    if (install)
      v_hat = remove_lever_arm(v_hat, log.omega->v, *install, ResidualRotation::absorbed_by_method);
    for (std::size_t i = 0; i < d.size(); ++i)
      push(i, v_in.row(static_cast<Eigen::Index>(i)).transpose(),
           v_hat.row(static_cast<Eigen::Index>(i)).transpose());
  } else {
    const double gap = default_max_gap_s(d), step = d.step_s > 0 ? d.step_s : median_step(d);
    const double omega_gap = log.omega ? default_max_gap_s(*log.omega) : 0.0;
    // Interpolation (never averaging) at the DVL's own rate: each sample stays a sample.
    const double own_rate = step > 0 ? 1.0 / step : 1.0;
    for (std::size_t i = 0; i < d.size(); ++i) {
      if (!d.is_valid(i)) {
        ++out.invalid;
        continue;
      }
      Vec3 v_in = d.v.row(static_cast<Eigen::Index>(i)).transpose();
      Vec3 w = Vec3::Zero();
      if (install) {
        const auto shifted = sample_at(d, d.t_s[i] - install->dt_s, own_rate, gap);
        const auto rate = sample_at(*log.omega, d.t_s[i], own_rate, omega_gap);
        if (!shifted || !rate) {
          ++out.skipped;
          continue;
        }
        v_in = *shifted;
        w = *rate;
      }
      Series3 one(1, 3);
      one.row(0) = v_in.transpose();
      Series3 v_hat = corr.apply(one);
      if (install) {
        Series3 w1(1, 3);
        w1.row(0) = w.transpose();
        v_hat = remove_lever_arm(v_hat, w1, *install, ResidualRotation::absorbed_by_method);
      }
      push(i, v_in, v_hat.row(0).transpose());
    }
  }
  out.v_b.resize(static_cast<Eigen::Index>(rows.size()), 3);
  for (std::size_t i = 0; i < rows.size(); ++i)
    out.v_b.row(static_cast<Eigen::Index>(i)) = rows[i].transpose();
  return out;
}

}  // namespace dvlinit::pipeline
