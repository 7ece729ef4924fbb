// The window posterior, its covariance and the floor (pipeline/uncertainty.hpp), the baseline's
// covariance, the stated priors file and the floor measurement, on windows with known truth.
#include <catch2/catch.hpp>
#include <fstream>
#include <random>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/simulate.hpp"
#include "dvlinit/core/so3.hpp"
#include "dvlinit/eval/metrics.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/pipeline/baseline.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"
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

/// v_d_meas with white noise of `sd` per axis such that (1 + k) .* (T v_d) + b = v_b exactly
/// before the noise; v_b_ref = v_b + white noise of `sd`.
std::pair<Series3, Series3> noised_window(const Series3& v_b, const Truth& t, double sd,
                                          std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  Series3 ref = v_b, d(v_b.rows(), 3);
  for (Eigen::Index i = 0; i < v_b.rows(); ++i) {
    const Vec3 u = (v_b.row(i).transpose() - t.b).cwiseQuotient(Vec3::Ones() + t.k);
    Vec3 noise_d, noise_r;
    for (int a = 0; a < 3; ++a) noise_d[a] = sd * n01(rng);
    for (int a = 0; a < 3; ++a) noise_r[a] = sd * n01(rng);
    d.row(i) = (t.T.transpose() * u + noise_d).transpose();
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
  const StatedPriors priors;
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
    for (int a = 0; a < 3; ++a) e[a] = priors.euler_sigma_deg[a] * n01(rng);
    t.T = euler_deg_to_matrix(e);
    for (int a = 0; a < 3; ++a) t.k[a] = priors.k_sigma[a] * n01(rng);
    Eigen::Vector4d beams;
    for (int a = 0; a < 4; ++a) beams[a] = priors.bias_beam_sigma_mps * n01(rng);
    t.b = t.T * (pinv * beams);
    const auto [ref, d] = noised_window(v_b, t, 0.004, 1000 + s);
    const Correction c =
        window_posterior("test", ref, d, stated_prior(priors, direction_rotation(ref, d)))
            .correction;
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
  const StatedPriors priors;
  const WindowPosterior post =
      window_posterior("test", ref, d, stated_prior(priors, direction_rotation(ref, d)));
  const Vec9 r = *post.correction.prior_ratio;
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
  CHECK(std::abs(post.correction.k[1]) < 0.1 * priors.k_sigma[1]);
  CHECK(std::abs(post.correction.k[2]) < 0.1 * priors.k_sigma[2]);
  CHECK(post.correction.k_sigma()[1] == Approx(priors.k_sigma[1]).epsilon(0.05));
}

TEST_CASE("The floor is deconvolved: x = x0 + G (x_app - x0), C = P - G P + G C_app G^T",
          "[uncertainty]") {
  // A noiseless excited window whose DVL has an apparent scale k_app on x: the window determines
  // k_app to ~1e-6, so with a floor F on k_x the ETC's k_x is P / (P + F) k_app with the sigma
  // sqrt(P F / (P + F)); without a floor it is k_app with a tiny sigma.
  Truth t;
  t.k = Vec3(0.008, 0, 0);
  t.b.setZero();
  const Series3 v_b = body_window(40, 2.0, 0.4, 0.3);
  const auto [ref, d] = noised_window(v_b, t, 1e-6, 3);
  const StatedPriors priors;
  const TermPrior prior = stated_prior(priors, direction_rotation(ref, d));
  BaseFloor floor;
  floor.k = Vec3(0.004, 0, 0);
  const Correction plain = window_posterior("test", ref, d, prior).correction;
  const Correction with_floor = window_posterior("test", ref, d, prior, {}, floor).correction;
  const double P = priors.k_sigma[0] * priors.k_sigma[0], F = floor.k[0] * floor.k[0];
  CHECK(plain.k[0] == Approx(0.008).margin(1e-5));
  CHECK(with_floor.k[0] == Approx(P / (P + F) * 0.008).margin(1e-5));
  CHECK(with_floor.k_sigma()[0] == Approx(std::sqrt(P * F / (P + F))).epsilon(1e-3));
  // The other terms, which the floor does not touch, are the same.
  CHECK(with_floor.k[1] == Approx(plain.k[1]).margin(1e-7));
  CHECK(geodesic_angle_deg(*with_floor.T_d_to_b, *plain.T_d_to_b) < 1e-4);
}

TEST_CASE("Baseline covariance: a roll it cannot see gets a large sigma, pitch and yaw a small one",
          "[uncertainty][svd]") {
  const Truth truth;
  const auto [ref, d] = noised_window(body_window(25, 2.0, 0.0, 0.0), truth, 0.003, 11);
  const Correction c = baseline_correction(ref, d);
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
  // The scale's sigma is the least-squares one: about sigma_e / sqrt(sum |u|^2) with the white
  // residual noise sigma_e (here sqrt(2) * 0.003 per axis over 25 samples of 2 m/s).
  const double expected = std::sqrt(2.0) * 0.003 / std::sqrt(25 * 4.0);
  CHECK(c.k_sigma()[0] == Approx(expected).epsilon(0.5));
  CHECK(c.k_sigma()[0] == c.k_sigma()[1]);
  // With excitation the roll is seen too.
  const auto [ref2, d2] = noised_window(body_window(40, 2.0, 0.4, 0.5), truth, 0.003, 12);
  CHECK(baseline_correction(ref2, d2).euler_sigma_deg()[0] < 2.0);
}

TEST_CASE("Stated priors: from the ETC ranges, round trip through priors.toml, clear errors",
          "[uncertainty][io]") {
  noise::EtcRanges r;
  const StatedPriors p = StatedPriors::from_ranges(r);
  CHECK(p.euler_sigma_deg[0] == Approx(14.0 / std::sqrt(12.0)));
  CHECK(p.k_sigma[1] == Approx(0.02 / std::sqrt(12.0)));
  CHECK(p.bias_beam_sigma_mps == Approx(0.002 / std::sqrt(12.0)));
  test::TempDir dir;
  StatedPriors q = p;
  q.floor.rotation_deg = Vec3(0, 0.25, 0.7);
  q.floor.k = Vec3(0.003, 0, 0);
  q.floor.windows = 12;
  q.floor.source = "a \"quoted\" source";
  const auto file = dir.path / "priors.toml";
  std::ofstream(file) << priors_toml(q);
  const StatedPriors back = load_priors(file);
  CHECK(back.euler_sigma_deg.isApprox(q.euler_sigma_deg, 1e-12));
  CHECK(back.k_sigma.isApprox(q.k_sigma, 1e-12));
  CHECK(back.bias_beam_sigma_mps == Approx(q.bias_beam_sigma_mps));
  CHECK(back.floor.rotation_deg.isApprox(q.floor.rotation_deg, 1e-12));
  CHECK(back.floor.k.isApprox(q.floor.k, 1e-12));
  CHECK(back.floor.windows == 12);
  CHECK(back.floor.source == q.floor.source);

  auto write = [&](const std::string& text) {
    std::ofstream(file) << text;
    return file;
  };
  CHECK_THROWS_WITH(
      load_priors(write("euler_sigma_deg = [4, 4]\n")),
      Contains(
          "priors.toml: key 'euler_sigma_deg' (line 1): expected an array of 3 numbers, got 2"));
  CHECK_THROWS_WITH(
      load_priors(write(
          "euler_sigma_deg = [4, 4, 4]\nk_sigma_pct = [0.5, -0.5, 0.5]\nbias_beam_sigma_mps = "
          "0.001\n[floor]\nrotation_deg = [0, 0, 0]\nk_pct = [0, 0, 0]\n")),
      Contains("key 'k_sigma_pct' (line 2): element [1]: expected a number > 0, got -0.5"));
  CHECK_THROWS_WITH(load_priors(write("euler_sigma_deg = [4, 4, 4]\nk_sigma_pct = [0.5, 0.5, 0.5]\n"
                                      "bias_beam_sigma_mps = 0.001\n")),
                    Contains("key 'floor': missing; expected a table [floor]"));
  CHECK_THROWS_WITH(load_priors(dir.path / "none.toml"),
                    Contains("none.toml: expected a priors file"));
}

TEST_CASE("The floor measured on logs with GT is the spread of the DVL's own terms",
          "[uncertainty]") {
  // Straight simulated runs whose recorded DVL has its own scale on x (+/-0.5 %) and yaw
  // (+/-0.8 deg), one value per run: the measured floor is their RMS, 0.5 % and 0.8 deg, less
  // the part the windows' own noise explains; the floor of a perfect DVL is 0.
  std::vector<Trajectory> runs, perfect;
  for (int i = 0; i < 4; ++i) {
    sim::SimOptions o;
    o.duration_s = 120;
    o.current_mps = 0.0;
    o.seed = 40 + i;
    o.dvl_noise_std = 0.002;
    perfect.push_back(sim::simulate(o));
    o.dvl_scale_pct = Vec3(i % 2 ? 0.5 : -0.5, 0, 0);
    o.dvl_misalign_deg = Vec3(0, 0, i < 2 ? 0.8 : -0.8);
    runs.push_back(sim::simulate(o));
  }
  const BaseFloor f = measure_base_floor(runs);
  CHECK(f.windows > 0);
  // d(v_b_gt)/d(v_dvl) is 1 / (1 + s): the apparent k of a +0.5 % DVL is -0.4975 %.
  CHECK(100 * f.k[0] == Approx(0.4988).margin(0.03));
  CHECK(f.rotation_deg[2] == Approx(0.8).margin(0.05));
  CHECK(f.rotation_deg[0] == 0.0);  // roll: no straight window determines it
  const BaseFloor f0 = measure_base_floor(perfect);
  CHECK(100 * f0.k[0] < 0.03);
  CHECK(f0.rotation_deg[2] < 0.05);
  sim::SimOptions turn;
  turn.scenario = sim::Scenario::long_turn;
  turn.duration_s = 120;
  CHECK_THROWS_AS(measure_base_floor({sim::simulate(turn)}, 25, 5, 0.001), DataError);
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
