// The shipped models: they match their checksums, track the true rotation of windows they were
// not trained on (roll included), and reproduce the committed reports' averages (regression
// pins: those reports come from the same code; correctness against known truth is checked with
// stand-in models in test_standin).
#include <catch2/catch.hpp>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "dvlinit/core/simulate.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/pipeline/neural.hpp"
#include "standin_models.hpp"
#include "test_helpers.hpp"

using Catch::Matchers::Contains;

namespace {
const std::filesystem::path kSource(DVLINIT_SOURCE_DIR);
const std::filesystem::path kPretrained = kSource / "models" / "pretrained";
const std::filesystem::path kReport = kSource / "docs" / "results" / "public_split" / "report.json";
const std::filesystem::path kInstallDir = kSource / "docs" / "results" / "install";

nlohmann::json read_json(const std::filesystem::path& file) {
  nlohmann::json j;
  std::ifstream(file) >> j;
  return j;
}
}  // namespace

TEST_CASE("shipped models match SHA256SUMS", "[pretrained]") {
  REQUIRE(std::filesystem::exists(kPretrained / "SHA256SUMS"));
  std::string out;
  // sha256sum -c prints "<file>: OK" per file and fails on any mismatch.
  REQUIRE(dvlinit::test::run("cd '" + kPretrained.string() + "' && sha256sum -c SHA256SUMS",
                             &out) == 0);
  CHECK_THAT(out, Contains("resalignnet.pt: OK"));
  CHECK_THAT(out, Contains("dcnet.pt: OK"));
  // The models trained with the installation terms removed (the +install rows).
  REQUIRE(dvlinit::test::run(
              "cd '" + (kPretrained / "install").string() + "' && sha256sum -c SHA256SUMS", &out) ==
          0);
  CHECK_THAT(out, Contains("resalignnet.pt: OK"));
  CHECK_THAT(out, Contains("dcnet.pt: OK"));
  // The networks of shorter windows, and the seed's (issue 28).
  for (const char* sub : {"window_10s", "window_5s", "seed", "seed/window_10s", "seed/window_5s"}) {
    INFO(sub);
    REQUIRE(dvlinit::test::run(
                "cd '" + (kPretrained / sub).string() + "' && sha256sum -c SHA256SUMS", &out) == 0);
    CHECK_THAT(out, Contains("resalignnet.pt: OK"));
    if (std::string(sub).rfind("seed", 0) == 0) CHECK_THAT(out, Contains("dcnet.pt: OK"));
  }
}

namespace {

/// ResAlignNet's own angles (the network's output, before the window posterior) against the truth
/// on windows of simulated vehicles it has not seen.
struct Tracking {
  std::vector<dvlinit::Vec3> truth, net, sigma;  ///< per window [deg]
  /// Per angle: RMS of the wrapped error, and the standard deviation of the truths.
  dvlinit::Vec3 rmse() const;
  dvlinit::Vec3 truth_sd() const;
};

dvlinit::Vec3 Tracking::rmse() const {
  dvlinit::Vec3 s = dvlinit::Vec3::Zero();
  for (std::size_t i = 0; i < truth.size(); ++i)
    for (int a = 0; a < 3; ++a) s[a] += std::pow(dvlinit::wrap_deg(net[i][a] - truth[i][a]), 2);
  return (s / static_cast<double>(truth.size())).cwiseSqrt();
}

dvlinit::Vec3 Tracking::truth_sd() const {
  dvlinit::Vec3 m = dvlinit::Vec3::Zero(), s = dvlinit::Vec3::Zero();
  for (const auto& t : truth) m += t;
  m /= static_cast<double>(truth.size());
  for (const auto& t : truth) s += (t - m).cwiseAbs2();
  return (s / static_cast<double>(truth.size() - 1)).cwiseSqrt();
}

/// Every window of 25 s of the trajectories, each noised with its own training-range ETC (PROTOCOL
/// section 3: each angle U(-7, 7) deg) on the recorded DVL, as the training packs are.
Tracking track(const std::filesystem::path& resalign, const std::vector<dvlinit::Trajectory>& trajs,
               int stride = 25) {
  using namespace dvlinit;
  const pipeline::NeuralInitializer net(resalign, kPretrained / "dcnet.pt");
  noise::EtcSampler sampler(noise::EtcRanges{}, {}, 2027);
  Tracking t;
  for (const Trajectory& traj : trajs) {
    for (Eigen::Index start = 0; start + 25 <= static_cast<Eigen::Index>(traj.size());
         start += stride) {
      const noise::Etc etc = sampler.draw("draw");
      const noise::NoisedInputs in = noise::apply_etc(
          traj, etc,
          noise::derive_seed(2027, etc.name, traj.id * 10000 + static_cast<int>(start),
                             noise::Role::eval));
      const auto o =
          net.resalign_output(in.v_b_ref.middleRows(start, 25), in.v_d_meas.middleRows(start, 25));
      t.truth.push_back(etc.euler_deg);
      t.net.emplace_back(o.mean[0], o.mean[1], o.mean[2]);
      Vec3 sigma = Vec3::Zero();
      if (o.sigma.size() == 3) sigma = Vec3(o.sigma[0], o.sigma[1], o.sigma[2]);
      t.sigma.push_back(sigma);
    }
  }
  return t;
}

/// Vehicles of a fleet the models were not trained on (dvl_simulate --fleet with seed 2027; the
/// training fleet is seed 101).
std::vector<dvlinit::Trajectory> unseen_vehicles(int n) {
  std::vector<dvlinit::Trajectory> out;
  for (int v = 1; v <= n; ++v)
    out.push_back(dvlinit::sim::simulate(dvlinit::sim::draw_vehicle(2027, v, 400.0, 1.0)));
  return out;
}

/// The windows of t whose roll sigma (the network's own) is under limit_deg.
Tracking confident(const Tracking& t, double limit_deg) {
  Tracking out;
  for (std::size_t i = 0; i < t.truth.size(); ++i)
    if (t.sigma[i][0] < limit_deg) {
      out.truth.push_back(t.truth[i]);
      out.net.push_back(t.net[i]);
      out.sigma.push_back(t.sigma[i]);
    }
  return out;
}

/// Pitch and yaw track the truth on the simulated vehicles: RMS error under half the truths' SD.
bool tracks_pitch_yaw(const Tracking& t) {
  return t.rmse()[1] < 0.5 * t.truth_sd()[1] && t.rmse()[2] < 0.5 * t.truth_sd()[2];
}

/// Roll tracks the truth on A-KIT (the test comment): MSE under 0.8 of the truths' variance over
/// all windows; on at least a quarter of them the network claims a roll sigma under 2 deg, and
/// there its RMS error is under 0.6 of the truths' SD.
bool tracks_roll(const Tracking& t) {
  const Tracking c = confident(t, 2.0);
  return std::pow(t.rmse()[0], 2) < 0.8 * std::pow(t.truth_sd()[0], 2) &&
         c.truth.size() >= t.truth.size() / 4 && c.rmse()[0] < 0.6 * c.truth_sd()[0];
}

std::string summary(const Tracking& t) {
  std::ostringstream s;
  s << t.truth.size() << " windows: RMS error " << t.rmse().transpose() << " deg, truths' SD "
    << t.truth_sd().transpose() << " deg";
  const Tracking c = confident(t, 2.0);
  if (c.truth.size() > 2)
    s << "; roll sigma < 2 deg on " << c.truth.size() << ": roll RMS error " << c.rmse()[0]
      << ", SD " << c.truth_sd()[0];
  return s.str();
}

}  // namespace

TEST_CASE("shipped ResAlignNet's own angles track the truth, roll included where it claims to know",
          "[pretrained]") {
  // The network's output before the window posterior, on windows it was not trained on, each
  // with its own ETC drawn from the training ranges (every angle U(-7, 7) deg, SD 4.04). Any
  // network that says the same angles of every window fails each check below: its squared error
  // about a constant is at least the truths' variance about their mean, on any set of windows.
  // The pre-alignment layer alone (roll 0) passes the pitch and yaw checks but none of roll's.
  //
  // Simulated vehicles (not the training fleet, seed 101): pitch and yaw come from the window's
  // mean directions; measured RMS errors 0.9 and 1.4 deg against SDs of 4.1 and 4.4, bound 0.5 SD.
  // Their roll is not determined by these windows and the network says so: its roll sigma is the
  // prior's (4.0 deg, measured mean 4.03; bound 0.75 of it).
  //
  // Roll, on A-KIT's calibration and evaluation trajectories 2, 7, 8, 9, 10 (never in a training
  // pack; windows every 5 s): the model card claims a validation MAE of 2.77 deg, about 3.5 deg
  // RMS for Gaussian errors, i.e. 1 - (3.5 / 4.04)^2 = 25 % of the truths' variance explained;
  // the bound asks 20 % (MSE < 0.8 of the variance; measured 44 %: RMS 3.09 against 4.11 deg over
  // 380 windows). Where the network claims a roll sigma under 2 deg (measured 140 of the 380; the
  // bound asks a quarter) its sigma says RMS errors of 2 deg or less against an SD of 4: the bound
  // is 0.6 SD, measured 1.90 deg against 4.42 (0.43 SD).
  using namespace dvlinit;
  const auto vehicles = unseen_vehicles(8);
  const Tracking sim = track(kPretrained / "resalignnet.pt", vehicles);
  INFO("simulated vehicles, " << summary(sim));
  CHECK(tracks_pitch_yaw(sim));
  double roll_sigma = 0;
  for (const auto& s : sim.sigma) roll_sigma += s[0] / static_cast<double>(sim.sigma.size());
  INFO("mean roll sigma " << roll_sigma << " deg");
  CHECK(roll_sigma > 0.75 * pipeline::SensorProfile{}.euler_sigma_deg()[0]);
  // The mutation: a network that says roll 0, pitch 0, yaw 0 of every window, with a roll sigma
  // of 1 deg (under 2: every window "confident") or of the prior's.
  test::TempDir dir;
  test::write_standin_resalignnet(dir.path / "zero.pt", Vec3::Zero(), Vec3::Constant(1.0));
  test::write_standin_resalignnet(dir.path / "zero_prior.pt", Vec3::Zero(), Vec3::Constant(4.0));
  CHECK_FALSE(tracks_pitch_yaw(track(dir.path / "zero.pt", vehicles)));
}

TEST_CASE("shipped ResAlignNet's roll tracks the truth on A-KIT where it claims to know",
          "[pretrained][akit]") {
  using namespace dvlinit;
  // The roll part of the case above (its comment has the bounds), on the recorded trajectories.
  DVLINIT_REQUIRE_AKIT();
  test::TempDir dir;
  test::write_standin_resalignnet(dir.path / "zero.pt", Vec3::Zero(), Vec3::Constant(1.0));
  test::write_standin_resalignnet(dir.path / "zero_prior.pt", Vec3::Zero(), Vec3::Constant(4.0));
  std::vector<Trajectory> akit;
  for (int id : {2, 7, 8, 9, 10}) akit.push_back(logs::read_akit(test::akit_dir(), id));
  const Tracking a = track(kPretrained / "resalignnet.pt", akit, 5);
  INFO("A-KIT, " << summary(a));
  CHECK(tracks_roll(a));
  for (const char* f : {"zero.pt", "zero_prior.pt"}) {
    const Tracking z = track(dir.path / f, akit, 5);
    INFO(f << ": " << summary(z));
    CHECK_FALSE(tracks_roll(z));
  }
}

TEST_CASE("shipped models reproduce the committed report's full average", "[pretrained][akit]") {
  DVLINIT_REQUIRE_AKIT();
  REQUIRE(std::filesystem::exists(kReport));
  nlohmann::json committed;
  std::ifstream(kReport) >> committed;
  dvlinit::test::TempDir dir;
  std::string out;
  REQUIRE(dvlinit::test::run(dvlinit::test::tool("dvl_benchmark") + " --data '" +
                                 dvlinit::test::akit_dir().string() + "' --sensor akit --models '" +
                                 kPretrained.string() +
                                 "' --methods full,oracle --threads 1 --quiet --out " +
                                 (dir.path / "r").string(),
                             &out) == 0);
  nlohmann::json now;
  std::ifstream(dir.path / "r" / "report.json") >> now;
  CHECK(now["average"]["full"]["vrmse_mean"].get<double>() ==
        Approx(committed["average"]["full"]["vrmse_mean"].get<double>()).margin(1e-6));
  CHECK(now["average"]["oracle"]["vrmse_mean"].get<double>() ==
        Approx(committed["average"]["oracle"]["vrmse_mean"].get<double>()).margin(1e-9));
  CHECK(now["models"]["resalignnet"]["sha256"] == committed["models"]["resalignnet"]["sha256"]);
}

TEST_CASE("shipped install models reproduce the committed installation report's averages",
          "[pretrained][akit]") {
  // docs/results/install/: every row applied with one installation (--install FILE), full with
  // the networks trained on installed data (models/pretrained/install/).
  DVLINIT_REQUIRE_AKIT();
  const auto committed = read_json(kInstallDir / "report.json");
  dvlinit::test::TempDir dir;
  std::string out;
  REQUIRE(dvlinit::test::run(dvlinit::test::tool("dvl_benchmark") + " --data '" +
                                 dvlinit::test::akit_dir().string() +
                                 "' --sensor akit --install '" +
                                 (kInstallDir / "install.json").string() + "' --models '" +
                                 (kPretrained / "install").string() +
                                 "' --threads 1 --quiet --out " + (dir.path / "r").string(),
                             &out) == 0);
  const auto now = read_json(dir.path / "r" / "report.json");
  for (const char* row : {"full", "baseline", "oracle"}) {
    INFO(row);
    REQUIRE(now["average"].contains(row));
    CHECK(now["average"][row]["vrmse_mean"].get<double>() ==
          Approx(committed["average"][row]["vrmse_mean"].get<double>()).margin(1e-6));
  }
  CHECK(now["models"]["dcnet"]["sha256"] == committed["models"]["dcnet"]["sha256"]);
}

TEST_CASE("shipped seed models give the seed rows, without a sigma, as the committed study",
          "[pretrained][akit]") {
  DVLINIT_REQUIRE_AKIT();
  const auto committed =
      read_json(kSource / "docs" / "results" / "seed" / "public" / "report.json");
  dvlinit::test::TempDir dir;
  std::string out;
  // Default rows: the seed rows are among them, from <models>/seed.
  REQUIRE(dvlinit::test::run(dvlinit::test::tool("dvl_benchmark") + " --data '" +
                                 dvlinit::test::akit_dir().string() +
                                 "' --sensor akit --repeats 2 --threads 1 --quiet --out " +
                                 (dir.path / "r").string(),
                             &out) == 0);
  const auto now = read_json(dir.path / "r" / "report.json");
  for (const char* row : {"seed_resalign", "seed_full"}) {
    INFO(row);
    REQUIRE(now["average"].contains(row));
    for (const auto& etc : now["etcs"])
      for (const auto& e : etc["methods"][row]["estimates"]) {
        CHECK(e["euler_deg"].is_array());
        CHECK(e["euler_sigma_deg"].is_null());  // missing, never 0
        CHECK(e["k_sigma"].is_null());
      }
  }
  CHECK(now["seed_models"]["dcnet"]["sha256"] == committed["seed_models"]["dcnet"]["sha256"]);
  // The committed study's rows (5 repeats) from the same files: the first 2 repeats' figures.
  for (const char* row : {"seed_resalign", "seed_full"})
    for (std::size_t i = 0; i < now["etcs"].size(); ++i) {
      INFO(row << " " << now["etcs"][i]["name"]);
      const auto& a = now["etcs"][i]["methods"][row]["vrmse_per_repeat"];
      const auto& b = committed["etcs"][i]["methods"][row]["vrmse_per_repeat"];
      for (std::size_t r = 0; r < a.size(); ++r)
        CHECK(a[r].get<double>() == Approx(b[r].get<double>()).margin(1e-6));
    }
}

TEST_CASE("a sweep runs each window length with the networks trained for it",
          "[pretrained][akit]") {
  DVLINIT_REQUIRE_AKIT();
  dvlinit::test::TempDir dir;
  std::string out;
  REQUIRE(dvlinit::test::run(dvlinit::test::tool("dvl_benchmark") + " --data '" +
                                 dvlinit::test::akit_dir().string() +
                                 "' --sensor akit --repeats 1 --etcs '" +
                                 (kSource / "configs" / "etc_paper.toml").string() +
                                 "' --methods physics,full,seed_full --sweep-window-s 5,10,50 "
                                 "--targets yaw=0.93,pitch=0.01 --threads 1 --quiet --out " +
                                 (dir.path / "r").string(),
                             &out) == 0);
  const auto sweep = read_json(dir.path / "r" / "sweep.json");
  REQUIRE(sweep.size() == 3);
  for (const auto& p : sweep) {
    const double w = p["window_s"].get<double>();
    INFO("window " << w << " s");
    // Every row runs at every length: the 5 s and 10 s networks there, the 25 s ones over
    // sub-windows of 50 s.
    for (const char* row : {"physics", "full", "seed_full"}) CHECK(p["average"].contains(row));
    const std::string sub = w == 50 ? "pretrained/resalignnet.pt"
                                    : "window_" + std::to_string(static_cast<int>(w)) + "s";
    CHECK_THAT(p["models"]["models"]["resalignnet"]["file"].get<std::string>(), Contains(sub));
    const std::string seed_sub = w == 50 ? "seed/resalignnet.pt" : "seed/" + sub;
    CHECK_THAT(p["models"]["seed_models"]["dcnet"]["file"].get<std::string>(),
               Contains(w == 50 ? "seed/dcnet.pt" : seed_sub));
    CHECK(p["median_sigma"]["full"]["yaw_deg"].get<double>() > 0);
    CHECK(p["median_sigma"]["seed_full"]["yaw_deg"].is_null());
  }
  // A shorter window knows less: full's median yaw sigma shrinks with the length.
  CHECK(sweep[0]["median_sigma"]["full"]["yaw_deg"].get<double>() >
        sweep[2]["median_sigma"]["full"]["yaw_deg"].get<double>());
  // Time to target: the shortest window whose median sigma is within it, read here from
  // sweep.json (yaw 0.93 deg: 10 s when written, between the 5 s and 10 s medians); pitch
  // 0.01 deg is within none; seed_full states no sigma.
  const auto targets = read_json(dir.path / "r" / "sweep_targets.json");
  for (const char* row : {"physics", "full"}) {
    INFO(row);
    nlohmann::json first = nullptr;
    for (const auto& p : sweep)
      if (p["median_sigma"][row]["yaw_deg"].get<double>() <= 0.93) {
        first = p["window_s"];
        break;
      }
    CHECK(targets["methods"][row]["yaw"] == first);
    CHECK(targets["methods"][row]["pitch"].is_null());
  }
  CHECK(targets["methods"]["seed_full"]["yaw"] == "no sigma");
  CHECK_THAT(dvlinit::test::read_file(dir.path / "r" / "sweep.md"),
             Contains("## Time to target [s]"));
}

TEST_CASE("end to end on a simulated vehicle no training used: full at the oracle's floor",
          "[pretrained]") {
  // A vehicle of settings no training run used (the fleet is dvl_simulate --fleet 40 --seed 101;
  // the families use seeds 1, 7, 23), chosen before it was run and not tuned: seed 57, 1.8 m/s, a
  // lever arm, a 0.3 s offset, 4 mm/s noise, a current, attitude motion. Both tables. Measured
  // when written: full 0.0262 / 0.0296 m/s against the oracle's 0.0263 / 0.0292 and the baseline's
  // 0.0265 / 0.0291: on this vehicle every method is at the floor, so full against the baseline is
  // within noise (-1.1 % and +1.7 %), and asserting full < baseline would be a coin flip. So is
  // the rotation: the calibration window is straight (the benchmark warns s2/s1 < 0.01), so roll,
  // 2.4-3.4 deg of the 2.5-3.4 deg alignment errors, is its prior's draw for every method. With
  // the installation posterior (issue 38; its errors-in-variables correction adds variance on a
  // 25 s straight window), full was 0.0265 / 0.0298 m/s, 0.7 % and 2.3 % above the oracle. What is
  // asserted: full within 3 % of the oracle, and every term it estimates inside 3 sigma in every
  // repeat. full < baseline is asserted on the average of a fleet of 20 such vehicles (CTest
  // fleet_full_vs_baseline, scripts/fleet_vs_baseline.py).
  // The paper's protocol (--install none), as measured; with --install auto every row's VRMSE
  // halves (each evaluation log's own dt and lever arm) and full is 4 % above the baseline, whose
  // installation comes from the whole calibration log where full's comes from its 25 s window.
  dvlinit::test::TempDir dir;
  std::string out;
  const std::string data = (dir.path / "vehicle").string();
  REQUIRE(dvlinit::test::run(
              dvlinit::test::tool("dvl_simulate") +
                  " --all-scenarios --seed 57 --speed-mps 1.8 --lever-arm-m=0.6,-0.1,0.3 "
                  "--dvl-time-offset-s 0.3 --dvl-noise-std 0.004 --current-mps 0.08 "
                  "--attitude-osc-deg 1.0 --out '" +
                  data + "'",
              &out) == 0);
  for (const char* table : {"etc_paper.toml", "etc_check.toml"}) {
    INFO(table);
    const auto rep = dir.path / table;
    REQUIRE(dvlinit::test::run(
                dvlinit::test::tool("dvl_benchmark") + " --data '" + data +
                    "' --calib 1 --eval 2,3,4,5 --methods baseline,full,oracle --etcs '" +
                    (kSource / "configs" / table).string() +
                    "' --install none --threads 1 --quiet --out '" + rep.string() + "'",
                &out) == 0);
    const auto r = read_json(rep / "report.json");
    const double full = r["average"]["full"]["vrmse_mean"],
                 oracle = r["average"]["oracle"]["vrmse_mean"];
    CHECK(full <= 1.03 * oracle);
    for (const auto& etc : r["etcs"]) {
      const auto& truth = etc["true_terms"];
      for (const auto& e : etc["methods"]["full"]["estimates"]) {
        for (int i = 0; i < 3; ++i) {
          double d = e["euler_deg"][i].get<double>() - truth["euler_deg"][i].get<double>();
          d = std::remainder(d, 360.0);
          CHECK(std::abs(d) <= 3 * e["euler_sigma_deg"][i].get<double>());
          CHECK(std::abs(e["k"][i].get<double>() - truth["k"][i].get<double>()) <=
                3 * e["k_sigma"][i].get<double>());
          CHECK(std::abs(e["b"][i].get<double>() - truth["b"][i].get<double>()) <=
                3 * e["b_sigma"][i].get<double>());
        }
      }
    }
  }
}
