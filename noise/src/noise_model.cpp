/// PROTOCOL section 3, steps 1-5, and the seed derivation that makes every
/// realisation reproducible. Data flows per sample: base v_b -> v_d -> v_s ->
/// beams beta (+ bias, + noise) -> v_d_meas; and v_b_gt (+ noise) -> v_b_ref.
#include "dvlinit/noise/noise_model.hpp"

#include <Eigen/LU>
#include <cmath>
#include <random>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/seed.hpp"

namespace dvlinit::noise {

namespace {

BeamMatrix make_janus_H() {
  const double s = kJanusTiltDeg * kDegToRad;
  BeamMatrix H;
  for (int i = 0; i < 4; ++i) {
    const double a = (45.0 + 90.0 * i) * kDegToRad;  // a_i = 45 + 90 (i - 1), i = 1..4
    H.row(i) << std::cos(a) * std::sin(s), std::sin(a) * std::sin(s), std::cos(s);
  }
  return H;
}

}  // namespace

const BeamMatrix& janus_H() {
  static const BeamMatrix H = make_janus_H();
  return H;
}

const Eigen::Matrix<double, 3, 4>& janus_pinv() {
  static const Eigen::Matrix<double, 3, 4> P = [] {
    const BeamMatrix& H = janus_H();
    return Eigen::Matrix<double, 3, 4>((H.transpose() * H).inverse() * H.transpose());
  }();
  return P;
}

const char* role_name(Role role) {
  switch (role) {
    case Role::train:
      return "train";
    case Role::calib:
      return "calib";
    case Role::eval:
      return "eval";
  }
  return "unknown";
}

const char* base_velocity_name(BaseVelocity base) {
  return base == BaseVelocity::gt ? "gt" : "dvl";
}

std::optional<BaseVelocity> base_velocity_of(const std::string& name) {
  for (const BaseVelocity b : {BaseVelocity::recorded_dvl, BaseVelocity::gt})
    if (name == base_velocity_name(b)) return b;
  return std::nullopt;
}

std::string base_velocity_expected(const std::string& name) {
  return std::string("expected ") + base_velocity_name(BaseVelocity::recorded_dvl) + " or " +
         base_velocity_name(BaseVelocity::gt) + ", got '" + name + "'";
}

BaseVelocity parse_base_velocity(const std::string& name, const std::string& what) {
  if (const auto b = base_velocity_of(name)) return *b;
  throw ConfigError(what + ": " + base_velocity_expected(name));
}

std::uint64_t derive_seed(std::uint64_t run_seed, const std::string& etc_name, int trajectory_id,
                          Role role) {
  // Each step is a bijection of the running state, so changing any one input
  // changes the seed; hashing the role name keeps seeds stable if the enum is reordered.
  std::uint64_t h = splitmix64(run_seed);
  h = splitmix64(h ^ fnv1a64(etc_name));
  h = splitmix64(h ^ static_cast<std::uint64_t>(static_cast<std::int64_t>(trajectory_id)));
  h = splitmix64(h ^ fnv1a64(role_name(role)));
  return h;
}

NoisedInputs apply_etc(const Trajectory& traj, const Etc& etc, std::uint64_t seed,
                       BaseVelocity base) {
  std::string why;
  if (!etc.is_valid(&why)) throw ConfigError(why);
  const Series3& v_b = base == BaseVelocity::gt ? traj.v_b_gt : traj.v_b_dvl;
  const Eigen::Index n = v_b.rows();
  if (traj.v_b_gt.rows() != n)
    throw DataError(traj.source, 0, 0,
                    "expected as many GT body velocities as DVL velocities, got " +
                        std::to_string(traj.v_b_gt.rows()) + " and " +
                        std::to_string(traj.v_b_dvl.rows()));

  const Mat3 T_b_to_d = etc.T_d_to_b().transpose();
  const Vec3 one_plus_k = Vec3::Ones() + etc.k();
  const BeamMatrix& H = janus_H();
  const Eigen::Matrix<double, 3, 4>& P = janus_pinv();

  // One generator, standard normals scaled by the STD (so a zero STD still
  // consumes draws and the stream layout never depends on the values).
  // Draw order, per sample: 4 beam normals (beams 1..4), then 3 reference normals (x, y, z).
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);

  NoisedInputs out;
  out.v_b_ref.resize(n, 3);
  out.v_d_meas.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Vec3 v_d = T_b_to_d * v_b.row(i).transpose();  // step 1
    const Vec3 v_s = one_plus_k.cwiseProduct(v_d);       // step 2
    Eigen::Vector4d noise_beam;
    for (int b = 0; b < 4; ++b) noise_beam[b] = etc.dvl_std * normal(rng);
    const Eigen::Vector4d beta = H * v_s + etc.bias_beam + noise_beam;  // step 3
    out.v_d_meas.row(i) = (P * beta).transpose();                       // step 4
    Vec3 m;
    for (int c = 0; c < 3; ++c) m[c] = etc.gnss_std * normal(rng);
    out.v_b_ref.row(i) = traj.v_b_gt.row(i) + m.transpose();  // step 5
  }
  return out;
}

Series3 invert_etc(const Series3& v_d_meas, const Etc& etc) {
  const Mat3 T_d_to_b = etc.T_d_to_b();
  const Vec3 bias_d = janus_pinv() * etc.bias_beam;
  const Vec3 one_plus_k = Vec3::Ones() + etc.k();
  Series3 v_b(v_d_meas.rows(), 3);
  for (Eigen::Index i = 0; i < v_d_meas.rows(); ++i)
    v_b.row(i) =
        (T_d_to_b * (v_d_meas.row(i).transpose() - bias_d).cwiseQuotient(one_plus_k)).transpose();
  return v_b;
}

TrueTerms true_terms(const Etc& etc) {
  TrueTerms t;
  const Vec3 one_plus_scale = Vec3::Ones() + etc.k();
  t.euler_deg = etc.euler_deg;
  t.k = one_plus_scale.cwiseInverse() - Vec3::Ones();
  // v_b = T diag(1 / (1 + s)) (v_d_meas - pinv(H) bias): the scale per DVL axis, then the bias.
  t.b = -(etc.T_d_to_b() * (janus_pinv() * etc.bias_beam).cwiseQuotient(one_plus_scale));
  return t;
}

}  // namespace dvlinit::noise
