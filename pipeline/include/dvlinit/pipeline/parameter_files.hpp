#pragma once
/// The estimator's own parameter files, read and written here so that the estimator itself
/// (uncertainty.hpp, install.hpp, methods.hpp) opens no file: the stated priors (priors.toml,
/// PROTOCOL section 6) and the installation terms (install.json of dvl_calibrate_install).
#include <filesystem>
#include <string>

#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

namespace dvlinit::pipeline {

/// Reads priors.toml (the keys priors_toml writes); throws ConfigError naming the file, key and
/// line.
StatedPriors load_priors(const std::filesystem::path& file);
/// The TOML form load_priors reads, with comments.
std::string priors_toml(const StatedPriors& priors);

/// Reads install.json, every field InstallTerms::to_json writes (the sigmas and fit statistics
/// optional for older files, 0 then); throws std::runtime_error naming the file and key.
InstallTerms load_install(const std::filesystem::path& file);

}  // namespace dvlinit::pipeline
