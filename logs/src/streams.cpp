#include "dvlinit/logs/streams.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"

namespace dvlinit::logs {

namespace {

std::string secs(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

}  // namespace

void check_stream(Stream& s) {
  if (static_cast<std::size_t>(s.v.rows()) != s.size() ||
      (!s.valid.empty() && s.valid.size() != s.size()))
    throw std::logic_error(s.source + ": stamps, values and flags of different lengths");
  std::size_t n_valid = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!std::isfinite(s.t_s[i]))
      throw DataError(s.source, 0, 0,
                      "message " + std::to_string(i + 1) + ": expected a finite time stamp");
    if (i > 0 && s.t_s[i] < s.t_s[i - 1])
      throw DataError(s.source, 0, 0,
                      "message " + std::to_string(i + 1) + ": time goes backwards (" +
                          format_double(s.t_s[i]) + " s after " + format_double(s.t_s[i - 1]) +
                          " s); expected non-decreasing stamps");
    if (s.is_valid(i)) {
      if (!s.v.row(static_cast<Eigen::Index>(i)).allFinite())
        throw DataError(
            s.source, 0, 0,
            "message " + std::to_string(i + 1) + ": expected a finite velocity in a valid message");
      ++n_valid;
    }
  }
  if (n_valid == 0)
    throw DataError(s.source, 0, 0, "expected at least one valid message, found none");
  s.step_s = median_step(s);
}

double median_step(const Stream& s) {
  std::vector<double> d;
  for (std::size_t i = 1; i < s.size(); ++i)
    if (s.is_valid(i) && s.is_valid(i - 1) && s.t_s[i] > s.t_s[i - 1])
      d.push_back(s.t_s[i] - s.t_s[i - 1]);
  if (d.empty()) return 0.0;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

double default_max_gap_s(const Stream& s) { return 2.5 * median_step(s); }

std::vector<Span> valid_spans(const Stream& s, double max_gap_s) {
  std::vector<Span> spans;
  std::size_t i = 0;
  while (i < s.size()) {
    if (!s.is_valid(i)) {
      ++i;
      continue;
    }
    Span sp;
    sp.begin = i;
    std::size_t j = i + 1;
    while (j < s.size() && s.is_valid(j) && s.t_s[j] - s.t_s[j - 1] <= max_gap_s) ++j;
    sp.end = j;
    sp.t0_s = s.t_s[i];
    sp.t1_s = s.t_s[j - 1];
    spans.push_back(sp);
    i = j;
  }
  return spans;
}

std::optional<Vec3> sample_at(const Stream& s, double t, double rate_hz, double max_gap_s) {
  constexpr double tol = 1e-9;
  const std::size_t n = s.size();
  const auto k = static_cast<std::size_t>(std::lower_bound(s.t_s.begin(), s.t_s.end(), t - tol) -
                                          s.t_s.begin());
  // The valid neighbours i0 <= t <= i1 with no gap between them (a sample exactly at t is both).
  std::size_t i0 = 0, i1 = 0;
  if (k < n && s.t_s[k] <= t + tol) {
    if (!s.is_valid(k)) return std::nullopt;
    i0 = i1 = k;
  } else {
    if (k == 0 || k >= n) return std::nullopt;  // no extrapolation beyond the first or last stamp
    i0 = k - 1;
    i1 = k;
    if (!s.is_valid(i0) || !s.is_valid(i1) || s.t_s[i1] - s.t_s[i0] > max_gap_s)
      return std::nullopt;
  }
  const double step = s.step_s > 0 ? s.step_s : median_step(s);
  const auto row = [&s](std::size_t j) {
    return s.v.row(static_cast<Eigen::Index>(j)).transpose();
  };
  if (step > 0 && step * 1.5 < 1.0 / rate_hz) {
    // Faster than the grid: the mean of the valid run around t within [t - h, t + h], when the
    // run covers the interval on both sides (else, at the start or end of a span, a one-sided
    // mean would lag: interpolate instead).
    const double h = 0.5 / rate_hz;
    Vec3 sum = row(i0);
    int count = 1;
    std::size_t lo = i0, hi = i0;
    while (lo > 0 && s.is_valid(lo - 1) && s.t_s[lo - 1] >= t - h &&
           s.t_s[lo] - s.t_s[lo - 1] <= max_gap_s)
      sum += row(--lo), ++count;
    while (hi + 1 < n && s.is_valid(hi + 1) && s.t_s[hi + 1] <= t + h &&
           s.t_s[hi + 1] - s.t_s[hi] <= max_gap_s)
      sum += row(++hi), ++count;
    if (s.t_s[lo] <= t - h + step && s.t_s[hi] >= t + h - step) return Vec3(sum / count);
  }
  if (i0 == i1) return Vec3(row(i0));
  const double a = (t - s.t_s[i0]) / (s.t_s[i1] - s.t_s[i0]);
  return Vec3((1 - a) * row(i0) + a * row(i1));
}

StreamWindow calibration_window(const Stream& dvl, const Stream& ref, const Stream* omega,
                                double start_s, double window_s, const ResampleOptions& o) {
  if (!(o.rate_hz > 0))
    throw ConfigError("calibration window: expected a positive rate, got " +
                      format_double(o.rate_hz));
  const auto n = static_cast<std::size_t>(std::llround(window_s * o.rate_hz));
  if (n < 3)
    throw ConfigError("calibration window: " + format_double(window_s) + " s at " +
                      format_double(o.rate_hz) + " Hz is fewer than 3 samples");
  const double dvl_gap = o.dvl_max_gap_s > 0 ? o.dvl_max_gap_s : default_max_gap_s(dvl);
  const double ref_gap = o.ref_max_gap_s > 0 ? o.ref_max_gap_s : default_max_gap_s(ref);
  const double omega_gap = omega ? default_max_gap_s(*omega) : 0.0;
  const std::vector<Span> spans = valid_spans(dvl, dvl_gap);
  if (spans.empty()) throw DataError(dvl.source, 0, 0, "expected valid DVL messages, found none");
  const double t_first = spans.front().t0_s;
  const double step = 1.0 / o.rate_hz;
  for (std::size_t si = 0; si < spans.size(); ++si) {
    const Span& sp = spans[si];
    double t0 = std::max(sp.t0_s, t_first + start_s);
    while (t0 + static_cast<double>(n - 1) * step <= sp.t1_s + 1e-9) {
      StreamWindow w;
      w.rate_hz = o.rate_hz;
      w.span = sp;
      w.dvl.resize(static_cast<Eigen::Index>(n), 3);
      w.ref.resize(static_cast<Eigen::Index>(n), 3);
      if (omega) w.omega = Series3(static_cast<Eigen::Index>(n), 3);
      double failed_at = -1.0;
      for (std::size_t i = 0; i < n && failed_at < 0; ++i) {
        const double t = t0 + static_cast<double>(i) * step;
        const auto d = sample_at(dvl, t, o.rate_hz, dvl_gap);
        const auto r = sample_at(ref, t, o.rate_hz, ref_gap);
        const auto w_b =
            omega ? sample_at(*omega, t, o.rate_hz, omega_gap) : std::optional<Vec3>(Vec3::Zero());
        if (!d || !r || !w_b) {
          failed_at = t;
          break;
        }
        w.time_s.push_back(t);
        w.dvl.row(static_cast<Eigen::Index>(i)) = d->transpose();
        w.ref.row(static_cast<Eigen::Index>(i)) = r->transpose();
        if (omega) w.omega->row(static_cast<Eigen::Index>(i)) = w_b->transpose();
      }
      if (failed_at < 0) {
        w.description = format_double(window_s) + " s from " + secs(t0 - t_first) +
                        " s after the first DVL stamp (span " + std::to_string(si + 1) + " of " +
                        std::to_string(spans.size()) + ": " + secs(sp.t0_s - t_first) + "-" +
                        secs(sp.t1_s - t_first) + " s)";
        return w;
      }
      t0 = failed_at + step;  // the reference (or the rate) has a gap there: start after it
    }
  }
  std::string found;
  for (const Span& sp : spans)
    found += (found.empty() ? "" : ", ") + secs(sp.t0_s - t_first) + "-" + secs(sp.t1_s - t_first) +
             " s";
  throw DataError(dvl.source, 0, 0,
                  "calibration window: expected " + format_double(window_s) +
                      " s of valid DVL data from " + format_double(start_s) +
                      " s on, inside one span and covered by the reference " + ref.source +
                      "; the DVL's spans (gaps over " + secs(dvl_gap) + " s split them) are " +
                      found);
}

Stream stream_of(const std::string& source, const std::vector<double>& time_s, const Series3& v) {
  Stream s;
  s.source = source;
  s.t_s = time_s;
  s.v = v;
  return s;
}

std::pair<std::size_t, std::size_t> window_samples(const std::string& source, std::size_t samples,
                                                   double rate_hz, double start_s,
                                                   double window_s) {
  const auto start = static_cast<std::size_t>(std::llround(start_s * rate_hz));
  const auto count = static_cast<std::size_t>(std::llround(window_s * rate_hz));
  if (count < 3 || start + count > samples) {
    char span[128];  // "25 s from 0 s at 0.9975 Hz", not std::to_string's "25.000000"
    std::snprintf(span, sizeof span, "%g s from %g s at %g Hz", window_s, start_s, rate_hz);
    throw DataError(source, 0, 0,
                    "calibration window: expected " + std::to_string(count) +
                        " samples from sample " + std::to_string(start) + " (" + span +
                        ", at least 3), the trajectory has " + std::to_string(samples));
  }
  return {start, count};
}

std::pair<std::size_t, std::size_t> window_samples(const Trajectory& traj, double start_s,
                                                   double window_s) {
  return window_samples(traj.source, traj.size(), traj.rate_hz, start_s, window_s);
}

}  // namespace dvlinit::logs
