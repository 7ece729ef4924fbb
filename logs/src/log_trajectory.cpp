#include "dvlinit/logs/log_trajectory.hpp"

#include <cctype>
#include <cmath>
#include <filesystem>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/geometry.hpp"
#include "dvlinit/core/so3.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/logs/streams.hpp"

namespace dvlinit::logs {

namespace {

/// The attitude whose body rates are omega (trapezoidal steps from the identity).
Series3 integrate_attitude(const std::vector<double>& time_s, const Series3& omega) {
  const auto n = static_cast<Eigen::Index>(time_s.size());
  Series3 rpy = Series3::Zero(n, 3);
  Mat3 C = Mat3::Identity();
  for (Eigen::Index i = 1; i < n; ++i) {
    const double dt = time_s[static_cast<std::size_t>(i)] - time_s[static_cast<std::size_t>(i - 1)];
    C = C * exp_so3(0.5 * (omega.row(i - 1) + omega.row(i)).transpose() * dt);
    rpy.row(i) = matrix_to_euler(C).transpose();
  }
  return rpy;
}

}  // namespace

int trajectory_folder_id(const std::string& spec) {
  std::filesystem::path p(spec);
  if (p.filename().empty()) p = p.parent_path();  // "X/Trajectory7/"
  const std::string name = p.filename().string();
  if (name.rfind("Trajectory", 0) != 0 || name.size() == 10 || name.size() > 14) return 0;
  for (std::size_t i = 10; i < name.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(name[i]))) return 0;
  std::error_code ec;
  return std::filesystem::is_directory(p, ec) ? std::stoi(name.substr(10)) : 0;
}

LogTrajectory log_as_trajectory(const VehicleLog& log, int id, double rate_hz) {
  if (!log.ref)
    throw DataError(log.source, 0, 0,
                    "as a trajectory: expected a reference velocity (a reference topic, columns "
                    "ref_x, ref_y, ref_z or the [reference] of a column map), which stands for the "
                    "truth");
  const double rate = rate_hz > 0 ? rate_hz : log.rate_hz;
  const StreamWindow w = whole_window(log, rate);
  LogTrajectory out;
  out.format = log.format;
  out.sensor = log.sensor;
  out.description = w.description;
  Trajectory& t = out.trajectory;
  t.id = id;
  t.source = log.source;
  t.rate_hz = w.rate_hz;
  t.time_s = w.time_s;
  const auto n = static_cast<Eigen::Index>(w.time_s.size());
  t.v_b_dvl = w.dvl;
  t.v_b_gt = w.ref;
  out.has_body_rates = w.omega.has_value();
  t.rpy_rad = out.has_body_rates ? integrate_attitude(t.time_s, *w.omega) : Series3::Zero(n, 3);
  t.v_n_gt.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i)
    t.v_n_gt.row(i) =
        (euler_to_matrix(t.rpy_rad.row(i).transpose()) * t.v_b_gt.row(i).transpose()).transpose();
  t.pos_llh = Series3::Zero(n, 3);
  return out;
}

LogTrajectory read_log_trajectory(const std::string& spec, const LogOptions& options, int id,
                                  double rate_hz) {
  // The A-KIT layout (an id of options.data_dir, or a TrajectoryN folder): its own trajectory with
  // the GT attitude, read once; any other log through read_log.
  const bool is_id = !spec.empty() && spec.find_first_not_of("0123456789") == std::string::npos;
  const int folder_n = trajectory_folder_id(spec);
  if (!is_id && folder_n == 0) return log_as_trajectory(read_log(spec, options), id, rate_hz);
  if (is_id && options.data_dir.empty())
    throw ConfigError("log '" + spec +
                      "': a trajectory id needs --data DIR (the folder holding TrajectoryN)");
  std::filesystem::path folder(spec);
  if (folder.filename().empty()) folder = folder.parent_path();  // "X/Trajectory7/"
  const std::filesystem::path data =
      is_id ? options.data_dir : (folder.has_parent_path() ? folder.parent_path() : ".");
  const int n = is_id ? std::stoi(spec) : folder_n;
  LogTrajectory out;
  out.trajectory = read_akit(data, n);
  out.trajectory.id = id;
  out.has_body_rates = true;
  out.format = "akit";
  out.sensor = named_sensor(data, n);
  out.description =
      "the A-KIT trajectory's own " + std::to_string(out.trajectory.size()) + " samples";
  if (rate_hz > 0 && std::abs(out.trajectory.rate_hz - rate_hz) > 0.01 * rate_hz)
    throw ConfigError(spec + ": an A-KIT trajectory at " + format_double(out.trajectory.rate_hz) +
                      " Hz, expected " + format_double(rate_hz) + " Hz (it is not resampled)");
  return out;
}

}  // namespace dvlinit::logs
