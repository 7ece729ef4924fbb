#pragma once
/// A sensor profile (configs/sensors/*.toml): what is known of a DVL and its installation
/// before a window is seen. It belongs to the sensor, not to the code: the estimator takes every
/// prior it uses from here (PROTOCOL section 4a).
///   - The nominal mounting T_nom = R(nominal_euler_deg) and the prior of the installation's
///     terms about it: each Euler angle of T_d^b uniform in nominal +- misalignment_range_deg,
///     each scale term uniform in +- scale_range_pct, each beam bias in +- bias_beam_range_mps.
///     The window posterior reads each uniform range as a Gaussian of the same variance
///     (half-range / sqrt(3)); the consistency tool draws the truth from the ranges themselves.
///   - The noise: the range of the DVL's white noise per beam and of the reference's per axis
///     (what the consistency tool draws; the estimator measures the noise of each window), and
///     whether the residuals are white or correlated (then each window's autocorrelation sets
///     its effective sample size).
///   - The base sensor's own systematic terms: a misalignment (about body x, y, z) and a scale per
///     body axis that the recorded DVL has on top of the installation's, which no window can tell
///     apart. A mean and a spread, measured over recordings (dvl_priors), not a mean square.
///   - The floor of unmodelled error: a velocity error per body axis that stays nearly constant
///     over a window (a current the DVL does not see, a slow drift of the reference), which a
///     window takes for a bias and, on a straight run, for a rotation of v / |v|.
///   - The prior of the installation's time offset and lever arm ([installation]): the value a
///     log that does not determine a term falls back to, with its sigma, and the scale against
///     which --install auto judges whether a log determines it (install.hpp).
#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "dvlinit/core/geometry.hpp"

namespace dvlinit::pipeline {

/// The base sensor's own terms (file comment), in the terms' coordinates: a rotation vector about
/// body x, y, z (left perturbation, T_app = exp([f]x) T) and a scale per body axis.
struct SystematicTerms {
  Vec3 rotation_mean_deg = Vec3::Zero();  ///< mean of its misalignment [deg]
  Vec3 rotation_sd_deg = Vec3::Zero();    ///< its spread from recording to recording [deg]
  Vec3 k_mean = Vec3::Zero();             ///< mean of its scale per body axis [fraction]
  Vec3 k_sd = Vec3::Zero();               ///< its spread [fraction]
  int recordings = 0;                     ///< recordings it was measured on (0: stated)
  int windows = 0;                        ///< windows it was measured on
  std::string source;                     ///< where it was measured
};

/// The prior of the installation terms of install.hpp (Gaussian: a value and a sigma per term).
struct InstallPrior {
  bool stated = false;                 ///< the profile has an [installation] table
  double dt_s = 0.0;                   ///< DVL time offset [s]
  double dt_sd_s = 0.0;                ///< its sigma [s]
  Vec3 lever_arm_m = Vec3::Zero();     ///< DVL position in the body frame [m]
  Vec3 lever_arm_sd_m = Vec3::Zero();  ///< its sigma per axis [m]
};

struct SensorProfile {
  std::string name = "unnamed";  ///< "akit", "simulated", "generic", or the user's
  std::string description;       ///< the sensor and installation it describes
  std::string file;              ///< where it was read from ("" for a profile made in code)

  Vec3 nominal_euler_deg = Vec3::Zero();                   ///< T_nom [phi, theta, psi] [deg]
  Vec3 misalignment_range_deg = Vec3::Constant(7.0);       ///< prior half-range per angle [deg]
  Vec3 scale_range_pct = Vec3::Constant(1.0);              ///< prior half-range per axis [%]
  double bias_beam_range_mps = 0.001;                      ///< prior half-range per beam [m/s]
  std::array<double, 2> beam_noise_mps{0.0001, 0.005};     ///< DVL white noise per beam [lo, hi]
  std::array<double, 2> reference_noise_mps{0.001, 0.01};  ///< reference noise per axis [lo, hi]
  /// The residuals of a window fit are white (a simulated DVL with white noise only): no
  /// autocorrelation is estimated from them. False (a recorded DVL, whose errors are slow): the
  /// effective sample size comes from each window's lag-1 autocorrelation.
  bool white_noise = false;
  SystematicTerms systematic;                 ///< the base sensor's own terms
  Vec3 floor_velocity_sd_mps = Vec3::Zero();  ///< unmodelled error per body axis [m/s]
  InstallPrior installation;                  ///< time offset and lever arm prior

  /// T_nom.
  Mat3 nominal_T_d_to_b() const;
  /// The Gaussian sigmas of the ranges (half-range / sqrt(3)): Euler angles [deg], k
  /// [fraction], beam bias [m/s].
  Vec3 euler_sigma_deg() const;
  Vec3 k_sigma() const;
  double bias_beam_sigma_mps() const;
  /// False (with the reason, naming the key) when a value is impossible.
  bool is_valid(std::string* why) const;
  nlohmann::ordered_json to_json() const;
};

/// The profiles shipped in configs/sensors/ (their names).
inline constexpr const char* kSensorAkit = "akit";
inline constexpr const char* kSensorSimulated = "simulated";
inline constexpr const char* kSensorGeneric = "generic";

}  // namespace dvlinit::pipeline
