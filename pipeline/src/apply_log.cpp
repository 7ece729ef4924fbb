#include "dvlinit/pipeline/apply_log.hpp"

#include "dvlinit/core/errors.hpp"
#include "dvlinit/logs/streams.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

namespace dvlinit::pipeline {

using logs::CorrectedLog;
using logs::Stream;
using logs::VehicleLog;

VehicleLog with_time_offset(const VehicleLog& log, const InstallTerms& terms) {
  VehicleLog out = log;
  if (log.regular && log.size() > 0)
    out.dvl.v = shift_series(log.dvl.v, log.rate_hz, terms, log.dvl.t_s.front());
  else
    for (double& t : out.dvl.t_s) t += terms.dt_at(t);
  return out;
}

AutoInstall estimate_log_install(const VehicleLog& log, const Correction& corr,
                                 const InstallPrior& prior, const AutoInstallOptions& options) {
  if (!log.ref)
    throw DataError(log.source, 0, 0,
                    "--install auto: expected a reference velocity, against which each log's "
                    "installation terms are estimated");
  const double step = log.dvl.step_s > 0 ? log.dvl.step_s : median_step(log.dvl);
  const double rate = log.regular && log.rate_hz > 0 ? log.rate_hz : 1.0 / step;
  const logs::StreamWindow w = logs::whole_window(log, rate);
  return estimate_install_auto(corr.apply(w.dvl), w.ref, w.omega ? &*w.omega : nullptr, w.rate_hz,
                               w.time_s.front(), prior, options, log.source);
}

CorrectedLog correct_log(const VehicleLog& log, const Correction& corr,
                         const InstallTerms* install) {
  if (install && !log.omega && !install->lever_arm_m.isZero())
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
    const Series3 v_in =
        install && d.size() > 0 ? shift_series(d.v, log.rate_hz, *install, d.t_s.front()) : d.v;
    Series3 v_hat = corr.apply(v_in);
    if (install && log.omega)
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
        const auto shifted = sample_at(d, d.t_s[i] - install->dt_at(d.t_s[i]), own_rate, gap);
        const auto rate = log.omega ? sample_at(*log.omega, d.t_s[i], own_rate, omega_gap)
                                    : std::optional<Vec3>(Vec3::Zero());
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
