#include "dvlinit/logs/read.hpp"

#include <spdlog/fmt/fmt.h>

#include <algorithm>
#include <cctype>
#include <sstream>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/logs/csv_map.hpp"
#ifdef DVLINIT_WITH_ROS1
#include "dvlinit/logs/ros1.hpp"
#include "ros2_log.hpp"
#endif

namespace dvlinit::logs {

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
  log.sensor = named_sensor(data_dir, id);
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

bool is_bag(const std::string& spec) {
  return spec.size() > 4 && spec.compare(spec.size() - 4, 4, ".bag") == 0;
}

namespace {

VehicleLog read_any_log(const std::string& spec, const LogOptions& options);

/// The DVL stream turned to the axes --dvl-frame names (read.hpp).
VehicleLog with_dvl_axes(VehicleLog log, const std::string& dvl_frame) {
  if (dvl_frame.empty()) return log;
  const Mat3 A = parse_dvl_axes(dvl_frame, "--dvl-frame");
  // As read -> as logged -> A.
  const Mat3 turn = A * parse_dvl_axes(log.dvl_axes, log.source + ": its DVL axes").transpose();
  log.dvl.v = log.dvl.v * turn.transpose();
  for (Mat3& c : log.dvl_covariance) c = turn * c * turn.transpose();
  if (log.stated_mounting)  // v_b = T v_read = T turn^T (turn v_read)
    log.stated_mounting->T_d_to_b = log.stated_mounting->T_d_to_b * turn.transpose();
  log.dvl_axes = dvl_frame;
  return log;
}

/// A ROS twist states no axes of its own: in the body's frame it is read in the body's
/// convention, in a frame that /tf_static joins to the body's the chain gives its mounting, and
/// in any other frame its axes are unknown (a DVL driver publishing in its own FRD axes looks, on
/// a straight run, like a plausible small mounting in FLU): refused unless --dvl-frame names them.
void require_stated_axes(const VehicleLog& log) {
  if (!log.dvl_axes_assumed || log.stated_mounting || log.dvl_frame_id.empty() ||
      log.dvl_frame_id == log.body_frame_id)
    return;
  const std::string body =
      log.body_frame_id.empty() ? "(none given)" : "'" + log.body_frame_id + "'";
  throw DataError(
      log.source, 0, 0,
      "DVL topic " + log.dvl_topic + ": its messages are in frame '" + log.dvl_frame_id +
          "', not the body's frame " + body + ", and the log has no /tf_static transform from " +
          log.dvl_frame_id +
          " to the body's frame, so the axes its velocity is given in are not "
          "stated (a twist's type does not document them). Give --dvl-frame flu, frd or "
          "'phi,theta,psi' (the axes of " +
          log.dvl_frame_id +
          "), or record /tf_static with the transform from the body's frame to " +
          log.dvl_frame_id);
}

}  // namespace

VehicleLog read_log(const std::string& spec, const LogOptions& options) {
  VehicleLog log = read_any_log(spec, options);
  if (options.topics.dvl_frame.empty()) require_stated_axes(log);
  return with_dvl_axes(std::move(log), options.topics.dvl_frame);
}

namespace {

VehicleLog read_any_log(const std::string& spec, const LogOptions& options) {
  if (is_ros2_log(spec)) return read_ros2_log(spec, options.topics);
  if (is_bag(spec)) {
#ifdef DVLINIT_WITH_ROS1
    return read_bag(spec, options.topics);
#else
    throw ConfigError(spec +
                      ": this build has no ROS 1 bag support (install "
                      "librosbag-storage-dev, scripts/setup.sh)");
#endif
  }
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
  if (const std::string w = t.end_warning(); !w.empty()) log.warnings.push_back(w);
  if (with_ref) {
    log.ref = stream_of(t.file + " (reference)", t.columns[0], series(4));
    check_stream(*log.ref);
  }
  return log;
}

}  // namespace

void write_corrected_csv(std::ostream& out, const std::vector<double>& time_s, const Series3& v) {
  out << "time,v_x,v_y,v_z\n";
  for (std::size_t i = 0; i < time_s.size(); ++i)
    out << format_double(time_s[i]) << ',' << format_double(v(i, 0)) << ','
        << format_double(v(i, 1)) << ',' << format_double(v(i, 2)) << '\n';
}

const std::vector<std::string>& corrected_formats() {
  static const std::vector<std::string> f{"auto", "csv", "bag", "mcap", "db3"};
  return f;
}

std::string corrected_format(const VehicleLog& log, const std::string& format) {
  const auto& known = corrected_formats();
  if (std::find(known.begin(), known.end(), format) == known.end())
    throw ConfigError("--output-format: expected one of auto, csv, bag, mcap, db3, got '" + format +
                      "'");
  if (format != "auto") return format;
  return log.format == "bag" || log.format == "mcap" || log.format == "db3" ? log.format : "csv";
}

std::filesystem::path corrected_log_path(const std::filesystem::path& dir, const VehicleLog& log,
                                         const std::string& format) {
  const std::string f = corrected_format(log, format);
  return dir / (log.name + "_corrected" + (f == "db3" ? std::string() : "." + f));
}

void write_corrected_log(OutputSet& outputs, const std::filesystem::path& file,
                         const VehicleLog& log, const CorrectedLog& c,
                         const CorrectedOptions& options) {
  const std::string format = corrected_format(log, options.format);
  const std::string topic = !options.topic.empty()   ? options.topic
                            : !log.dvl_topic.empty() ? log.dvl_topic + "_corrected"
                                                     : "/dvl/twist_corrected";
  if (format == "mcap" || format == "db3")
    return write_corrected_ros2(outputs, file, log, c, topic, options.estimate_json, format);
  if (format == "bag") {
#ifdef DVLINIT_WITH_ROS1
    write_corrected_bag(outputs, file, topic,
                        log.body_frame_id.empty() ? "base_link" : log.body_frame_id, c,
                        log.body_frame);
    return;
#else
    throw ConfigError(file.string() + ": this build has no ROS 1 bag support");
#endif
  }
  const Mat3 P = to_frd(log.body_frame);
  const Series3 v_out = c.v_b * P.transpose();
  outputs.add(file, [&](std::ostream& f) { write_corrected_csv(f, c.time_s, v_out); });
}

}  // namespace dvlinit::logs
