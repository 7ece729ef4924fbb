#include "dvlinit/pipeline/parameter_files.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/data_dir.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/toml_reader.hpp"

namespace dvlinit::pipeline {

namespace {

std::array<double, 2> noise_range(const TomlTableReader& r, const std::string& key) {
  const toml::node& n = r.require(key);
  if (toml_number_of(n)) {
    const double v = r.number(key, toml_check_non_negative);
    return {v, v};
  }
  const Eigen::VectorXd v = r.array(key, 2, toml_check_non_negative);
  if (v[1] < v[0]) r.fail(key, &n, "expected [lo, hi] with lo <= hi [m/s]");
  return {v[0], v[1]};
}

void read_mounting_and_terms(const TomlTableReader& top, const std::string& f, SensorProfile& p) {
  const TomlTableReader m(*top.table("mounting"), f + ": [mounting]",
                          {{"nominal_euler_deg", "an array of 3 angles [phi, theta, psi] [deg]"},
                           {"misalignment_range_deg", "an array of 3 half-ranges [deg]"}});
  m.reject_unknown_keys();
  p.nominal_euler_deg = m.array<3>("nominal_euler_deg", toml_check_finite);
  p.misalignment_range_deg = m.array<3>("misalignment_range_deg", toml_check_positive);
  const TomlTableReader t(*top.table("terms"), f + ": [terms]",
                          {{"scale_range_pct", "an array of 3 half-ranges [%]"},
                           {"bias_beam_range_mps", "a half-range per beam [m/s]"}});
  t.reject_unknown_keys();
  p.scale_range_pct = t.array<3>("scale_range_pct", toml_check_positive);
  p.bias_beam_range_mps = t.number("bias_beam_range_mps", toml_check_positive);
  const TomlTableReader n(*top.table("noise"), f + ": [noise]",
                          {{"beam_std_mps", "[lo, hi] or one value [m/s]"},
                           {"reference_std_mps", "[lo, hi] or one value [m/s]"},
                           {"white", "true (white residuals) or false (correlated: estimated)"}});
  n.reject_unknown_keys();
  p.beam_noise_mps = noise_range(n, "beam_std_mps");
  p.reference_noise_mps = noise_range(n, "reference_std_mps");
  p.white_noise = n.boolean("white");
}

void read_systematic_and_floor(const TomlTableReader& top, const std::string& f, SensorProfile& p) {
  const TomlTableReader s(*top.table("systematic"), f + ": [systematic]",
                          {{"rotation_mean_deg", "an array of 3 angles about body x, y, z [deg]"},
                           {"rotation_sd_deg", "an array of 3 spreads [deg]"},
                           {"scale_mean_pct", "an array of 3 scales per body axis [%]"},
                           {"scale_sd_pct", "an array of 3 spreads [%]"},
                           {"recordings", "the number of recordings it was measured on"},
                           {"windows", "the number of windows it was measured on"},
                           {"source", "a string: where it was measured"}});
  s.reject_unknown_keys();
  SystematicTerms& t = p.systematic;
  t.rotation_mean_deg = s.array<3>("rotation_mean_deg", toml_check_finite);
  t.rotation_sd_deg = s.array<3>("rotation_sd_deg", toml_check_non_negative);
  t.k_mean = s.array<3>("scale_mean_pct", toml_check_finite) / 100.0;
  t.k_sd = s.array<3>("scale_sd_pct", toml_check_non_negative) / 100.0;
  if (s.has("recordings"))
    t.recordings = static_cast<int>(s.number("recordings", toml_check_non_negative));
  if (s.has("windows")) t.windows = static_cast<int>(s.number("windows", toml_check_non_negative));
  if (s.has("source")) t.source = s.string("source", false);
  const TomlTableReader fl(*top.table("floor"), f + ": [floor]",
                           {{"velocity_sd_mps", "an array of 3 spreads per body axis [m/s]"}});
  fl.reject_unknown_keys();
  p.floor_velocity_sd_mps = fl.array<3>("velocity_sd_mps", toml_check_non_negative);
  if (!top.has("installation"))
    return;  // optional: without it, --install auto models no installation
  const TomlTableReader in(*top.table("installation"), f + ": [installation]",
                           {{"time_offset_s", "the DVL's time offset [s]"},
                            {"time_offset_sd_s", "its sigma [s]"},
                            {"lever_arm_m", "an array of 3: the DVL's position in the body [m]"},
                            {"lever_arm_sd_m", "an array of 3 sigmas [m]"}});
  in.reject_unknown_keys();
  InstallPrior& i = p.installation;
  i.stated = true;
  i.dt_s = in.number("time_offset_s", toml_check_finite);
  i.dt_sd_s = in.number("time_offset_sd_s", toml_check_positive);
  i.lever_arm_m = in.array<3>("lever_arm_m", toml_check_finite);
  i.lever_arm_sd_m = in.array<3>("lever_arm_sd_m", toml_check_positive);
}

}  // namespace

SensorProfile load_profile(const std::filesystem::path& file) {
  const std::string f = file.string();
  const toml::table root = load_toml(f, "a sensor profile (TOML, configs/sensors/*.toml)");
  const TomlTableReader top(root, f,
                            {{"name", "a string: the profile's name"},
                             {"description", "a string: the sensor and installation"},
                             {"mounting", "a table [mounting]"},
                             {"terms", "a table [terms]"},
                             {"noise", "a table [noise]"},
                             {"systematic", "a table [systematic]"},
                             {"floor", "a table [floor]"},
                             {"installation", "a table [installation] (optional)"}});
  top.reject_unknown_keys();
  SensorProfile p;
  p.file = f;
  p.name = top.string("name");
  if (top.has("description")) p.description = top.string("description", false);
  read_mounting_and_terms(top, f, p);
  read_systematic_and_floor(top, f, p);
  std::string why;
  if (!p.is_valid(&why)) throw ConfigError(f + ": " + why);
  return p;
}

std::string profile_toml(const SensorProfile& p) {
  const SystematicTerms& s = p.systematic;
  auto pair = [](const std::array<double, 2>& r) {
    return "[" + format_double(r[0]) + ", " + format_double(r[1]) + "]";
  };
  std::ostringstream o;
  o << "# Sensor profile (pipeline/include/dvlinit/pipeline/sensor_profile.hpp, PROTOCOL section "
       "4a).\n"
    << "name = " << toml_string(p.name) << "\n"
    << "description = " << toml_string(p.description) << "\n\n"
    << "# The installation's prior: each Euler angle of T_d^b uniform in nominal +- range.\n"
    << "[mounting]\n"
    << "nominal_euler_deg = " << toml_array(p.nominal_euler_deg) << "\n"
    << "misalignment_range_deg = " << toml_array(p.misalignment_range_deg) << "\n\n"
    << "# Each scale term uniform in +- range [%], each beam bias in +- range [m/s].\n"
    << "[terms]\n"
    << "scale_range_pct = " << toml_array(p.scale_range_pct) << "\n"
    << "bias_beam_range_mps = " << format_double(p.bias_beam_range_mps) << "\n\n"
    << "# White noise of the DVL per beam and of the reference per axis: [lo, hi] [m/s]; white:\n"
    << "# whether a window's residuals are white (else each window's autocorrelation is "
       "measured).\n"
    << "[noise]\n"
    << "beam_std_mps = " << pair(p.beam_noise_mps) << "\n"
    << "reference_std_mps = " << pair(p.reference_noise_mps) << "\n"
    << "white = " << (p.white_noise ? "true" : "false") << "\n\n"
    << "# The base sensor's own misalignment (about body x, y, z) and scale per body axis, which\n"
    << "# no window tells from the installation's: a mean and the spread of a new window.\n"
    << "[systematic]\n"
    << "rotation_mean_deg = " << toml_array(s.rotation_mean_deg) << "\n"
    << "rotation_sd_deg = " << toml_array(s.rotation_sd_deg) << "\n"
    << "scale_mean_pct = " << toml_array(100.0 * s.k_mean) << "\n"
    << "scale_sd_pct = " << toml_array(100.0 * s.k_sd) << "\n"
    << "recordings = " << s.recordings << "\n"
    << "windows = " << s.windows << "\n"
    << "source = " << toml_string(s.source) << "\n\n"
    << "# Unmodelled velocity error, nearly constant over a window, per body axis [m/s].\n"
    << "[floor]\n"
    << "velocity_sd_mps = " << toml_array(p.floor_velocity_sd_mps) << "\n";
  if (const InstallPrior& i = p.installation; i.stated)
    o << "\n# The prior of the DVL's time offset [s] and lever arm [m] (install.hpp): what a log "
         "that\n# does not determine a term falls back to, and the scale --install auto judges "
         "it by.\n"
      << "[installation]\n"
      << "time_offset_s = " << format_double(i.dt_s) << "\n"
      << "time_offset_sd_s = " << format_double(i.dt_sd_s) << "\n"
      << "lever_arm_m = " << toml_array(i.lever_arm_m) << "\n"
      << "lever_arm_sd_m = " << toml_array(i.lever_arm_sd_m) << "\n";
  return o.str();
}

SensorProfile find_profile(const std::string& name_or_file, const std::string& flag) {
  if (name_or_file.empty()) throw ConfigError(flag + ": expected a profile name or file");
  const std::filesystem::path as_file(name_or_file);
  const bool is_name = name_or_file.find_first_of("/.") == std::string::npos;
  if (!is_name || std::filesystem::exists(as_file)) return load_profile(as_file);
  const std::filesystem::path dir = shipped_path(kSensorProfiles, flag);
  const std::filesystem::path file = dir / (name_or_file + ".toml");
  if (std::filesystem::exists(file)) return load_profile(file);
  std::string names;
  if (std::filesystem::is_directory(dir))
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (e.path().extension() == ".toml")
        names += (names.empty() ? "" : ", ") + e.path().stem().string();
  throw ConfigError(flag + ": no sensor profile '" + name_or_file +
                    "': expected a file or one of " +
                    (names.empty() ? "the profiles of " + dir.string() : names));
}

ChosenProfile choose_profile(const std::string& given, const std::string& named_by_data,
                             const std::string& data_source, const std::string& flag) {
  ChosenProfile c;
  if (!given.empty()) {
    c.profile = find_profile(given, flag);
    c.reason = flag + " " + given;
  } else if (!named_by_data.empty()) {
    c.profile = find_profile(named_by_data, data_source);
    c.reason = "named by " + data_source;
  } else {
    c.profile = find_profile(kSensorGeneric, flag);
    c.reason = "none given (" + flag + ") and none named by " + data_source +
               ": the conservative generic profile";
  }
  c.mounting_source = "sensor profile " + c.profile.name;
  return c;
}

void require_install_prior(const SensorProfile& profile, const std::string& flag) {
  if (profile.installation.stated) return;
  throw ConfigError(flag + ": the sensor profile " + profile.name + " (" +
                    (profile.file.empty() ? std::string("made in code") : profile.file) +
                    ") has no [installation] table, the prior each log's terms are judged against "
                    "and fall back to: add time_offset_s, time_offset_sd_s, lever_arm_m and "
                    "lever_arm_sd_m (configs/sensors/generic.toml has one)");
}

bool install_auto(const SensorProfile& profile, const std::string& mode) {
  if (mode != "auto") return false;
  if (profile.installation.stated) return true;
  spdlog::warn(
      "--install auto: the sensor profile {} states no [installation] prior, so the DVL's "
      "time offset and lever arm are neither estimated nor applied (add time_offset_s, "
      "time_offset_sd_s, lever_arm_m and lever_arm_sd_m, as configs/sensors/generic.toml "
      "does)",
      profile.name);
  return false;
}

InstallTerms load_install(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in)
    throw std::runtime_error(file.string() +
                             ": expected an install.json from dvl_calibrate_install, none exists");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(file.string() + ": not valid JSON: " + e.what());
  }
  if (!j.is_object())
    throw std::runtime_error(file.string() + ": expected a JSON object (install.json)");
  // Every field to_json writes; the terms are required, their sigmas and the fit's statistics
  // optional (older files and hand-written ones have only the terms), but checked when present.
  auto vec = [&](const char* key, bool required, Vec3 fallback = Vec3::Zero()) {
    if (!j.contains(key)) {
      if (required)
        throw std::runtime_error(file.string() + ": key '" + key +
                                 "': missing; expected an array of 3 numbers");
      return fallback;
    }
    const auto& a = j[key];
    if (!a.is_array() || a.size() != 3 || !a[0].is_number() || !a[1].is_number() ||
        !a[2].is_number())
      throw std::runtime_error(file.string() + ": key '" + key +
                               "': expected an array of 3 numbers");
    return Vec3(a[0].get<double>(), a[1].get<double>(), a[2].get<double>());
  };
  auto num = [&](const char* key, bool required, const char* unit) {
    if (!j.contains(key)) {
      if (required)
        throw std::runtime_error(file.string() + ": key '" + key +
                                 "': missing; expected a number (" + unit + ")");
      return 0.0;
    }
    if (!j[key].is_number())
      throw std::runtime_error(file.string() + ": key '" + key + "': expected a number (" + unit +
                               ")");
    return j[key].get<double>();
  };
  if (j.contains("jumps"))
    throw std::runtime_error(file.string() +
                             ": key 'jumps': changes of the time offset are times of one log's "
                             "clock and hold for that log only; estimate them on each log with "
                             "--install auto");
  InstallTerms t;
  t.dt_s = num("dt_s", true, "seconds");
  t.lever_arm_m = vec("lever_arm_m", true);
  t.rotation_deg = vec("rotation_deg", true);
  t.dt_sigma_s = num("dt_sigma_s", false, "seconds");
  t.lever_arm_sigma_m = vec("lever_arm_sigma_m", false);
  t.rotation_sigma_deg = vec("rotation_sigma_deg", false);
  t.residual_rms_mps = num("residual_rms_mps", false, "m/s");
  t.raw_rms_mps = num("raw_rms_mps", false, "m/s");
  t.yaw_rate_rms_dps = num("yaw_rate_rms_dps", false, "deg/s");
  if (j.contains("trajectories")) {
    const auto& a = j["trajectories"];
    if (!a.is_array() || !std::all_of(a.begin(), a.end(), [](const nlohmann::json& x) {
          return x.is_number_integer();
        }))
      throw std::runtime_error(file.string() +
                               ": key 'trajectories': expected an array of trajectory ids");
    t.trajectories = a.get<std::vector<int>>();
  }
  for (const double s :
       {t.dt_sigma_s, t.lever_arm_sigma_m.minCoeff(), t.rotation_sigma_deg.minCoeff()})
    if (!(s >= 0)) throw std::runtime_error(file.string() + ": the sigmas must be >= 0");
  return t;
}

}  // namespace dvlinit::pipeline
