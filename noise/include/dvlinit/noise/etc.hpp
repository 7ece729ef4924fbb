#pragma once
/// The error-term combination (ETC) of PROTOCOL section 3, its TOML table loader,
/// and the training-ETC sampler with the seed's exclusion rule.
#include <array>
#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "dvlinit/core/geometry.hpp"
#include "dvlinit/core/validation.hpp"

namespace dvlinit::noise {

/// One error-term combination.
struct Etc {
  std::string name;               ///< e.g. "ETC1"
  Vec3 euler_deg = Vec3::Zero();  ///< [phi, theta, psi] of T_d^b [deg], each in (-180, 180]
  Vec3 scale_pct = Vec3::Zero();  ///< per DVL axis scale factor [%]
  Eigen::Vector4d bias_beam = Eigen::Vector4d::Zero();  ///< per beam bias [m/s]
  double dvl_std = 0.0;                                 ///< per beam noise STD [m/s], >= 0
  double gnss_std = 0.0;  ///< per axis reference noise STD [m/s], >= 0

  /// T_d^b = R(phi, theta, psi).
  Mat3 T_d_to_b() const;
  /// k = scale_pct / 100.
  Vec3 k() const;
  /// False (with the reason) when a value is impossible (negative STD, angle
  /// outside (-180, 180], scale <= -100 %, non-finite numbers, empty name).
  bool is_valid(std::string* why) const;
};

/// Loads an ETC table ([[etc]] entries with keys name, euler_deg, scale_pct,
/// bias_beam, dvl_std, gnss_std). Missing, unknown or mistyped keys, impossible
/// values, an empty table and duplicate names are ConfigErrors naming the file,
/// the entry (index and name) and the key.
std::vector<Etc> load_etc_table(const std::filesystem::path& file);
/// Same from TOML text; file is used in messages.
std::vector<Etc> parse_etc_table(const std::string& toml_text, const std::string& file);
/// Serialises a table in the same form (round-trips through parse_etc_table).
std::string format_etc_table(const std::vector<Etc>& etcs);

/// Ranges of the training-ETC draws ([lo, hi], uniform), PROTOCOL section 3 defaults.
struct EtcRanges {
  std::vector<double> euler_deg{-7.0, 7.0};      ///< each Euler angle [deg]
  std::vector<double> scale_pct{-1.0, 1.0};      ///< each scale factor [%]
  std::vector<double> bias_beam{-0.001, 0.001};  ///< each beam bias [m/s]
  std::vector<double> dvl_std{0.0001, 0.01};     ///< beam noise STD [m/s]
  std::vector<double> gnss_std{0.001, 0.01};     ///< reference noise STD [m/s]
  double exclusion_deg = 0.25;  ///< reject draws this close (all 3 angles) to an excluded ETC
  /// The first range that is impossible, by its config key ("etc_ranges.<field>").
  Validity check() const;
};

/// Draws training ETCs from ranges, rejecting those within exclusion_deg on all
/// three angles of any excluded (evaluation) ETC, as the seed does.
class EtcSampler {
 public:
  EtcSampler(EtcRanges ranges, std::vector<Etc> excluded, std::uint64_t seed);
  /// Next accepted draw, named name.
  Etc draw(const std::string& name);
  /// True when etc is within the exclusion distance of an excluded ETC.
  bool is_excluded(const Etc& etc) const;
  /// Number of rejected draws so far.
  std::size_t rejected() const { return rejected_; }

 private:
  EtcRanges ranges_;
  std::vector<Etc> excluded_;
  std::mt19937_64 rng_;
  std::size_t rejected_ = 0;
};

}  // namespace dvlinit::noise
