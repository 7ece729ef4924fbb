#include "dvlinit/logs/vehicle_log.hpp"

#include <spdlog/fmt/fmt.h>

#include <cmath>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"

namespace dvlinit::logs {

StreamWindow log_calibration_window(const VehicleLog& log, double rate_hz, double start_s,
                                    double window_s, const ResampleOptions& options) {
  if (!log.ref)
    throw DataError(
        log.source, 1, 0,
        "calibration log: expected a reference velocity (columns ref_x, ref_y, ref_z, a "
        "reference topic or the [reference] of a column map)");
  if (log.regular && std::abs(log.rate_hz - rate_hz) <= 0.01 * rate_hz) {
    const auto [start, count] =
        window_samples(log.source, log.size(), log.rate_hz, start_s, window_s);
    StreamWindow w;
    w.rate_hz = log.rate_hz;
    w.time_s.assign(log.dvl.t_s.begin() + static_cast<std::ptrdiff_t>(start),
                    log.dvl.t_s.begin() + static_cast<std::ptrdiff_t>(start + count));
    const auto s0 = static_cast<Eigen::Index>(start), n = static_cast<Eigen::Index>(count);
    w.dvl = log.dvl.v.middleRows(s0, n);
    w.ref = log.ref->v.middleRows(s0, n);
    if (log.omega) w.omega = log.omega->v.middleRows(s0, n);
    w.span = {0, log.size(), log.dvl.t_s.front(), log.dvl.t_s.back()};
    w.description = format_double(window_s) + " s = " + std::to_string(count) +
                    " samples from sample " + std::to_string(start) +
                    " (the log's own samples at " + format_double(log.rate_hz) + " Hz)";
    return w;
  }
  // Resampling averages a faster DVL down and interpolates between close samples; a DVL much
  // slower than the grid would have most of its window invented.
  const double step = log.dvl.step_s > 0 ? log.dvl.step_s : median_step(log.dvl);
  if (step * rate_hz > 1.5)
    throw DataError(
        log.source, 0, 0,
        fmt::format(
            "calibration window: expected a DVL at {:g} Hz or faster (2/3 of the {:g} Hz the "
            "window "
            "is resampled at), the DVL runs at {:g} Hz: most of the window would be interpolated, "
            "not measured",
            rate_hz / 1.5, rate_hz, 1.0 / step));
  ResampleOptions o = options;
  o.rate_hz = rate_hz;
  return calibration_window(log.dvl, *log.ref, log.omega ? &*log.omega : nullptr, start_s, window_s,
                            o);
}

StreamWindow whole_window(const VehicleLog& log, double rate_hz) {
  if (log.regular && std::abs(log.rate_hz - rate_hz) <= 0.01 * rate_hz)
    return log_calibration_window(log, rate_hz, 0.0, static_cast<double>(log.size()) / log.rate_hz);
  const std::vector<Span> spans = valid_spans(log.dvl, default_max_gap_s(log.dvl));
  const double r0 = log.ref->t_s.front(), r1 = log.ref->t_s.back();
  double best = 0.0, best_t0 = 0.0;
  for (const Span& s : spans) {
    const double t0 = std::max(s.t0_s, r0), t1 = std::min(s.t1_s, r1);
    if (t1 - t0 > best) best = t1 - t0, best_t0 = t0;
  }
  // Samples t0 + i / rate_hz, i < n, with the last at or before t1.
  const double window_s = (std::floor(best * rate_hz + 1e-9) + 1) / rate_hz;
  if (window_s * rate_hz < 2)
    throw DataError(log.source, 0, 0,
                    "as a trajectory: expected a span of valid DVL samples that the reference "
                    "covers, found none longer than two samples at " +
                        format_double(rate_hz) + " Hz");
  return log_calibration_window(log, rate_hz, best_t0 - log.dvl.t_s.front(), window_s);
}

}  // namespace dvlinit::logs
