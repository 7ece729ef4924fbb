// Stand-in models (tests/standin_models.hpp) that output the true terms of a noised window: the
// pipeline, dvl_infer and dvl_benchmark must then give the oracle's correction. These tests fail
// on index-order errors of k and b, on T_d^b taken for its transpose, on a wrong
// Correction::from_terms and on a DCNet fed the wrong frame or channel order; the second case
// shows that the comparison does fail on mutated stand-ins.
//
// What the pipeline takes from the networks (neural.hpp, fusion.hpp): they ran on the window, so
// they stand in only where the window posterior is weaker than their own stated error, by the
// information they add beyond the posterior's (never the sum). So the networks' values come out
// exactly when the window is pinned to its prior and the networks are far more certain than that
// prior: the profile's sigmas are kPin (1e-10 rad, fraction or m/s) with no systematic terms, and
// the stand-ins' are kNet = 1e-15. ResAlignNet informs the rotation about body x alone (its roll;
// pitch and yaw are the window's, neural.cpp), and the Euler-uniform prior correlates that
// direction with the others, so a roll pulled off the prior would drag yaw along by the prior's
// correlation (about sin(pitch) of it): the pinned rotation prior is centred on the true T_d^b. The
// network still decides the rotation about body x, by 1e5 in sigma: a stand-in roll taken for its
// yaw, or from T_b^d, moves the result far off (the mutation case). The window posterior then moves
// off the prior by at most (information) x kPin^2 x (data - prior): with the residual sigma floored
// at 1e-4 m/s (PosteriorOptions), 25 samples and |u| <= 3 m/s the information is at most 25 x 1e8 x
// 9 = 2.3e10, times 1e-20 is 2.3e-10 of a disagreement of at most 0.1: 2e-11. The fused estimate is
// then the network's but for the share mu = (kNet / kPin)^2 = 1e-10 of that disagreement: 1e-11.
// Both stay under every 1e-9 below.
//
// The oracle and the true terms: with the scale per DVL axis, as the ETC applies it (PROTOCOL
// section 5), the true terms are the oracle's map exactly: T D (v_d - pinv(H) bias) with
// D = diag(1 / (1 + scale)). The seed's form, the scale per body axis, would differ from it by
//   delta_i = (D T - T D) (v_d_meas_i - pinv(H) bias_beam),
// which vanishes only when the scale is the same on every axis: the checks compare against the
// oracle on ETC1 as configs/etc_paper.toml gives it (|delta| up to 5e-4 m/s on this trajectory,
// so a body-axis scale would fail them) and on ETC1 with its scale replaced by the mean of its
// three (delta = 0).
#include <algorithm>
#include <catch2/catch.hpp>
#include <fstream>
#include <nlohmann/json.hpp>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/simulate.hpp"
#include "dvlinit/eval/metrics.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/pipeline/methods.hpp"
#include "dvlinit/pipeline/neural.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"
#include "standin_models.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using namespace dvlinit::pipeline;
using namespace dvlinit::eval;
using Catch::Matchers::Contains;
using dvlinit::noise::true_terms;
using dvlinit::noise::TrueTerms;

namespace {

const std::filesystem::path kSource(DVLINIT_SOURCE_DIR);

/// Every prior's 1-sigma in the pinned configuration (file comment) [rad, fraction, m/s].
constexpr double kPin = 1e-10;
/// The stand-ins' own 1-sigma (file comment) [rad, fraction, m/s].
constexpr double kNet = 1e-15;
/// The models' window [samples] at 1 Hz.
constexpr int kWindow = 25;

noise::Etc paper_etc(const std::string& name) {
  for (const auto& e : noise::load_etc_table(kSource / "configs" / "etc_paper.toml"))
    if (e.name == name) return e;
  throw std::runtime_error("configs/etc_paper.toml has no " + name);
}

/// The ETC with its scale replaced by the mean of its three (named "<name>iso"): the form the
/// neural correction model undoes exactly (file comment).
noise::Etc isotropic(noise::Etc e) {
  e.name += "iso";
  e.scale_pct = Vec3::Constant(e.scale_pct.mean());
  return e;
}

/// ETC1 as the paper table gives it, and its isotropic twin.
std::vector<noise::Etc> test_etcs() { return {paper_etc("ETC1"), isotropic(paper_etc("ETC1"))}; }

/// The oracle's corrected velocity minus the seed's body-axis form of the true terms (file
/// comment), from the ETC alone.
Series3 first_order_remainder(const noise::Etc& etc, const Series3& v_d_meas) {
  const Mat3 D = (Vec3::Ones() + etc.k()).cwiseInverse().asDiagonal();
  const Mat3 T = etc.T_d_to_b();
  const Mat3 C = D * T - T * D;
  const Vec3 bias_d = noise::janus_pinv() * etc.bias_beam;
  return (v_d_meas.rowwise() - bias_d.transpose()) * C.transpose();
}

/// The pinned sensor profile of `etc` (file comment): nominal at the true T_d^b, every sigma kPin
/// (a uniform half-range of sqrt(3) kPin), no systematic terms, no floor.
SensorProfile pinned_profile(const noise::Etc& etc) {
  SensorProfile p;
  p.name = "pinned";
  p.nominal_euler_deg = true_terms(etc).euler_deg;
  p.misalignment_range_deg = Vec3::Constant(std::sqrt(3.0) * kPin * kRadToDeg);
  p.scale_range_pct = Vec3::Constant(std::sqrt(3.0) * kPin * 100);
  p.bias_beam_range_mps = std::sqrt(3.0) * kPin;
  return p;
}

/// What the stand-ins say.
struct StandIn {
  Vec3 euler_deg, k, b;
};
StandIn standin_of(const TrueTerms& t) { return {t.euler_deg, t.k, t.b}; }

/// Writes dir/resalignnet.pt and dir/dcnet.pt saying `s`, every sigma kNet.
void write_standins(const std::filesystem::path& dir, const StandIn& s) {
  std::filesystem::create_directories(dir);
  test::write_standin_resalignnet(dir / "resalignnet.pt", s.euler_deg,
                                  Vec3::Constant(kNet * kRadToDeg), kWindow);
  test::write_standin_dcnet(dir / "dcnet.pt", s.k, s.b, Vec3::Constant(kNet), Vec3::Constant(kNet),
                            kWindow);
}

double max_abs(const Eigen::MatrixXd& m) { return m.cwiseAbs().maxCoeff(); }

/// A clean simulated trajectory: the simulator's DVL without errors of its own.
Trajectory clean_trajectory(sim::Scenario scenario, int id, std::uint64_t seed) {
  sim::SimOptions o;
  o.scenario = scenario;
  o.id = id;
  o.seed = seed;
  o.duration_s = 300.0;
  return sim::simulate(o);
}

/// How far the pinned pipeline is from the oracle on one noised trajectory: the largest of the
/// rotation's (T_d^b elements and Euler angles [deg]), the terms' and the corrected velocity's
/// differences (after the first-order remainder), for resalign and full.
struct Deviation {
  double rotation = 0, euler_deg = 0, k = 0, b = 0, velocity = 0;
  double max() const { return std::max({rotation, euler_deg, k, b, velocity}); }
};
std::ostream& operator<<(std::ostream& o, const Deviation& d) {
  return o << "rotation " << d.rotation << ", euler " << d.euler_deg << " deg, k " << d.k << ", b "
           << d.b << " m/s, velocity " << d.velocity << " m/s";
}

Deviation pinned_deviation(const std::filesystem::path& models, const noise::Etc& etc,
                           const noise::NoisedInputs& in, double rate_hz) {
  const NeuralInitializer net(models / "resalignnet.pt", models / "dcnet.pt",
                              NeuralOptions{pinned_profile(etc), true});
  // As the benchmark runs them: methods on the calibration data, applied by apply_estimate.
  const MethodPtr resalign = make_method(
      "resalign", [&net](const Series3& r, const Series3& d) { return net.align(r, d); }, kWindow);
  const MethodPtr full = make_method(
      "full", [&net](const Series3& r, const Series3& d) { return net.full(r, d); }, kWindow);
  const CalibrationData data{in.v_b_ref, in.v_d_meas, 0, kWindow, rate_hz};
  const Correction a = resalign->estimate(data), f = full->estimate(data);
  const Correction oracle = oracle_correction(etc);
  const TrueTerms truth = true_terms(etc);
  Deviation d;
  d.rotation =
      std::max(max_abs(*a.T_d_to_b - *oracle.T_d_to_b), max_abs(*f.T_d_to_b - *oracle.T_d_to_b));
  d.euler_deg =
      std::max(max_abs(a.euler_deg() - truth.euler_deg), max_abs(f.euler_deg() - truth.euler_deg));
  d.k = max_abs(f.k - oracle.k);
  d.b = max_abs(f.b - oracle.b);
  const Series3 v_full = apply_estimate(f, in.v_d_meas, rate_hz);
  const Series3 v_oracle = apply_estimate(oracle, in.v_d_meas, rate_hz);
  d.velocity = max_abs(v_full - v_oracle);
  return d;
}

noise::NoisedInputs noised(const Trajectory& traj, const noise::Etc& etc) {
  return noise::apply_etc(traj, etc, noise::derive_seed(1, etc.name, traj.id, noise::Role::calib),
                          noise::BaseVelocity::gt);
}

}  // namespace

TEST_CASE("stand-ins: pinned resalign and full give the oracle's rotation, terms and velocity",
          "[standin]") {
  const Trajectory traj = clean_trajectory(sim::Scenario::lawnmower, 1, 3);
  for (const noise::Etc& etc : test_etcs()) {
    INFO(etc.name);
    test::TempDir dir;
    write_standins(dir.path, standin_of(true_terms(etc)));
    const noise::NoisedInputs in = noised(traj, etc);
    const Deviation d = pinned_deviation(dir.path, etc, in, traj.rate_hz);
    INFO(d);
    // 1e-9 each: the pinned posterior's 2e-11 (file comment) with margin.
    CHECK(d.rotation < 1e-9);
    CHECK(d.euler_deg < 1e-9);
    CHECK(d.k < 1e-9);
    CHECK(d.b < 1e-9);
    CHECK(d.velocity < 1e-9);
    const double delta = max_abs(first_order_remainder(etc, in.v_d_meas));
    INFO("the seed's body-axis form would differ by " << delta << " m/s");
    if (etc.name == "ETC1iso")
      CHECK(delta < 1e-15);  // the commutator of an isotropic scale: rounding only
    else
      CHECK(delta > 1e-4);  // ETC1's: the comparison above tells the two forms apart
  }
}

TEST_CASE("stand-ins: a mutated stand-in fails the same comparison", "[standin]") {
  // Each mutation is what a bug upstream of the correction would do to the terms; each must move
  // the pipeline far beyond the 1e-9 of the test above (the smallest effect, a swap of k_y and
  // k_z on ETC1, is |k_y - k_z| = 1e-3 of a velocity of 1-2 m/s).
  const noise::Etc etc = paper_etc("ETC1");
  const Trajectory traj = clean_trajectory(sim::Scenario::lawnmower, 1, 3);
  const noise::NoisedInputs in = noised(traj, etc);
  const StandIn good = standin_of(true_terms(etc));
  const Mat3 T = euler_deg_to_matrix(good.euler_deg);
  std::vector<std::pair<std::string, StandIn>> mutants;
  {
    StandIn m = good;
    std::swap(m.k[1], m.k[2]);
    mutants.emplace_back("k_y and k_z swapped", m);
  }
  {
    StandIn m = good;
    std::swap(m.b[0], m.b[1]);
    mutants.emplace_back("b_x and b_y swapped", m);
  }
  {
    StandIn m = good;
    std::swap(m.k, m.b);
    mutants.emplace_back("k and b swapped", m);
  }
  {
    StandIn m = good;
    m.euler_deg = matrix_to_euler_deg(T.transpose());
    mutants.emplace_back("T_b^d for T_d^b", m);
  }
  {
    StandIn m = good;
    m.euler_deg = Vec3(good.euler_deg[2], good.euler_deg[1], good.euler_deg[0]);
    mutants.emplace_back("angles in the order [psi, theta, phi]", m);
  }
  for (const auto& [what, m] : mutants) {
    INFO(what);
    test::TempDir dir;
    write_standins(dir.path, m);
    const Deviation d = pinned_deviation(dir.path, etc, in, traj.rate_hz);
    INFO(d);
    CHECK(d.max() > 1e-6);
    CHECK(d.velocity > 1e-6);
  }
}

TEST_CASE("stand-ins: DCNet is given the reference, then the DVL aligned by T_d^b", "[standin]") {
  // The probe's b is the window mean of (its channels 0-2 minus 3-5); pinned, full reports it. It
  // must equal mean(v_b_ref - T_d^b v_d_meas) over the window: T_b^d instead moves it by about
  // |(T - T^T) v| = 0.3 m/s, the channels swapped flip its sign (2 x 1e-2 m/s here), against the
  // float32 rounding of the probe's input: 2^-24 of |v| <= 3 m/s on each of the two terms, 4e-7.
  const noise::Etc etc = paper_etc("ETC1");
  const Trajectory traj = clean_trajectory(sim::Scenario::lawnmower, 1, 3);
  const noise::NoisedInputs in = noised(traj, etc);
  const TrueTerms truth = true_terms(etc);
  test::TempDir dir;
  test::write_standin_resalignnet(dir.path / "resalignnet.pt", truth.euler_deg,
                                  Vec3::Constant(kNet * kRadToDeg), kWindow);
  test::write_probe_dcnet(dir.path / "dcnet.pt", kNet, kWindow);
  const NeuralInitializer net(dir.path / "resalignnet.pt", dir.path / "dcnet.pt",
                              NeuralOptions{pinned_profile(etc), true});
  const Series3 ref = in.v_b_ref.topRows(kWindow), dvl = in.v_d_meas.topRows(kWindow);
  const Correction full = net.full(ref, dvl);
  const Vec3 expected = (ref - rotate(etc.T_d_to_b(), dvl)).colwise().mean().transpose();
  INFO("expected b " << expected.transpose() << ", full's " << full.b.transpose());
  CHECK(max_abs(full.b - expected) < 4e-7);
  CHECK(max_abs(full.k) < 1e-9);
  CHECK(expected.cwiseAbs().maxCoeff() > 1e-3);  // the sign flip would show
}

TEST_CASE("stand-ins: dvl_infer writes their terms and the oracle's corrected log",
          "[standin][infer]") {
  test::TempDir dir;
  const auto d = dir.path;
  std::string out;
  REQUIRE(test::run(test::tool("dvl_simulate") +
                        " --scenario lawnmower --id 1 --seed 3 --duration-s 300 --out " +
                        (d / "sim").string(),
                    &out) == 0);
  REQUIRE(test::run(test::tool("dvl_simulate") +
                        " --scenario square --id 2 --seed 4 --duration-s 300 --out " +
                        (d / "sim").string(),
                    &out) == 0);
  const auto etcs = test_etcs();
  std::ofstream(d / "etcs.toml") << noise::format_etc_table(etcs);
  for (const noise::Etc& etc : etcs) {
    INFO(etc.name);
    std::ofstream(d / "pinned.toml") << pipeline::profile_toml(pinned_profile(etc));
    const auto noised_dir = d / ("noised_" + etc.name), models = d / ("models_" + etc.name),
               res = d / ("res_" + etc.name);
    REQUIRE(test::run(test::tool("dvl_noise") + " --data " + (d / "sim").string() + " --etcs " +
                          (d / "etcs.toml").string() + " --etc " + etc.name +
                          " --seed 1 --role calib --base gt --out " + noised_dir.string(),
                      &out) == 0);
    const TrueTerms truth = true_terms(etc);
    write_standins(models, standin_of(truth));
    const int rc_infer =
        test::run(test::tool("dvl_infer") + " --resalign " + (models / "resalignnet.pt").string() +
                      " --dcnet " + (models / "dcnet.pt").string() + " --sensor " +
                      (d / "pinned.toml").string() + " --dcnet-prior --threads 1 --calib " +
                      (noised_dir / "Trajectory1").string() + " --apply " +
                      (noised_dir / "Trajectory1").string() + "," +
                      (noised_dir / "Trajectory2").string() + " --out " + res.string(),
                  &out);
    INFO(out);
    REQUIRE(rc_infer == 0);
    nlohmann::json est;
    std::ifstream(res / "estimate.json") >> est;
    REQUIRE(est["body_frame"] == "frd");  // A-KIT folders: no FLU turn of the terms
    CHECK(est["networks"]["dcnet"]["used_as_prior"] == true);
    // estimate.json and the corrected CSVs print doubles to round trip (%.17g, nlohmann), so the
    // files add nothing to the pinned posterior's 2e-11 (file comment): 1e-9 again.
    for (int a = 0; a < 3; ++a) {
      INFO("axis " << a);
      CHECK(std::abs(est["euler_deg"][a].get<double>() - truth.euler_deg[a]) < 1e-9);
      CHECK(std::abs(est["k"][a].get<double>() - truth.k[a]) < 1e-9);
      CHECK(std::abs(est["b"][a].get<double>() - truth.b[a]) < 1e-9);
      for (int c = 0; c < 3; ++c)
        CHECK(std::abs(est["T_d_to_b"][a][c].get<double>() - etc.T_d_to_b()(a, c)) < 1e-9);
    }
    for (int id : {1, 2}) {
      INFO("Trajectory" << id);
      const Series3 v_d_meas =
          logs::read_akit(noised_dir, id).v_b_dvl;  // dvl_noise writes v_d_meas there
      const CsvTable c = read_csv(res / ("Trajectory" + std::to_string(id) + "_corrected.csv"),
                                  {"time", "v_x", "v_y", "v_z"});
      REQUIRE(c.rows() == static_cast<std::size_t>(v_d_meas.rows()));
      Series3 v(v_d_meas.rows(), 3);
      for (Eigen::Index i = 0; i < v.rows(); ++i)
        for (int a = 0; a < 3; ++a)
          v(i, a) = c.columns[static_cast<std::size_t>(1 + a)][static_cast<std::size_t>(i)];
      const Series3 oracle = noise::invert_etc(v_d_meas, etc);
      CHECK(max_abs(v - oracle) < 1e-9);
    }
  }
}

namespace {

/// A folder for dvl_benchmark on stand-ins: simulated data (d/sim), a table of one ETC
/// (d/etcs.toml) and stand-ins of its true terms (d/models).
void benchmark_folder(const std::filesystem::path& d, const noise::Etc& etc) {
  std::string out;
  const int rc =
      test::run(test::tool("dvl_simulate") + " --all-scenarios --seed 1 --duration-s 300 --out " +
                    (d / "sim").string(),
                &out);
  INFO(out);
  REQUIRE(rc == 0);
  std::ofstream(d / "etcs.toml") << noise::format_etc_table({etc});
  write_standins(d / "models", standin_of(true_terms(etc)));
}

}  // namespace

TEST_CASE("stand-ins: dvl_benchmark reports full's VRMSE equal to the oracle's",
          "[standin][benchmark]") {
  // On ETC1iso the true terms are the oracle (delta = 0): the full row's correction equals the
  // oracle's to 2e-11 in every term (file comment), so every VRMSE agrees to 1e-9 relative (the
  // report prints doubles to round trip). The resalign row (rotation alone) must not: it keeps the
  // scale and bias, so the comparison can tell rows apart.
  test::TempDir dir;
  const auto d = dir.path;
  std::string out;
  const noise::Etc etc = isotropic(paper_etc("ETC1"));
  benchmark_folder(d, etc);
  std::ofstream(d / "pinned.toml") << pipeline::profile_toml(pinned_profile(etc));
  const int rc_benchmark = test::run(
      test::tool("dvl_benchmark") + " --data " + (d / "sim").string() + " --etcs " +
          (d / "etcs.toml").string() + " --calib 1 --eval 2,3,4,5 --repeats 2 --methods " +
          "full,resalign,oracle --models " + (d / "models").string() + " --sensor " +
          (d / "pinned.toml").string() + " --dcnet-prior --threads 1 --quiet --out " +
          (d / "report").string(),
      &out);
  INFO(out);
  REQUIRE(rc_benchmark == 0);
  nlohmann::json report;
  std::ifstream(d / "report" / "report.json") >> report;
  const auto& m = report["etcs"][0]["methods"];
  const double full = m["full"]["vrmse_mean"], oracle = m["oracle"]["vrmse_mean"];
  INFO("full " << full << ", oracle " << oracle << ", resalign "
               << m["resalign"]["vrmse_mean"].get<double>());
  REQUIRE(oracle > 0);
  CHECK(std::abs(full - oracle) <= 1e-9 * oracle);
  for (const auto& [id, o] : m["oracle"]["per_trajectory"].items()) {
    INFO("trajectory " << id);
    CHECK(std::abs(m["full"]["per_trajectory"][id].get<double>() - o.get<double>()) <=
          1e-9 * o.get<double>());
  }
  for (std::size_t r = 0; r < m["oracle"]["vrmse_per_repeat"].size(); ++r) {
    INFO("repeat " << r);
    const double f = m["full"]["vrmse_per_repeat"][r], o = m["oracle"]["vrmse_per_repeat"][r];
    CHECK(std::abs(f - o) <= 1e-9 * o);
  }
  CHECK(std::abs(m["resalign"]["vrmse_mean"].get<double>() - oracle) > 1e-6);
  CHECK(std::abs(report["average"]["full"]["vrmse_mean"].get<double>() - oracle) <= 1e-9 * oracle);
}

TEST_CASE("stand-ins: the seed rows chain ResAlignNet's own rotation into DCNet, in body axes",
          "[standin]") {
  // seed_resalign is the network's rotation alone; seed_full hands DCNet the DVL aligned by that
  // rotation (not by a posterior) and applies its terms in the seed's body-axis form
  // v_hat = (1 + k) .* (T v) + b. Neither states a sigma. The network's angles are 1 deg off the
  // truth in each axis, so a chain through the truth (or the window posterior) would move the
  // probe's b by about |1 deg x v| = 0.02 m/s, far beyond the probe's float32 4e-7.
  const noise::Etc etc = paper_etc("ETC1");
  const Trajectory traj = clean_trajectory(sim::Scenario::lawnmower, 1, 3);
  const noise::NoisedInputs in = noised(traj, etc);
  const Vec3 net_euler = true_terms(etc).euler_deg + Vec3::Constant(1.0);
  const Mat3 T_net = euler_deg_to_matrix(net_euler);
  const Series3 ref = in.v_b_ref.topRows(kWindow), dvl = in.v_d_meas.topRows(kWindow);
  test::TempDir dir;
  test::write_standin_resalignnet(dir.path / "resalignnet.pt", net_euler, Vec3::Constant(1.0),
                                  kWindow);
  test::write_probe_dcnet(dir.path / "probe.pt", kNet, kWindow);
  const Vec3 k(0.01, -0.02, 0.005), b(0.003, -0.001, 0.002);
  test::write_standin_dcnet(dir.path / "dcnet.pt", k, b, Vec3::Constant(1e-3), Vec3::Constant(1e-3),
                            kWindow);
  const auto probed = std::make_shared<NeuralInitializer>(
      dir.path / "resalignnet.pt", dir.path / "probe.pt", NeuralOptions{pinned_profile(etc)});
  const auto methods = seed_methods(probed);
  REQUIRE(methods.size() == 2);
  CHECK(methods[0]->name() == "seed_resalign");
  CHECK(methods[1]->name() == "seed_full");
  const CalibrationData data{ref, dvl, 0, static_cast<std::size_t>(kWindow), traj.rate_hz};
  const Correction rot = methods[0]->estimate(data);
  CHECK_FALSE(rot.has_covariance);
  CHECK_FALSE(rot.estimates_k);
  CHECK(max_abs(*rot.T_d_to_b - T_net) < 1e-12);
  const Correction chained = methods[1]->estimate(data);
  const Vec3 expected = (ref - rotate(T_net, dvl)).colwise().mean().transpose();
  INFO("expected b " << expected.transpose() << ", seed_full's " << chained.b.transpose());
  CHECK(max_abs(chained.b - expected) < 4e-7);
  CHECK(max_abs(chained.b - (ref - rotate(etc.T_d_to_b(), dvl)).colwise().mean().transpose()) >
        1e-3);
  CHECK_FALSE(chained.has_covariance);

  const NeuralInitializer fixed(dir.path / "resalignnet.pt", dir.path / "dcnet.pt",
                                NeuralOptions{pinned_profile(etc)});
  const Correction c = fixed.seed_pipeline(ref, dvl, true, "seed_full");
  CHECK(c.scale_axes == ScaleAxes::body);
  const Series3 body = rotate(T_net, dvl);
  Series3 expected_v(body.rows(), 3);
  for (Eigen::Index i = 0; i < body.rows(); ++i)
    expected_v.row(i) =
        (Vec3::Ones() + k).cwiseProduct(body.row(i).transpose()).transpose() + b.transpose();
  CHECK(max_abs(c.apply(dvl) - expected_v) < 1e-12);
  // The DVL-axes form would differ (the commutator of a non-isotropic scale with the rotation).
  const Correction dvl_axes = Correction::from_terms("x", T_net, k, b);
  CHECK(max_abs(dvl_axes.apply(dvl) - expected_v) > 1e-4);
}

TEST_CASE("stand-ins: a window's networks come from window_<W>s beside the default ones",
          "[standin]") {
  test::TempDir dir;
  std::filesystem::create_directories(dir.path / "window_10s");
  CHECK(models_for_window(dir.path, 10.0) == dir.path);  // no resalignnet.pt there yet
  test::write_standin_resalignnet(dir.path / "window_10s" / "resalignnet.pt", Vec3::Zero(),
                                  Vec3::Constant(1.0), 10);
  CHECK(models_for_window(dir.path, 10.0) == dir.path / "window_10s");
  CHECK(models_for_window(dir.path, 25.0) == dir.path);
  CHECK(models_for_window(dir.path, 5.0) == dir.path);
  // ResAlignNet alone loads (no DCNet: no seed_full, no DCNet prior).
  const auto net = std::make_shared<NeuralInitializer>(dir.path / "window_10s" / "resalignnet.pt",
                                                       std::filesystem::path());
  CHECK_FALSE(net->has_dcnet());
  CHECK(net->window() == 10);
  CHECK(seed_methods(net).size() == 1);
  CHECK_THROWS_WITH(
      NeuralInitializer(dir.path / "window_10s" / "resalignnet.pt", std::filesystem::path(),
                        NeuralOptions{pinned_profile(paper_etc("ETC1")), true}),
      Contains("dcnet.pt"));
}

TEST_CASE("stand-ins: dvl_benchmark's default rows hold the seed rows its seed folder has",
          "[standin][benchmark]") {
  // The seed folder with ResAlignNet alone: seed_resalign is a default row, seed_full is not; asked
  // for, seed_full is refused naming the folder. With a DCNet beside it, both rows run.
  test::TempDir dir;
  const auto d = dir.path;
  std::string out;
  const noise::Etc etc = paper_etc("ETC1");
  benchmark_folder(d, etc);
  std::filesystem::create_directories(d / "models" / "seed");
  test::write_standin_resalignnet(d / "models" / "seed" / "resalignnet.pt",
                                  true_terms(etc).euler_deg, Vec3::Constant(1.0), kWindow);
  const std::string bench = test::tool("dvl_benchmark") + " --data " + (d / "sim").string() +
                            " --etcs " + (d / "etcs.toml").string() +
                            " --calib 1 --eval 2 --repeats 1 --models " + (d / "models").string() +
                            " --threads 1 --quiet --out ";
  REQUIRE(test::run(bench + (d / "r1").string(), &out) == 0);
  nlohmann::json report;
  std::ifstream(d / "r1" / "report.json") >> report;
  CHECK(report["average"].contains("seed_resalign"));
  CHECK_FALSE(report["average"].contains("seed_full"));
  CHECK(test::run(bench + (d / "r2").string() + " --methods seed_full", &out) != 0);
  CHECK_THAT(out, Contains("seed_full") && Contains((d / "models" / "seed").string()));
  test::write_standin_dcnet(d / "models" / "seed" / "dcnet.pt", Vec3::Zero(), Vec3::Zero(),
                            Vec3::Constant(1e-3), Vec3::Constant(1e-3), kWindow);
  REQUIRE(test::run(bench + (d / "r3").string(), &out) == 0);
  std::ifstream(d / "r3" / "report.json") >> report;
  CHECK(report["average"].contains("seed_full"));
  CHECK(report["etcs"][0]["methods"]["seed_full"]["estimates"][0]["k_sigma"].is_null());
}
