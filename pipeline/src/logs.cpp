#include "dvlinit/pipeline/logs.hpp"

#include <spdlog/fmt/fmt.h>

#include <algorithm>
#include <cctype>
#include <sstream>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/pipeline/benchmark.hpp"
#include "dvlinit/pipeline/csv_map.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

namespace dvlinit::pipeline {

namespace {

bool all_digits(const std::string& s) {
  return !s.empty() &&
         std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

/// A regular log: DVL and reference on the same stamps.
VehicleLog regular_log(std::string name, const std::string& source, std::string format,
                       const std::vector<double>& time_s, double rate_hz, const Series3& dvl) {
  VehicleLog log;
  log.name = std::move(name);
  log.source = source;
  log.format = std::move(format);
  log.dvl = stream_of(source + " (DVL)", time_s, dvl);
  check_stream(log.dvl);
  log.regular = true;
  log.rate_hz = rate_hz;
  return log;
}

VehicleLog from_trajectory(const std::filesystem::path& data_dir, int id) {
  const Trajectory t = read_akit(data_dir, id);
  VehicleLog log = regular_log("Trajectory" + std::to_string(id), t.source, "akit", t.time_s,
                               t.rate_hz, t.v_b_dvl);
  log.omega = stream_of(t.source + " (body rates from the GT attitude)", t.time_s, body_rates(t));
  const auto ref_file =
      trajectory_dir(data_dir, id) / ("REF_trajectory" + std::to_string(id) + ".csv");
  if (std::filesystem::exists(ref_file)) {
    const CsvTable ref =
        read_csv(ref_file, {"Time [s]", "Ref X [m/s]", "Ref Y [m/s]", "Ref Z [m/s]"});
    if (ref.rows() != t.size())
      throw DataError(ref.file, 0, 0,
                      "expected " + std::to_string(t.size()) + " rows as the DVL file, got " +
                          std::to_string(ref.rows()));
    Series3 v(t.size(), 3);
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (std::abs(ref.columns[0][i] - t.time_s[i]) > 1e-6)
        throw DataError(ref.file, static_cast<long>(i + 2), 1,
                        "time: expected the DVL time stamp " + format_double(t.time_s[i]));
      for (int c = 0; c < 3; ++c) v(i, c) = ref.columns[1 + c][i];
    }
    log.ref = stream_of(ref.file, t.time_s, v);
  } else {
    log.ref = stream_of(t.source + " (GT body velocity)", t.time_s, t.v_b_gt);
  }
  check_stream(*log.ref);
  check_stream(*log.omega);
  return log;
}

}  // namespace

const std::vector<std::string>& csv_log_header(bool with_reference) {
  static const std::vector<std::string> plain{"time", "dvl_x", "dvl_y", "dvl_z"};
  static const std::vector<std::string> ref{"time",  "dvl_x", "dvl_y", "dvl_z",
                                            "ref_x", "ref_y", "ref_z"};
  return with_reference ? ref : plain;
}

VehicleLog read_log(const std::string& spec, const LogOptions& options) {
  const std::filesystem::path p(spec);
  const std::filesystem::path& data_dir = options.data_dir;
  if (all_digits(spec)) {
    if (data_dir.empty())
      throw ConfigError("log '" + spec +
                        "': a trajectory id needs --data DIR (the folder holding TrajectoryN)");
    return from_trajectory(data_dir, std::stoi(spec));
  }
  if (std::filesystem::is_directory(p)) {
    const std::filesystem::path dir =
        p.filename().empty() ? p.parent_path() : p;  // "X/Trajectory7/"
    const std::string name = dir.filename().string();
    const std::string num = name.rfind("Trajectory", 0) == 0 ? name.substr(10) : "";
    if (!all_digits(num))
      throw DataError(spec, 0, 0, "expected a TrajectoryN folder (A-KIT layout) or a CSV log");
    return from_trajectory(dir.has_parent_path() ? dir.parent_path() : std::filesystem::path("."),
                           std::stoi(num));
  }
  if (!std::filesystem::exists(p))
    throw DataError(spec, 0, 0,
                    "expected a log (a TrajectoryN folder, a trajectory id, a CSV file or a ROS "
                    "bag), none exists");
  if (!options.csv_map.empty()) return read_mapped_log(p, CsvMap::load(options.csv_map));
  const CsvTable t = read_csv(p);
  const bool with_ref = t.header.size() == 7;
  if (t.header != csv_log_header(with_ref)) {
    std::ostringstream m;
    m << "header: expected 'time,dvl_x,dvl_y,dvl_z' or 'time,dvl_x,dvl_y,dvl_z,ref_x,ref_y,ref_z', "
         "got '";
    for (std::size_t i = 0; i < t.header.size(); ++i) m << (i ? "," : "") << t.header[i];
    m << "'";
    throw DataError(t.file, 1, 0, m.str());
  }
  const double rate_hz = check_regular_time(t.columns[0], t.file, 0.01);
  const auto n = static_cast<Eigen::Index>(t.rows());
  auto series = [&](int first) {
    Series3 v(n, 3);
    for (Eigen::Index i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c)
        v(i, c) = t.columns[static_cast<std::size_t>(first + c)][static_cast<std::size_t>(i)];
    return v;
  };
  VehicleLog log = regular_log(p.stem().string(), t.file, "csv", t.columns[0], rate_hz, series(1));
  if (with_ref) {
    log.ref = stream_of(t.file + " (reference)", t.columns[0], series(4));
    check_stream(*log.ref);
  }
  return log;
}

VehicleLog with_time_offset(const VehicleLog& log, double dt_s) {
  VehicleLog out = log;
  if (log.regular)
    out.dvl.v = shift_series(log.dvl.v, log.rate_hz, dt_s);
  else
    for (double& t : out.dvl.t_s) t += dt_s;
  return out;
}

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

void write_corrected_csv(std::ostream& out, const std::vector<double>& time_s, const Series3& v) {
  out << "time,v_x,v_y,v_z\n";
  for (std::size_t i = 0; i < time_s.size(); ++i)
    out << format_double(time_s[i]) << ',' << format_double(v(i, 0)) << ','
        << format_double(v(i, 1)) << ',' << format_double(v(i, 2)) << '\n';
}

}  // namespace dvlinit::pipeline
