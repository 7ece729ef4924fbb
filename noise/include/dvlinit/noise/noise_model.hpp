#pragma once
/// The Janus 4-beam DVL model and the noising steps of PROTOCOL section 3:
///   v_d = T_b^d v_b;  v_s = (1 + k) .* v_d;  beta = H v_s + bias_beam + n;
///   v_d_meas = pinv(H) beta;  v_b_ref = v_b_gt + m.
/// Every draw comes from a generator seeded by derive_seed(run seed, ETC name,
/// trajectory id, role), so calibration and evaluation never share noise and a
/// run is reproducible bit for bit.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>

#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/noise/etc.hpp"

namespace dvlinit::noise {

/// Beam tilt from the DVL z axis [deg] and beam azimuths a_i = 45 + 90 (i - 1) deg.
constexpr double kJanusTiltDeg = 20.0;
using BeamMatrix = Eigen::Matrix<double, 4, 3>;
/// H: row i = [cos(a_i) sin(s), sin(a_i) sin(s), cos(s)].
const BeamMatrix& janus_H();
/// pinv(H) = (H^T H)^-1 H^T.
const Eigen::Matrix<double, 3, 4>& janus_pinv();

/// Who a noise realisation is for.
enum class Role { train, calib, eval };
const char* role_name(Role role);

/// Seed of one realisation (splitmix64 over the run seed, an FNV-1a hash of the
/// ETC name, the trajectory id and the role).
std::uint64_t derive_seed(std::uint64_t run_seed, const std::string& etc_name, int trajectory_id,
                          Role role);

/// Which velocity the DVL measurement is built from.
enum class BaseVelocity {
  recorded_dvl,  ///< the recorded DVL v_b_dvl (the seed paper's choice, default)
  gt             ///< the GT body velocity v_b_gt (clean synthetic studies)
};

/// The names of the bases in configs, flags and reports: "dvl" and "gt".
const char* base_velocity_name(BaseVelocity base);
/// The base of a name ("dvl", "gt"); nothing for any other.
std::optional<BaseVelocity> base_velocity_of(const std::string& name);
/// What a base name must be: "expected dvl or gt, got 'NAME'".
std::string base_velocity_expected(const std::string& name);
/// Parses "dvl" or "gt"; throws ConfigError "<what>: expected dvl or gt, got '...'".
BaseVelocity parse_base_velocity(const std::string& name, const std::string& what);

/// The two inputs of both pipelines for one trajectory.
struct NoisedInputs {
  Series3 v_b_ref;   ///< reference velocity, body frame [m/s]
  Series3 v_d_meas;  ///< measured DVL velocity, DVL frame [m/s]
};

/// Applies an ETC to a trajectory with the given seed.
NoisedInputs apply_etc(const Trajectory& traj, const Etc& etc, std::uint64_t seed,
                       BaseVelocity base = BaseVelocity::recorded_dvl);

/// Exact inverse of the deterministic part (no noise): the oracle correction
/// v = T_d^b ((v_d_meas - pinv(H) bias_beam) ./ (1 + k)).
Series3 invert_etc(const Series3& v_d_meas, const Etc& etc);

/// The true terms of an ETC in the correction model v_hat = T_d^b ((1 + k) .* v_d_meas) + b (the
/// scale per DVL axis), which undo it exactly (PROTOCOL section 5): the ETC's Euler angles,
/// k_i = 1 / (1 + scale_i) - 1, b = -T_d^b (pinv(H) bias_beam ./ (1 + scale)).
struct TrueTerms {
  Vec3 euler_deg = Vec3::Zero();
  Vec3 k = Vec3::Zero();
  Vec3 b = Vec3::Zero();  ///< [m/s]
};
TrueTerms true_terms(const Etc& etc);

}  // namespace dvlinit::noise
