#include "dvlinit/pipeline/sensor_profile.hpp"

#include <cmath>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/json.hpp"

namespace dvlinit::pipeline {

namespace {
const double kSqrt3 = std::sqrt(3.0);
}  // namespace

Mat3 SensorProfile::nominal_T_d_to_b() const { return euler_deg_to_matrix(nominal_euler_deg); }
Vec3 SensorProfile::euler_sigma_deg() const { return misalignment_range_deg / kSqrt3; }
Vec3 SensorProfile::k_sigma() const { return scale_range_pct / (100.0 * kSqrt3); }
double SensorProfile::bias_beam_sigma_mps() const { return bias_beam_range_mps / kSqrt3; }

bool SensorProfile::is_valid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  auto three = [&](const Vec3& v, const char* key, double lo, double hi, bool open_lo,
                   const char* unit) {
    for (int a = 0; a < 3; ++a)
      if (!(std::isfinite(v[a]) && (open_lo ? v[a] > lo : v[a] >= lo) && v[a] < hi))
        return fail(std::string(key) + ": expected values in " + (open_lo ? "(" : "[") +
                    format_double(lo) + ", " + format_double(hi) + ") " + unit + ", got " +
                    format_double(v[a]));
    return true;
  };
  auto range = [&](const std::array<double, 2>& r, const char* key) {
    if (!(std::isfinite(r[0]) && std::isfinite(r[1]) && r[0] >= 0 && r[1] >= r[0]))
      return fail(std::string(key) + ": expected [lo, hi] with 0 <= lo <= hi [m/s], got [" +
                  format_double(r[0]) + ", " + format_double(r[1]) + "]");
    return true;
  };
  if (name.empty()) return fail("name: expected a profile name");
  for (int a = 0; a < 3; ++a)
    if (!(std::abs(nominal_euler_deg[a]) <= 180))
      return fail("mounting.nominal_euler_deg: expected angles in [-180, 180] deg, got " +
                  format_double(nominal_euler_deg[a]));
  return three(misalignment_range_deg, "mounting.misalignment_range_deg", 0, 90, true, "deg") &&
         three(scale_range_pct, "terms.scale_range_pct", 0, 50, true, "%") &&
         (bias_beam_range_mps > 0 && bias_beam_range_mps < 1
              ? true
              : fail("terms.bias_beam_range_mps: expected a half-range in (0, 1) m/s, got " +
                     format_double(bias_beam_range_mps))) &&
         range(beam_noise_mps, "noise.beam_std_mps") &&
         range(reference_noise_mps, "noise.reference_std_mps") &&
         three(systematic.rotation_sd_deg, "systematic.rotation_sd_deg", 0, 90, false, "deg") &&
         three(systematic.k_sd * 100, "systematic.scale_sd_pct", 0, 50, false, "%") &&
         three(floor_velocity_sd_mps, "floor.velocity_sd_mps", 0, 10, false, "m/s") &&
         (!installation.stated ||
          ((std::isfinite(installation.dt_s) && std::abs(installation.dt_s) < 60
                ? true
                : fail("installation.time_offset_s: expected a value in (-60, 60) s, got " +
                       format_double(installation.dt_s))) &&
           (installation.dt_sd_s > 0 && installation.dt_sd_s < 60
                ? true
                : fail("installation.time_offset_sd_s: expected a sigma in (0, 60) s, got " +
                       format_double(installation.dt_sd_s))) &&
           three(installation.lever_arm_m.cwiseAbs(), "installation.lever_arm_m (absolute)", 0, 100,
                 false, "m") &&
           three(installation.lever_arm_sd_m, "installation.lever_arm_sd_m", 0, 100, true, "m")));
}

nlohmann::ordered_json SensorProfile::to_json() const {
  return {{"name", name},
          {"description", description},
          {"file", file},
          {"nominal_euler_deg", vec_json(nominal_euler_deg)},
          {"misalignment_range_deg", vec_json(misalignment_range_deg)},
          {"scale_range_pct", vec_json(scale_range_pct)},
          {"bias_beam_range_mps", bias_beam_range_mps},
          {"beam_std_mps", {beam_noise_mps[0], beam_noise_mps[1]}},
          {"reference_std_mps", {reference_noise_mps[0], reference_noise_mps[1]}},
          {"white_noise", white_noise},
          {"systematic",
           {{"rotation_mean_deg", vec_json(systematic.rotation_mean_deg)},
            {"rotation_sd_deg", vec_json(systematic.rotation_sd_deg)},
            {"scale_mean_pct", vec_json(100.0 * systematic.k_mean)},
            {"scale_sd_pct", vec_json(100.0 * systematic.k_sd)},
            {"recordings", systematic.recordings},
            {"windows", systematic.windows},
            {"source", systematic.source}}},
          {"floor", {{"velocity_sd_mps", vec_json(floor_velocity_sd_mps)}}},
          {"installation",
           installation.stated
               ? nlohmann::ordered_json{{"time_offset_s", installation.dt_s},
                                        {"time_offset_sd_s", installation.dt_sd_s},
                                        {"lever_arm_m", vec_json(installation.lever_arm_m)},
                                        {"lever_arm_sd_m", vec_json(installation.lever_arm_sd_m)}}
               : nlohmann::ordered_json()}};
}

}  // namespace dvlinit::pipeline
