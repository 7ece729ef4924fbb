#include "dvlinit/logs/akit.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/read_file.hpp"

namespace dvlinit::logs {

const std::vector<std::string>& akit_dvl_header() {
  static const std::vector<std::string> h{"Time [s]", "DVL X [m/s]", "DVL Y [m/s]", "DVL Z [m/s]"};
  return h;
}

const std::vector<std::string>& akit_gt_header() {
  static const std::vector<std::string> h{
      "Time [s]",     "Longitude [rad]", "Latitude [rad]", "Altitude [m]", "V North [m/s]",
      "V East [m/s]", "V Down [m/s]",    "Roll [rad]",     "Pitch [rad]",  "Yaw [rad]"};
  return h;
}

std::filesystem::path trajectory_dir(const std::filesystem::path& data_dir, int id) {
  return data_dir / ("Trajectory" + std::to_string(id));
}

double check_regular_time(const std::vector<double>& t, const std::string& file,
                          double rate_tolerance, long first_line) {
  if (t.size() < 2)
    throw DataError(file, 0, 0, "expected at least 2 samples, got " + std::to_string(t.size()));
  for (std::size_t i = 1; i < t.size(); ++i)
    if (!(t[i] > t[i - 1]))
      throw DataError(file, first_line + static_cast<long>(i), 1,
                      "time: expected strictly increasing time stamps, got " + format_double(t[i]) +
                          " after " + format_double(t[i - 1]));
  // The nominal step is the median step: a gap or a duplicate stamp stands out.
  std::vector<double> steps(t.size() - 1);
  for (std::size_t i = 1; i < t.size(); ++i) {
    steps[i - 1] = t[i] - t[i - 1];
    if (!std::isfinite(steps[i - 1]))  // finite stamps far apart, e.g. -1e308 then 1e308
      throw DataError(file, first_line + static_cast<long>(i), 1,
                      "time: expected a finite time step, got " + format_double(t[i]) + " after " +
                          format_double(t[i - 1]));
  }
  std::vector<double> sorted = steps;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double dt = sorted[sorted.size() / 2];
  for (std::size_t i = 0; i < steps.size(); ++i)
    if (std::abs(steps[i] - dt) > rate_tolerance * dt) {
      std::ostringstream m;
      m << "time: expected a regular step of " << dt << " s (tolerance " << rate_tolerance * 100
        << " %), got a step of " << steps[i] << " s";
      // A step of about two or more nominal steps is missing samples; anything
      // else (a late or early stamp) is jitter in the rate.
      // The ratio overflows for a denormal median step (5e-324 s): counted only while it fits.
      const double ratio = steps[i] / dt;
      if (ratio > 1.5 && ratio < 1e15) {
        const long long missing = std::llround(ratio) - 1;
        m << " (a gap of about " << missing << (missing == 1 ? " sample)" : " samples)");
      } else if (ratio > 1.5)
        m << " (a gap of more than 1e15 samples)";
      else
        m << " (an irregular rate)";
      throw DataError(file, first_line + static_cast<long>(i + 1), 1, m.str());
    }
  const double rate_hz = static_cast<double>(t.size() - 1) / (t.back() - t.front());
  if (!std::isfinite(rate_hz) || !(rate_hz > 0.0))  // spans of 1e-323 s or of more than 1e308 s
    throw DataError(file, first_line, 1,
                    "time: expected time stamps that give a finite sample rate, got " +
                        std::to_string(t.size()) + " stamps from " + format_double(t.front()) +
                        " to " + format_double(t.back()) + " s");
  return rate_hz;
}

Trajectory read_akit(const std::filesystem::path& data_dir, int id, const ReadOptions& opt) {
  if (!std::filesystem::is_directory(data_dir))
    throw DataError(data_dir.string(), 0, 0, "expected a data folder, none exists");
  const auto dir = trajectory_dir(data_dir, id);
  if (!std::filesystem::is_directory(dir))
    throw DataError(dir.string(), 0, 0,
                    "expected the folder of trajectory " + std::to_string(id) + ", none exists");
  const auto dvl_file = dir / ("DVL_trajectory" + std::to_string(id) + ".csv");
  const auto gt_file = dir / ("GT_trajectory" + std::to_string(id) + ".csv");
  const CsvTable dvl = read_csv(dvl_file, akit_dvl_header());
  const CsvTable gt = read_csv(gt_file, akit_gt_header());
  if (dvl.rows() < opt.min_samples)
    throw DataError(dvl.file, 0, 0,
                    "expected at least " + std::to_string(opt.min_samples) + " rows, got " +
                        std::to_string(dvl.rows()));
  if (gt.rows() != dvl.rows())
    throw DataError(gt.file, static_cast<long>(std::min(gt.rows(), dvl.rows()) + 2), 0,
                    "expected " + std::to_string(dvl.rows()) + " rows as in " + dvl.file +
                        ", got " + std::to_string(gt.rows()));
  Trajectory traj;
  traj.id = id;
  traj.source = dir.string();
  traj.time_s = dvl.columns[0];
  traj.rate_hz = check_regular_time(traj.time_s, dvl.file, opt.rate_tolerance);
  const auto n = static_cast<Eigen::Index>(dvl.rows());
  for (Eigen::Index i = 0; i < n; ++i) {
    if (std::abs(gt.columns[0][i] - traj.time_s[i]) > opt.stamp_tolerance_s) {
      std::ostringstream tol;  // "1e-06", not the round-trip digits of format_double
      tol << opt.stamp_tolerance_s;
      throw DataError(gt.file, i + 2, 1,
                      "time: expected the DVL time stamp " + format_double(traj.time_s[i]) +
                          " s of " + dvl.file + " (tolerance " + tol.str() + " s), got " +
                          format_double(gt.columns[0][i]));
    }
  }
  traj.v_b_dvl.resize(n, 3);
  traj.pos_llh.resize(n, 3);
  traj.v_n_gt.resize(n, 3);
  traj.rpy_rad.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) {
      traj.v_b_dvl(i, c) = dvl.columns[1 + c][i];
      traj.pos_llh(i, c) = gt.columns[1 + c][i];
      traj.v_n_gt(i, c) = gt.columns[4 + c][i];
      traj.rpy_rad(i, c) = gt.columns[7 + c][i];
    }
  traj.update_body_velocity();
  return traj;
}

void write_akit(const std::filesystem::path& data_dir, const Trajectory& traj, OutputSet* set) {
  const auto dir = trajectory_dir(data_dir, traj.id);
  if (!set) std::filesystem::create_directories(dir);  // a set creates (and on failure removes) it
  const auto n = static_cast<Eigen::Index>(traj.size());
  auto join = [](const std::vector<std::string>& h) {
    std::string s;
    for (std::size_t i = 0; i < h.size(); ++i) s += (i ? "," : "") + h[i];
    return s;
  };
  auto write = [set](const std::filesystem::path& file,
                     const std::function<void(std::ostream&)>& body) {
    if (set)
      set->add(file, body);
    else
      write_file_atomic(file, body);
  };
  write(dir / ("DVL_trajectory" + std::to_string(traj.id) + ".csv"), [&](std::ostream& out) {
    out << join(akit_dvl_header()) << '\n';
    for (Eigen::Index i = 0; i < n; ++i)
      out << format_double(traj.time_s[i]) << ',' << format_double(traj.v_b_dvl(i, 0)) << ','
          << format_double(traj.v_b_dvl(i, 1)) << ',' << format_double(traj.v_b_dvl(i, 2)) << '\n';
  });
  write(dir / ("GT_trajectory" + std::to_string(traj.id) + ".csv"), [&](std::ostream& out) {
    out << join(akit_gt_header()) << '\n';
    for (Eigen::Index i = 0; i < n; ++i) {
      out << format_double(traj.time_s[i]);
      for (const Series3* s : {&traj.pos_llh, &traj.v_n_gt, &traj.rpy_rad})
        for (int c = 0; c < 3; ++c) out << ',' << format_double((*s)(i, c));
      out << '\n';
    }
  });
}

std::vector<int> list_trajectories(const std::filesystem::path& data_dir) {
  std::vector<int> ids;
  if (!std::filesystem::is_directory(data_dir))
    throw DataError(data_dir.string(), 0, 0, "expected a data folder, none exists");
  for (const auto& e : std::filesystem::directory_iterator(data_dir)) {
    const std::string name = e.path().filename().string();
    if (!e.is_directory() || name.rfind("Trajectory", 0) != 0) continue;
    const std::string num = name.substr(10);
    if (!num.empty() && std::all_of(num.begin(), num.end(), ::isdigit))
      ids.push_back(std::stoi(num));
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

std::string named_sensor(const std::filesystem::path& data_dir, int id) {
  const auto sim = trajectory_dir(data_dir, id) / ("SIM_trajectory" + std::to_string(id) + ".json");
  if (std::filesystem::exists(sim)) {
    const auto text = read_whole_file(sim);
    if (!text)
      throw DataError(sim.string(), 0, 0, "expected a readable file (dvl_simulate's JSON)");
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(*text);
    } catch (const nlohmann::json::exception& e) {
      throw DataError(sim.string(), 0, 0,
                      std::string("expected JSON (dvl_simulate's): ") + e.what());
    }
    if (j.contains("sensor") && j["sensor"].is_string()) return j["sensor"].get<std::string>();
  }
  const auto file = data_dir / "SENSOR";
  if (std::filesystem::exists(file)) {
    const auto text = read_whole_file(file);
    if (!text) throw DataError(file.string(), 0, 0, "expected a readable file");
    std::istringstream in(*text);
    std::string line;
    std::getline(in, line);
    while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
    if (line.empty())
      throw DataError(file.string(), 1, 0, "expected a sensor profile name or file");
    const bool is_name = line.find_first_of("/.") == std::string::npos;
    return is_name ? line : (data_dir / line).string();
  }
  return "";
}

}  // namespace dvlinit::logs
