#pragma once
/// The estimator's own parameter files, read and written here so that the estimator itself
/// (uncertainty.hpp, install.hpp, methods.hpp) opens no file: the sensor profiles
/// (configs/sensors/*.toml, PROTOCOL section 6) and the installation terms (install.json of
/// dvl_calibrate_install).
#include <filesystem>
#include <string>

#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/sensor_profile.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

namespace dvlinit::pipeline {

/// Reads a sensor profile (the keys profile_toml writes); throws ConfigError naming the file,
/// table, key and line.
SensorProfile load_profile(const std::filesystem::path& file);
/// The TOML form load_profile reads, with comments.
std::string profile_toml(const SensorProfile& profile);
/// A profile by name (configs/sensors/NAME.toml of the data folder, core/data_dir.hpp) or by file;
/// a ConfigError naming `flag` lists the shipped names when there is no such profile.
SensorProfile find_profile(const std::string& name_or_file, const std::string& flag = "--sensor");

/// The profile of a run and why it was chosen: the one given (--sensor, a config key) when
/// `given` is not empty, else the one the data names (logs' named_sensor), else generic.
struct ChosenProfile {
  SensorProfile profile;
  std::string reason;  ///< "--sensor akit", "named by DATA/SENSOR", "none named: generic"
  /// Where profile.nominal_euler_deg comes from: "sensor profile NAME", or what a log states
  /// ("/tf_static base_link -> dvl_link", dvl_infer --mounting auto).
  std::string mounting_source;
};
ChosenProfile choose_profile(const std::string& given, const std::string& named_by_data,
                             const std::string& data_source, const std::string& flag = "--sensor");

/// ConfigError (naming `flag`, the profile and its file) when the profile has no [installation]
/// table, the prior --install auto judges each log's terms against and falls back to.
void require_install_prior(const SensorProfile& profile, const std::string& flag);

/// Whether --install `mode` estimates the installation: "auto" where the profile states its prior.
/// "auto" (the tools' default) on a profile without one is used without installation terms, and a
/// warning names the profile and what to add.
bool install_auto(const SensorProfile& profile, const std::string& mode);

/// Reads install.json, every field InstallTerms::to_json writes (the sigmas and fit statistics
/// optional for older files, 0 then); throws std::runtime_error naming the file and key.
InstallTerms load_install(const std::filesystem::path& file);

}  // namespace dvlinit::pipeline
