// Installation calibration: a simulated log with a known DVL time offset and
// lever arm is recovered within 0.05 s and 0.05 m per axis with 1-sigma bounds
// that cover the truth; a straight line is refused; the stage undoes the terms.
#include <catch2/catch.hpp>
#include <fstream>
#include <random>

#include "dvlinit/core/simulate.hpp"
#include "dvlinit/eval/metrics.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/noise/etc.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using Catch::Matchers::Contains;

namespace {

sim::SimOptions turning_log(std::uint64_t seed) {
  sim::SimOptions o;
  o.scenario = sim::Scenario::lawnmower;
  o.duration_s = 600;
  o.leg_s = 40;
  o.attitude_osc_deg = 3.0;  // roll and pitch rates make the vertical lever arm observable
  o.lever_arm_m = Vec3(-1.9, 0.1, 0.3);
  o.dvl_time_offset_s = 1.4;
  o.dvl_noise_std = 0.005;
  o.seed = seed;
  return o;
}

}  // namespace

TEST_CASE("installation terms of a simulated log are recovered", "[install]") {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const sim::SimOptions o = turning_log(seed);
    const auto terms = pipeline::estimate_install({sim::simulate(o)});
    INFO("seed " << seed << ": dt " << terms.dt_s << " +- " << terms.dt_sigma_s << ", l "
                 << terms.lever_arm_m.transpose() << " +- " << terms.lever_arm_sigma_m.transpose());
    CHECK(std::abs(terms.dt_s - o.dvl_time_offset_s) < 0.05);
    // The stated uncertainty covers the truth (3 sigma: three seeds, three axes).
    CHECK(std::abs(terms.dt_s - o.dvl_time_offset_s) < 3 * terms.dt_sigma_s + 1e-3);
    for (int i = 0; i < 3; ++i) {
      CHECK(std::abs(terms.lever_arm_m[i] - o.lever_arm_m[i]) < 0.05);
      CHECK(std::abs(terms.lever_arm_m[i] - o.lever_arm_m[i]) < 3 * terms.lever_arm_sigma_m[i]);
    }
    CHECK(terms.residual_rms_mps < 0.5 * terms.raw_rms_mps);
  }
}

TEST_CASE("a weakly determined time offset gets a sigma that covers its error (the jackknife)",
          "[install]") {
  // Long turns, where the body-frame velocity barely changes and dt is nearly unobservable:
  // draws 10, 22 and 34 of scripts/install_consistency.py --seed 7, whose curvature sigma was
  // 0.016-0.028 s for errors of 0.39-0.45 s (z of 15-27).
  struct Draw {
    std::uint64_t seed;
    double dt, noise, slow;
    Vec3 lever;
  };
  for (const Draw& d : {Draw{7010, -0.46, 0.0147, 0.005, Vec3(0.394, -0.87, 0.462)},
                        Draw{7022, 0.384, 0.0072, 0.0027, Vec3(0.033, -0.59, 0.904)},
                        Draw{7034, -0.496, 0.0132, 0.0042, Vec3(-0.414, -0.519, 0.173)}}) {
    sim::SimOptions o;
    o.scenario = sim::Scenario::long_turn;
    o.duration_s = 400;
    o.dvl_time_offset_s = d.dt;
    o.lever_arm_m = d.lever;
    o.dvl_noise_std = d.noise;
    o.dvl_slow_std = d.slow;
    o.seed = d.seed;
    const auto terms = pipeline::estimate_install({sim::simulate(o)});
    INFO("seed " << d.seed << ": dt " << terms.dt_s << " +- " << terms.dt_sigma_s << " (truth "
                 << d.dt << ")");
    CHECK(std::abs(terms.dt_s - d.dt) < 3 * terms.dt_sigma_s);
    for (int i = 0; i < 3; ++i)
      CHECK(std::abs(terms.lever_arm_m[i] - d.lever[i]) < 3 * terms.lever_arm_sigma_m[i]);
  }
}

TEST_CASE("a straight line is refused with the observability message", "[install]") {
  sim::SimOptions o;
  o.scenario = sim::Scenario::straight;
  o.lever_arm_m = Vec3(-1.9, 0, 0);
  o.dvl_time_offset_s = 1.0;
  Trajectory t = sim::simulate(o);
  t.source = "straight.csv";
  CHECK_THROWS_WITH(pipeline::estimate_install({t}), Contains("straight.csv") &&
                                                         Contains("not observable") &&
                                                         Contains("yaw rate") && Contains("turns"));
}

TEST_CASE("the installation stage undoes the terms", "[install]") {
  sim::SimOptions o = turning_log(5);
  o.dvl_noise_std = 0.0;
  const Trajectory t = sim::simulate(o);
  pipeline::InstallTerms truth;
  truth.dt_s = o.dvl_time_offset_s;
  truth.lever_arm_m = o.lever_arm_m;
  const Series3 corrected =
      pipeline::remove_lever_arm(pipeline::shift_series(t.v_b_dvl, t.rate_hz, truth.dt_s),
                                 body_rates(t), truth, pipeline::ResidualRotation::undo);
  const Series3 inner = corrected.middleRows(5, t.size() - 10);  // away from the clamped ends
  const double before = eval::vrmse(t.v_b_gt, t.v_b_dvl);
  const double after = eval::vrmse(t.v_b_gt.middleRows(5, t.size() - 10), inner);
  INFO("VRMSE before " << before << ", after " << after);
  CHECK(after < 0.1 * before);
}

TEST_CASE("body rates from attitude differencing match the simulator's rates", "[install]") {
  sim::SimOptions o = turning_log(7);
  const Trajectory t = sim::simulate(o);
  const Series3 w = body_rates(t);
  const sim::VehicleModel model(o);
  double worst = 0;
  for (std::size_t i = 1; i + 1 < t.size(); ++i)
    worst = std::max(worst, (w.row(i).transpose() - model.at(t.time_s[i]).omega_b_rps).norm());
  CHECK(worst < 2e-3);  // central difference over 2 s of a smooth manoeuvre [rad/s]
}

TEST_CASE("install.json round trip and bad files", "[install][io]") {
  test::TempDir dir;
  pipeline::InstallTerms t;  // every field set, to values a lost field would not give back
  t.dt_s = 1.25;
  t.lever_arm_m = Vec3(-1.9, 0.05, 0.2);
  t.rotation_deg = Vec3(0.1, -0.2, 0.3);
  t.dt_sigma_s = 0.0061;
  t.lever_arm_sigma_m = Vec3(0.009, 0.011, 0.044);
  t.rotation_sigma_deg = Vec3(0.5, 0.02, 0.03);
  t.residual_rms_mps = 0.025;
  t.raw_rms_mps = 0.1996;
  t.yaw_rate_rms_dps = 4.2;
  t.trajectories = {1, 3};
  const auto file = dir.path / "install.json";
  std::ofstream(file) << t.to_json().dump(2);
  const auto back = pipeline::load_install(file);
  CHECK(back.dt_s == t.dt_s);
  CHECK(back.lever_arm_m == t.lever_arm_m);
  CHECK(back.rotation_deg == t.rotation_deg);
  CHECK(back.dt_sigma_s == t.dt_sigma_s);
  CHECK(back.lever_arm_sigma_m == t.lever_arm_sigma_m);
  CHECK(back.rotation_sigma_deg == t.rotation_sigma_deg);
  CHECK(back.residual_rms_mps == t.residual_rms_mps);
  CHECK(back.raw_rms_mps == t.raw_rms_mps);
  CHECK(back.yaw_rate_rms_dps == t.yaw_rate_rms_dps);
  CHECK(back.trajectories == t.trajectories);
  CHECK(back.to_json() == t.to_json());  // and nothing else is written that load() drops
  std::ofstream(dir.path / "neg.json")
      << "{\"dt_s\": 1.0, \"lever_arm_m\": [1, 2, 3], \"rotation_deg\": [0, 0, 0], "
         "\"dt_sigma_s\": -1}";
  CHECK_THROWS_WITH(pipeline::load_install(dir.path / "neg.json"),
                    Contains("neg.json") && Contains(">= 0"));
  std::ofstream(dir.path / "bad.json") << "{\"dt_s\": 1.0, \"lever_arm_m\": [1, 2]}";
  CHECK_THROWS_WITH(pipeline::load_install(dir.path / "bad.json"),
                    Contains("bad.json") && Contains("lever_arm_m"));
  CHECK_THROWS_WITH(pipeline::load_install(dir.path / "none.json"), Contains("none.json"));
}

TEST_CASE("A-KIT trajectory 1: the installation terms of PROTOCOL section 5", "[install][akit]") {
  DVLINIT_REQUIRE_AKIT();
  const auto terms = pipeline::estimate_install({logs::read_akit(test::akit_dir(), 1)});
  // About 1.4 s and 1.9 m along x (the DVL behind the INS), per PROTOCOL section 5.
  CHECK(terms.dt_s == Approx(1.4).margin(0.15));
  CHECK(terms.lever_arm_m[0] == Approx(-1.9).margin(0.15));
  CHECK(terms.residual_rms_mps < 0.25 * terms.raw_rms_mps);
}

TEST_CASE("the noise model injects known installation terms that the calibration recovers",
          "[install][noise]") {
  // A log without installation terms, given dt and l_b by install_dvl_from_gt,
  // then noised with ETC1 (recorded-DVL base) and inverted with the truth.
  sim::SimOptions o = turning_log(4);
  o.lever_arm_m = Vec3::Zero();
  o.dvl_time_offset_s = 0.0;
  o.dvl_noise_std = 0.0;
  Trajectory t = sim::simulate(o);
  pipeline::InstallTerms injected;
  injected.dt_s = 0.8;
  injected.lever_arm_m = Vec3(-1.5, 0.2, 0.4);
  t.v_b_dvl = pipeline::install_dvl_from_gt(t, injected);

  // The same model as the simulator's: a log simulated with these terms agrees.
  sim::SimOptions with = o;
  with.dvl_time_offset_s = injected.dt_s;
  with.lever_arm_m = injected.lever_arm_m;
  const Trajectory simulated = sim::simulate(with);
  const std::size_t margin = 5;  // the ends are clamped differently
  const auto n = static_cast<Eigen::Index>(t.size() - 2 * margin);
  CHECK(eval::vrmse(simulated.v_b_dvl.middleRows(margin, n), t.v_b_dvl.middleRows(margin, n)) <
        0.02);

  const auto etcs =
      noise::load_etc_table(std::string(DVLINIT_SOURCE_DIR) + "/configs/etc_paper.toml");
  const noise::NoisedInputs noised = noise::apply_etc(t, etcs.front(), 17);
  Trajectory recovered = t;
  recovered.v_b_dvl = noise::invert_etc(noised.v_d_meas, etcs.front());
  const auto terms = pipeline::estimate_install({recovered});
  INFO("dt " << terms.dt_s << " +- " << terms.dt_sigma_s << ", l "
             << terms.lever_arm_m.transpose());
  CHECK(std::abs(terms.dt_s - injected.dt_s) < 0.05);
  for (int i = 0; i < 3; ++i)
    CHECK(std::abs(terms.lever_arm_m[i] - injected.lever_arm_m[i]) < 0.05);
}

namespace {

/// --install auto on a simulated log whose DVL is already in the body frame (identity correction):
/// the recorded DVL against the GT, with the simulator's body rates.
pipeline::AutoInstall auto_on(const Trajectory& t, const pipeline::InstallPrior& prior,
                              const pipeline::AutoInstallOptions& opt = {}) {
  const Series3 w = body_rates(t);
  return pipeline::estimate_install_auto(t.v_b_dvl, t.v_b_gt, &w, t.rate_hz, t.time_s.front(),
                                         prior, opt, t.source);
}

pipeline::InstallPrior none_prior() {
  pipeline::InstallPrior p;
  p.stated = true;
  p.dt_sd_s = 1.5;
  p.lever_arm_sd_m = Vec3::Constant(1.0);
  return p;
}

}  // namespace

TEST_CASE("--install auto: a turning log determines its terms and they are applied",
          "[install][auto]") {
  const sim::SimOptions o = turning_log(4);
  const auto a = auto_on(sim::simulate(o), none_prior());
  INFO(a.to_json().dump(1));
  REQUIRE(a.dt_source.size() == 1);  // no jump found in a log without one
  CHECK(a.dt_source[0] == "log");
  CHECK(a.dt_ratio[0] < 0.5);
  CHECK(std::abs(a.applied.dt_s - o.dvl_time_offset_s) < 3 * a.applied.dt_sigma_s + 1e-3);
  for (int i = 0; i < 3; ++i) {
    CHECK(a.lever_source[i] == "log");
    CHECK(std::abs(a.applied.lever_arm_m[i] - o.lever_arm_m[i]) <
          3 * a.applied.lever_arm_sigma_m[i]);
  }
  CHECK(a.applied.rotation_deg.isZero());  // the method's alignment holds the rotation
  CHECK(a.rms_after_mps < 0.5 * a.rms_before_mps);
}

TEST_CASE("--install auto: a jump of the time offset is found and each segment has its own",
          "[install][auto]") {
  sim::SimOptions o = turning_log(5);
  o.duration_s = 1200;
  o.dvl_time_offset_s = 0.3;
  o.dvl_time_offset_jump_s = 0.9;  // 1.2 s from 700 s on
  o.dvl_time_offset_jump_at_s = 700;
  const auto a = auto_on(sim::simulate(o), none_prior());
  INFO(a.to_json().dump(1));
  REQUIRE(a.applied.jumps.size() == 1);
  CHECK(std::abs(a.applied.jumps[0].at_s - 700) <= 5);
  CHECK(std::abs(a.applied.dt_s - 0.3) < 3 * a.applied.dt_sigma_s + 1e-3);
  CHECK(std::abs(a.applied.jumps[0].dt_s - 1.2) < 3 * a.applied.jumps[0].dt_sigma_s + 1e-3);
  CHECK(a.applied.dt_at(699) == a.applied.dt_s);
  CHECK(a.applied.dt_at(701) == a.applied.jumps[0].dt_s);
  // Without the segmentation the one offset lies between the two and the fit is worse.
  pipeline::AutoInstallOptions one;
  one.jumps = false;
  const auto b = auto_on(sim::simulate(o), none_prior(), one);
  CHECK(b.applied.jumps.empty());
  CHECK(a.rms_after_mps < b.rms_after_mps);
}

namespace {

/// A log that goes straight on at 1 m/s with a surge of `surge` m/s (period 40 s), no rotation,
/// the DVL with white noise of `noise` m/s and no installation terms (400 s at 1 Hz).
struct StraightLog {
  Series3 v_ref, v_hat, omega;
  StraightLog(double surge, double noise, std::uint64_t seed) {
    const int n = 400;
    v_ref = Series3::Zero(n, 3);
    omega = Series3::Zero(n, 3);
    for (int i = 0; i < n; ++i) v_ref(i, 0) = 1.0 + surge * std::sin(2 * kPi * i / 40.0);
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0.0, noise);
    v_hat = v_ref;
    for (int i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) v_hat(i, c) += g(rng);
  }
  pipeline::AutoInstall run(const pipeline::InstallPrior& p) const {
    return pipeline::estimate_install_auto(v_hat, v_ref, &omega, 1.0, 0.0, p, {}, "straight");
  }
};

}  // namespace

TEST_CASE("--install auto: a straight run determines nothing and falls back to the prior",
          "[install][auto]") {
  const StraightLog s(0.0, 0.01, 1);  // constant velocity, no rotation: nothing to see
  const auto a = s.run(none_prior());
  INFO(a.to_json().dump(1));
  CHECK(a.dt_source[0] == "none");
  for (int i = 0; i < 3; ++i) CHECK(a.lever_source[i] == "none");
  CHECK(a.applied.dt_s == 0.0);
  CHECK(a.applied.dt_sigma_s == 1.5);  // the prior's
  CHECK(a.applied.lever_arm_m.isZero());
  CHECK(a.applied.lever_arm_sigma_m.isApprox(Vec3::Constant(1.0)));
  CHECK(a.rms_after_mps == a.rms_before_mps);
}

TEST_CASE("--install auto: where the log and the prior disagree, neither is applied",
          "[install][auto]") {
  // A tight prior (0.05 m) wrong by 1.5 m against a log that determines the lever arm well.
  sim::SimOptions o = turning_log(7);
  o.lever_arm_m = Vec3::Zero();
  pipeline::InstallPrior p = none_prior();
  p.lever_arm_m = Vec3(1.5, 0, 0);
  p.lever_arm_sd_m = Vec3::Constant(0.05);
  const auto a = auto_on(sim::simulate(o), p);
  INFO(a.to_json().dump(1));
  CHECK(a.lever_source[0] == "conflict");
  CHECK(a.applied.lever_arm_m[0] == 0.0);
  CHECK(a.dt_source[0] == "log");  // the other terms are unaffected
}

TEST_CASE("--install auto: a prior value that makes the log's fit worse is not applied",
          "[install][auto]") {
  // A weak surge: the log's offset sigma (about 0.1 s) is too wide to determine it against a
  // prior of 0.15 +- 0.05 s, which it does not contradict either; so the prior's value is the
  // fallback. The truth is 0: it is applied only where it lowers the log's residual.
  const StraightLog s(0.05, 0.011, 3);
  pipeline::InstallPrior p = none_prior();
  p.dt_s = 0.15;
  p.dt_sd_s = 0.05;
  const auto a = s.run(p);
  INFO(a.to_json().dump(1));
  CHECK(a.dt_ratio[0] > 0.5);  // not determined
  CHECK(a.dt_source[0] == "refused");
  CHECK(a.applied.dt_s == 0.0);
  CHECK(a.rms_after_mps == a.rms_before_mps);
}

TEST_CASE("--install auto: a profile without an installation prior is refused", "[install][auto]") {
  const Trajectory t = sim::simulate(turning_log(8));
  CHECK_THROWS_WITH(auto_on(t, pipeline::InstallPrior{}), Contains("[installation]"));
}
