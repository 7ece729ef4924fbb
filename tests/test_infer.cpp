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
void make_noised_logs(const std::filesystem::path& dir, const std::string& etc_toml,
                      double current_mps = 0.05) {
  const std::string current = " --current-mps " + std::to_string(current_mps);
  std::string out;
  REQUIRE(test::run(test::tool("dvl_simulate") +
                        " --scenario lawnmower --id 1 --seed 3 --duration-s 300" + current +
                        " --out " + (dir / "sim").string(),
                    &out) == 0);
  REQUIRE(test::run(test::tool("dvl_simulate") +
                        " --scenario square --id 2 --seed 4 --duration-s 300" + current +
                        " --out " + (dir / "sim").string(),
                    &out) == 0);
  std::ofstream(dir / "etc.toml") << etc_toml;
  REQUIRE(test::run(test::tool("dvl_noise") + " --data " + (dir / "sim").string() + " --etcs " +
                        (dir / "etc.toml").string() +
                        " --etc K --seed 1 --role calib --base gt --out " +
                        (dir / "noised").string(),
                    &out) == 0);
}

const char* kEtc =
    "[[etc]]\nname = \"K\"\neuler_deg = [-2.0, 3.0, 4.0]\nscale_pct = [0.5, 0.5, 0.5]\n"
    "bias_beam = [0.0, 0.0, 0.0, 0.0]\ndvl_std = 0.001\ngnss_std = 0.001\n";

/// Debian's interpreter, which writes the ROS 1 bags of these tests with Python's rosbag.
const std::string kPython = "/usr/bin/python3";
constexpr const char* kNoRosbag =
    "/usr/bin/python3 cannot import rosbag (python3-rosbag, python3-geometry-msgs, "
    "python3-nav-msgs)";
bool python_has_rosbag() {
  return test::run(kPython + " -c 'import rosbag, geometry_msgs.msg, nav_msgs.msg'") == 0;
}

}  // namespace

TEST_CASE("dvl_infer baseline recovers a known rotation and scale on an exciting window",
          "[infer]") {
  test::TempDir dir;
  make_noised_logs(dir.path, kEtc, 0.3);
  std::string out;
  const auto res = dir.path / "res";
  // Body-frame velocity varies only through sway and heave (0.3 m/s drift here):
  // over 200 s that excites all axes, so the SVD sees the whole rotation.
  REQUIRE(test::run(test::tool("dvl_infer") + " --method baseline --calib " +
                        (dir.path / "noised" / "Trajectory1").string() +
                        " --calib-window-s 200 --apply " +
                        (dir.path / "noised" / "Trajectory2").string() + " --out " + res.string(),
                    &out) == 0);
  nlohmann::json est;
  std::ifstream(res / "estimate.json") >> est;
  const Vec3 e(est["euler_deg"][0], est["euler_deg"][1], est["euler_deg"][2]);
  // Noise 0.001 m/s on ~2 m/s over 200 samples: well under 0.1 deg.
  CHECK(geodesic_angle_deg(euler_deg_to_matrix(e), euler_deg_to_matrix(Vec3(-2, 3, 4))) < 0.1);
  CHECK(est["k"][0].get<double>() == Approx(1.0 / 1.005 - 1.0).margin(5e-4));
  CHECK(std::filesystem::exists(res / "Trajectory2_corrected.csv"));
  CHECK(est["applied"][0]["vrmse_vs_reference"].get<double>() < 0.01);
  // The baseline has no bias: b is fixed at 0, its sigma missing (null), never 0.
  for (int a = 0; a < 3; ++a) CHECK(est["b_sigma"][a].is_null());
  CHECK(est["uncertainty"]["fixed"] == nlohmann::json::array({"b_x", "b_y", "b_z"}));
  CHECK(est["k_sigma"][0].get<double>() > 0);
}

TEST_CASE("dvl_infer with the pretrained models recovers pitch and yaw on a straight window",
          "[infer]") {
  DVLINIT_NEEDS(std::filesystem::exists(kPretrained + "/resalignnet.pt"),
                "no pretrained models in models/pretrained");
  test::TempDir dir;
  make_noised_logs(dir.path, kEtc);
  std::string out;
  const auto res = dir.path / "res";
  REQUIRE(test::run(test::tool("dvl_infer") + " --calib " +
                        (dir.path / "noised" / "Trajectory1").string() + " --apply " +
                        (dir.path / "noised" / "Trajectory1").string() + "," +
                        (dir.path / "noised" / "Trajectory2").string() + " --out " + res.string(),
                    &out) == 0);
  nlohmann::json est;
  std::ifstream(res / "estimate.json") >> est;
  // Trained on A-KIT only, used on simulated data (Sim2Real in reverse): pitch
  // and yaw are observable from a straight window; roll is not. These pass for any network (the
  // window posterior decides pitch and yaw); that the network's own angles track the truth, roll
  // included, is tests/test_pretrained.cpp's "own angles track the truth".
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
    CHECK(test::run(test::tool("dvl_infer") + " --method baseline --calib " +
                        (dir.path / "nope.csv").string() + " --out " + (dir.path / "r").string(),
                    &out) != 0);
    CHECK_THAT(out, Contains("nope.csv"));
  }
  SECTION("a model file that is not TorchScript") {
    std::ofstream(dir.path / "fake.pt") << "not a model";
    CHECK(test::run(test::tool("dvl_infer") + " --resalign " + (dir.path / "fake.pt").string() +
                        " --dcnet " + (dir.path / "fake.pt").string() + " --calib " + calib +
                        " --out " + (dir.path / "r").string(),
                    &out) != 0);
    CHECK_THAT(out, Contains("fake.pt"));
  }
  SECTION("a CSV log with a bad header") {
    std::ofstream(dir.path / "log.csv") << "time,dvl_x,dvl_y\n0,1,2\n";
    CHECK(test::run(test::tool("dvl_infer") + " --method baseline --calib " +
                        (dir.path / "log.csv").string() + " --out " + (dir.path / "r").string(),
                    &out) != 0);
    CHECK_THAT(out, Contains("log.csv:1"));
    CHECK_THAT(out, Contains("header"));
  }
  SECTION("a CSV calibration log without reference columns") {
    std::ofstream f(dir.path / "log.csv");
    f << "time,dvl_x,dvl_y,dvl_z\n";
    for (int i = 0; i < 40; ++i) f << i << ",2,0,0\n";
    f.close();
    CHECK(test::run(test::tool("dvl_infer") + " --method baseline --calib " +
                        (dir.path / "log.csv").string() + " --out " + (dir.path / "r").string(),
                    &out) != 0);
    CHECK_THAT(out, Contains("ref_x"));
  }
  SECTION("a log shorter than the calibration window") {
    CHECK(test::run(test::tool("dvl_infer") + " --method baseline --calib " + calib +
                        " --calib-window-s 1000 --out " + (dir.path / "r").string(),
                    &out) != 0);
    CHECK_THAT(out, Contains("calibration window"));
  }
  SECTION("an applied log that does not exist: nothing is written") {
    CHECK(test::run(test::tool("dvl_infer") + " --method baseline --calib " + calib + " --apply " +
                        calib + "," + (dir.path / "missing.csv").string() + " --out " +
                        (dir.path / "r").string(),
                    &out) != 0);
    CHECK_THAT(out, Contains("missing.csv"));
    CHECK_FALSE(std::filesystem::exists(dir.path / "r" / "estimate.json"));
  }
  SECTION("an unknown flag") {
    CHECK(test::run(test::tool("dvl_infer") + " --calib " + calib + " --bogus 1", &out) == 2);
    CHECK_THAT(out, Contains("bogus"));
  }
  CHECK_FALSE(std::filesystem::exists(dir.path / "r" / "estimate.json"));
}

TEST_CASE(
    "dvl_infer on ROS bags: the A-KIT estimate in FLU, one corrected message per DVL message, 4 Hz "
    "too",
    "[infer][bags][akit]") {
  DVLINIT_REQUIRE_AKIT();
  const std::string py = kPython;
  DVLINIT_NEEDS(python_has_rosbag(), kNoRosbag);
  test::TempDir dir;
  const auto d = dir.path.string();
  const std::string make =
      py + " " + std::string(DVLINIT_SOURCE_DIR) + "/tests/python/make_bags.py " + d + "/noised ";
  std::string out;
  // The public data noised with ETC1, as A-KIT folders and as bags: the DVL at its own stamps with
  // +-40 ms jitter, the applied log with two dropouts of 7 and 6.5 s, the odometry at 10 Hz in
  // base_link (FLU); and the calibration log at 4 Hz.
  REQUIRE(test::run(test::tool("dvl_noise") + " --data " + test::akit_dir().string() +
                        " --trajectories 7,2 --etcs " + std::string(DVLINIT_SOURCE_DIR) +
                        "/configs/etc_paper.toml --etc ETC1 --role calib --out " + d + "/noised",
                    &out) == 0);
  REQUIRE(
      test::run(make + "7 " + d + "/cal.bag --jitter-s 0.04 --seed 1 --csv-prefix " + d + "/cal",
                &out) == 0);
  REQUIRE(test::run(make + "2 " + d +
                        "/app.bag --jitter-s 0.04 --dropout 100,7 --dropout 250,6.5 --seed 2",
                    &out) == 0);
  REQUIRE(test::run(make + "7 " + d + "/cal4.bag --dvl-rate-hz 4 --seed 3", &out) == 0);
  // --install none: the readers and frames compared like for like (the folders carry no body
  // rate, so --install auto would estimate the lever arm from the bags alone).
  auto infer = [&](const std::string& args, const std::string& res) {
    INFO(args);
    REQUIRE(
        test::run(test::tool("dvl_infer") + " " + args + " --install none --out " + d + "/" + res,
                  &out) == 0);
    nlohmann::json est;
    std::ifstream(d + "/" + res + "/estimate.json") >> est;
    return est;
  };
  const auto folders =
      infer("--calib " + d + "/noised/Trajectory7 --apply " + d + "/noised/Trajectory2", "csv");
  const auto bags = infer("--calib " + d + "/cal.bag --apply " + d + "/app.bag", "bag");
  const auto bags4 = infer("--calib " + d + "/cal4.bag", "bag4");
  const auto mapped = infer("--calib " + d + "/cal.csv --csv-map " +
                                std::string(DVLINIT_SOURCE_DIR) + "/configs/csv_map_rostopic.toml",
                            "map");
  auto T_of = [](const nlohmann::json& e) {
    return euler_deg_to_matrix(Vec3(e["euler_deg"][0], e["euler_deg"][1], e["euler_deg"][2]));
  };
  const Mat3 P = Vec3(1, -1, -1).asDiagonal();
  CHECK(folders["body_frame"] == "frd");
  CHECK(bags["body_frame"] == "flu");
  // The same data: the bag's rotation, in FLU, is P T P of the folders' (jitter, dropouts and the
  // resampled 10 Hz reference move it by a few hundredths of a degree; target 0.5 deg).
  const double diff = geodesic_angle_deg(T_of(bags), P * T_of(folders) * P);
  INFO("bag vs A-KIT folders: " << diff << " deg");
  CHECK(diff < 0.5);
  CHECK(geodesic_angle_deg(T_of(bags4), T_of(bags)) < 0.5);
  CHECK(geodesic_angle_deg(T_of(mapped), T_of(bags)) < 1e-6);  // the rostopic CSVs are the bag
  // One corrected message per DVL message of the applied bag, in base_link.
  const auto& a = bags["applied"][0];
  CHECK(a["messages"] == a["dvl_messages"]);
  CHECK(a["messages"].get<int>() > 380);
  CHECK(bags["ros"]["parent_frame"] == "base_link");
  CHECK(bags["ros"]["child_frame"] == "dvl_link");
  CHECK_THAT(bags["ros"]["static_transform_publisher"].get<std::string>(),
             Contains("base_link dvl_link"));
  REQUIRE(
      test::run(py + " -c \"import rosbag; b = rosbag.Bag('" + d +
                    "/bag/app_corrected.bag'); "
                    "m = [x for _, x, _ in b.read_messages()]; assert len(m) == " +
                    std::to_string(a["messages"].get<int>()) +
                    "; assert m[0].header.frame_id == 'base_link'; "
                    "assert b.get_type_and_topic_info().topics['/dvl/twist_corrected'].msg_type == "
                    "'geometry_msgs/TwistWithCovarianceStamped'\"",
                &out) == 0);
}

TEST_CASE("dvl_infer refuses a window the prior cannot explain, naming --dvl-frame",
          "[infer][cli][prior_check]") {
  // A square run with a strong sway (roll observable), its DVL in FRD: read as FRD it is
  // initialized; read as FLU (--dvl-frame flu: a twist in the DVL's own axes taken for REP-103's)
  // T_d^b would be 180 deg off in roll, far outside the profile's +-7 deg, so the tool exits
  // non-zero, names the frame the data point to, and writes nothing.
  test::TempDir dir;
  std::string out;
  REQUIRE(test::run(test::tool("dvl_simulate") +
                        " --scenario square --id 1 --seed 5 --duration-s 200 --current-mps 0.6 "
                        "--osc-period-s 10 --out " +
                        (dir.path / "sim").string(),
                    &out) == 0);
  const std::string base = test::tool("dvl_infer") + " --data " + (dir.path / "sim").string() +
                           " --calib 1 --method physics --threads 1 --out ";
  REQUIRE(test::run(base + (dir.path / "ok").string(), &out) == 0);
  nlohmann::json est;
  std::ifstream(dir.path / "ok" / "estimate.json") >> est;
  CHECK(est["dvl_axes"] == "frd");
  CHECK(test::run(base + (dir.path / "flu").string() + " --dvl-frame flu", &out) != 0);
  CHECK_THAT(out, Contains("the data and the prior disagree"));
  CHECK_THAT(out, Contains("the data point to --dvl-frame frd"));
  CHECK_THAT(out, Contains("No estimate is given"));
  CHECK_FALSE(std::filesystem::exists(dir.path / "flu" / "estimate.json"));
  CHECK(test::run(base + (dir.path / "bad").string() + " --dvl-frame up", &out) != 0);
  CHECK_THAT(out, Contains("--dvl-frame: expected frd, flu or three Euler angles"));
}

TEST_CASE("dvl_infer on ROS 1 bags written by Python rosbag, the DVL twist in FLU and in FRD",
          "[infer][bags][prior_check][frames]") {
  // Bags written by another implementation (Debian's Python rosbag, tests/python/make_bags.py) of
  // one noised, sway-excited run (roll observable): the DVL twist in REP-103 axes (FLU, frame_id
  // base_link), and in the DVL's own axes (FRD, frame_id dvl_link, as a marine_acoustic_msgs-style
  // driver publishes it), without and with /tf_static. The FLU bag and the FRD bag read with
  // --dvl-frame frd are the same data: the same mounting, and T_d_to_b maps each one's DVL vectors
  // as logged (FRD: with the half turn). The FRD bag with no /tf_static and no flag states no
  // axes: refused, naming the frame, the body's frame and --dvl-frame. With /tf_static's half turn
  // base_link -> dvl_link it is read right with no flag (PROTOCOL section 1).
  const std::string py = kPython;
  DVLINIT_NEEDS(python_has_rosbag(), kNoRosbag);
  test::TempDir dir;
  const auto d = dir.path.string();
  std::string out;
  std::ofstream(dir.path / "etc.toml")
      << "[[etc]]\nname = \"B\"\neuler_deg = [1.0, -4.7, 6.4]\nscale_pct = [0.2, 0.1, 0.1]\n"
         "bias_beam = [0.0001, 0.0002, 0.0001, 0.0001]\ndvl_std = 0.002\ngnss_std = 0.005\n";
  REQUIRE(test::run(test::tool("dvl_simulate") +
                        " --scenario square --id 1 --seed 5 --duration-s 200 --current-mps 0.6 "
                        "--osc-period-s 10 --out " +
                        d + "/sim",
                    &out) == 0);
  REQUIRE(test::run(test::tool("dvl_noise") + " --data " + d + "/sim --etcs " + d +
                        "/etc.toml --etc B --role calib --out " + d + "/noised",
                    &out) == 0);
  const std::string make =
      py + " " + std::string(DVLINIT_SOURCE_DIR) + "/tests/python/make_bags.py " + d + "/noised 1 ";
  REQUIRE(test::run(make + d + "/flu.bag --jitter-s 0.04 --seed 1", &out) == 0);
  REQUIRE(test::run(make + d + "/frd.bag --jitter-s 0.04 --seed 1 --dvl-axes frd", &out) == 0);
  REQUIRE(test::run(make + d + "/tf.bag --jitter-s 0.04 --seed 1 --dvl-axes frd --tf-static " +
                        "half-turn",
                    &out) == 0);
  const std::string infer =
      test::tool("dvl_infer") + " --method physics --threads 1 --calib " + d + "/";
  auto estimate = [&](const std::string& args, const std::string& res) {
    INFO(args);
    REQUIRE(test::run(infer + args + " --out " + d + "/" + res, &out) == 0);
    nlohmann::json est;
    std::ifstream(d + "/" + res + "/estimate.json") >> est;
    return est;
  };
  auto T_of = [](const nlohmann::json& e) {
    Mat3 T;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) T(r, c) = e["T_d_to_b"][r][c].get<double>();
    return T;
  };
  const Mat3 P = Vec3(1, -1, -1).asDiagonal();
  const auto flu = estimate("flu.bag", "flu");
  const auto frd = estimate("frd.bag --dvl-frame frd", "frd");
  CHECK(flu["dvl_axes"] == "flu");
  CHECK(frd["dvl_axes"] == "frd");
  for (int a = 0; a < 3; ++a)
    CHECK(std::abs(flu["internal_frd"]["euler_deg"][a].get<double>() -
                   frd["internal_frd"]["euler_deg"][a].get<double>()) < 1e-9);
  // FLU: P T P; FRD: P T, the half turn of the DVL's axes in it (a roll near 180 deg).
  CHECK((T_of(flu) * P - T_of(frd)).norm() < 1e-9);
  CHECK(std::abs(std::abs(frd["euler_deg"][0].get<double>()) - 180.0) < 10.0);
  CHECK_THAT(frd["ros"]["static_transform_publisher"].get<std::string>(),
             Contains("base_link dvl_link"));
  // No /tf_static, no flag: refused before any estimate, naming what to give.
  CHECK(test::run(infer + "frd.bag --out " + d + "/wrong", &out) != 0);
  CHECK_THAT(out, Contains("in frame 'dvl_link', not the body's frame 'base_link'"));
  CHECK_THAT(out, Contains("Give --dvl-frame flu, frd"));
  CHECK_FALSE(std::filesystem::exists(dir.path / "wrong" / "estimate.json"));
  // /tf_static states the half turn: the right estimate with no flag (target 0.5 deg).
  const auto by_tf = estimate("tf.bag", "tf");
  CHECK(by_tf["nominal_mounting"]["source"] == "/tf_static base_link -> dvl_link");
  for (int a = 0; a < 3; ++a)
    CHECK(std::abs(by_tf["nominal_mounting"]["stated_lever_arm_m"][a].get<double>() -
                   Vec3(0.5, 0, 0.3)[a]) < 1e-12);  // FLU (0.5, 0, -0.3) in FRD
  const double tf_diff = geodesic_angle_deg(T_of(by_tf), T_of(frd));
  INFO("bag with /tf_static against --dvl-frame frd: " << tf_diff << " deg");
  CHECK(tf_diff < 0.5);
}

TEST_CASE("dvl_infer on ROS 2 logs written by Foxglove's libraries, in both DVL conventions",
          "[infer][ros2][prior_check]") {
  // tests/data/ros2 (written by @mcap/core and @foxglove/rosmsg2-serialization, README there):
  // the same DVL velocity as /dvl/twist in FRD, /dvl/twist_flu in FLU and /dvl/data
  // (marine_acoustic_msgs/Dvl, which documents FRD-like axes), the odometry in FLU. Read in the
  // right axes all three give one estimate; /dvl/twist read as the default FLU mirrors the 0.2 m/s
  // lateral velocity (about 22 deg of yaw, beyond generic's 10 deg range): refused, naming the
  // frame. Both storages: MCAP and the rosbag2 SQLite of Jazzy. The window is 8-19 s, where every
  // DVL message of all three topics is valid (the fixtures flag some before).
  const std::string fixtures = std::string(DVLINIT_SOURCE_DIR) + "/tests/data/ros2/";
  test::TempDir dir;
  std::string out;
  for (const std::string file : {"dvl_zstd.mcap", "jazzy.db3"}) {
    INFO(file);
    const std::string infer =
        test::tool("dvl_infer") +
        " --method physics --threads 1 --calib-start-s 8 --calib-window-s 11 --rate-hz 1 "
        "--ref-topic /odom --calib " +
        fixtures + file + " ";
    auto estimate = [&](const std::string& args, const std::string& res) {
      INFO(args);
      const auto o = dir.path / (file + res);
      REQUIRE(test::run(infer + args + " --out " + o.string(), &out) == 0);
      nlohmann::json est;
      std::ifstream(o / "estimate.json") >> est;
      return est;
    };
    std::vector<nlohmann::json> same;
    same.push_back(estimate("--dvl-topic /dvl/twist --dvl-frame frd", "frd"));
    if (file == "dvl_zstd.mcap") {  // the other topics are in the MCAP fixture only
      same.push_back(estimate("--dvl-topic /dvl/twist_flu --dvl-frame flu", "flu"));
      same.push_back(estimate("--dvl-topic /dvl/data", "dvl"));
      CHECK(same[1]["dvl_axes"] == "flu");
      CHECK(same[2]["dvl_axes"] == "frd");
    }
    // The twists give the same estimate to rounding; /dvl/data's to 1e-3 deg: its own invalid
    // messages (2.5-5 s) start its spans elsewhere, so the 1 Hz grid the 4 Hz DVL is averaged
    // onto sits elsewhere (4e-4 deg measured).
    for (std::size_t i = 0; i < same.size(); ++i)
      for (int a = 0; a < 3; ++a)
        CHECK(std::abs(same[i]["internal_frd"]["euler_deg"][a].get<double>() -
                       same[0]["internal_frd"]["euler_deg"][a].get<double>()) <
              (i == 2 ? 1e-3 : 1e-9));
    // The fixture's DVL is the body: T_d_to_b, for the FRD twist as logged, is the half turn.
    CHECK(std::abs(same[0]["internal_frd"]["euler_deg"][2].get<double>()) < 1.0);
    CHECK(std::abs(std::abs(same[0]["euler_deg"][0].get<double>()) - 180.0) < 1.0);
    {
      // Both fixtures' /tf_static state base_link -> dvl_link, a half turn about x: the twist read
      // in the body's axes (FLU) is centred on that mounting, and gives the same installation with
      // no flag: the same T_d_to_b for the same vectors as logged.
      const auto by_tf = estimate("--dvl-topic /dvl/twist", "tf");
      CHECK(by_tf["dvl_axes"] == "flu");
      CHECK(by_tf["nominal_mounting"]["source"] == "/tf_static base_link -> dvl_link");
      for (int a = 0; a < 3; ++a) {
        CHECK(std::abs(by_tf["nominal_mounting"]["stated_lever_arm_m"][a].get<double>() -
                       Vec3(0.5, 0, 0.3)[a]) < 1e-12);  // FLU (0.5, 0, -0.3) in FRD
        for (int b = 0; b < 3; ++b)
          CHECK(std::abs(by_tf["T_d_to_b"][a][b].get<double>() -
                         same[0]["T_d_to_b"][a][b].get<double>()) < 1e-9);
      }
    }
    // Without a stated mounting (a log without /tf_static, or --mounting profile), the prior is
    // the profile's, and the window refuses it.
    CHECK(test::run(infer + "--dvl-topic /dvl/twist --mounting profile --out " +
                        (dir.path / "wrong").string(),
                    &out) != 0);
    CHECK_THAT(out, Contains("the data point to --dvl-frame frd"));
    CHECK_FALSE(std::filesystem::exists(dir.path / "wrong"));
    // The corrected log follows the input (MCAP: MCAP; db3: a rosbag2 folder of db3), or
    // --output-format; each carries the estimate.json it was corrected with.
    const std::string stem = std::filesystem::path(file).stem().string();
    const bool db3 = file == "jazzy.db3";
    for (const std::string format : {"auto", db3 ? "mcap" : "db3"}) {
      INFO(format);
      const auto o = dir.path / ("applied_" + format);
      REQUIRE(test::run(infer + "--dvl-topic /dvl/twist --dvl-frame frd --apply " + fixtures +
                            file + " --output-format " + format + " --out " + o.string(),
                        &out) == 0);
      const bool folder = format == "db3" || (format == "auto" && db3);
      const auto written = o / (stem + (folder ? "_corrected" : "_corrected.mcap"));
      CHECK(std::filesystem::exists(folder ? written / (stem + "_corrected_0.db3") : written));
      nlohmann::json est;
      std::ifstream(o / "estimate.json") >> est;
      CHECK(est["applied"][0]["output"] == written.string());
      CHECK(est["applied"][0]["messages"].get<int>() > 0);
      CHECK(est["applied"][0]["vrmse_vs_reference"].get<double>() < 0.05);
    }
    CHECK(test::run(infer + "--dvl-topic /dvl/twist --dvl-frame frd --output-format rosbag --out " +
                        (dir.path / "badformat").string(),
                    &out) != 0);
    CHECK_THAT(out, Contains("--output-format") && Contains("rosbag"));
  }
}

TEST_CASE("dvl_infer --install auto: each log's own time offset and lever arm, a jump found",
          "[infer][install]") {
  // Two recordings of one vehicle (the DVL 1.9 m behind the INS) whose offsets differ, as after
  // a logger restart: 0.4 s on the calibration log; 1.2 s on the applied one, then 0.4 s from
  // 700 s on. One installation for both (--install FILE) would be wrong on one of them.
  test::TempDir dir;
  std::string out;
  const std::string common =
      " --scenario lawnmower --leg-s 40 --attitude-osc-deg 3 --lever-arm-m=-1.9,0.1,0.3 "
      "--dvl-noise-std 0.005 --rate-hz 1 --out " +
      (dir.path / "sim").string();
  REQUIRE(test::run(test::tool("dvl_simulate") + common +
                        " --id 1 --seed 11 --duration-s 600 --dvl-time-offset-s 0.4",
                    &out) == 0);
  REQUIRE(test::run(test::tool("dvl_simulate") + common +
                        " --id 2 --seed 12 --duration-s 1200 --dvl-time-offset-s 1.2 "
                        "--dvl-time-offset-jump-s=-0.8 --dvl-time-offset-jump-at-s 700",
                    &out) == 0);
  const auto res = dir.path / "res";
  const std::string infer = test::tool("dvl_infer") + " --method physics --calib " +
                            (dir.path / "sim" / "Trajectory1").string() + " --apply " +
                            (dir.path / "sim" / "Trajectory2").string() + " --sensor simulated";
  REQUIRE(test::run(infer + " --install auto --out " + res.string(), &out) == 0);
  INFO(out);
  nlohmann::json est;
  std::ifstream(res / "estimate.json") >> est;
  // The calibration window's own offset (25 s), from the installation posterior: within 3 sigma
  // of the truth, a sigma well below the prior's 0.87 s (the attitude's oscillation shows it).
  const auto& cal = est["installation"];
  CHECK(std::abs(cal["dt_s"].get<double>() - 0.4) < 3 * cal["dt_sigma_s"].get<double>());
  CHECK(cal["dt_sigma_s"].get<double>() < 0.25);
  const auto& ap = est["applied"][0]["install"];
  CHECK(ap["applied"]["dt_s"].get<double>() == Approx(1.2).margin(0.05));
  REQUIRE(ap["applied"]["jumps"].size() == 1);
  CHECK(ap["applied"]["jumps"][0]["at_s"].get<double>() == Approx(700).margin(10));
  CHECK(ap["applied"]["jumps"][0]["dt_s"].get<double>() == Approx(0.4).margin(0.05));
  for (int i = 0; i < 3; ++i) {
    CHECK(ap["source"]["lever_arm"][i] == "log");
    CHECK(ap["applied"]["lever_arm_m"][i].get<double>() ==
          Approx(std::array<double, 3>{-1.9, 0.1, 0.3}[i]).margin(0.05));
  }
  // Against the reference, the applied log is far closer with its own terms than without any.
  REQUIRE(test::run(infer + " --install none --out " + (dir.path / "none").string(), &out) == 0);
  nlohmann::json none;
  std::ifstream(dir.path / "none" / "estimate.json") >> none;
  CHECK(est["applied"][0]["vrmse_vs_reference"].get<double>() <
        0.3 * none["applied"][0]["vrmse_vs_reference"].get<double>());
}

namespace {

/// The JSON lines a tool printed on stdout (one object per line).
std::vector<nlohmann::json> json_lines(const std::filesystem::path& file) {
  std::vector<nlohmann::json> out;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(nlohmann::json::parse(line));
  return out;
}

}  // namespace

TEST_CASE(
    "dvl_watch: each report is the offline estimate of the window ending there; events when a "
    "target is met; a file still being written",
    "[watch][infer]") {
  // A lawnmower in a world current with a lever arm and a DVL time offset (the installation
  // posterior's case). dvl_watch reports every 50 s; its report at 100 s must be dvl_infer's
  // estimate of the first 100 s (sigma (a), this_log), term for term, to 1e-6 relative.
  test::TempDir dir;
  const auto d = dir.path.string();
  std::string out;
  REQUIRE(test::run(test::tool("dvl_simulate") +
                        " --scenario lawnmower --id 1 --seed 11 --duration-s 300 "
                        "--world-current-mps 0.3 --lever-arm-m 0.5,0.1,0.3 --dvl-time-offset-s "
                        "0.3 --dvl-noise-std 0.005 --dvl-misalign-deg 1,-2,3 --out " +
                        d + "/sim",
                    &out) == 0);
  const std::string common =
      " --method physics --sensor simulated --threads 1 --calib " + d + "/sim/Trajectory1 ";
  // (The JSON lines on stdout into a file; the events on stderr into `out`.)
  REQUIRE(test::run("(" + test::tool("dvl_watch") + common + "--every-s 50 --targets " +
                        "yaw=0.2,pitch=0.2,k_x=0.3 --out " + d + "/w > " + d + "/lines.jsonl)",
                    &out) == 0);
  const std::string events = out;
  REQUIRE(test::run(test::tool("dvl_infer") + common + "--calib-window-s 100 --out " + d + "/i",
                    &out) == 0);
  const auto lines = json_lines(dir.path / "lines.jsonl");
  REQUIRE(lines.size() == 6);  // 50, 100, ..., 300 s
  nlohmann::json est, summary;
  std::ifstream(dir.path / "i" / "estimate.json") >> est;
  std::ifstream(dir.path / "w" / "watch.json") >> summary;
  CHECK(summary["reports"].size() == lines.size());
  const auto& at100 = lines[1];
  CHECK(at100["t_s"].get<double>() == 100.0);
  CHECK(at100["sigma"] == "a (this log)");
  REQUIRE(est.contains("this_log"));
  const auto& a = est["this_log"];
  auto same = [](double watch, double offline) {
    return std::abs(watch - offline) <= 1e-6 * std::max(1e-9, std::abs(offline));
  };
  const char* euler[3] = {"roll", "pitch", "yaw"};
  const char* axis[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    INFO("axis " << i);
    const auto& t = at100["terms"];
    CHECK(same(t[euler[i]]["value"], a["euler_deg"][i]));
    CHECK(same(t[euler[i]]["sigma"], a["euler_sigma_deg"][i]));
    CHECK(same(t[std::string("k_") + axis[i]]["value"], 100 * a["k"][i].get<double>()));
    CHECK(same(t[std::string("k_") + axis[i]]["sigma"], 100 * a["k_sigma"][i].get<double>()));
    CHECK(same(t[std::string("b_") + axis[i]]["value"], 1000 * a["b"][i].get<double>()));
    CHECK(same(t[std::string("b_") + axis[i]]["sigma"], 1000 * a["b_sigma"][i].get<double>()));
    CHECK(same(t[std::string("l_") + axis[i]]["value"], a["lever_arm_m"][i]));
    CHECK(same(t[std::string("l_") + axis[i]]["sigma"], a["lever_arm_sigma_m"][i]));
  }
  CHECK(same(at100["terms"]["dt"]["value"], a["dt_s"]));
  CHECK(same(at100["terms"]["dt"]["sigma"], a["dt_sigma_s"]));
  // The time each target was met is the first report whose sigma is within it (read here from the
  // lines, independently of the tool's tracker), with its event line; "not reached" is null.
  std::size_t reached = 0;
  for (const auto& target : summary["targets"]) {
    INFO(target.dump());
    const std::string term = target["term"];
    nlohmann::json first = nullptr;
    for (const auto& l : lines)
      if (!l["terms"][term]["sigma"].is_null() &&
          l["terms"][term]["sigma"].get<double>() <= target["sigma"].get<double>()) {
        first = l["t_s"];
        break;
      }
    CHECK(target["reached_at_s"] == first);
    if (!first.is_null()) {
      ++reached;
      CHECK_THAT(events, Contains(term + " reached"));
    }
  }
  CHECK(reached > 0);  // the case is one where the turns determine something
  CHECK(summary["complete"].get<bool>() == (reached == summary["targets"].size()));

  // --follow: the same folder written in two parts 2 s apart (120 rows, then the rest), watched
  // while it grows (a read between the two files' appends is not readable yet, and read again):
  // the same reports as the whole folder watched at once.
  const std::string src = d + "/sim/Trajectory1/", grow = d + "/grow/Trajectory1/";
  std::filesystem::create_directories(grow);
  for (const char* f : {"DVL_trajectory1.csv", "GT_trajectory1.csv"})
    REQUIRE(test::run(std::string("(head -n 121 ") + src + f + " > " + grow + f + ")", &out) == 0);
  const std::string rest =
      "sleep 2; for f in DVL_trajectory1.csv GT_trajectory1.csv; do tail -n "
      "+122 " +
      src + "$f >> " + grow + "$f; done";
  const std::string watch_cmd = test::tool("dvl_watch") +
                                " --method physics --sensor simulated --threads 1 --calib " + grow +
                                " --every-s 50 --targets yaw=0.2,pitch=0.2,k_x=0.3 --follow "
                                "--poll-s 0.3 --idle-s 4 > " +
                                d + "/follow.jsonl";
  std::ofstream(dir.path / "follow.sh") << "(" << rest << ") &\n"
                                        << watch_cmd << "\nrc=$?\nwait\nexit $rc\n";
  const int follow_rc = test::run("sh " + d + "/follow.sh", &out);
  INFO(out);
  REQUIRE(follow_rc == 0);
  const auto followed = json_lines(dir.path / "follow.jsonl");
  REQUIRE(followed.size() == lines.size());
  for (std::size_t i = 0; i < lines.size(); ++i) {
    INFO("report " << i);
    CHECK(followed[i]["t_s"] == lines[i]["t_s"]);
    CHECK(followed[i]["terms"] == lines[i]["terms"]);
  }
  // Bad targets: named, with the accepted names.
  CHECK(test::run(test::tool("dvl_watch") + common + "--targets heading=0.1", &out) != 0);
  CHECK_THAT(out, Contains("--targets: 'heading=0.1': expected NAME=SIGMA"));
}

TEST_CASE(
    "dvl_plan: candidates ranked by the time to target, predicted against what the turn gives",
    "[plan][infer]") {
  // 100 s straight in a world current, then a 90 deg turn (dvl_simulate's square with a 100 s
  // leg). dvl_plan on the first 100 s predicts each term's sigma (a) after each candidate; the
  // turn's prediction is checked against dvl_infer on the first 135 s (the turn and its ramp),
  // within 1/1.5-1.5 for yaw, pitch and k_x (scripts/plan_check.py measures 20 vehicles).
  test::TempDir dir;
  const auto d = dir.path.string();
  std::string out;
  REQUIRE(test::run(test::tool("dvl_simulate") +
                        " --scenario square --leg-s 100 --duration-s 140 --world-current-mps 0.3 "
                        "--world-current-dir-deg 40 --lever-arm-m 0.5,0.1,0.3 "
                        "--dvl-time-offset-s 0.3 --dvl-noise-std 0.005 --dvl-misalign-deg 1,-2,3 "
                        "--seed 4 --out " +
                        d + "/sim",
                    &out) == 0);
  const std::string common =
      " --method physics --sensor simulated --threads 1 --calib " + d + "/sim/Trajectory1";
  // The current along the track at 100 s, which a straight window cannot tell from the speed:
  // from the simulation's heading there (GT yaw, row 101).
  REQUIRE(
      test::run("awk -F, 'NR == 102 { print $10 }' " + d + "/sim/Trajectory1/GT_trajectory1.csv",
                &out) == 0);
  const double yaw = std::stod(out);
  const double along = 0.3 * std::cos(40 * kDegToRad - yaw);
  REQUIRE(test::run(test::tool("dvl_plan") + common + " --calib-window-s 100 --current-along-mps " +
                        std::to_string(along) + " --out " + d + "/p",
                    &out) == 0);
  CHECK_THAT(out, Contains("| rank | manoeuvre |"));
  nlohmann::json plan, est;
  std::ifstream(dir.path / "p" / "plan.json") >> plan;
  REQUIRE(plan["ranking"].size() == 6);
  // Ranked: every candidate meeting all targets before those that do not, faster first.
  double last = 0;
  bool unmet_seen = false;
  for (const auto& r : plan["ranking"]) {
    if (r["all_met_s"].is_null()) {
      unmet_seen = true;
      continue;
    }
    CHECK_FALSE(unmet_seen);
    CHECK(r["all_met_s"].get<double>() >= last);
    last = r["all_met_s"].get<double>();
    for (const auto& [term, sigma] : r["sigma_after"].items())
      if (!sigma.is_null() && !plan["now"][term].is_null())
        CHECK(sigma.get<double>() <= plan["now"][term].get<double>() * (1 + 1e-9));
  }
  REQUIRE(test::run(test::tool("dvl_infer") + common + " --calib-window-s 135 --out " + d + "/i",
                    &out) == 0);
  std::ifstream(dir.path / "i" / "estimate.json") >> est;
  nlohmann::json turn;
  for (const auto& r : plan["ranking"])
    if (r["text"] == "turn by 90 deg") turn = r;
  REQUIRE(turn.is_object());
  CHECK(turn["duration_s"].get<double>() == Approx(35.0));
  const auto& a = est["this_log"];
  const double ratios[3] = {
      turn["sigma_after"]["yaw"].get<double>() / a["euler_sigma_deg"][2].get<double>(),
      turn["sigma_after"]["pitch"].get<double>() / a["euler_sigma_deg"][1].get<double>(),
      turn["sigma_after"]["k_x"].get<double>() / (100 * a["k_sigma"][0].get<double>())};
  for (const double r : ratios) {
    INFO("predicted / achieved " << r);
    CHECK(r > 1 / 1.5);
    CHECK(r < 1.5);
  }
  // estimate.json's advice: the weakest term against its target and the candidate that narrows
  // it most (never wider than now).
  const auto& advice = est["advice"];
  REQUIRE(advice.is_object());
  CHECK(advice["sigma_after"].get<double>() <= advice["sigma_now"].get<double>() * (1 + 1e-9));
  // The weakest of the default targets (yaw, pitch 0.1 deg, roll 0.5 deg, k_x 0.1 %), read here
  // from this_log.
  const std::pair<const char*, double> ratio[4] = {
      {"yaw", a["euler_sigma_deg"][2].get<double>() / 0.1},
      {"pitch", a["euler_sigma_deg"][1].get<double>() / 0.1},
      {"roll", a["euler_sigma_deg"][0].get<double>() / 0.5},
      {"k_x", 100 * a["k_sigma"][0].get<double>() / 0.1}};
  const auto weakest =
      *std::max_element(std::begin(ratio), std::end(ratio),
                        [](const auto& x, const auto& y) { return x.second < y.second; });
  CHECK(advice["weakest_term"] == weakest.first);
  CHECK_THAT(advice["text"].get<std::string>(),
             Contains(advice["weakest_term"].get<std::string>()));
  CHECK(test::run(test::tool("dvl_plan") + common + " --manoeuvres hover:3", &out) != 0);
  CHECK_THAT(out, Contains("--manoeuvres: 'hover:3': expected KIND:AMOUNT"));
}

TEST_CASE("dvl_navigate: a 1 % scale error drifts 1 % of the first leg; corrected, none",
          "[navigate][infer]") {
  // A lawnmower whose recorded DVL reads 1 % long along x (no noise, no current): dead-reckoned
  // as recorded, the first straight leg's end is 1 % of its distance off; the reciprocal legs
  // cancel most of it by the end. With the exact correction (estimate.json's A = diag(1/1.01, 1,
  // 1)), no drift. Against the log's position and against the integral of its velocity alike
  // (the simulator integrates one into the other).
  test::TempDir dir;
  const auto d = dir.path.string();
  std::string out;
  REQUIRE(test::run(test::tool("dvl_simulate") +
                        " --scenario lawnmower --duration-s 400 --leg-s 90 --current-mps 0 "
                        "--attitude-osc-deg 0 --dvl-scale-pct 1,0,0 --seed 3 --out " +
                        d + "/sim",
                    &out) == 0);
  std::ofstream(dir.path / "exact.json")
      << "{\"body_frame\": \"frd\", \"dvl_axes\": \"frd\", \"correction\": {\"A\": [[" << 1 / 1.01
      << ", 0, 0], [0, 1, 0], [0, 0, 1]], \"c\": [0, 0, 0]}}\n";
  REQUIRE(test::run(test::tool("dvl_navigate") + " --data " + d + "/sim --trajectories 1 " +
                        "--estimate exact=" + d + "/exact.json --out " + d + "/nav",
                    &out) == 0);
  nlohmann::json nav;
  std::ifstream(dir.path / "nav" / "navigation.json") >> nav;
  const auto& m = nav["trajectories"][0]["methods"];
  for (const char* ref : {"against_position", "against_velocity_integral"}) {
    INFO(ref);
    const auto& rec = m["recorded"][ref];
    REQUIRE(rec["leg_ends"].size() >= 2);
    CHECK(rec["leg_ends"][0]["pct"].get<double>() == Approx(1.0).margin(0.05));
    CHECK(rec["final_pct"].get<double>() < 0.5 * rec["leg_ends"][0]["pct"].get<double>());
    const auto& ex = m["exact"][ref];
    CHECK(ex["final_pct"].get<double>() < 0.01);
    CHECK(ex["largest_pct"].get<double>() < 0.01);
  }
  // A bad estimate file: named, with what was expected.
  std::ofstream(dir.path / "bad.json") << "{\"correction\": {\"A\": [1, 2]}}\n";
  CHECK(test::run(test::tool("dvl_navigate") + " --data " + d + "/sim --trajectories 1 " +
                      "--estimate bad=" + d + "/bad.json --out " + d + "/nav2",
                  &out) != 0);
  CHECK_THAT(out, Contains("bad.json: correction: expected A (3 x 3) and c (3)"));
}
