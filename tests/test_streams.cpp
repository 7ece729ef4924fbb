// Asynchronous streams (spans, sampling, the calibration window), body-frame conventions and CSV
// logs read through a column map (pipeline/streams.hpp, csv_map.hpp, logs.hpp).
#include <catch2/catch.hpp>
#include <fstream>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/csv_map.hpp"
#include "dvlinit/logs/log_trajectory.hpp"
#include "dvlinit/logs/read.hpp"
#include "dvlinit/logs/ros2/mcap.hpp"
#include "dvlinit/logs/streams.hpp"
#include "dvlinit/pipeline/apply_log.hpp"
#include "dvlinit/pipeline/correction.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using namespace dvlinit::pipeline;
using namespace dvlinit::logs;
using Catch::Matchers::Contains;

namespace {

/// v(t) = (2 + 0.1 t, sin t, t / 100) sampled at the given stamps.
Stream ramp_stream(const std::vector<double>& t, const std::string& source = "s") {
  Stream s;
  s.source = source;
  s.t_s = t;
  s.v.resize(static_cast<Eigen::Index>(t.size()), 3);
  for (std::size_t i = 0; i < t.size(); ++i)
    s.v.row(static_cast<Eigen::Index>(i)) << 2 + 0.1 * t[i], std::sin(t[i]), t[i] / 100;
  check_stream(s);
  return s;
}

std::vector<double> stamps(double t0, double t1, double step) {
  std::vector<double> t;
  for (int i = 0; t0 + i * step <= t1 + 1e-9; ++i) t.push_back(t0 + i * step);
  return t;
}

}  // namespace

TEST_CASE("Spans: a dropout or a flagged sample splits them, jitter does not", "[streams]") {
  std::vector<double> t = stamps(0, 100, 1.0);
  for (std::size_t i = 0; i < t.size(); ++i) t[i] += 0.04 * std::sin(7.0 * i);  // +-40 ms jitter
  t.erase(t.begin() + 40, t.begin() + 47);                                      // a 7 s dropout
  Stream s = ramp_stream(t);
  s.valid.assign(s.size(), 1);
  s.valid[70] = 0;  // a message flagged invalid
  const auto spans = valid_spans(s, default_max_gap_s(s));
  REQUIRE(spans.size() == 3);
  CHECK(spans[0].t1_s == Approx(39).margin(0.05));
  CHECK(spans[1].t0_s == Approx(47).margin(0.05));
  CHECK(spans[1].end == 70);
  CHECK(spans[2].begin == 71);
  CHECK(default_max_gap_s(s) == Approx(2.5).margin(0.1));
}

TEST_CASE("sample_at interpolates a slow stream, averages a fast one, never crosses a gap",
          "[streams]") {
  const Stream slow = ramp_stream(stamps(0, 50, 1.0));
  // At 1 Hz grid times between samples: linear interpolation of the neighbours.
  const auto v = sample_at(slow, 10.25, 1.0, 2.5);
  REQUIRE(v);
  CHECK((*v)[0] == Approx(2 + 0.1 * 10.25));
  CHECK((*v)[1] == Approx(0.75 * std::sin(10.0) + 0.25 * std::sin(11.0)));
  CHECK_FALSE(sample_at(slow, -0.5, 1.0, 2.5));  // no extrapolation
  CHECK_FALSE(sample_at(slow, 50.5, 1.0, 2.5));
  // A 50 Hz stream sampled at 1 Hz: the mean of its 51 samples over [t - 0.5, t + 0.5], for the
  // sine sin(t) * sum_k cos(0.02 k) / 51 = 0.9572 sin(t), not its value sin(t).
  const Stream fast = ramp_stream(stamps(0, 50, 0.02));
  const auto f = sample_at(fast, 20.0, 1.0, 0.05);
  REQUIRE(f);
  CHECK((*f)[1] == Approx(std::sin(20.0) * std::sin(51 * 0.01) / std::sin(0.01) / 51).margin(1e-6));
  CHECK((*f)[0] == Approx(4.0).margin(1e-9));
  // A gap: samples 20 s apart are not bridged.
  std::vector<double> t = stamps(0, 10, 1.0), t2 = stamps(30, 40, 1.0);
  t.insert(t.end(), t2.begin(), t2.end());
  const Stream gappy = ramp_stream(t);
  CHECK_FALSE(sample_at(gappy, 20.0, 1.0, 2.5));
  CHECK(sample_at(gappy, 30.0, 1.0, 2.5));
}

TEST_CASE("The calibration window: the first W s inside one span that the reference covers",
          "[streams]") {
  // The DVL has a dropout from 10 to 17 s; the reference starts at 20 s: the window starts at 20 s.
  std::vector<double> t = stamps(0, 10, 1.0), t2 = stamps(17, 80, 1.0);
  t.insert(t.end(), t2.begin(), t2.end());
  const Stream dvl = ramp_stream(t, "log.bag:/dvl/twist");
  const Stream ref = ramp_stream(stamps(20, 80, 0.1), "log.bag:/nav/odom");
  ResampleOptions o;
  o.rate_hz = 1.0;
  const StreamWindow w = calibration_window(dvl, ref, nullptr, 0.0, 25.0, o);
  REQUIRE(w.time_s.size() == 25);
  CHECK(w.time_s.front() == Approx(20.0));
  CHECK(w.span.t0_s == Approx(17.0));
  CHECK_THAT(w.description, Contains("span 2 of 2"));
  // Both streams are the same function: the window's DVL and reference agree (to the averaging).
  CHECK((w.dvl.col(0) - w.ref.col(0)).cwiseAbs().maxCoeff() < 1e-9);
  // No span long enough: the error names the DVL, the reference and the spans.
  CHECK_THROWS_WITH(
      calibration_window(dvl, ref, nullptr, 0.0, 70.0, o),
      Contains("log.bag:/dvl/twist: calibration window: expected 70 s of valid DVL data") &&
          Contains("log.bag:/nav/odom") && Contains("0.000-10.000 s, 17.000-80.000 s"));
}

TEST_CASE("A log as a trajectory: its longest span the reference covers, on one grid, its rates",
          "[streams]") {
  // The DVL at 4 Hz with a dropout from 10 to 17 s; the reference at 50 Hz from 20 to 80 s; a
  // body rate of 0.05 rad/s about z and 0.02 about x (a turn with a bank rate).
  std::vector<double> t = stamps(0, 10, 0.25), t2 = stamps(17, 80, 0.25);
  t.insert(t.end(), t2.begin(), t2.end());
  VehicleLog log;
  log.source = "mission.mcap";
  log.format = "mcap";
  log.dvl = ramp_stream(t, "mission.mcap:/dvl/twist");
  log.ref = ramp_stream(stamps(20, 80, 0.02), "mission.mcap:/nav/odom");
  log.rate_hz = 4.0;
  const std::vector<double> tw = stamps(0, 80, 0.02);
  log.omega = stream_of(
      "mission.mcap:/nav/odom (angular)", tw,
      Series3(
          Eigen::RowVector3d(0.02, 0.0, 0.05).replicate(static_cast<Eigen::Index>(tw.size()), 1)));
  const LogTrajectory lt = log_as_trajectory(log, 2001, 1.0);
  const Trajectory& tr = lt.trajectory;
  CHECK(tr.id == 2001);
  CHECK(tr.rate_hz == Approx(1.0));
  // The span the reference covers, [20, 80], on the 1 Hz grid: 61 samples.
  REQUIRE(tr.size() == 61);
  CHECK(tr.time_s.front() == Approx(20.0));
  CHECK(tr.time_s.back() == Approx(80.0));
  // The reference stands for the truth, the DVL stays the DVL: both the same function here.
  for (std::size_t i = 0; i < tr.size(); i += 7) {
    const auto r = static_cast<Eigen::Index>(i);
    CHECK(tr.v_b_gt(r, 0) == Approx(2 + 0.1 * tr.time_s[i]).margin(1e-9));
    CHECK(tr.v_b_dvl(r, 2) == Approx(tr.time_s[i] / 100).margin(1e-9));
  }
  // The attitude is integrated from the rates: body_rates gives them back.
  REQUIRE(lt.has_body_rates);
  const Series3 w = body_rates(tr);
  CHECK((w.rowwise() - Eigen::RowVector3d(0.02, 0.0, 0.05)).cwiseAbs().maxCoeff() < 1e-9);
  // v_n_gt is v_b_gt turned by that attitude (its norm).
  CHECK(tr.v_n_gt.row(30).norm() == Approx(tr.v_b_gt.row(30).norm()));
  // Without a reference: refused, naming the log.
  VehicleLog no_ref = log;
  no_ref.ref.reset();
  CHECK_THROWS_WITH(log_as_trajectory(no_ref, 1),
                    Contains("mission.mcap") && Contains("expected a reference velocity"));
  // Without a body rate: a constant attitude, said.
  VehicleLog no_rate = log;
  no_rate.omega.reset();
  const LogTrajectory lr = log_as_trajectory(no_rate, 1, 1.0);
  CHECK_FALSE(lr.has_body_rates);
  CHECK(body_rates(lr.trajectory).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("Streams refuse time going backwards and non-finite values", "[streams]") {
  Stream s;
  s.source = "log.bag:/dvl/twist";
  s.t_s = {0, 1, 0.5};
  s.v = Series3::Zero(3, 3);
  CHECK_THROWS_WITH(check_stream(s),
                    Contains("log.bag:/dvl/twist: message 3: time goes backwards"));
  s.t_s = {0, 1, 2};
  s.v(1, 2) = NAN;
  CHECK_THROWS_WITH(check_stream(s), Contains("message 2: expected a finite velocity"));
  s.valid = {1, 0, 1};  // a flagged message may hold anything
  CHECK_NOTHROW(check_stream(s));
}

TEST_CASE(
    "Body frames: the mounting for the vectors as logged, B T A: P T P for a twist in FLU, P T "
    "for a DVL's own FRD axes in an FLU body",
    "[streams][geometry][frames]") {
  Correction c = Correction::from_terms("x", euler_deg_to_matrix(Vec3(2, 3, -4)),
                                        Vec3(0.01, 0.02, 0.03), Vec3(0.001, 0.002, 0.003));
  c.has_covariance = true;
  c.covariance = Mat9::Identity() * 1e-6;
  c.covariance(0, 1) = c.covariance(1, 0) = 5e-7;
  const Mat3 P = flu_frd();
  const Correction f = in_body_frame(c, BodyFrame::flu, P);  // a twist in the body's FLU axes
  CHECK(f.euler_deg().isApprox(Vec3(2, -3, 4), 1e-9));
  CHECK(f.b.isApprox(Vec3(0.001, -0.002, -0.003)));
  CHECK(f.k == c.k);
  CHECK(f.covariance(0, 1) == Approx(-5e-7));  // theta_x, theta_y: the y axis turned
  // The same velocity corrected in either frame is the same vector, turned.
  Series3 v(1, 3);
  v << 2.0, 0.3, -0.1;
  CHECK(((c.apply(v) * P.transpose()) - f.apply(v * P.transpose())).norm() < 1e-12);
  // A DVL logging its own FRD axes in an FLU body: T_d_to_b = P T holds the half turn (roll
  // 180 + 2 deg, pitch and yaw mirrored); the raw FRD vector goes through it and the terms as
  // PROTOCOL states them, v_b = T ((1 + k) .* v) + b, to the corrected FLU vector. The covariance
  // turns as for the twist (theta is a body-frame rotation vector).
  const Correction g = in_body_frame(c, BodyFrame::flu);
  CHECK(g.T_d_to_b->isApprox(P * *c.T_d_to_b, 1e-12));
  CHECK(std::abs(std::remainder(g.euler_deg()[0] - 182.0, 360.0)) < 1e-9);
  CHECK(g.euler_deg().tail<2>().isApprox(Vec3(2, -3, 4).tail<2>(), 1e-9));
  CHECK(g.covariance.isApprox(f.covariance, 1e-12));
  CHECK(g.euler_sigma_deg().isApprox(f.euler_sigma_deg(), 1e-9));
  const Vec3 raw = v.row(0).transpose();
  const Vec3 by_terms = *g.T_d_to_b * ((Vec3::Ones() + g.k).cwiseProduct(raw)) + g.b;
  CHECK((by_terms - P * c.apply(v).row(0).transpose()).norm() < 1e-12);
  CHECK((g.apply(v).row(0).transpose() - by_terms).norm() < 1e-12);
  // Any axes: the map turns as B A_map A.
  const Mat3 A = euler_deg_to_matrix(Vec3(0, 0, 45));
  const Correction h = in_body_frame(c, BodyFrame::frd, A);
  CHECK(h.T_d_to_b->isApprox(*c.T_d_to_b * A, 1e-12));
  CHECK((h.apply(v) - c.apply(v * A.transpose())).norm() < 1e-12);
  CHECK_THROWS_WITH(parse_body_frame("ned", "--body-frame"),
                    Contains("--body-frame: expected frd"));
}

TEST_CASE("A CSV log through a column map: own stamps per stream, blanks, units, FLU, errors",
          "[streams][io]") {
  test::TempDir dir;
  // A merged log: DVL rows and odometry rows interleaved, blanks where a sensor did not report,
  // text columns, times in milliseconds, FLU axes.
  std::ofstream(dir.path / "log.csv") << "t_ms,frame,vx,vy,vz,ux,uy,uz,ok\n"
                                         "0,dvl,2.0,0.1,0.0,,,,1\n"
                                         "50,odom,,,,2.0,0.1,0.0,\n"
                                         "1000,dvl,2.1,0.2,0.1,,,,0\n"
                                         "1050,odom,,,,2.1,0.2,0.1,\n"
                                         "2000,dvl,2.2,0.3,0.2,,,,1\n";
  std::ofstream(dir.path / "map.toml")
      << "[dvl]\ntime = \"t_ms\"\ntime_unit = \"ms\"\nvelocity = [\"vx\", \"vy\", \"vz\"]\n"
         "frame = \"flu\"\nvalid = \"ok\"\n"
         "[reference]\ntime = \"t_ms\"\ntime_unit = \"ms\"\n"
         "velocity = [\"ux\", \"uy\", \"uz\"]\nframe = \"flu\"\n";
  const VehicleLog log = read_mapped_log(dir.path / "log.csv", CsvMap::load(dir.path / "map.toml"));
  CHECK(log.format == "csv-map");
  CHECK(log.body_frame == BodyFrame::flu);
  REQUIRE(log.dvl.size() == 3);
  REQUIRE(log.ref->size() == 2);
  CHECK(log.dvl.t_s[1] == Approx(1.0));
  CHECK(log.ref->t_s[0] == Approx(0.05));
  CHECK(log.dvl.v.row(0).isApprox(Eigen::RowVector3d(2.0, -0.1, -0.0)));  // FLU -> FRD
  CHECK_FALSE(log.dvl.is_valid(1));
  // Errors name the file, table, key and line, or the CSV's line and column.
  std::ofstream(dir.path / "bad.toml")
      << "[dvl]\ntime = \"t_ms\"\ntime_unit = \"minutes\"\nvelocity = [\"vx\", \"vy\", \"vz\"]\n"
         "[reference]\ntime = \"t_ms\"\nvelocity = [\"ux\", \"uy\", \"uz\"]\n";
  CHECK_THROWS_WITH(
      CsvMap::load(dir.path / "bad.toml"),
      Contains(
          "bad.toml: [dvl]: key 'time_unit' (line 3): expected s, ms, us or ns, got 'minutes'"));
  std::ofstream(dir.path / "typo.toml")
      << "[dvl]\ntime = \"t_ms\"\nvelocity = [\"vx\", \"vy\", \"vq\"]\n"
         "[reference]\ntime = \"t_ms\"\nvelocity = [\"ux\", \"uy\", \"uz\"]\n";
  CHECK_THROWS_WITH(read_mapped_log(dir.path / "log.csv", CsvMap::load(dir.path / "typo.toml")),
                    Contains("log.csv:1: header: expected a column 'vq'"));
  std::ofstream(dir.path / "half.csv") << "t_ms,frame,vx,vy,vz,ux,uy,uz,ok\n0,dvl,2.0,,0.0,,,,1\n";
  CHECK_THROWS_WITH(read_mapped_log(dir.path / "half.csv", CsvMap::load(dir.path / "map.toml")),
                    Contains("half.csv:2: dvl: expected all of vx, vy, vz or none of them"));
}

namespace {

/// The fixtures' trajectory (tests/data/ros2/README.md): the DVL's velocity in FRD axes.
Vec3 fixture_v_frd(double t_s) {
  const double tau = t_s - 1700000000.0;
  return Vec3(1 + 0.1 * std::sin(2 * kPi * tau / 10), 0.2, 0.05);
}

/// The largest difference of a stream's valid samples from the fixture's trajectory, with the
/// axes turned by A first.
double fixture_error(const Stream& s, const Mat3& A = Mat3::Identity()) {
  double e = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.valid[i])
      e = std::max(e,
                   (A * fixture_v_frd(s.t_s[i]) - s.v.row(static_cast<Eigen::Index>(i)).transpose())
                       .cwiseAbs()
                       .maxCoeff());
  return e;
}

/// The stamps are seconds since the epoch (1.7e9 s): a double resolves them to 2.4e-7 s, which
/// moves the fixture's velocity (at most 0.063 m/s^2) by 1.5e-8 m/s.
constexpr double kStampTol = 1e-7;

const std::filesystem::path kRos2Fixtures =
    std::filesystem::path(DVLINIT_SOURCE_DIR) / "tests" / "data" / "ros2";

}  // namespace

TEST_CASE("read_log: ROS 2 logs by their magic bytes, each stream in its documented axes",
          "[logs][ros2]") {
  LogOptions o;
  o.topics.reference = "/odom";  // nav_msgs/Odometry, an FLU twist
  o.topics.body_frame = BodyFrame::flu;
  for (const char* file : {"dvl_zstd.mcap", "dvl_lz4.mcap", "jazzy.db3", "humble_db3"}) {
    INFO(file);
    const auto path = (kRos2Fixtures / file).string();
    // marine_acoustic_msgs/Dvl documents its axes (FRD-like): taken as they are.
    o.topics.dvl = std::string(file) == "dvl_zstd.mcap" ? "/dvl/data" : "/dvl/twist";
    o.topics.dvl_frame = o.topics.dvl == "/dvl/twist" ? "frd" : "";  // that twist is FRD
    const VehicleLog log = read_log(path, o);
    CHECK(log.format == (std::string(file).find("mcap") != std::string::npos ? "mcap" : "db3"));
    CHECK(log.dvl_axes == "frd");
    CHECK(fixture_error(log.dvl) < kStampTol);
    REQUIRE(log.ref);
    CHECK(fixture_error(*log.ref) < kStampTol);  // the odometry's FLU twist, turned to FRD
    // The output follows the input: MCAP in, MCAP out; db3 in, a rosbag2 folder of db3 out.
    CHECK(corrected_log_path("out", log).extension() == (log.format == "mcap" ? ".mcap" : ""));
    CHECK(corrected_log_path("out", log, "mcap").extension() == ".mcap");
    CHECK(corrected_log_path("out", log, "csv").extension() == ".csv");
    CHECK_THROWS_WITH(corrected_log_path("out", log, "rosbag"),
                      Contains("--output-format") && Contains("db3") && Contains("rosbag"));
  }
  // A twist without documented axes takes the body's convention (FLU here): the FRD twist read
  // so is mirrored, which --dvl-frame frd undoes and the flu twist does not need.
  o.topics.dvl = "/dvl/twist";
  o.topics.dvl_frame = "";
  const auto mcap = (kRos2Fixtures / "dvl_zstd.mcap").string();
  const VehicleLog mirrored = read_log(mcap, o);
  CHECK(mirrored.dvl_axes == "flu");
  CHECK(fixture_error(mirrored.dvl, flu_frd()) < kStampTol);
  // /dvl/twist_flu is in dvl_flu, which no /tf_static joins to base_link: its axes are not
  // stated, so it is refused without --dvl-frame (PROTOCOL section 1), and read with it.
  o.topics.dvl = "/dvl/twist_flu";
  CHECK_THROWS_WITH(read_log(mcap, o), Contains("in frame 'dvl_flu', not the body's frame "
                                                "'base_link'") &&
                                           Contains("Give --dvl-frame"));
  o.topics.dvl_frame = "flu";
  CHECK(fixture_error(read_log(mcap, o).dvl) < kStampTol);
  o.topics.dvl_frame = "0,0,90";  // any rotation: v_frd = R v_logged
  const VehicleLog turned = read_log(mcap, o);
  CHECK(turned.dvl_axes == "0,0,90");
  CHECK(fixture_error(turned.dvl, euler_deg_to_matrix(Vec3(0, 0, 90)) * flu_frd()) < kStampTol);
  o.topics.dvl = "/no/such/topic";
  o.topics.dvl_frame = "";
  CHECK_THROWS_WITH(read_log(mcap, o), Contains("/no/such/topic"));
}

TEST_CASE("read_log: the mounting /tf_static states, in the axes the DVL is read in",
          "[logs][ros2]") {
  // The fixture's /tf_static: base_link -> dvl_link a half turn about x (FLU body, FRD DVL),
  // at (0.5, 0, -0.3) m; /dvl/twist and /dvl/data are in dvl_link, /dvl/twist_flu in dvl_flu
  // (no transform).
  LogOptions o;
  o.topics.reference = "/odom";
  const auto mcap = (kRos2Fixtures / "dvl_zstd.mcap").string();
  const Mat3 half_turn = flu_frd();
  for (const auto& [topic, dvl_frame, T] :
       {std::make_tuple("/dvl/data", "", Mat3(Mat3::Identity())),  // documented FRD: T = P R
        std::make_tuple("/dvl/twist", "", half_turn),              // read as FLU: T = P R P
        std::make_tuple("/dvl/twist", "frd", Mat3(Mat3::Identity()))}) {
    INFO(topic << " --dvl-frame '" << dvl_frame << "'");
    o.topics.dvl = topic;
    o.topics.dvl_frame = dvl_frame;
    const VehicleLog log = read_log(mcap, o);
    REQUIRE(log.stated_mounting);
    CHECK((log.stated_mounting->T_d_to_b - T).norm() < 1e-12);
    CHECK((log.stated_mounting->lever_arm_m - Vec3(0.5, 0, 0.3)).norm() < 1e-12);
    CHECK(log.stated_mounting->source == "/tf_static base_link -> dvl_link");
  }
  o.topics.dvl = "/dvl/twist_flu";
  o.topics.dvl_frame = "flu";
  CHECK_FALSE(read_log(mcap, o).stated_mounting);  // no transform of dvl_flu: none stated
}

TEST_CASE("read_log: a ROS 2 DVL topic's invalid messages split its spans; the window skips them",
          "[logs][ros2]") {
  // /dvl/data has messages 10 and 11 (2.5 s) with 2 good beams and message 20 (5 s) NaN, both
  // invalid: a window asked for from the start begins in the span after the second gap.
  LogOptions o;
  o.topics.dvl = "/dvl/data";
  o.topics.reference = "/odom";
  const VehicleLog log = read_log((kRos2Fixtures / "dvl_zstd.mcap").string(), o);
  REQUIRE(log.dvl.valid.size() == 80);
  for (std::size_t k = 0; k < 80; ++k) CHECK(log.dvl.valid[k] == (k != 10 && k != 11 && k != 20));
  const StreamWindow w = log_calibration_window(log, 1.0, 0.0, 11.0);
  CHECK(w.time_s.front() - log.dvl.t_s.front() == Approx(5.25));
  CHECK_THAT(w.description, Contains("span 3 of 3: 5.250-19.750 s"));
  CHECK_THROWS_WITH(log_calibration_window(log, 1.0, 0.0, 19.0),
                    Contains("/dvl/data") && Contains("expected 19 s of valid DVL data"));
}

TEST_CASE("write_corrected_log: the input's ROS 2 format out, or the one asked for, read back",
          "[logs][ros2]") {
  // MCAP in: MCAP out (auto) or a db3 folder (--output-format db3); db3 in: a db3 folder.
  const auto [input, format, dvl_topic] =
      GENERATE(std::make_tuple("dvl_zstd.mcap", "auto", "/dvl/data"),
               std::make_tuple("dvl_zstd.mcap", "db3", "/dvl/data"),
               std::make_tuple("jazzy.db3", "auto", "/dvl/twist"));
  INFO(input << " --output-format " << format);
  LogOptions o;
  o.topics.dvl = dvl_topic;
  o.topics.dvl_frame = o.topics.dvl == "/dvl/twist" ? "frd" : "";
  o.topics.reference = "/odom";
  o.topics.body_frame = BodyFrame::flu;
  const VehicleLog in = read_log((kRos2Fixtures / input).string(), o);
  // T_d^b a yaw of 10 deg, k and b non-zero: the output is that map of the DVL, in FLU on the wire.
  const Correction c = Correction::from_terms("t", euler_deg_to_matrix(Vec3(0, 0, 10)),
                                              Vec3(0.01, 0, 0), Vec3(0, 0.002, 0));
  const CorrectedLog corrected = correct_log(in, c, nullptr);
  test::TempDir dir;
  const auto file = corrected_log_path(dir.path, in, format);
  const bool db3 = std::string(format) == "db3" || in.format == "db3";
  CHECK(file.filename() == in.name + (db3 ? "_corrected" : "_corrected.mcap"));
  const std::string estimate = R"({"euler_deg": [0, 0, 10]})";
  {
    OutputSet outputs;
    write_corrected_log(outputs, file, in, corrected, {format, "", estimate});
    outputs.commit();
  }
  if (db3) {
    CHECK(std::filesystem::is_regular_file(file / "metadata.yaml"));
    CHECK(std::filesystem::is_regular_file(file / (in.name + "_corrected_0.db3")));
  } else {
    const auto meta = ros2::McapReader::open(file).metadata();
    REQUIRE(meta.size() == 1);
    CHECK(meta[0].values.at("estimate") == estimate);
  }
  LogOptions back = o;
  back.topics.dvl = back.topics.reference = o.topics.dvl + "_corrected";
  back.topics.dvl_frame = "";
  const VehicleLog out = read_log(file.string(), back);
  CHECK(out.format == (db3 ? "db3" : "mcap"));
  REQUIRE(out.dvl.size() == corrected.time_s.size());
  double err = 0;
  for (std::size_t i = 0; i < out.dvl.size(); ++i) {
    CHECK(std::abs(out.dvl.t_s[i] - corrected.time_s[i]) < 1e-6);
    err = std::max(err, (out.dvl.v.row(static_cast<Eigen::Index>(i)) -
                         corrected.v_b.row(static_cast<Eigen::Index>(i)))
                            .cwiseAbs()
                            .maxCoeff());
  }
  CHECK(err < 1e-12);
  CHECK(corrected.v_b.cwiseAbs().maxCoeff() > 0.1);
}
