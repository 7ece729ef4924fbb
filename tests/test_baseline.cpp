// Baseline (SVD + scalar scale), metrics (VRMSE, oracle, hindsight) and the
// benchmark procedure, on trajectories with known truth.
#include <catch2/catch.hpp>
#include <random>

#include "dvlinit/eval/benchmark.hpp"
#include "dvlinit/eval/metrics.hpp"
#include "dvlinit/eval/report.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/pipeline/baseline.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using Catch::Matchers::Contains;

namespace {

/// A trajectory whose body velocity turns in all three axes (excites the rotation).
Trajectory exciting_trajectory(int n, int id = 1) {
  Trajectory t;
  t.id = id;
  t.source = "synthetic";
  t.rate_hz = 1.0;
  t.time_s.resize(n);
  t.pos_llh = Series3::Zero(n, 3);
  t.v_n_gt.resize(n, 3);
  t.rpy_rad = Series3::Zero(n, 3);
  for (int i = 0; i < n; ++i) {
    t.time_s[i] = i;
    t.v_n_gt.row(i) << 2.0 * std::cos(0.11 * i), 1.5 * std::sin(0.07 * i) + 0.3,
        0.4 * std::sin(0.23 * i);
    t.rpy_rad.row(i) << 0.02 * std::sin(0.3 * i), 0.03 * std::cos(0.2 * i), 0.05 * i;
  }
  t.update_body_velocity();
  t.v_b_dvl = t.v_b_gt;
  return t;
}

/// A straight run: constant forward body velocity, constant attitude.
Trajectory straight_trajectory(int n, int id = 2) {
  Trajectory t = exciting_trajectory(n, id);
  for (int i = 0; i < n; ++i) {
    t.v_n_gt.row(i) << 2.0, 0.0, 0.0;
    t.rpy_rad.row(i) << 0.0, 0.0, 0.0;
  }
  t.update_body_velocity();
  t.v_b_dvl = t.v_b_gt;
  return t;
}

noise::Etc test_etc(double dvl_std, double gnss_std) {
  noise::Etc e;
  e.name = "T";
  e.euler_deg = Vec3(-3.0, 4.5, 170.0);
  e.scale_pct = Vec3(0.5, 0.5, 0.5);  // equal per axis: the scalar model is exact
  e.bias_beam.setZero();
  e.dvl_std = dvl_std;
  e.gnss_std = gnss_std;
  return e;
}

}  // namespace

TEST_CASE("SVD alignment recovers the rotation exactly without noise", "[svd]") {
  const Trajectory t = exciting_trajectory(60);
  const noise::Etc etc = test_etc(0, 0);
  const auto in = noise::apply_etc(t, etc, 1, noise::BaseVelocity::gt);
  const Mat3 T = pipeline::align_svd(in.v_b_ref, in.v_d_meas);
  CHECK(is_rotation(T, 1e-12));
  CHECK(geodesic_angle_deg(T, etc.T_d_to_b()) < 1e-6);
  const auto corr =
      pipeline::baseline_correction(in.v_b_ref, in.v_d_meas, pipeline::SensorProfile{});
  // With equal scale on all axes and no bias the scalar model is exact.
  CHECK(corr.k[0] == Approx(-0.005 / 1.005).margin(1e-12));
  CHECK(eval::vrmse(t.v_b_gt, corr.apply(in.v_d_meas)) < 1e-12);
  CHECK(pipeline::observability(in.v_b_ref, in.v_d_meas).rotation_observable);
}

TEST_CASE("SVD alignment error is bounded with noise", "[svd]") {
  const Trajectory t = exciting_trajectory(200);
  const noise::Etc etc = test_etc(0.005, 0.005);
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const auto in = noise::apply_etc(t, etc, seed, noise::BaseVelocity::gt);
    const Mat3 T = pipeline::align_svd(in.v_b_ref, in.v_d_meas);
    // Noise 0.005 m/s on ~2 m/s over 200 samples: ~0.01 deg; 0.1 deg is a loose bound.
    CHECK(geodesic_angle_deg(T, etc.T_d_to_b()) < 0.1);
  }
}

TEST_CASE("the reflection guard keeps det = +1", "[svd]") {
  // A DVL that is a mirror image of the reference: the unconstrained solution is a reflection.
  Series3 ref(3, 3), dvl(3, 3);
  ref << 1, 0, 0, 0, 1, 0, 0, 0, 1;
  dvl << 1, 0, 0, 0, 1, 0, 0, 0, -1;
  const Mat3 T = pipeline::align_svd(ref, dvl);
  CHECK(T.determinant() == Approx(1.0).margin(1e-12));
}

TEST_CASE("the seed's baseline (no guard) applies the reflection, with no rotation or sigma",
          "[svd]") {
  Series3 ref(3, 3), dvl(3, 3);
  ref << 1, 0, 0, 0, 1, 0, 0, 0, 1;
  dvl << 1, 0, 0, 0, 1, 0, 0, 0, -1;
  const pipeline::Correction c = pipeline::seed_baseline_correction(ref, dvl);
  CHECK(c.A.determinant() < 0);
  CHECK_FALSE(c.T_d_to_b.has_value());
  CHECK_FALSE(c.has_covariance);
  CHECK((c.apply(dvl) - ref).norm() < 1e-12);  // the mirror is undone exactly
  // Where the SVD is a rotation, the row is the baseline's map.
  const Series3 same = ref;
  const pipeline::Correction r = pipeline::seed_baseline_correction(ref, same);
  REQUIRE(r.T_d_to_b.has_value());
  CHECK(r.T_d_to_b->isApprox(Mat3::Identity(), 1e-12));
}

TEST_CASE("a straight line warns that the rotation about the velocity is not observable", "[svd]") {
  const Trajectory t = straight_trajectory(25);
  const auto in = noise::apply_etc(t, test_etc(0.0001, 0.0001), 3, noise::BaseVelocity::gt);
  const auto obs = pipeline::observability(in.v_b_ref, in.v_d_meas);
  CHECK_FALSE(obs.rotation_observable);
  CHECK(obs.ratio_21 < 1e-2);
  CHECK_THAT(obs.message, Contains("does not excite the rotation about the velocity"));
}

TEST_CASE("VRMSE of a known error", "[metrics]") {
  Series3 a = Series3::Zero(4, 3), b = Series3::Zero(4, 3);
  b.col(0).setConstant(0.3);
  b.col(1).setConstant(0.4);
  CHECK(eval::vrmse(a, b) == Approx(0.5).epsilon(1e-14));
  CHECK_THROWS(eval::vrmse(a, Series3::Zero(3, 3)));
}

TEST_CASE("oracle is the exact inverse without noise; hindsight recovers the terms", "[metrics]") {
  const Trajectory t = exciting_trajectory(300);
  noise::Etc etc = test_etc(0, 0);
  etc.scale_pct = Vec3(0.5, -0.3, 0.9);
  etc.bias_beam << 0.0005, -0.0002, 0.0001, 0.0007;
  const auto in = noise::apply_etc(t, etc, 1, noise::BaseVelocity::gt);
  CHECK(eval::vrmse(t.v_b_gt, eval::oracle_correction(etc).apply(in.v_d_meas)) < 1e-12);
  // Per-axis scale in the DVL frame is not exactly a per-axis scale in the body
  // frame (the rotation mixes axes): the fit is close but not exact.
  const auto h = eval::hindsight_correction(t.v_b_gt, in.v_d_meas);
  CHECK(eval::vrmse(t.v_b_gt, h.apply(in.v_d_meas)) < 4e-3);
  CHECK(geodesic_angle_deg(*h.T_d_to_b, etc.T_d_to_b()) < 0.2);
  // With equal scales and a body-frame bias the truth is inside the model: exact.
  noise::Etc inside = test_etc(0, 0);
  const auto in2 = noise::apply_etc(t, inside, 1, noise::BaseVelocity::gt);
  Series3 biased = in2.v_d_meas;
  biased.rowwise() += (inside.T_d_to_b().transpose() * Vec3(0.01, -0.02, 0.005)).transpose();
  const auto h2 = eval::hindsight_correction(t.v_b_gt, biased);
  const auto o2 = eval::oracle_correction(inside);
  CHECK(geodesic_angle_deg(*h2.T_d_to_b, inside.T_d_to_b()) < 1e-6);
  CHECK((h2.k - Vec3::Constant(1.0 / 1.005 - 1.0)).cwiseAbs().maxCoeff() < 1e-9);
  CHECK((h2.apply(biased) - o2.apply(in2.v_d_meas)).cwiseAbs().maxCoeff() < 1e-9);
}

TEST_CASE("euler errors are wrapped", "[metrics]") {
  const Vec3 e = eval::euler_error_deg(Vec3(179, 0, -179), Vec3(-179, 0, 179));
  CHECK(e[0] == Approx(-2));
  CHECK(e[2] == Approx(2));
}

TEST_CASE("benchmark procedure on synthetic data gives the expected ordering", "[benchmark]") {
  std::map<int, Trajectory> trajs{{1, exciting_trajectory(80, 1)},
                                  {2, exciting_trajectory(120, 2)},
                                  {3, straight_trajectory(100, 3)}};
  noise::Etc etc = test_etc(0.002, 0.005);
  etc.scale_pct = Vec3(0.5, 0.1, 0.2);
  etc.bias_beam << 0.0005, 0.0002, 0.0001, 0.0005;
  eval::BenchmarkOptions opt;
  opt.calib_id = 1;
  opt.eval_ids = {2, 3};
  opt.repeats = 3;
  opt.base = noise::BaseVelocity::gt;
  eval::Benchmark bench;
  const auto r1 = bench.run(opt, {etc}, trajs);
  const auto r2 = bench.run(opt, {etc}, trajs);
  const auto& m = r1.etcs.at(0).methods;
  REQUIRE(m.at("baseline").vrmse.size() == 3);
  CHECK(m.at("baseline").vrmse == r2.etcs.at(0).methods.at("baseline").vrmse);  // reproducible
  CHECK(m.at("baseline").vrmse[0] != m.at("baseline").vrmse[1]);                // repeats differ
  // The oracle removes everything but the beam noise: 0.002 m/s per beam gives
  // about 2.97 x 0.002 = 0.006 m/s in the DVL frame (pinv(H) of the Janus geometry).
  CHECK(eval::mean_std(m.at("oracle").vrmse).first < 0.008);
  CHECK(eval::mean_std(m.at("oracle").vrmse).first > 0.004);
  CHECK(eval::mean_std(m.at("hindsight").vrmse).first <=
        eval::mean_std(m.at("oracle").vrmse).first + 1e-4);
  const auto j = eval::report_json(r1);
  CHECK(j["protocol"] == "dvlinit-akit-v1");
  CHECK(j["etcs"][0]["methods"]["baseline"].contains("align_err_deg"));
  CHECK(j["etcs"][0]["methods"]["baseline"]["per_trajectory"].contains("3"));
  CHECK(j["average"]["oracle"]["vrmse_mean"].get<double>() ==
        Approx(eval::mean_std(m.at("oracle").vrmse).first));
  CHECK_THAT(eval::report_markdown(r1), Contains("| average |"));
}

TEST_CASE("benchmark rejects bad options with a clear message", "[benchmark]") {
  std::map<int, Trajectory> trajs{{1, exciting_trajectory(20, 1)}, {2, exciting_trajectory(30, 2)}};
  eval::BenchmarkOptions opt;
  opt.calib_id = 1;
  opt.eval_ids = {2};
  eval::Benchmark bench;
  const auto etc = test_etc(0.001, 0.001);
  opt.methods = {"baseline", "nope"};
  CHECK_THROWS_WITH(bench.run(opt, {etc}, trajs), Contains("unknown method 'nope'"));
  opt.methods = {"baseline"};
  opt.window_s = 25;  // 25 samples > 20
  CHECK_THROWS_WITH(bench.run(opt, {etc}, trajs), Contains("the trajectory has 20"));
  opt.window_s = 10;
  opt.eval_ids = {2, 5};
  CHECK_THROWS_WITH(bench.run(opt, {etc}, trajs), Contains("trajectory 5"));
}

TEST_CASE("public split on A-KIT: the baseline is far from the oracle on a straight window",
          "[benchmark][akit]") {
  DVLINIT_REQUIRE_AKIT();
  std::map<int, Trajectory> trajs;
  for (int id : {7, 2, 8, 9, 10}) trajs[id] = logs::read_akit(test::akit_dir(), id);
  const auto etcs =
      noise::load_etc_table(std::string(DVLINIT_SOURCE_DIR) + "/configs/etc_paper.toml");
  eval::BenchmarkOptions opt;
  opt.repeats = 2;
  const auto r = eval::Benchmark().run(opt, etcs, trajs);
  for (const auto& e : r.etcs) {
    const double oracle = eval::mean_std(e.methods.at("oracle").vrmse).first;
    // Known floor of the data (PROTOCOL section 5): 0.11-0.24 m/s on turning trajectories.
    CHECK(oracle > 0.05);
    CHECK(oracle < 0.3);
    // Trajectory 7's first 25 s are nearly straight: the SVD roll is unreliable.
    CHECK_FALSE(e.calib_observability.rotation_observable);
    CHECK(eval::mean_std(e.methods.at("baseline").vrmse).first > oracle);
  }
}

TEST_CASE("a row with reflections in some repeats is reported (seed_baseline, A-KIT 4)",
          "[benchmark][akit]") {
  // Trajectory 4's first 25 s give the unguarded SVD a reflection in most repeats, not all: the
  // report once read past the end of the shorter list of angles (a crash).
  DVLINIT_REQUIRE_AKIT();
  std::map<int, Trajectory> trajs;
  for (int id : {4, 2}) trajs[id] = logs::read_akit(test::akit_dir(), id);
  const auto etcs =
      noise::load_etc_table(std::string(DVLINIT_SOURCE_DIR) + "/configs/etc_paper.toml");
  eval::BenchmarkOptions opt;
  opt.calib_id = 4;
  opt.eval_ids = {2};
  opt.methods = {"baseline", "seed_baseline"};
  const auto r = eval::Benchmark().run(opt, etcs, trajs);
  int reflections = 0;
  for (const auto& e : r.etcs)
    for (const auto& c : e.methods.at("seed_baseline").corrections)
      reflections += c.A.determinant() < 0;
  CHECK(reflections > 0);
  CHECK(reflections < 25);
  const auto j = eval::report_json(r);
  CHECK(j["average"]["seed_baseline"]["vrmse_mean"].get<double>() > 0);
  CHECK(j["average"]["seed_baseline"]["align_err_deg"].is_number());  // over the rotations
}
