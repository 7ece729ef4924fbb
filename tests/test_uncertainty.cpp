// The window posterior, its covariance and the floor (pipeline/uncertainty.hpp), the baseline's
// covariance, the sensor profiles and the systematic terms' measurement, on windows with known
// truth.
#include <catch2/catch.hpp>
#include <fstream>
#include <random>
#include <regex>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/simulate.hpp"
#include "dvlinit/core/so3.hpp"
#include "dvlinit/eval/metrics.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/pipeline/baseline.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"
#include "dvlinit/pipeline/prior_check.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using namespace dvlinit::pipeline;
using namespace dvlinit::eval;
using Catch::Matchers::Contains;
using dvlinit::noise::true_terms;
using dvlinit::noise::TrueTerms;

namespace {

/// A window of body velocities: forward speed V with a surge of `surge` m/s and lateral and
/// vertical components of `lateral` m/s, varying over the window (so k and b are separable when
/// surge > 0 and roll is observable when lateral > 0).
Series3 body_window(int n, double V, double surge, double lateral) {
  Series3 v(n, 3);
  for (int i = 0; i < n; ++i)
    v.row(i) << V + surge * std::sin(0.3 * i), lateral * std::cos(0.21 * i),
        0.5 * lateral * std::sin(0.17 * i);
  return v;
}

struct Truth {
  Mat3 T = euler_deg_to_matrix(Vec3(3.0, -4.0, 5.0));
  Vec3 k = Vec3(-0.004, 0.006, 0.002);
  Vec3 b = Vec3(0.0008, -0.0005, 0.0003);
};

/// v_d_meas with white noise of `sd` per axis such that T ((1 + k) .* v_d) + b = v_b exactly
/// before the noise (the scale per DVL axis); v_b_ref = v_b + white noise of `sd`.
std::pair<Series3, Series3> noised_window(const Series3& v_b, const Truth& t, double sd,
                                          std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  Series3 ref = v_b, d(v_b.rows(), 3);
  for (Eigen::Index i = 0; i < v_b.rows(); ++i) {
    const Vec3 u =
        (t.T.transpose() * (v_b.row(i).transpose() - t.b)).cwiseQuotient(Vec3::Ones() + t.k);
    Vec3 noise_d, noise_r;
    for (int a = 0; a < 3; ++a) noise_d[a] = sd * n01(rng);
    for (int a = 0; a < 3; ++a) noise_r[a] = sd * n01(rng);
    d.row(i) = (u + noise_d).transpose();
    ref.row(i) += noise_r.transpose();
  }
  return {ref, d};
}

Vec9 error_of(const Correction& c, const Truth& t) {
  Vec9 e;
  e << log_so3(t.T * c.T_d_to_b->transpose()), c.k - t.k, c.b - t.b;  // T_true = exp(e) T_hat
  return e;
}

}  // namespace

TEST_CASE("AR(1) variance factor: 1 for white residuals, the closed form, at most N",
          "[uncertainty]") {
  CHECK(ar1_mean_variance_factor(0.0, 25) == 1.0);
  // rho = 0.5, N = 25: 3 - 2 * 0.5 * (1 - 0.5^25) / (25 * 0.25) = 2.84.
  CHECK(ar1_mean_variance_factor(0.5, 25) ==
        Approx(3.0 - 1.0 * (1 - std::pow(0.5, 25)) / 6.25).epsilon(1e-12));
  CHECK(ar1_mean_variance_factor(0.999, 25) <= 25.0);
  CHECK(ar1_mean_variance_factor(0.999, 25) > 20.0);
  Eigen::VectorXd alt(6);
  alt << 1, -1, 1, -1, 1, -1;
  CHECK(lag1_autocorrelation(alt) == 0.0);  // negative correlation is clamped: never deflates
  Eigen::VectorXd slow(50);
  for (int i = 0; i < 50; ++i) slow[i] = std::sin(0.05 * i);
  CHECK(lag1_autocorrelation(slow) > 0.9);
}

TEST_CASE("Window posterior: its sigmas cover the truth as often as they claim", "[uncertainty]") {
  // Simulation-based calibration: the truth is drawn from the stated prior, the window from the
  // model; then every term's error lies within 1 and 2 posterior sigmas 68.3 % and 95.4 % of
  // the time, for the terms the window determines and for those it leaves to the prior alike.
  // Over N = 300 draws the covered count is binomial: SD sqrt(0.954 * 0.046 / 300) = 0.012 and
  // sqrt(0.683 * 0.317 / 300) = 0.027, so a calibrated posterior stays within 4 SD: [0.906, 1]
  // and [0.575, 0.791]. A sigma 30 % too small covers 86 % at 2 sigma (caught), 30 % too large
  // 83 % at 1 sigma (caught). The clamp of the autocorrelation at 0 inflates a white window's
  // sigma by about 4 % (its factor averages 1.08 here), which the bounds absorb.
  const SensorProfile profile;  // the training ranges, no systematic terms
  const Series3 v_b = body_window(40, 2.0, 0.4, 0.3);
  const auto& H = noise::janus_H();
  const Eigen::Matrix<double, 3, 4> pinv = noise::janus_pinv();
  const int N = 300;
  Vec9 within2 = Vec9::Zero(), within1 = Vec9::Zero();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int s = 0; s < N; ++s) {
    Truth t;
    Vec3 e;
    for (int a = 0; a < 3; ++a) e[a] = profile.euler_sigma_deg()[a] * n01(rng);
    t.T = euler_deg_to_matrix(e);
    for (int a = 0; a < 3; ++a) t.k[a] = profile.k_sigma()[a] * n01(rng);
    Eigen::Vector4d beams;
    for (int a = 0; a < 4; ++a) beams[a] = profile.bias_beam_sigma_mps() * n01(rng);
    t.b = t.T * (pinv * beams);
    const auto [ref, d] = noised_window(v_b, t, 0.004, 1000 + s);
    const Mat3 start = direction_rotation(ref, d);
    const Correction c =
        window_posterior("test", ref, d, profile_prior(profile), {}, {}, &start).correction;
    REQUIRE(c.has_covariance);
    const Vec9 err = error_of(c, t);
    for (int i = 0; i < 9; ++i) {
      const double sd = std::sqrt(c.covariance(i, i));
      within2[i] += std::abs(err[i]) <= 2 * sd;
      within1[i] += std::abs(err[i]) <= sd;
    }
  }
  (void)H;
  for (int i = 0; i < 9; ++i) {
    INFO("term " << term_names()[i] << ": within 2 sigma " << within2[i] / N << ", within 1 sigma "
                 << within1[i] / N);
    CHECK(within2[i] / N >= 0.906);
    CHECK(within1[i] / N >= 0.575);
    CHECK(within1[i] / N <= 0.791);
  }
}

TEST_CASE("Window posterior on a straight window leaves roll, k_y, k_z and b at the prior",
          "[uncertainty]") {
  const Truth truth;
  const Series3 v_b = body_window(25, 2.0, 0.0, 0.0);
  const auto [ref, d] = noised_window(v_b, truth, 0.003, 7);
  const SensorProfile profile;
  const Mat3 start = direction_rotation(ref, d);
  const WindowPosterior post =
      window_posterior("test", ref, d, profile_prior(profile), {}, {}, &start);
  const Vec9 r = post.correction.prior_ratio->head<9>();
  // The rotation about the forward velocity and the per-axis terms no velocity excites: the
  // window adds next to nothing to the prior (ratio near 1).
  CHECK(r[0] > 0.9);
  for (int i : {4, 5, 6, 7, 8}) CHECK(r[i] > 0.9);
  // Pitch and yaw (rotation about body y and z) and the along-track scale: fixed by the window.
  CHECK(r[1] < 0.05);
  CHECK(r[2] < 0.05);
  CHECK(r[3] < 0.25);  // k_x: only the bias b_x (prior 1.2 mm/s, 0.06 % at 2 m/s) blurs it
  const Vec9 e = error_of(post.correction, truth);
  CHECK(std::abs(e[1]) < 4 * std::sqrt(post.correction.covariance(1, 1)));
  CHECK(std::abs(e[2]) < 4 * std::sqrt(post.correction.covariance(2, 2)));
  // k_y and k_z stay at the prior mean 0 (not a spurious value) with the prior's sigma.
  CHECK(std::abs(post.correction.k[1]) < 0.1 * profile.k_sigma()[1]);
  CHECK(std::abs(post.correction.k[2]) < 0.1 * profile.k_sigma()[2]);
  CHECK(post.correction.k_sigma()[1] == Approx(profile.k_sigma()[1]).epsilon(0.05));
}

TEST_CASE(
    "Systematic terms are deconvolved: x = x0 + G (x_app - m - x0), C = P - G P + G C_app G^T",
    "[uncertainty]") {
  // A noiseless excited window whose DVL has an apparent scale k_app on x: the window determines
  // k_app to ~1e-6, so with systematic terms N(m, F) on k_x the installation's k_x is
  // P / (P + F) (k_app - m) with the sigma sqrt(P F / (P + F)); without them it is k_app with a
  // tiny sigma.
  Truth t;
  t.k = Vec3(0.008, 0, 0);
  t.b.setZero();
  const Series3 v_b = body_window(40, 2.0, 0.4, 0.3);
  const auto [ref, d] = noised_window(v_b, t, 1e-6, 3);
  const SensorProfile profile;
  const TermPrior prior = profile_prior(profile);
  const Mat3 start = direction_rotation(ref, d);
  SystematicPrior sys;
  sys.mean[3] = 0.003;
  sys.covariance(3, 3) = 0.004 * 0.004;
  const Correction plain = window_posterior("test", ref, d, prior, {}, {}, &start).correction;
  const Correction with_sys = window_posterior("test", ref, d, prior, {}, sys, &start).correction;
  const double P = profile.k_sigma()[0] * profile.k_sigma()[0], F = sys.covariance(3, 3);
  // (The prior of b about the nominal mounting pulls the plain k_x by 2.5e-5 here; under the
  // wider prior P + F of the apparent terms it pulls less.)
  CHECK(plain.k[0] == Approx(0.008).margin(5e-5));
  CHECK(with_sys.k[0] == Approx(P / (P + F) * (0.008 - 0.003)).margin(1e-5));
  CHECK(with_sys.k_sigma()[0] == Approx(std::sqrt(P * F / (P + F))).epsilon(1e-3));
  // The other terms, which the systematic terms do not touch, are the same but for the coupling of
  // the DVL's x axis (the scale's) with the body axes through the 5 deg mounting.
  CHECK(with_sys.k[1] == Approx(plain.k[1]).margin(1e-6));
  CHECK(geodesic_angle_deg(*with_sys.T_d_to_b, *plain.T_d_to_b) < 5e-4);
  // A systematic rotation mean is taken off the rotation the window sees.
  SystematicPrior yaw;
  yaw.mean[2] = 0.5 * kDegToRad;
  yaw.covariance(2, 2) = std::pow(0.2 * kDegToRad, 2);
  const Correction with_yaw = window_posterior("test", ref, d, prior, {}, yaw, &start).correction;
  const double Py = prior.covariance(2, 2), Fy = yaw.covariance(2, 2);
  const double expected = Py / (Py + Fy) * (log_so3(*plain.T_d_to_b)[2] - yaw.mean[2]);
  CHECK(log_so3(*with_yaw.T_d_to_b)[2] == Approx(expected).margin(2e-4 * kDegToRad));
}

TEST_CASE("Baseline covariance: a roll it cannot see gets a large sigma, pitch and yaw a small one",
          "[uncertainty][svd]") {
  const Truth truth;
  const auto [ref, d] = noised_window(body_window(25, 2.0, 0.0, 0.0), truth, 0.003, 11);
  const SensorProfile profile;
  const Correction c = baseline_correction(ref, d, profile);
  REQUIRE(c.has_covariance);
  // About the forward velocity (body x) nothing is seen: the 180 deg regulariser is all there
  // is. The rotation about body y and z (the direction of the velocity) is fixed to a fraction of a
  // degree. (The Euler pitch and yaw inherit part of the roll's sigma, since a roll about the DVL
  // axis of a mounting tilted by 4-5 deg moves them: that is the coupling PROTOCOL section 4
  // names.)
  const Vec3 theta_sd = c.covariance.topLeftCorner<3, 3>().diagonal().cwiseSqrt() * kRadToDeg;
  CHECK(theta_sd[0] > 60.0);
  CHECK(theta_sd[1] < 0.5);
  CHECK(theta_sd[2] < 0.5);
  CHECK(c.euler_sigma_deg()[0] > 60.0);
  CHECK_FALSE(c.estimates_b);
  // Its k is s - 1 on every axis. Along the track s is the least-squares scale (about
  // sigma_e / sqrt(sum |u|^2), here sqrt(2) * 0.003 per axis over 25 samples of 2 m/s), blurred by
  // the bias it does not model (b_x / |v|, 1.2 mm/s / 2 m/s = 0.06 %); across the track a scalar
  // cannot be the per-axis terms, so k_y and k_z err by k_y - s, k_z - s: the prior's sigma and
  // more, never the along-track one.
  const double ls = std::sqrt(2.0) * 0.003 / std::sqrt(25 * 4.0);
  CHECK(c.k_sigma()[0] > ls);
  CHECK(c.k_sigma()[0] < 0.2 * profile.k_sigma()[0]);
  CHECK(c.k_sigma()[1] > profile.k_sigma()[1]);
  CHECK(c.k_sigma()[2] > profile.k_sigma()[2]);
  // A profile with systematic terms widens the rotation by their spread and mean.
  SensorProfile own = profile;
  own.systematic.rotation_mean_deg = Vec3(0, 0, 0.6);
  own.systematic.rotation_sd_deg = Vec3(0, 0, 0.8);
  const Correction w = baseline_correction(ref, d, own);
  const double extra = std::hypot(0.6, 0.8) * kDegToRad;
  CHECK(std::sqrt(w.covariance(2, 2)) ==
        Approx(std::hypot(std::sqrt(c.covariance(2, 2)), extra)).epsilon(1e-6));
  // With excitation the roll is seen too.
  const auto [ref2, d2] = noised_window(body_window(40, 2.0, 0.4, 0.5), truth, 0.003, 12);
  CHECK(baseline_correction(ref2, d2, profile).euler_sigma_deg()[0] < 2.0);
}

TEST_CASE("Sensor profiles: the shipped ones load, round trip through TOML, clear errors",
          "[uncertainty][io]") {
  for (const char* name : {kSensorAkit, kSensorSimulated, kSensorGeneric}) {
    const SensorProfile p =
        load_profile(std::string(DVLINIT_SOURCE_DIR) + "/configs/sensors/" + name + ".toml");
    CHECK(p.name == name);
    CHECK(p.is_valid(nullptr));
  }
  SensorProfile p;
  CHECK(p.euler_sigma_deg()[0] == Approx(14.0 / std::sqrt(12.0)));
  CHECK(p.k_sigma()[1] == Approx(0.02 / std::sqrt(12.0)));
  CHECK(p.bias_beam_sigma_mps() == Approx(0.002 / std::sqrt(12.0)));
  test::TempDir dir;
  p.name = "mine";
  p.description = "a \"quoted\" DVL";
  p.nominal_euler_deg = Vec3(0, 0, 45);
  p.systematic.rotation_mean_deg = Vec3(0, -0.1, 0.6);
  p.systematic.rotation_sd_deg = Vec3(0, 0.25, 0.7);
  p.systematic.k_mean = Vec3(-0.001, 0, 0);
  p.systematic.k_sd = Vec3(0.003, 0, 0);
  p.systematic.windows = 12;
  p.systematic.recordings = 3;
  p.systematic.source = "a \"quoted\" source";
  p.floor_velocity_sd_mps = Vec3(0.01, 0.02, 0.005);
  p.beam_noise_mps = {0.001, 0.002};
  p.white_noise = true;
  const auto file = dir.path / "mine.toml";
  std::ofstream(file) << profile_toml(p);
  const SensorProfile back = load_profile(file);
  CHECK(back.name == "mine");
  CHECK(back.description == p.description);
  CHECK(back.nominal_euler_deg.isApprox(p.nominal_euler_deg, 1e-12));
  CHECK(back.misalignment_range_deg.isApprox(p.misalignment_range_deg, 1e-12));
  CHECK(back.scale_range_pct.isApprox(p.scale_range_pct, 1e-12));
  CHECK(back.bias_beam_range_mps == p.bias_beam_range_mps);
  CHECK(back.beam_noise_mps == p.beam_noise_mps);
  CHECK(back.reference_noise_mps == p.reference_noise_mps);
  CHECK(back.white_noise);
  CHECK(back.systematic.rotation_mean_deg.isApprox(p.systematic.rotation_mean_deg, 1e-12));
  CHECK(back.systematic.rotation_sd_deg.isApprox(p.systematic.rotation_sd_deg, 1e-12));
  CHECK(back.systematic.k_mean.isApprox(p.systematic.k_mean, 1e-12));
  CHECK(back.systematic.k_sd.isApprox(p.systematic.k_sd, 1e-12));
  CHECK(back.systematic.windows == 12);
  CHECK(back.systematic.recordings == 3);
  CHECK(back.systematic.source == p.systematic.source);
  CHECK(back.floor_velocity_sd_mps.isApprox(p.floor_velocity_sd_mps, 1e-12));
  CHECK(find_profile(file.string()).name == "mine");

  auto write = [&](const std::string& text) {
    std::ofstream(file) << text;
    return file;
  };
  std::string text = profile_toml(p);
  CHECK_THROWS_WITH(
      load_profile(write(std::regex_replace(text, std::regex("misalignment_range_deg = .*"),
                                            "misalignment_range_deg = [7, 7]"))),
      Contains("mine.toml: [mounting]: key 'misalignment_range_deg' (line 8): "
               "expected an array of 3 numbers, got 2"));
  CHECK_THROWS_WITH(load_profile(write(std::regex_replace(text, std::regex("scale_sd_pct = .*"),
                                                          "scale_sd_pct = [0.3, -0.1, 0]"))),
                    Contains("[systematic]: key 'scale_sd_pct'"));
  CHECK_THROWS_WITH(
      load_profile(write(std::regex_replace(text, std::regex("\\[floor\\][^]*"), ""))),
      Contains("key 'floor': missing; expected a table [floor]"));
  CHECK_THROWS_WITH(load_profile(dir.path / "none.toml"),
                    Contains("none.toml: expected a sensor profile"));
  CHECK_THROWS_WITH(find_profile("no_such_sensor"),
                    Contains("--sensor: no sensor profile 'no_such_sensor': expected a file or one "
                             "of akit, generic, simulated"));
}

TEST_CASE("True terms undo an ETC to first order, as the oracle does", "[uncertainty]") {
  noise::Etc etc;
  etc.name = "E";
  etc.euler_deg = Vec3(-4, 3, 6);
  etc.scale_pct = Vec3(0.5, -0.8, 0.3);
  etc.bias_beam << 0.001, -0.0005, 0.0002, 0.0008;
  const TrueTerms t = true_terms(etc);
  CHECK(t.k[1] == Approx(1.0 / 0.992 - 1.0));
  const Correction oracle = oracle_correction(etc);
  const Correction terms = Correction::from_terms("t", etc.T_d_to_b(), t.k, t.b);
  // The two maps differ by where diag(1 + k) sits, before or after T: by about |v| times the spread
  // of the scales (1.3 %) times the angles (0.13 rad), 3.4 mm/s at 2 m/s; a wrong k or b (by a
  // sign, or the scale instead of 1 / (1 + scale) - 1) moves it by 10 mm/s or more.
  Series3 v(1, 3);
  v << 2.0, 0.1, -0.05;
  CHECK((oracle.apply(v) - terms.apply(v)).norm() < 0.004);
  CHECK(oracle.k == t.k);
  CHECK(oracle.b == t.b);
}

TEST_CASE("Euler Jacobian and minimal rotation", "[geometry]") {
  CHECK(euler_jacobian_deg(Mat3::Identity()).isApprox(kRadToDeg * Mat3::Identity(), 1e-6));
  const Mat3 R = euler_deg_to_matrix(Vec3(10, -20, 150));
  const Mat3 J = euler_jacobian_deg(R);
  const Vec3 d(1e-4, -2e-4, 3e-4);
  CHECK((matrix_to_euler_deg(exp_so3(d) * R) - matrix_to_euler_deg(R) - J * d).norm() < 1e-5);
  const Vec3 a(2, 0.3, -0.1), b(-0.5, 1.9, 0.4);
  const Mat3 Q = minimal_rotation(a, b);
  CHECK(is_rotation(Q, 1e-12));
  CHECK((Q * a.normalized() - b.normalized()).norm() < 1e-12);
  CHECK(std::abs(log_so3(Q).dot(a)) < 1e-9);  // the axis is normal to both: no twist
  CHECK(minimal_rotation(a, 3 * a).isApprox(Mat3::Identity(), 1e-12));
  CHECK((minimal_rotation(a, -a) * a + a).norm() < 1e-9);
  CHECK(minimal_rotation(Vec3::Zero(), b) == Mat3::Identity());
}

namespace {

/// The first 25 s of a simulated square run noised with an ETC of those angles; current_mps is the
/// sway/heave drift (0.6: strong enough to make the rotation about the velocity observable).
noise::NoisedInputs prior_check_window(const Vec3& euler_deg, double current_mps) {
  sim::SimOptions o;
  o.scenario = sim::Scenario::square;
  o.duration_s = 200;
  o.seed = 5;
  o.current_mps = current_mps;
  o.osc_period_s = 10;
  const Trajectory traj = sim::simulate(o);
  noise::Etc etc;
  etc.name = "P";
  etc.euler_deg = euler_deg;
  etc.scale_pct = Vec3(0.2, 0.1, 0.1);
  etc.bias_beam << 0.0001, 0.0002, 0.0001, 0.0001;
  etc.dvl_std = 0.002;
  etc.gnss_std = 0.005;
  noise::NoisedInputs in = noise::apply_etc(traj, etc, 3, noise::BaseVelocity::gt);
  in.v_b_ref = in.v_b_ref.topRows(25).eval();
  in.v_d_meas = in.v_d_meas.topRows(25).eval();
  return in;
}

}  // namespace

TEST_CASE("prior check: the window agrees with a prior that holds its mounting", "[prior_check]") {
  const SensorProfile simulated = find_profile(kSensorSimulated);
  for (const double current : {0.05, 0.6}) {
    INFO("current " << current);
    const auto in = prior_check_window(Vec3(1, -4.7, 6.4), current);
    const PriorAgreement a = check_prior_agreement(in.v_b_ref, in.v_d_meas, simulated);
    INFO(a.message);
    CHECK(a.agrees);
    CHECK(a.d2 < 10);
    CHECK(a.range_excess_sigma == 0);
  }
}

TEST_CASE("prior check: DVL axes read mirrored are refused where the window shows roll",
          "[prior_check]") {
  // A twist logged in FRD read as FLU (or the reverse) is v_d -> P v_d: T_d^b turned by 180 deg
  // about x. A strong sway makes roll observable (s2/s1 about 2e-3): the SVD sees the 180 deg and
  // the other convention agrees. With the default sway (s2/s1 < 1e-3) nothing in the window shows
  // it, and the check must not pretend otherwise (it agrees: no false refusal either way).
  const SensorProfile simulated = find_profile(kSensorSimulated);
  const Mat3 P = Vec3(1, -1, -1).asDiagonal();
  const auto excited = prior_check_window(Vec3(1, -4.7, 6.4), 0.6);
  const PriorAgreement a = check_prior_agreement(excited.v_b_ref, excited.v_d_meas * P, simulated);
  INFO(a.message);
  CHECK_FALSE(a.agrees);
  CHECK(a.d2 > kPriorConflictChi2);
  CHECK(a.other_convention_agrees);
  CHECK(a.angle_from_nominal_deg > 170);
  const auto quiet = prior_check_window(Vec3(1, -4.7, 6.4), 0.05);
  CHECK(check_prior_agreement(quiet.v_b_ref, quiet.v_d_meas * P, simulated).agrees);
}

TEST_CASE("prior check: a mounting outside the profile's ranges is refused", "[prior_check]") {
  // Yaw 12 deg against simulated's +-7: the window determines yaw to about 0.3 deg, so the
  // posterior lies some 15 sigma beyond the range; generic's +-10 deg with its 0.6 deg spread
  // allows it (2 sigma), as a wider prior should.
  const auto in = prior_check_window(Vec3(1, -4.7, 12), 0.05);
  const PriorAgreement tight =
      check_prior_agreement(in.v_b_ref, in.v_d_meas, find_profile(kSensorSimulated));
  INFO(tight.message);
  CHECK_FALSE(tight.agrees);
  CHECK(tight.range_excess_sigma > kRangeSigmas);
  CHECK_FALSE(tight.other_convention_agrees);
  CHECK_THAT(tight.message, Catch::Matchers::Contains("yaw outside its range"));
  const PriorAgreement wide =
      check_prior_agreement(in.v_b_ref, in.v_d_meas, find_profile(kSensorGeneric));
  INFO(wide.message);
  CHECK(wide.agrees);
}
