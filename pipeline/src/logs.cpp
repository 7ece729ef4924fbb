#include "dvlinit/pipeline/logs.hpp"

#include <algorithm>
#include <cctype>
#include <sstream>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/pipeline/install.hpp"

namespace dvlinit::pipeline {

namespace {

bool all_digits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

VehicleLog from_trajectory(const std::filesystem::path& data_dir, int id) {
  const Trajectory t = read_akit(data_dir, id);
  VehicleLog log;
  log.name = "Trajectory" + std::to_string(id);
  log.source = t.source;
  log.time_s = t.time_s;
  log.rate_hz = t.rate_hz;
  log.v_d_meas = t.v_b_dvl;
  log.omega_b = body_rates(t);
  const auto ref_file = trajectory_dir(data_dir, id) / ("REF_trajectory" + std::to_string(id) + ".csv");
  if (std::filesystem::exists(ref_file)) {
    const CsvTable ref = read_csv(ref_file, {"Time [s]", "Ref X [m/s]", "Ref Y [m/s]", "Ref Z [m/s]"});
    if (ref.rows() != t.size())
      throw DataError(ref.file, 0, 0, "expected " + std::to_string(t.size()) + " rows as the DVL file, got " +
                                          std::to_string(ref.rows()));
    Series3 v(t.size(), 3);
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (std::abs(ref.columns[0][i] - t.time_s[i]) > 1e-6)
        throw DataError(ref.file, static_cast<long>(i + 2), 1, "time: expected the DVL time stamp " +
                                                                    format_double(t.time_s[i]));
      for (int c = 0; c < 3; ++c) v(i, c) = ref.columns[1 + c][i];
    }
    log.v_b_ref = v;
  } else {
    log.v_b_ref = t.v_b_gt;
  }
  return log;
}

}  // namespace

const std::vector<std::string>& csv_log_header(bool with_reference) {
  static const std::vector<std::string> plain{"time", "dvl_x", "dvl_y", "dvl_z"};
  static const std::vector<std::string> ref{"time", "dvl_x", "dvl_y", "dvl_z", "ref_x", "ref_y", "ref_z"};
  return with_reference ? ref : plain;
}

VehicleLog read_log(const std::string& spec, const std::filesystem::path& data_dir) {
  const std::filesystem::path p(spec);
  if (all_digits(spec)) {
    if (data_dir.empty())
      throw ConfigError("log '" + spec + "': a trajectory id needs --data DIR (the folder holding TrajectoryN)");
    return from_trajectory(data_dir, std::stoi(spec));
  }
  if (std::filesystem::is_directory(p)) {
    const std::filesystem::path dir = p.filename().empty() ? p.parent_path() : p;  // "X/Trajectory7/"
    const std::string name = dir.filename().string();
    const std::string num = name.rfind("Trajectory", 0) == 0 ? name.substr(10) : "";
    if (!all_digits(num))
      throw DataError(spec, 0, 0, "expected a TrajectoryN folder (A-KIT layout) or a CSV log");
    return from_trajectory(dir.has_parent_path() ? dir.parent_path() : std::filesystem::path("."), std::stoi(num));
  }
  if (!std::filesystem::exists(p))
    throw DataError(spec, 0, 0, "expected a log (a TrajectoryN folder, a trajectory id or a CSV file), none exists");
  const CsvTable t = read_csv(p);
  const bool with_ref = t.header.size() == 7;
  if (t.header != csv_log_header(with_ref)) {
    std::ostringstream m;
    m << "header: expected 'time,dvl_x,dvl_y,dvl_z' or 'time,dvl_x,dvl_y,dvl_z,ref_x,ref_y,ref_z', got '";
    for (std::size_t i = 0; i < t.header.size(); ++i) m << (i ? "," : "") << t.header[i];
    m << "'";
    throw DataError(t.file, 1, 0, m.str());
  }
  VehicleLog log;
  log.name = p.stem().string();
  log.source = t.file;
  log.time_s = t.columns[0];
  log.rate_hz = check_regular_time(log.time_s, t.file, 0.01);
  const auto n = static_cast<Eigen::Index>(t.rows());
  log.v_d_meas.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) log.v_d_meas(i, c) = t.columns[1 + c][i];
  if (with_ref) {
    Series3 v(n, 3);
    for (Eigen::Index i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) v(i, c) = t.columns[4 + c][i];
    log.v_b_ref = v;
  }
  return log;
}

void write_corrected_csv(std::ostream& out, const std::vector<double>& time_s, const Series3& v) {
  out << "time,v_x,v_y,v_z\n";
  for (std::size_t i = 0; i < time_s.size(); ++i)
    out << format_double(time_s[i]) << ',' << format_double(v(i, 0)) << ',' << format_double(v(i, 1)) << ','
        << format_double(v(i, 2)) << '\n';
}

}  // namespace dvlinit::pipeline
