#include "dvlinit/logs/csv_map.hpp"

#include <algorithm>
#include <cmath>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/toml_reader.hpp"

namespace dvlinit::logs {

namespace {

/// Seconds per unit of a time column.
double time_scale_of(const std::string& unit, const TomlTableReader& r) {
  if (unit == "s") return 1.0;
  if (unit == "ms") return 1e-3;
  if (unit == "us") return 1e-6;
  if (unit == "ns") return 1e-9;
  r.fail("time_unit", &r.require("time_unit"), "expected s, ms, us or ns, got '" + unit + "'");
}

CsvStreamMap read_stream(const toml::table& t, const std::string& where, bool rates) {
  TomlTableReader::Expectations keys{{"file", "a file name (may hold {dir} and {stem})"},
                                     {"time", "the name of the time column"},
                                     {"time_unit", "s, ms, us or ns"}};
  keys.push_back({rates ? "rate" : "velocity", "an array of 3 column names"});
  keys.push_back(rates ? std::pair<std::string, std::string>{"unit", "rad/s or deg/s"}
                       : std::pair<std::string, std::string>{"frame", "frd or flu"});
  if (!rates) keys.push_back({"valid", "the name of a validity column"});
  const TomlTableReader r(t, where, keys);
  r.reject_unknown_keys();
  CsvStreamMap m;
  if (r.has("file")) m.file = r.string("file");
  m.time = r.string("time");
  m.time_scale = time_scale_of(r.has("time_unit") ? r.string("time_unit") : std::string("s"), r);
  const std::string key = rates ? "rate" : "velocity";
  const toml::node& n = r.require(key);
  const toml::array* arr = n.as_array();
  if (!arr || arr->size() != 3) r.fail(key, &n, "expected an array of 3 column names");
  for (const auto& e : *arr) {
    const auto s = e.value_exact<std::string>();
    if (!s || s->empty()) r.fail(key, &e, "expected a column name (a string)");
    m.columns.push_back(*s);
  }
  if (rates) {
    const std::string unit = r.has("unit") ? r.string("unit") : std::string("rad/s");
    if (unit == "deg/s")
      m.value_scale = kDegToRad;
    else if (unit != "rad/s")
      r.fail("unit", &r.require("unit"), "expected rad/s or deg/s, got '" + unit + "'");
  } else {
    if (r.has("frame")) m.frame = parse_body_frame(r.string("frame"), where + ": key 'frame'");
    if (r.has("valid")) m.valid = r.string("valid", false);
  }
  return m;
}

std::string substitute(std::string pattern, const std::filesystem::path& log) {
  auto replace = [&](const std::string& key, const std::string& value) {
    for (std::size_t p; (p = pattern.find(key)) != std::string::npos;)
      pattern.replace(p, key.size(), value);
  };
  const std::string dir = log.has_parent_path() ? log.parent_path().string() : std::string(".");
  replace("{dir}", dir);
  replace("{stem}", log.stem().string());
  return pattern;
}

/// One stream of the map from its file: rows with all value cells empty carry no sample; a row
/// with some but not all is an error naming the line. A file whose last row has no final newline
/// adds its warning to warnings (once per file).
Stream read_mapped_stream(const CsvStreamMap& m, const std::filesystem::path& log_file,
                          const std::string& what, std::vector<std::string>& warnings) {
  const std::filesystem::path file =
      m.file.empty() ? log_file : std::filesystem::path(substitute(m.file, log_file));
  std::vector<std::string> cols{m.time};
  cols.insert(cols.end(), m.columns.begin(), m.columns.end());
  if (!m.valid.empty()) cols.push_back(m.valid);
  const CsvTable t = read_csv_columns(file, cols);
  if (const std::string w = t.end_warning();
      !w.empty() && std::find(warnings.begin(), warnings.end(), w) == warnings.end())
    warnings.push_back(w);
  Stream s;
  s.source =
      t.file + " (" + what + ": " + m.columns[0] + ", " + m.columns[1] + ", " + m.columns[2] + ")";
  const Mat3 P = to_frd(m.frame);
  std::vector<Vec3> rows;
  long previous_line = 0;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    int present = 0;
    for (int c = 0; c < 3; ++c) present += std::isfinite(t.columns[1 + c][i]) ? 1 : 0;
    if (present == 0) continue;
    const long line = static_cast<long>(i + 2);
    if (present != 3)
      throw DataError(t.file, line, 0,
                      what + ": expected all of " + m.columns[0] + ", " + m.columns[1] + ", " +
                          m.columns[2] + " or none of them");
    if (!std::isfinite(t.columns[0][i]))
      throw DataError(
          t.file, line, 0,
          what + ": column '" + m.time + "': expected a time stamp in a row with values");
    // Time going backwards is refused at its line here (check_stream would name the sample).
    if (!s.t_s.empty() && t.columns[0][i] * m.time_scale < s.t_s.back())
      throw DataError(t.file, line, 0,
                      what + ": column '" + m.time + "': time goes backwards (" +
                          format_double(t.columns[0][i] * m.time_scale) + " s after " +
                          format_double(s.t_s.back()) + " s at line " +
                          std::to_string(previous_line) + "); expected non-decreasing stamps");
    previous_line = line;
    s.t_s.push_back(t.columns[0][i] * m.time_scale);
    rows.push_back(m.value_scale * (P * Vec3(t.columns[1][i], t.columns[2][i], t.columns[3][i])));
    if (!m.valid.empty())
      s.valid.push_back(std::isfinite(t.columns[4][i]) && t.columns[4][i] != 0.0 ? 1 : 0);
  }
  if (rows.empty())
    throw DataError(t.file, 0, 0,
                    what + ": expected rows with values in " + m.columns[0] + ", " + m.columns[1] +
                        ", " + m.columns[2] + ", found none");
  s.v.resize(static_cast<Eigen::Index>(rows.size()), 3);
  for (std::size_t i = 0; i < rows.size(); ++i)
    s.v.row(static_cast<Eigen::Index>(i)) = rows[i].transpose();
  check_stream(s);
  return s;
}

}  // namespace

CsvMap CsvMap::load(const std::filesystem::path& file) {
  const std::string f = file.string();
  const toml::table root = load_toml(f, "a CSV column map (TOML, configs/csv_map_rostopic.toml)");
  const TomlTableReader top(root, f,
                            {{"dvl", "a table [dvl]"},
                             {"reference", "a table [reference]"},
                             {"angular_rate", "a table [angular_rate]"}});
  top.reject_unknown_keys();
  CsvMap m;
  m.file = f;
  m.dvl = read_stream(*top.table("dvl"), f + ": [dvl]", false);
  m.reference = read_stream(*top.table("reference"), f + ": [reference]", false);
  if (const toml::table* a = top.table("angular_rate", true))
    m.angular_rate = read_stream(*a, f + ": [angular_rate]", true);
  return m;
}

VehicleLog read_mapped_log(const std::filesystem::path& log_file, const CsvMap& map) {
  VehicleLog log;
  log.name = log_file.stem().string();
  log.source = log_file.string();
  log.format = "csv-map";
  log.dvl = read_mapped_stream(map.dvl, log_file, "dvl", log.warnings);
  log.ref = read_mapped_stream(map.reference, log_file, "reference", log.warnings);
  if (map.angular_rate) {
    // Rates of an FLU body are turned like every other body vector.
    CsvStreamMap rates = *map.angular_rate;
    rates.frame = map.reference.frame;
    log.omega = read_mapped_stream(rates, log_file, "angular_rate", log.warnings);
  }
  log.body_frame = map.reference.frame;
  log.dvl_axes = body_frame_name(map.dvl.frame);
  log.rate_hz = log.dvl.step_s > 0 ? 1.0 / log.dvl.step_s : 0.0;
  return log;
}

}  // namespace dvlinit::logs
