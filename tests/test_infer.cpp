// dvl_infer end to end: a simulated log noised with known terms, initialized
// from a window and applied to logs; and its error paths (message, non-zero
// exit, no partial output).
#include <algorithm>
#include <catch2/catch.hpp>
#include <fstream>
#include <nlohmann/json.hpp>

#include "dvlinit/core/geometry.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using Catch::Matchers::Contains;

namespace {

const std::string kPretrained = std::string(DVLINIT_SOURCE_DIR) + "/models/pretrained";

/// Simulates two lawnmower trajectories and noises them with a known ETC.
void make_noised_logs(const std::filesystem::path& dir, const std::string& etc_toml, double current_mps = 0.05) {
  const std::string current = " --current-mps " + std::to_string(current_mps);
  std::string out;
  REQUIRE(test::run(test::tool("dvl_simulate") + " --scenario lawnmower --id 1 --seed 3 --duration-s 300" + current + " --out " +
                        (dir / "sim").string(), &out) == 0);
  REQUIRE(test::run(test::tool("dvl_simulate") + " --scenario square --id 2 --seed 4 --duration-s 300" + current + " --out " +
                        (dir / "sim").string(), &out) == 0);
  std::ofstream(dir / "etc.toml") << etc_toml;
  REQUIRE(test::run(test::tool("dvl_noise") + " --data " + (dir / "sim").string() + " --etcs " +
                        (dir / "etc.toml").string() + " --etc K --seed 1 --role calib --base gt --out " +
                        (dir / "noised").string(), &out) == 0);
}

const char* kEtc =
    "[[etc]]\nname = \"K\"\neuler_deg = [-2.0, 3.0, 4.0]\nscale_pct = [0.5, 0.5, 0.5]\n"
    "bias_beam = [0.0, 0.0, 0.0, 0.0]\ndvl_std = 0.001\ngnss_std = 0.001\n";

}  // namespace

TEST_CASE("dvl_infer baseline recovers a known rotation and scale on an exciting window", "[infer]") {
  test::TempDir dir;
  make_noised_logs(dir.path, kEtc, 0.3);
  std::string out;
  const auto res = dir.path / "res";
  // Body-frame velocity varies only through sway and heave (0.3 m/s drift here):
  // over 200 s that excites all axes, so the SVD sees the whole rotation.
  REQUIRE(test::run(test::tool("dvl_infer") + " --method baseline --calib " + (dir.path / "noised" / "Trajectory1").string() +
                        " --calib-window-s 200 --apply " + (dir.path / "noised" / "Trajectory2").string() + " --out " +
                        res.string(), &out) == 0);
  nlohmann::json est;
  std::ifstream(res / "estimate.json") >> est;
  const Vec3 e(est["euler_deg"][0], est["euler_deg"][1], est["euler_deg"][2]);
  // Noise 0.001 m/s on ~2 m/s over 200 samples: well under 0.1 deg.
  CHECK(geodesic_angle_deg(euler_deg_to_matrix(e), euler_deg_to_matrix(Vec3(-2, 3, 4))) < 0.1);
  CHECK(est["k"][0].get<double>() == Approx(1.0 / 1.005 - 1.0).margin(5e-4));
  CHECK(std::filesystem::exists(res / "Trajectory2_corrected.csv"));
  CHECK(est["applied"][0]["vrmse_vs_reference"].get<double>() < 0.01);
}

TEST_CASE("dvl_infer with the pretrained models recovers pitch and yaw on a straight window", "[infer]") {
  if (!std::filesystem::exists(kPretrained + "/resalignnet.pt")) {
    WARN("SKIPPED: no pretrained models in models/pretrained");
    return;
  }
  test::TempDir dir;
  make_noised_logs(dir.path, kEtc);
  std::string out;
  const auto res = dir.path / "res";
  REQUIRE(test::run(test::tool("dvl_infer") + " --calib " + (dir.path / "noised" / "Trajectory1").string() +
                        " --apply " + (dir.path / "noised" / "Trajectory1").string() + "," +
                        (dir.path / "noised" / "Trajectory2").string() + " --out " + res.string(), &out) == 0);
  nlohmann::json est;
  std::ifstream(res / "estimate.json") >> est;
  // Trained on A-KIT only, used on simulated data (Sim2Real in reverse): pitch
  // and yaw are observable from a straight window; roll is not.
  CHECK(std::abs(est["euler_deg"][1].get<double>() - 3.0) < 2.0);
  CHECK(std::abs(est["euler_deg"][2].get<double>() - 4.0) < 2.0);
  CHECK(est["models"]["resalignnet"]["sha256"].get<std::string>().size() == 64);
  CHECK(est["applied"].size() == 2);
  // Every term within 2 sigma of the truth (the ETC's angles; k = 1 / 1.005 - 1 on every axis;
  // b = 0), with pitch and yaw taken from the window to well under a degree and the terms no
  // velocity excites on this straight window reported at their prior.
  const Vec3 truth_deg(-2, 3, 4);
  for (int a = 0; a < 3; ++a) {
    INFO("axis " << a);
    CHECK(std::abs(wrap_deg(est["euler_deg"][a].get<double>() - truth_deg[a])) <=
          2 * est["euler_sigma_deg"][a].get<double>());
    CHECK(std::abs(est["k"][a].get<double>() - (1.0 / 1.005 - 1.0)) <=
          2 * est["k_sigma"][a].get<double>());
    CHECK(std::abs(est["b"][a].get<double>()) <= 2 * est["b_sigma"][a].get<double>());
  }
  CHECK(est["euler_sigma_deg"][1].get<double>() < 1.0);
  CHECK(est["euler_sigma_deg"][2].get<double>() < 1.0);
  const auto& u = est["uncertainty"];
  CHECK(u["covariance"]["matrix"].size() == 9);
  CHECK(u["covariance"]["order"][3] == "k_x");
  const auto at_prior = u["at_prior"].get<std::vector<std::string>>();
  for (const char* t : {"k_y", "k_z", "b_y", "b_z"})
    CHECK(std::find(at_prior.begin(), at_prior.end(), t) != at_prior.end());
  for (const char* t : {"pitch", "yaw", "k_x"})
    CHECK(std::find(at_prior.begin(), at_prior.end(), t) == at_prior.end());
  CHECK(est["networks"]["resalignnet"]["euler_deg"].size() == 3);
}

TEST_CASE("dvl_infer error paths: message, non-zero exit, no output", "[infer][cli]") {
  test::TempDir dir;
  make_noised_logs(dir.path, kEtc);
  const std::string calib = (dir.path / "noised" / "Trajectory1").string();
  std::string out;
  SECTION("missing calibration log") {
    CHECK(test::run(test::tool("dvl_infer") + " --method baseline --calib " + (dir.path / "nope.csv").string() +
                        " --out " + (dir.path / "r").string(), &out) != 0);
    CHECK_THAT(out, Contains("nope.csv"));
  }
  SECTION("a model file that is not TorchScript") {
    std::ofstream(dir.path / "fake.pt") << "not a model";
    CHECK(test::run(test::tool("dvl_infer") + " --resalign " + (dir.path / "fake.pt").string() + " --dcnet " +
                        (dir.path / "fake.pt").string() + " --calib " + calib + " --out " + (dir.path / "r").string(),
                    &out) != 0);
    CHECK_THAT(out, Contains("fake.pt"));
  }
  SECTION("a CSV log with a bad header") {
    std::ofstream(dir.path / "log.csv") << "time,dvl_x,dvl_y\n0,1,2\n";
    CHECK(test::run(test::tool("dvl_infer") + " --method baseline --calib " + (dir.path / "log.csv").string() +
                        " --out " + (dir.path / "r").string(), &out) != 0);
    CHECK_THAT(out, Contains("log.csv:1"));
    CHECK_THAT(out, Contains("header"));
  }
  SECTION("a CSV calibration log without reference columns") {
    std::ofstream f(dir.path / "log.csv");
    f << "time,dvl_x,dvl_y,dvl_z\n";
    for (int i = 0; i < 40; ++i) f << i << ",2,0,0\n";
    f.close();
    CHECK(test::run(test::tool("dvl_infer") + " --method baseline --calib " + (dir.path / "log.csv").string() +
                        " --out " + (dir.path / "r").string(), &out) != 0);
    CHECK_THAT(out, Contains("ref_x"));
  }
  SECTION("a log shorter than the calibration window") {
    CHECK(test::run(test::tool("dvl_infer") + " --method baseline --calib " + calib + " --calib-window-s 1000 --out " +
                        (dir.path / "r").string(), &out) != 0);
    CHECK_THAT(out, Contains("calibration window"));
  }
  SECTION("an applied log that does not exist: nothing is written") {
    CHECK(test::run(test::tool("dvl_infer") + " --method baseline --calib " + calib + " --apply " + calib + "," +
                        (dir.path / "missing.csv").string() + " --out " + (dir.path / "r").string(), &out) != 0);
    CHECK_THAT(out, Contains("missing.csv"));
    CHECK_FALSE(std::filesystem::exists(dir.path / "r" / "estimate.json"));
  }
  SECTION("an unknown flag") {
    CHECK(test::run(test::tool("dvl_infer") + " --calib " + calib + " --bogus 1", &out) == 2);
    CHECK_THAT(out, Contains("bogus"));
  }
  CHECK_FALSE(std::filesystem::exists(dir.path / "r" / "estimate.json"));
}
