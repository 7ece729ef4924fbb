// The installation posterior (pipeline/install_posterior.hpp) against known truth: simulated
// recordings with a current fixed in the world, the true terms (the mounting, k, b, the DVL's time
// offset and lever arm) drawn from the simulated profile's prior, and `full` (the shipped networks
// on the posterior) judged by mean (error / sigma)^2 per term on a 25 s straight window and on a
// 200 s window with turns. Seeded; sized (100 draws) so that the sampling spread of a mean z^2
// (about 0.14) stays well inside its band, while each fault of tests/reliability/inject_faults.sh
// (the errors-in-variables correction off, the network counted twice, every sigma halved or
// doubled, the installation terms dropped) moves some term far out of it.
#include <catch2/catch.hpp>
#include <cmath>
#include <map>

#include "dvlinit/core/simulate.hpp"
#include "dvlinit/eval/benchmark.hpp"
#include "dvlinit/eval/consistency_run.hpp"
#include "dvlinit/pipeline/install_posterior.hpp"
#include "dvlinit/pipeline/neural.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"
#include "dvlinit/pipeline/plan.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using Catch::Matchers::Contains;

namespace {

/// A lawnmower in a 0.3 m/s current: a straight first leg (the 25 s window at its start), then
/// turns through the current (the 200 s window from 40 s).
Trajectory lawnmower_in_a_current() {
  sim::SimOptions o;
  o.scenario = sim::Scenario::lawnmower;
  o.duration_s = 400.0;
  o.leg_s = 70.0;
  o.world_current_mps = 0.3;
  o.world_current_dir_deg = 40.0;
  o.seed = 2026;
  o.id = 1;
  return sim::simulate(o);
}

pipeline::SensorProfile simulated_profile() {
  return pipeline::find_profile(pipeline::kSensorSimulated, "test");
}

struct Judged {
  std::map<std::string, eval::MethodConsistency> by_method;
};

/// The consistency check of full (sigma (b)) and full (a) on one window.
Judged judge(const Trajectory& traj, double start_s, double window_s, int draws) {
  const pipeline::SensorProfile profile = simulated_profile();
  const auto dir = std::filesystem::path(DVLINIT_SOURCE_DIR) / "models" / "pretrained";
  auto net = std::make_shared<pipeline::NeuralInitializer>(
      dir / "resalignnet.pt", dir / "dcnet.pt", pipeline::NeuralOptions{profile, false, true});
  std::vector<pipeline::MethodPtr> methods;
  for (auto& m : pipeline::neural_methods(net))
    if (m->name() == "full") methods.push_back(m);
  eval::ConsistencyRunOptions ro;
  ro.repeats = 1;
  ro.seed = 11;
  ro.draw_install = true;
  ro.this_log = true;
  const std::vector<eval::ConsistencyWindow> windows{
      eval::calibration_window(traj, start_s, window_s)};
  const auto check = eval::check_consistency(methods, windows, profile, profile, draws, ro);
  Judged j;
  for (const auto& m : check.stats) j.by_method[m.method] = m;
  return j;
}

/// Every term the method estimates has a mean z^2 in [lo, hi] (and |mean z| below 0.5).
void require_consistent(const eval::MethodConsistency& m, const std::string& what, double lo,
                        double hi) {
  int judged = 0;
  for (std::size_t i = 0; i < eval::kConsistencyTerms; ++i) {
    const eval::TermStats& t = m.terms[i];
    if (t.count == 0) continue;
    ++judged;
    const double mean_z2 = t.mean_z2, mean_z = t.mean_z;
    INFO(what << ", " << m.method << ", " << eval::consistency_term_names()[i] << ": mean z^2 "
              << mean_z2 << ", mean z " << mean_z << " over " << t.count << " draws");
    CHECK(mean_z2 >= lo);
    CHECK(mean_z2 <= hi);
    CHECK(std::abs(mean_z) <= 0.5);
  }
  CHECK(judged == eval::kConsistencyTerms);  // all 13: the installation is modelled and judged
}

}  // namespace

TEST_CASE("full's sigmas are right on 25 s straight and 200 s turning in a current",
          "[install_posterior][consistency]") {
  const Trajectory traj = lawnmower_in_a_current();
  const Judged straight = judge(traj, 0.0, 25.0, 100);
  const Judged turning = judge(traj, 40.0, 200.0, 100);
  for (const char* name : {"full", "full (a)"}) {
    require_consistent(straight.by_method.at(name), "25 s straight", 0.55, 1.6);
    require_consistent(turning.by_method.at(name), "200 s with turns", 0.55, 1.6);
  }
}

TEST_CASE("the installation posterior recovers dt and the lever arm where the log turns",
          "[install_posterior]") {
  // Clean data with a known installation: the posterior finds it within a few sigma, and its
  // sigmas are well below the prior's (the turns determine them).
  Trajectory traj = lawnmower_in_a_current();
  pipeline::InstallTerms truth;
  truth.dt_s = 0.8;
  truth.lever_arm_m = Vec3(1.2, -0.3, 0.4);
  traj.v_b_dvl = pipeline::install_dvl_from_gt(traj, truth);
  const Series3 omega = body_rates(traj);
  const auto [start, count] = std::pair<std::size_t, std::size_t>{40, 200};
  const pipeline::CalibrationData data{traj.v_b_gt, traj.v_b_dvl, start,
                                       count,       traj.rate_hz, &omega};
  const pipeline::SensorProfile profile = simulated_profile();
  const pipeline::Correction c = pipeline::physics_correction(data, profile, true);
  REQUIRE(c.estimates_install);
  INFO("dt " << c.dt_s << " +- " << c.dt_sigma_s() << ", lever arm " << c.lever_arm_m.transpose()
             << " +- " << c.lever_arm_sigma_m().transpose());
  CHECK(std::abs(c.dt_s - truth.dt_s) < 0.05);
  CHECK((c.lever_arm_m - truth.lever_arm_m).cwiseAbs().maxCoeff() < 0.1);
  CHECK(c.dt_sigma_s() < 0.5 * profile.installation.dt_sd_s);
  // The window moved dt by more than its prior sigma: it is not reported at its prior.
  REQUIRE(c.prior_shift);
  CHECK((*c.prior_shift)[9] > 0.9);
  const auto unc = pipeline::uncertainty_json(c, profile);
  for (const auto& t : unc.at("at_prior")) CHECK(t.get<std::string>() != "dt");
}

TEST_CASE("the scale is not attenuated by the DVL's noise on a long window with little excitation",
          "[install_posterior]") {
  // Errors in variables, as the issue measured it: lawnmowers of 600 s, the DVL misaligned by
  // (2, 1.5, -2) deg with no scale error, white DVL noise of 0.01 m/s per axis, the generic
  // profile, a 300 s window. Plain least squares gave k_y and k_z a mean z of -2 to -3.9 (biased
  // low by var(noise) / var(v)); the corrected objective does not.
  const pipeline::SensorProfile profile = pipeline::find_profile(pipeline::kSensorGeneric, "test");
  noise::Etc etc;
  etc.name = "EIV";
  etc.euler_deg = Vec3(2.0, 1.5, -2.0);
  etc.dvl_std = 0.0001;
  etc.gnss_std = 0.001;
  std::vector<double> z_y, z_z;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    sim::SimOptions o;
    o.scenario = sim::Scenario::lawnmower;
    o.duration_s = 600.0;
    o.dvl_noise_std = 0.01;
    o.seed = seed;
    const Trajectory traj = sim::simulate(o);
    const noise::NoisedInputs in =
        noise::apply_etc(traj, etc, 100 + seed, noise::BaseVelocity::recorded_dvl);
    const pipeline::CalibrationData data{in.v_b_ref, in.v_d_meas, 100, 300, traj.rate_hz};
    const pipeline::Correction c = pipeline::physics_correction(data, profile, false);
    const noise::TrueTerms t = noise::true_terms(etc);
    z_y.push_back((c.k[1] - t.k[1]) / c.k_sigma()[1]);
    z_z.push_back((c.k[2] - t.k[2]) / c.k_sigma()[2]);
  }
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
  };
  INFO("mean z of k_y " << mean(z_y) << ", of k_z " << mean(z_z));
  CHECK(std::abs(mean(z_y)) < 1.0);
  CHECK(std::abs(mean(z_z)) < 1.0);
}

TEST_CASE("dvl_plan's manoeuvres and its prediction from the Fisher information",
          "[plan][install]") {
  using namespace dvlinit::pipeline;
  // A 90 deg turn to starboard at 3 deg/s: 30 s of turn and the 5 s ramp; at its end the current
  // (fixed in the world) is seen turned by -90 deg in the body: (0.1, 0.2) -> (-0.2, 0.1) ...
  PlanVehicle v;
  v.speed_mps = 2.0;
  v.current_b = Vec3(0.1, 0.2, 0.0);
  v.rate_hz = 1.0;
  const ManoeuvreSamples s = synthesise({"turn", 90.0}, v);
  REQUIRE(s.t_s.size() == 35);
  CHECK(s.t_s.back() == Approx(35.0));
  const Vec3 end = s.v_b.back();
  // ... heading +90 deg (FRD: to starboard): v_b = (U, 0, 0) + Rz(90 deg)^T c = (2 + 0.2, -0.1, 0)
  CHECK((end - Vec3(2.2, -0.1, 0.0)).norm() < 1e-3);
  CHECK(s.omega_b.back().norm() < 1e-9);                // the ramp is over
  CHECK(s.omega_b[15].z() == Approx(3.0 * kDegToRad));  // mid-turn at the turn rate
  // Straight on: nothing moves; a speed change: only u.
  const ManoeuvreSamples st = synthesise({"straight", 10.0}, v);
  REQUIRE(st.t_s.size() == 10);
  for (const Vec3& x : st.v_b) CHECK((x - Vec3(2.1, 0.2, 0.0)).norm() < 1e-12);
  const ManoeuvreSamples sp = synthesise({"speed", 0.5}, v);
  CHECK((sp.v_b.back() - Vec3(2.6, 0.2, 0.0)).norm() < 1e-9);
  CHECK_THROWS_WITH(parse_manoeuvres("turn:90,hover:3", "--manoeuvres"),
                    Contains("'hover:3': expected KIND:AMOUNT"));
  CHECK(parse_manoeuvres("straight:60,zigzag:20", "--manoeuvres").size() == 2);

  // The prediction: with a diagonal prior of the 13 terms, more data never widens a sigma, a turn
  // in a current narrows roll's and k_y's more than going straight on for as long does, and a
  // term of zero variance (not modelled) stays at zero. Straight on, the lateral velocity is
  // constant, so roll and k_y are confounded with the biases; the turn varies it.
  Correction c = Correction::from_terms("x", Mat3::Identity(), Vec3::Zero(), Vec3::Zero());
  ThisLogEstimate a;
  for (int i = 0; i < 3; ++i) a.covariance(i, i) = std::pow(2.0 * kDegToRad, 2);
  for (int i = 3; i < 9; ++i) a.covariance(i, i) = i < 6 ? 1e-4 : 1e-6;
  a.covariance(9, 9) = 0.25;  // dt; the lever arm not modelled (0)
  c.has_covariance = true;
  c.covariance = a.covariance.topLeftCorner<9, 9>();
  c.estimates_install = true;
  c.covariance13 = a.covariance;
  c.this_log = a;
  v.residual_sd_mps = Vec3::Constant(0.01);
  const TermTargets targets = parse_targets("yaw=0.5,roll=0.5", "--targets");
  auto same = [](const Correction& x) { return x; };
  const PlanPrediction turn = predict(c, v, {"turn", 90.0}, targets, same);
  const PlanPrediction straight = predict(c, v, {"straight", 35.0}, targets, same);
  const TermReading now = read_terms(c);
  for (int i = 0; i < 10; ++i) {
    INFO("term " << watch_term_names()[static_cast<std::size_t>(i)]);
    CHECK(turn.after.sigma[i] <= now.sigma[i] * (1 + 1e-9));
    CHECK(straight.after.sigma[i] <= now.sigma[i] * (1 + 1e-9));
  }
  CHECK(turn.after.sigma[0] < 0.8 * straight.after.sigma[0]);  // roll
  CHECK(turn.after.sigma[4] < straight.after.sigma[4]);        // k_y
  for (int i = 10; i < 13; ++i) CHECK(turn.after.sigma[i] == 0.0);
  // Targets met: yaw 0.5 deg is met during the turn, at a time inside it.
  REQUIRE(turn.target_met_s[0]);
  CHECK(*turn.target_met_s[0] > 0);
  CHECK(*turn.target_met_s[0] <= turn.duration_s);
}
