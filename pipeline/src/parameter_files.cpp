#include "dvlinit/pipeline/parameter_files.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/toml_reader.hpp"

namespace dvlinit::pipeline {

StatedPriors load_priors(const std::filesystem::path& file) {
  const std::string f = file.string();
  const toml::table root = load_toml(f, "a priors file (TOML, configs/priors.toml)");
  const TomlTableReader top(root, f,
                            {{"euler_sigma_deg", "an array of 3 sigmas [deg]"},
                             {"k_sigma_pct", "an array of 3 sigmas [%]"},
                             {"bias_beam_sigma_mps", "a sigma per beam [m/s]"},
                             {"floor", "a table [floor]"}});
  top.reject_unknown_keys();
  StatedPriors p;
  p.euler_sigma_deg = top.array<3>("euler_sigma_deg", toml_check_positive);
  p.k_sigma = top.array<3>("k_sigma_pct", toml_check_positive) / 100.0;
  p.bias_beam_sigma_mps = top.number("bias_beam_sigma_mps", toml_check_positive);
  const toml::table* fl = top.table("floor");
  const TomlTableReader fr(*fl, f + ": [floor]",
                           {{"rotation_deg", "an array of 3 sigmas about body x, y, z [deg]"},
                            {"k_pct", "an array of 3 sigmas [%]"},
                            {"windows", "the number of windows it was measured on"},
                            {"source", "a string: where it was measured"}});
  fr.reject_unknown_keys();
  p.floor.rotation_deg = fr.array<3>("rotation_deg", toml_check_non_negative);
  p.floor.k = fr.array<3>("k_pct", toml_check_non_negative) / 100.0;
  if (fr.has("windows"))
    p.floor.windows = static_cast<std::size_t>(fr.number("windows", toml_check_non_negative));
  if (fr.has("source")) p.floor.source = fr.string("source", false);
  std::string why;
  if (!p.is_valid(&why)) throw ConfigError(f + ": " + why);
  return p;
}

std::string priors_toml(const StatedPriors& p) {
  std::ostringstream s;
  s << "# Stated priors of the window posterior "
       "(pipeline/include/dvlinit/pipeline/uncertainty.hpp).\n"
    << "# 1-sigma of each mounting Euler angle [phi, theta, psi] of T_d^b [deg], of each scale "
       "term [%],\n"
    << "# of each beam bias [m/s] (b = -T pinv(H) bias in the body frame).\n"
    << "euler_sigma_deg = " << toml_array(p.euler_sigma_deg) << "\n"
    << "k_sigma_pct = " << toml_array(100.0 * p.k_sigma) << "\n"
    << "bias_beam_sigma_mps = " << format_double(p.bias_beam_sigma_mps) << "\n\n"
    << "# The base sensor's own misalignment (about body x, y, z) and scale, which a window cannot "
       "tell\n"
    << "# from the ETC's; added to every estimate's covariance. 0 where no window determines the "
       "term.\n"
    << "[floor]\n"
    << "rotation_deg = " << toml_array(p.floor.rotation_deg) << "\n"
    << "k_pct = " << toml_array(100.0 * p.floor.k) << "\n"
    << "windows = " << p.floor.windows << "\n"
    << "source = " << toml_string(p.floor.source) << "\n";
  return s.str();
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
