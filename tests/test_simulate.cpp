// Simulate-then-recover tests of the trajectory simulator: known lever arm and
// time offset put in, recovered from the written A-KIT files.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/simulate.hpp"
#include "dvlinit/core/so3.hpp"
#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/akit.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using Catch::Matchers::Contains;

namespace {

sim::SimOptions clean(sim::Scenario s) {
  sim::SimOptions o;
  o.scenario = s;
  o.dvl_noise_std = 0.0;
  o.lever_arm_m.setZero();
  o.dvl_time_offset_s = 0.0;
  return o;
}

double max_abs_diff(const Series3& a, const Series3& b) { return (a - b).cwiseAbs().maxCoeff(); }

bool same_bits(const Series3& a, const Series3& b) {
  return a.rows() == b.rows() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

// Body rate from the recorded attitude by a central difference of the rotation.
Vec3 omega_from_attitude(const Trajectory& t, Eigen::Index i) {
  const Mat3 C0 = euler_to_matrix(t.rpy_rad.row(i - 1).transpose());
  const Mat3 C1 = euler_to_matrix(t.rpy_rad.row(i + 1).transpose());
  return log_so3(C0.transpose() * C1) / (t.time_s[i + 1] - t.time_s[i - 1]);
}

}  // namespace

TEST_CASE("every scenario has the expected length and rate and round-trips through A-KIT files",
          "[sim]") {
  test::TempDir dir;
  int id = 1;
  for (sim::Scenario s : sim::all_scenarios()) {
    CAPTURE(sim::scenario_name(s));
    sim::SimOptions o;
    o.scenario = s;
    o.id = id++;
    o.rate_hz = 2.0;
    o.duration_s = 300.0;
    o.dvl_noise_std = 0.01;
    o.lever_arm_m = Vec3(1.9, 0.0, 0.3);
    o.dvl_time_offset_s = 1.4;
    const Trajectory t = sim::simulate(o);
    REQUIRE(t.size() == 600);
    REQUIRE(sim::sample_count(o) == 600);
    CHECK(t.time_s.front() == 0.0);
    CHECK(t.time_s[599] == Approx(599 / 2.0));
    CHECK(t.rate_hz == 2.0);
    CHECK(t.v_b_gt.allFinite());
    CHECK(t.v_b_dvl.allFinite());
    // Yaw and roll wrapped to (-pi, pi].
    CHECK(t.rpy_rad.col(2).maxCoeff() <= kPi);
    CHECK(t.rpy_rad.col(2).minCoeff() > -kPi);
    // Altitude = -depth, starting near the A-KIT site.
    CHECK(t.pos_llh(0, 0) == Approx(0.609));
    CHECK(t.pos_llh(0, 1) == Approx(0.5733));
    CHECK(t.pos_llh(0, 2) == Approx(-20.0));
    // Speed through the water ~ 2 m/s.
    for (Eigen::Index i = 0; i < t.v_b_gt.rows(); ++i)
      CHECK(t.v_b_gt.row(i).norm() == Approx(2.0).epsilon(0.05));

    logs::write_akit(dir.path, t);
    const Trajectory r = logs::read_akit(dir.path, o.id);
    REQUIRE(r.size() == t.size());
    CHECK(r.rate_hz == Approx(2.0).epsilon(1e-12));
    for (std::size_t i = 0; i < t.size(); ++i) REQUIRE(r.time_s[i] == t.time_s[i]);
    CHECK(max_abs_diff(r.pos_llh, t.pos_llh) <= 1e-12);
    CHECK(max_abs_diff(r.v_n_gt, t.v_n_gt) <= 1e-12);
    CHECK(max_abs_diff(r.rpy_rad, t.rpy_rad) <= 1e-12);
    CHECK(max_abs_diff(r.v_b_gt, t.v_b_gt) <= 1e-12);
    CHECK(max_abs_diff(r.v_b_dvl, t.v_b_dvl) <= 1e-12);
  }
}

TEST_CASE("scenarios turn as described", "[sim]") {
  auto heading_change_deg = [](const Trajectory& t, Eigen::Index a, Eigen::Index b) {
    return wrap_deg((t.rpy_rad(b, 2) - t.rpy_rad(a, 2)) * kRadToDeg);
  };
  auto o = clean(sim::Scenario::lawnmower);
  o.attitude_osc_deg = 0.0;
  o.leg_s = 60.0;
  o.turn_rate_dps = 3.0;
  o.turn_ramp_s = 5.0;
  // Cycle = 60 + 60 + 5 s: legs at [0, 60], [125, 185], [250, 310].
  const Trajectory lm = sim::simulate(o);
  CHECK(std::abs(heading_change_deg(lm, 0, 60)) < 1e-9);
  CHECK(std::abs(std::abs(heading_change_deg(lm, 0, 125)) - 180.0) < 1e-9);
  CHECK(std::abs(heading_change_deg(lm, 0, 250)) < 1e-9);  // alternating directions

  o.scenario = sim::Scenario::square;
  // Cycle = 60 + 30 + 5 s.
  const Trajectory sq = sim::simulate(o);
  CHECK(heading_change_deg(sq, 0, 95) == Approx(90.0).margin(1e-9));
  CHECK(heading_change_deg(sq, 0, 190) == Approx(180.0).margin(1e-9));

  o.scenario = sim::Scenario::long_turn;
  const Trajectory lt = sim::simulate(o);
  CHECK(heading_change_deg(lt, 100, 110) == Approx(30.0).margin(1e-9));

  o.scenario = sim::Scenario::dive_and_turn;
  o.depth_rate_mps = 0.2;
  o.duration_s = 400.0;
  o.current_mps = 0.0;
  const Trajectory dv = sim::simulate(o);
  // Descends 0.2 m/s during the first half, then holds depth and heading.
  CHECK(dv.v_n_gt(100, 2) == Approx(0.2).margin(1e-9));
  CHECK(dv.pos_llh(150, 2) - dv.pos_llh(50, 2) == Approx(-20.0).margin(1e-3));
  CHECK(std::abs(dv.v_n_gt(300, 2)) < 1e-9);
  CHECK(std::abs(heading_change_deg(dv, 300, 390)) < 1e-9);
  CHECK(dv.rpy_rad(100, 1) < 0.0);  // nose down while descending
}

TEST_CASE("the analytic body rate equals the rotation's central difference", "[sim]") {
  for (sim::Scenario s : sim::all_scenarios()) {
    CAPTURE(sim::scenario_name(s));
    auto o = clean(s);
    o.attitude_osc_deg = 2.0;
    o.osc_period_s = 13.0;
    const sim::VehicleModel model(o);
    const double h = 1e-4;
    for (double t = -3.0; t < 400.0; t += 7.3) {
      const Mat3 C0 = model.at(t - h).C_b_to_n, C1 = model.at(t + h).C_b_to_n;
      const Vec3 fd = log_so3(C0.transpose() * C1) / (2 * h);
      CHECK((fd - model.at(t).omega_b_rps).norm() < 1e-8);
    }
  }
}

TEST_CASE(
    "straight run: no yaw rate, and the DVL is the GT body velocity without installation terms",
    "[sim]") {
  auto o = clean(sim::Scenario::straight);
  const Trajectory t = sim::simulate(o);
  REQUIRE(t.size() == 400);
  double max_yaw_rate = 0.0;
  for (Eigen::Index i = 1; i + 1 < static_cast<Eigen::Index>(t.size()); ++i) {
    const double yaw_rate = wrap_rad(t.rpy_rad(i + 1, 2) - t.rpy_rad(i - 1, 2)) / 2.0;
    max_yaw_rate = std::max(max_yaw_rate, std::abs(yaw_rate));
  }
  // Only the attitude oscillation: 0.5 deg * 2 pi / 17 s = 0.18 deg/s at most.
  CHECK(max_yaw_rate < 0.19 * kDegToRad);
  o.attitude_osc_deg = 0.0;
  const Trajectory flat = sim::simulate(o);
  CHECK((flat.rpy_rad.col(2).array() - flat.rpy_rad(0, 2)).abs().maxCoeff() < 1e-12);
  // v_b_gt is recomputed from v_n and rpy, so equality holds to rounding only.
  CHECK(max_abs_diff(t.v_b_dvl, t.v_b_gt) < 1e-9);
  CHECK(max_abs_diff(flat.v_b_dvl, flat.v_b_gt) < 1e-9);
}

TEST_CASE("a lever arm in a long turn gives DVL - GT = omega x l", "[sim]") {
  auto o = clean(sim::Scenario::long_turn);
  o.lever_arm_m = Vec3(1.9, 0.0, 0.3);
  o.turn_rate_dps = 4.0;
  const Trajectory t = sim::simulate(o);
  const sim::VehicleModel model(o);
  double max_err_model = 0.0, max_err_fd = 0.0, mean_lateral = 0.0;
  for (Eigen::Index i = 1; i + 1 < static_cast<Eigen::Index>(t.size()); ++i) {
    const Vec3 resid = (t.v_b_dvl.row(i) - t.v_b_gt.row(i)).transpose();
    const Vec3 omega = model.at(t.time_s[i]).omega_b_rps;
    max_err_model = std::max(max_err_model, (resid - omega.cross(o.lever_arm_m)).norm());
    max_err_fd =
        std::max(max_err_fd, (resid - omega_from_attitude(t, i).cross(o.lever_arm_m)).norm());
    mean_lateral += resid[1];
  }
  mean_lateral /= static_cast<double>(t.size() - 2);
  CHECK(max_err_model < 1e-9);
  // From the 1 Hz attitude alone: the oscillation limits the central difference.
  CHECK(max_err_fd < 5e-4);
  // Lateral residual ~ yaw rate x lever arm x: 4 deg/s * 1.9 m.
  CHECK(mean_lateral == Approx(4.0 * kDegToRad * 1.9).epsilon(0.01));
}

TEST_CASE("a DVL time offset shows up as the best-matching shift", "[sim]") {
  for (double offset : {-2.0, 0.0, 1.0, 3.0}) {
    CAPTURE(offset);
    auto o = clean(sim::Scenario::lawnmower);
    o.leg_s = 20.0;
    o.turn_rate_dps = 6.0;
    o.current_mps = 0.2;
    o.dvl_time_offset_s = offset;
    const Trajectory t = sim::simulate(o);
    const auto n = static_cast<Eigen::Index>(t.size());
    int best = 99;
    double best_err = std::numeric_limits<double>::infinity();
    for (int k = -5; k <= 5; ++k) {
      // Compare DVL[i] with GT[i + k] over the common samples.
      double err = 0.0;
      for (Eigen::Index i = 5; i + 5 < n; ++i)
        err += (t.v_b_dvl.row(i) - t.v_b_gt.row(i + k)).squaredNorm();
      if (err < best_err) best_err = err, best = k;
    }
    CHECK(best == static_cast<int>(offset));
    CHECK(best_err < 1e-15);
  }
}

TEST_CASE(
    "a current fixed in the world moves the body-frame ground velocity in the turns, so that the "
    "scenarios differ in their excitation",
    "[sim]") {
  // Without it, straight, lawnmower and long_turn give the same body-frame velocities (the
  // body-fixed drift follows the vehicle); with it, a turn changes the current's body components.
  auto lateral_sd = [](sim::Scenario s, double current) {
    sim::SimOptions o = clean(s);
    o.current_mps = 0.0;
    o.attitude_osc_deg = 0.0;
    o.world_current_mps = current;
    o.world_current_dir_deg = 30.0;
    o.duration_s = 600.0;
    const Trajectory t = sim::simulate(o);
    const Eigen::VectorXd v = t.v_b_gt.col(1);
    return std::sqrt((v.array() - v.mean()).square().mean());
  };
  for (sim::Scenario s :
       {sim::Scenario::straight, sim::Scenario::lawnmower, sim::Scenario::long_turn})
    CHECK(lateral_sd(s, 0.0) < 1e-9);  // no current: no lateral excitation at all
  CHECK(lateral_sd(sim::Scenario::straight, 0.3) < 1e-9);  // a constant crab, no change
  // In turns the 0.3 m/s current sweeps through the lateral axis: sd 0.3 / sqrt(2) over full
  // circles; on a lawnmower's reciprocal legs (north and south) its lateral part is +-0.3 sin 30
  // deg = +-0.15 m/s, less in the turns between them.
  CHECK(lateral_sd(sim::Scenario::long_turn, 0.3) == Approx(0.3 / std::sqrt(2.0)).epsilon(0.1));
  CHECK(lateral_sd(sim::Scenario::lawnmower, 0.3) > 0.1);
  CHECK(lateral_sd(sim::Scenario::lawnmower, 0.3) < 0.16);
  // The GT in the world is the through-water velocity plus the current.
  sim::SimOptions o = clean(sim::Scenario::long_turn);
  o.world_current_mps = 0.3;
  o.world_current_dir_deg = 90.0;  // towards east
  const sim::VehicleModel m(o);
  const sim::VehicleState st = m.at(123.0);
  CHECK(st.current_n_mps.isApprox(Vec3(0.0, 0.3, 0.0), 1e-12));
  CHECK((st.C_b_to_n * st.v_b_mps - st.current_n_mps).norm() == Approx(o.speed_mps).epsilon(0.05));
}

TEST_CASE("the same seed gives the same bits, another seed differs", "[sim]") {
  auto o = clean(sim::Scenario::square);
  o.dvl_noise_std = 0.02;
  o.seed = 7;
  const Trajectory a = sim::simulate(o), b = sim::simulate(o);
  CHECK(same_bits(a.v_b_dvl, b.v_b_dvl));
  CHECK(same_bits(a.v_n_gt, b.v_n_gt));
  CHECK(same_bits(a.rpy_rad, b.rpy_rad));
  CHECK(same_bits(a.pos_llh, b.pos_llh));
  o.seed = 8;
  const Trajectory c = sim::simulate(o);
  CHECK(max_abs_diff(a.v_b_dvl, c.v_b_dvl) > 1e-3);
  CHECK(max_abs_diff(a.rpy_rad, c.rpy_rad) > 1e-3);
  // The noise has the requested size and does not move the path.
  o.seed = 7;
  o.dvl_noise_std = 0.0;
  const Trajectory quiet = sim::simulate(o);
  CHECK(same_bits(quiet.v_n_gt, a.v_n_gt));
  const Series3 n = a.v_b_dvl - quiet.v_b_dvl;
  const double std_est = std::sqrt(n.squaredNorm() / static_cast<double>(n.size()));
  CHECK(std_est == Approx(0.02).epsilon(0.1));
}

TEST_CASE("invalid simulator options are rejected", "[sim]") {
  auto bad = [](auto mutate, const char* field) {
    sim::SimOptions o;
    o.scenario = sim::Scenario::lawnmower;
    mutate(o);
    std::string why;
    CHECK_FALSE(o.is_valid(&why));
    CHECK_THAT(why, Contains(field));
    CHECK_THROWS_AS(sim::simulate(o), ConfigError);
  };
  sim::SimOptions ok;
  std::string why = "x";
  CHECK(ok.is_valid(&why));
  CHECK(why.empty());
  bad([](sim::SimOptions& o) { o.rate_hz = 0; }, "rate_hz");
  bad([](sim::SimOptions& o) { o.rate_hz = std::numeric_limits<double>::quiet_NaN(); }, "rate_hz");
  bad([](sim::SimOptions& o) { o.duration_s = -1; }, "duration_s");
  bad([](sim::SimOptions& o) { o.duration_s = 0.5; }, "at least 2 samples");
  bad([](sim::SimOptions& o) { o.speed_mps = 0; }, "speed_mps");
  bad([](sim::SimOptions& o) { o.turn_rate_dps = 0; }, "turn_rate_dps");
  bad([](sim::SimOptions& o) { o.leg_s = -5; }, "leg_s");
  bad([](sim::SimOptions& o) { o.depth_rate_mps = 3.0; }, "depth_rate_mps");
  bad([](sim::SimOptions& o) { o.osc_period_s = 0; }, "osc_period_s");
  bad([](sim::SimOptions& o) { o.attitude_osc_deg = -1; }, "attitude_osc_deg");
  bad([](sim::SimOptions& o) { o.current_mps = -0.1; }, "current_mps");
  bad([](sim::SimOptions& o) { o.dvl_noise_std = -0.1; }, "dvl_noise_std");
  bad([](sim::SimOptions& o) { o.lever_arm_m[1] = std::numeric_limits<double>::infinity(); },
      "lever_arm_m");
  bad([](sim::SimOptions& o) { o.id = 0; }, "id");

  CHECK(sim::parse_scenario("long_turn") == sim::Scenario::long_turn);
  for (sim::Scenario s : sim::all_scenarios())
    CHECK(sim::parse_scenario(sim::scenario_name(s)) == s);
  try {
    sim::parse_scenario("zigzag");
    FAIL("expected a ConfigError");
  } catch (const ConfigError& e) {
    CHECK_THAT(e.what(), Contains("zigzag") && Contains("straight") && Contains("lawnmower") &&
                             Contains("long_turn") && Contains("square") &&
                             Contains("dive_and_turn"));
  }
}

TEST_CASE("dvl_simulate writes the five scenarios and the truth", "[sim][cli]") {
  if (!std::filesystem::exists(test::tool("dvl_simulate")))
    DVLINIT_SKIP("dvl_simulate is not built (a build without LibTorch)");
  test::TempDir dir;
  std::string out;
  const int rc =
      test::run(test::tool("dvl_simulate") + " --out '" + dir.path.string() +
                    "' --all-scenarios --duration-s 100 --lever-arm-m 1.9,0,0.3 --seed 3",
                &out);
  INFO(out);
  REQUIRE(rc == 0);
  CHECK(logs::list_trajectories(dir.path) == std::vector<int>{1, 2, 3, 4, 5});
  for (int id = 1; id <= 5; ++id) {
    const Trajectory t = logs::read_akit(dir.path, id);
    CHECK(t.size() == 100);
    CHECK(std::filesystem::exists(logs::trajectory_dir(dir.path, id) /
                                  ("SIM_trajectory" + std::to_string(id) + ".json")));
  }
  // A bad scenario is a clean error, no crash.
  CHECK(
      test::run(test::tool("dvl_simulate") + " --out '" + dir.path.string() + "' --scenario zigzag",
                &out) == 1);
  CHECK_THAT(out, Contains("zigzag"));
  CHECK(test::run(test::tool("dvl_simulate") + " --scenario straight", &out) ==
        2);  // --out is required
}
