// Edge cases of vehicle logs (issue 29, item 4), each with its clear error or its correct result:
// the DVL twist in FRD and in FLU axes, a gap inside the calibration window, an empty or absent
// DVL topic, duplicate and swapped stamps, and files cut off mid-record. The logs are written
// here from one simulated recording (core/simulate.hpp): a CSV through a column map and an MCAP
// of the project's own writer (ros2::McapWriter); ROS 1 bags of Python's rosbag are
// tests/test_infer.cpp's, a bag of our writer is cut off here. The library (logs::read_log)
// gives the numbers; dvl_infer the user-visible errors (exit 1-127, stderr naming the
// file, topic or line).
#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/geometry.hpp"
#include "dvlinit/core/simulate.hpp"
#include "dvlinit/logs/read.hpp"
#ifdef DVLINIT_WITH_ROS1
#include "dvlinit/logs/ros1.hpp"
#endif
#include "dvlinit/logs/ros2/mcap_writer.hpp"
#include "dvlinit/logs/ros2/messages.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using namespace dvlinit::logs;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

/// The DVL's true mounting: T_d^b = R(1, -2, 3) deg (FRD).
const Vec3 kTrueEulerDeg(1.0, -2.0, 3.0);
constexpr std::int64_t kT0ns = 1700000000LL * 1000000000LL;

/// One recording at 1 Hz: the body velocity (FRD) and the DVL's (its own axes, FRD).
struct Recording {
  std::vector<double> t;
  Series3 v_b, v_d;
};

/// A square run with a strong sway (roll observable), as tests/test_infer.cpp's refusal case.
Recording recording(double duration_s = 200) {
  sim::SimOptions o;
  o.scenario = sim::Scenario::square;
  o.duration_s = duration_s;
  o.current_mps = 0.6;
  o.osc_period_s = 10;
  o.seed = 5;
  const Trajectory tr = sim::simulate(o);
  Recording r;
  r.t = tr.time_s;
  for (double& t : r.t) t -= tr.time_s.front();
  r.v_b = tr.v_b_gt;
  r.v_d = tr.v_b_gt * euler_deg_to_matrix(kTrueEulerDeg);  // rows: v_d^T = v_b^T T
  return r;
}

/// What to do to the DVL messages of a written log.
struct Edits {
  double gap_from_s = -1, gap_to_s = -1;  ///< DVL messages in [from, to) left out
  int duplicate = -1;                     ///< this DVL message written twice, same stamp
  int swap = -1;                          ///< this message and the next: stamps swapped
  bool swap_in_file = false;              ///< MCAP: written in swapped order, log times kept
};

bool in_gap(const Edits& e, double t) { return t >= e.gap_from_s && t < e.gap_to_s; }

/// The DVL message order: index i of the recording for each message written.
std::vector<std::size_t> dvl_order(const Recording& r, const Edits& e) {
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < r.t.size(); ++i) {
    if (in_gap(e, r.t[i])) continue;
    order.push_back(i);
    if (static_cast<int>(i) == e.duplicate) order.push_back(i);
  }
  return order;
}

/// Seconds as the window descriptions print them ("15.000").
std::string secs(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

Vec3 row(const Series3& s, std::size_t i) {
  return s.row(static_cast<Eigen::Index>(i)).transpose();
}

/// A merged CSV (one row per second: the DVL's columns, blank in a gap, and the reference's), the
/// DVL in `dvl` axes, the body in `body` axes.
void write_csv(const fs::path& file, const Recording& r, BodyFrame dvl, BodyFrame body,
               const Edits& e = {}) {
  std::ofstream f(file);
  f << "t,vx,vy,vz,ux,uy,uz\n";
  const Mat3 A = to_frd(dvl), P = to_frd(body);  // both their own inverses
  std::vector<std::size_t> rows;
  for (std::size_t i = 0; i < r.t.size(); ++i) {
    rows.push_back(i);
    if (static_cast<int>(i) == e.duplicate) rows.push_back(i);
  }
  if (e.swap >= 0) std::swap(rows[static_cast<std::size_t>(e.swap)], rows[e.swap + 1u]);
  f.precision(17);
  for (const std::size_t i : rows) {
    const Vec3 d = A * row(r.v_d, i), b = P * row(r.v_b, i);
    f << r.t[i] << ',';
    if (in_gap(e, r.t[i]))
      f << ",,,";
    else
      f << d.x() << ',' << d.y() << ',' << d.z() << ',';
    f << b.x() << ',' << b.y() << ',' << b.z() << '\n';
  }
}

/// Its column map.
void write_map(const fs::path& file, const std::string& dvl_frame, const std::string& body_frame) {
  std::ofstream(file) << "[dvl]\ntime = \"t\"\nvelocity = [\"vx\", \"vy\", \"vz\"]\nframe = \""
                      << dvl_frame
                      << "\"\n[reference]\ntime = \"t\"\nvelocity = [\"ux\", \"uy\", \"uz\"]\n"
                         "frame = \""
                      << body_frame << "\"\n";
}

/// An MCAP of our writer: /dvl/twist (the DVL's own axes, FRD), /dvl/twist_flu (the same in FLU
/// axes), /nav/twist (the reference, FLU body, base_link), all TwistWithCovarianceStamped, and
/// /dvl/empty (a channel without messages); the edits on both DVL topics.
void write_mcap_log(const fs::path& file, const Recording& r, const Edits& e = {},
                    std::size_t chunk_bytes = 1024 * 1024) {
  std::ofstream out(file, std::ios::binary);
  ros2::McapWriterOptions opt;
  opt.chunk_bytes = chunk_bytes;
  ros2::McapWriter w(out, opt);
  const auto type = ros2::MessageType::twist_with_covariance_stamped;
  const auto schema = w.add_schema(ros2::type_name(type), "ros2msg", ros2::definition_text(type));
  const auto frd = w.add_channel(schema, "/dvl/twist", "cdr");
  const auto flu = w.add_channel(schema, "/dvl/twist_flu", "cdr");
  const auto ref = w.add_channel(schema, "/nav/twist", "cdr");
  w.add_channel(schema, "/dvl/empty", "cdr");
  const Mat3 P = flu_frd();
  auto stamp = [&](std::size_t i) { return kT0ns + std::llround(r.t[i] * 1e9); };
  auto put = [&](std::uint16_t channel, std::int64_t stamp_ns, std::uint64_t log_ns,
                 const std::string& frame, const Vec3& v) {
    ros2::TwistOut m;
    m.stamp_ns = stamp_ns;
    m.frame_id = frame;
    m.linear = v;
    m.linear_covariance = Mat3::Identity() * 1e-4;
    const auto bytes = ros2::encode_twist_with_covariance(m);
    w.add_message(channel, log_ns, log_ns, bytes.data(), bytes.size());
  };
  // slot: the recording index each DVL message is written beside (with the reference of that
  // second); content: the message written there (a swap exchanges two, stamps and values).
  const std::vector<std::size_t> slot = dvl_order(r, e);
  std::vector<std::size_t> content = slot;
  std::vector<std::uint64_t> logged;  // log times: received in the order written
  for (const std::size_t i : slot) logged.push_back(static_cast<std::uint64_t>(stamp(i)));
  if (e.swap >= 0) {
    const auto k = static_cast<std::size_t>(e.swap);
    std::swap(content[k], content[k + 1]);
    if (e.swap_in_file) std::swap(logged[k], logged[k + 1]);  // each with its own log time
  }
  std::size_t next = 0;
  for (std::size_t i = 0; i < r.t.size(); ++i) {
    put(ref, stamp(i), static_cast<std::uint64_t>(stamp(i)), "base_link", P * row(r.v_b, i));
    for (; next < slot.size() && slot[next] == i; ++next) {
      const std::size_t c = content[next];
      put(frd, stamp(c), logged[next], "dvl_link", row(r.v_d, c));
      put(flu, stamp(c), logged[next], "dvl_flu", P * row(r.v_d, c));
    }
  }
  w.finish();
}

/// Runs a tool that must refuse: exit 1-127 (an error, not a crash or a signal).
void check_refused(const std::string& cmd, std::string& out) {
  INFO(cmd);
  const int rc = test::run(cmd, &out);
  INFO(out);
  CHECK(rc > 0);
  CHECK(rc < 128);
}

nlohmann::json read_json(const fs::path& file) {
  nlohmann::json j;
  std::ifstream(file) >> j;
  return j;
}

Vec3 euler_of(const nlohmann::json& est) {
  return Vec3(est["euler_deg"][0], est["euler_deg"][1], est["euler_deg"][2]);
}
/// The mounting with both frames FRD (estimate.json internal_frd, PROTOCOL section 1).
Vec3 internal_euler_of(const nlohmann::json& est) { return euler_of(est["internal_frd"]); }

/// dvl_infer --method physics on a calibration log; the estimate (a failure ends the case).
struct Infer {
  fs::path dir;
  std::string out;
  nlohmann::json operator()(const std::string& args, const std::string& name) {
    const fs::path res = dir / name;
    const std::string cmd = test::tool("dvl_infer") + " --method physics --threads 1 --calib " +
                            args + " --out " + res.string();
    INFO(cmd);
    const int rc = test::run(cmd, &out);
    INFO(out);
    REQUIRE(rc == 0);
    return read_json(res / "estimate.json");
  }
  /// The same, expected to be refused.
  std::string refused(const std::string& args) {
    check_refused(test::tool("dvl_infer") + " --method physics --threads 1 --calib " + args +
                      " --out " + (dir / "refused").string(),
                  out);
    CHECK_FALSE(fs::exists(dir / "refused" / "estimate.json"));
    return out;
  }
};

}  // namespace

TEST_CASE("Log edges: the DVL twist in FRD and in FLU axes, CSV map and our MCAP",
          "[logs][edges][prior_check]") {
  // tests/test_infer.cpp covers A-KIT folders (--dvl-frame flu refused), ROS 1 bags of Python's
  // rosbag and ROS 2 logs of Foxglove's writer; here the CSV column map and our own MCAP writer.
  const Recording rec = recording();
  test::TempDir dir;
  const fs::path d = dir.path;
  Infer infer{d, {}};
  // The CSV: the DVL in its own axes (FRD) or in FLU, the body in FLU (a ROS export), or all FRD.
  write_csv(d / "frd.csv", rec, BodyFrame::frd, BodyFrame::flu);
  write_csv(d / "flu.csv", rec, BodyFrame::flu, BodyFrame::flu);
  write_csv(d / "all_frd.csv", rec, BodyFrame::frd, BodyFrame::frd);
  write_map(d / "map_frd.toml", "frd", "flu");
  write_map(d / "map_flu.toml", "flu", "flu");
  write_map(d / "map_all_frd.toml", "frd", "frd");
  const std::string map = " --csv-map " + d.string() + "/map_";
  const auto frd = infer(d.string() + "/frd.csv" + map + "frd.toml", "csv_frd");
  const auto flu = infer(d.string() + "/flu.csv" + map + "flu.toml", "csv_flu");
  // The map says flu, --dvl-frame frd overrides it: the FRD columns read right.
  const auto flag = infer(d.string() + "/frd.csv" + map + "flu.toml --dvl-frame frd", "csv_flag");
  const auto all_frd = infer(d.string() + "/all_frd.csv" + map + "all_frd.toml", "csv_all");
  CHECK(frd["dvl_axes"] == "frd");
  CHECK(flu["dvl_axes"] == "flu");
  CHECK(flag["dvl_axes"] == "frd");
  CHECK(frd["body_frame"] == "flu");
  CHECK(all_frd["body_frame"] == "frd");
  const Vec3 e_frd = euler_of(frd), e_flu = euler_of(flu), e_flag = euler_of(flag);
  // One mounting (internal_frd: both frames FRD); T_d_to_b for the vectors as each log gives them
  // (PROTOCOL section 1): the FRD columns in an FLU body P T (the half turn in it), the FLU ones
  // P T P.
  CHECK((internal_euler_of(frd) - internal_euler_of(flu)).cwiseAbs().maxCoeff() < 1e-9);
  CHECK((e_frd - e_flag).cwiseAbs().maxCoeff() < 1e-9);
  CHECK(std::abs(std::abs(e_frd[0]) - 180.0) < 10.0);
  // Given in the body's frame: FLU's [phi, -theta, -psi] is FRD's [phi, theta, psi], the truth.
  const Vec3 e_all = euler_of(all_frd);
  CHECK((Vec3(e_flu[0], -e_flu[1], -e_flu[2]) - e_all).cwiseAbs().maxCoeff() < 1e-9);
  INFO("estimate (FRD body) " << e_all.transpose() << ", truth " << kTrueEulerDeg.transpose());
  CHECK(geodesic_angle_deg(euler_deg_to_matrix(e_all), euler_deg_to_matrix(kTrueEulerDeg)) < 0.1);
  // The FRD columns read as FLU (the map's frame, or --dvl-frame): refused, naming the frame.
  for (const std::string& args : {d.string() + "/frd.csv" + map + "flu.toml",
                                  d.string() + "/frd.csv" + map + "frd.toml --dvl-frame flu"}) {
    INFO(args);
    const std::string out = infer.refused(args);
    CHECK_THAT(out, Contains("The DVL's axes were read as flu"));
    CHECK_THAT(out, Contains("the data point to --dvl-frame frd"));
  }

  // Our MCAP: /dvl/twist in the DVL's axes (FRD), /dvl/twist_flu in FLU, the reference in FLU.
  write_mcap_log(d / "rec.mcap", rec);
  const std::string mcap = d.string() + "/rec.mcap --ref-topic /nav/twist --dvl-topic ";
  const auto m_frd = infer(mcap + "/dvl/twist --dvl-frame frd", "mcap_frd");
  const auto m_flu = infer(mcap + "/dvl/twist_flu --dvl-frame flu", "mcap_flu");
  CHECK(m_frd["dvl_axes"] == "frd");
  CHECK(m_flu["dvl_axes"] == "flu");
  CHECK(m_flu["body_frame"] == "flu");
  CHECK((internal_euler_of(m_frd) - internal_euler_of(m_flu)).cwiseAbs().maxCoeff() < 1e-9);
  CHECK((euler_of(m_flu) - e_flu).cwiseAbs().maxCoeff() < 1e-6);
  // The same recording as the CSV: the same estimate, to the stamps' rounding to ns.
  CHECK((euler_of(m_frd) - e_frd).cwiseAbs().maxCoeff() < 1e-6);
  // A twist in a frame other than the body's, no /tf_static, no flag: its axes are not stated,
  // refused before any estimate, whichever axes it holds.
  for (const std::string topic : {"/dvl/twist", "/dvl/twist_flu"}) {
    const std::string out = infer.refused(mcap + topic);
    CHECK_THAT(out, Contains("not the body's frame 'base_link'"));
    CHECK_THAT(out, Contains("Give --dvl-frame flu, frd or 'phi,theta,psi'"));
  }
  infer.refused(mcap + "/dvl/twist_flu --dvl-frame frd");
  CHECK_THAT(infer.out, Contains("the data point to --dvl-frame flu"));
}

TEST_CASE("Log edges: a gap in the calibration window: the window is taken after it, never across",
          "[logs][edges][streams]") {
  // 5 s of missing DVL messages 10 s into the log (t = 10-14 s; the last before at 9 s, the first
  // after at 15 s): the 25 s window from the start lies in span 2, from 15 s.
  const Recording rec = recording();
  test::TempDir dir;
  const fs::path d = dir.path;
  Edits gap;
  gap.gap_from_s = 10;
  gap.gap_to_s = 15;
  write_csv(d / "gap.csv", rec, BodyFrame::frd, BodyFrame::flu, gap);
  write_map(d / "map.toml", "frd", "flu");
  write_mcap_log(d / "gap.mcap", rec, gap);
  LogOptions csv;
  csv.csv_map = d / "map.toml";
  LogOptions mcap;
  mcap.topics.dvl = "/dvl/twist";
  mcap.topics.dvl_frame = "frd";
  mcap.topics.reference = "/nav/twist";
  for (const auto& [file, options] :
       {std::make_pair(d / "gap.csv", csv), std::make_pair(d / "gap.mcap", mcap)}) {
    INFO(file);
    const VehicleLog log = read_log(file.string(), options);
    REQUIRE(log.dvl.size() == rec.t.size() - 5);
    for (const double start : {0.0, 5.0}) {  // from 5 s: 5-9 s is too short as well
      INFO("--calib-start-s " << start);
      const StreamWindow w = log_calibration_window(log, 1.0, start, 25.0);
      REQUIRE(w.time_s.size() == 25);
      CHECK(w.time_s.front() - log.dvl.t_s.front() == Approx(15.0).margin(1e-6));
      CHECK(w.span.t0_s - log.dvl.t_s.front() == Approx(15.0).margin(1e-6));
      CHECK_THAT(w.description, Contains("25 s from 15.000 s after the first DVL stamp (span 2 of "
                                         "2: 15.000-" +
                                         secs(rec.t.back()) + " s)"));
      // Each window sample is the DVL message at its time, as written: nothing interpolated.
      for (std::size_t i = 0; i < w.time_s.size(); ++i)
        CHECK((w.dvl.row(static_cast<Eigen::Index>(i)).transpose() - row(rec.v_d, 15 + i))
                  .cwiseAbs()
                  .maxCoeff() < 1e-12);
    }
    // A window from 8 s cannot start at 8 s (its 25 s would cross the gap): it starts at 15 s.
    CHECK(log_calibration_window(log, 1.0, 8.0, 25.0).time_s.front() - log.dvl.t_s.front() ==
          Approx(15.0).margin(1e-6));
  }
  // dvl_infer says where the window is.
  Infer infer{d, {}};
  const auto est = infer(d.string() + "/gap.csv --csv-map " + d.string() + "/map.toml", "gap");
  CHECK_THAT(est["calibration"]["window"].get<std::string>(),
             Contains("from 15.000 s after the first DVL stamp (span 2 of 2"));
  // A 40 s log with the same gap has spans of 9 s and about 24 s: a 30 s window fits in neither.
  const Recording shorter = recording(40);
  write_csv(d / "short.csv", shorter, BodyFrame::frd, BodyFrame::flu, gap);
  const std::string out = infer.refused(d.string() + "/short.csv --csv-map " + d.string() +
                                        "/map.toml --calib-window-s 30");
  CHECK_THAT(out, Contains("short.csv (dvl: vx, vy, vz): calibration window: expected 30 s of "
                           "valid DVL data from 0 s on, inside one span"));
  CHECK_THAT(out, Contains("0.000-9.000 s, 15.000-" + secs(shorter.t.back()) + " s"));
  // The plain CSV layout (time,dvl_x,...) is a regular log: a gap is refused at its line.
  {
    std::ofstream f(d / "plain.csv");
    f << "time,dvl_x,dvl_y,dvl_z,ref_x,ref_y,ref_z\n";
    for (std::size_t i = 0; i < rec.t.size(); ++i)
      if (!in_gap(gap, rec.t[i]))
        f << rec.t[i] << ',' << rec.v_d(i, 0) << ',' << rec.v_d(i, 1) << ',' << rec.v_d(i, 2) << ','
          << rec.v_b(i, 0) << ',' << rec.v_b(i, 1) << ',' << rec.v_b(i, 2) << '\n';
  }
  const std::string plain = infer.refused(d.string() + "/plain.csv");
  CHECK_THAT(plain, Contains("plain.csv:12:1: time: expected a regular step of 1 s"));
  CHECK_THAT(plain, Contains("(a gap of about 5 samples)"));
}

TEST_CASE("Log edges: an empty or absent DVL topic or column is an error naming it and the file",
          "[logs][edges]") {
  const Recording rec = recording(60);
  test::TempDir dir;
  const fs::path d = dir.path;
  write_mcap_log(d / "rec.mcap", rec);
  Infer infer{d, {}};
  const std::string mcap = d.string() + "/rec.mcap --ref-topic /nav/twist --dvl-topic ";
  // The channel is there, with 0 messages.
  std::string out = infer.refused(mcap + "/dvl/empty");
  CHECK_THAT(out, Contains("rec.mcap: topic /dvl/empty (geometry_msgs/msg/"
                           "TwistWithCovarianceStamped): expected messages, found none"));
  // No such topic: named, with the log's topics.
  out = infer.refused(mcap + "/dvl/missing");
  CHECK_THAT(out, Contains("rec.mcap") && Contains("/dvl/missing"));
  CHECK_THAT(out, Contains("/dvl/twist_flu"));
  // A CSV whose DVL columns are all blank; a map naming a column the CSV lacks.
  {
    std::ofstream f(d / "blank.csv");
    f << "t,vx,vy,vz,ux,uy,uz\n";
    for (int i = 0; i < 60; ++i) f << i << ",,,,2,0,0\n";
  }
  write_map(d / "map.toml", "frd", "flu");
  out = infer.refused(d.string() + "/blank.csv --csv-map " + d.string() + "/map.toml");
  CHECK_THAT(out, Contains("blank.csv: dvl: expected rows with values in vx, vy, vz, found none"));
  std::ofstream(d / "noz.csv") << "t,vx,vy,ux,uy,uz\n0,1,0,1,0,0\n";
  out = infer.refused(d.string() + "/noz.csv --csv-map " + d.string() + "/map.toml");
  CHECK_THAT(out, Contains("noz.csv:1: header: expected a column 'vz'"));
}

TEST_CASE("Log edges: duplicate stamps are kept (same result), swapped stamps refused",
          "[logs][edges][streams]") {
  const Recording rec = recording();
  test::TempDir dir;
  const fs::path d = dir.path;
  Infer infer{d, {}};
  Edits dup, swap, reordered;
  dup.duplicate = 30;  // message 31 written twice
  swap.swap = 40;      // messages 41 and 42: header stamps 41 s then 40 s, received in that order
  reordered.swap = 40;
  reordered.swap_in_file = true;  // written out of order, their log times right
  write_mcap_log(d / "clean.mcap", rec);
  write_mcap_log(d / "dup.mcap", rec, dup);
  write_mcap_log(d / "swap.mcap", rec, swap);
  write_mcap_log(d / "reordered.mcap", rec, reordered);
  const std::string topics = " --ref-topic /nav/twist --dvl-topic /dvl/twist --dvl-frame frd";
  // The window from 20 s holds message 31 (30 s) and 41-42 (40-41 s).
  const std::string window = " --calib-start-s 20";
  const auto clean = infer(d.string() + "/clean.mcap" + topics + window, "clean");
  // ROS 2 (logs/ros2/README.md "Order"): a repeated stamp is kept and counted in a warning; the
  // window samples the first of the two at its stamp, so the estimate is the clean log's.
  const auto dupe = infer(d.string() + "/dup.mcap" + topics + window, "dup");
  CHECK_THAT(infer.out, Contains("dup.mcap: topic /dvl/twist: 1 messages repeat the previous "
                                 "message's header stamp"));
  CHECK((euler_of(dupe) - euler_of(clean)).cwiseAbs().maxCoeff() < 1e-12);
  // Messages in the file out of order but with their log times: read in log-time order, the
  // clean log's result, no warning.
  const auto back = infer(d.string() + "/reordered.mcap" + topics + window, "reordered");
  CHECK_THAT(infer.out, !Contains("header stamp"));
  CHECK((euler_of(back) - euler_of(clean)).cwiseAbs().maxCoeff() < 1e-12);
  // Header stamps going backwards in recording order: refused, naming the file, topic, message.
  std::string out = infer.refused(d.string() + "/swap.mcap" + topics + window);
  CHECK_THAT(out, Contains("swap.mcap:/dvl/twist: message 42: time goes backwards (1700000040 s "
                           "after 1700000041 s)"));
  {
    LogOptions o;
    o.topics.dvl = "/dvl/twist";
    o.topics.dvl_frame = "frd";
    o.topics.reference = "/nav/twist";
    const VehicleLog log = read_log((d / "dup.mcap").string(), o);
    CHECK(log.dvl.size() == rec.t.size() + 1);
    REQUIRE(log.warnings.size() == 1);
  }

  // CSV through a map: a repeated row is kept silently (non-decreasing stamps, streams.hpp) and
  // gives the clean result; swapped rows are refused at their line.
  write_map(d / "map.toml", "frd", "flu");
  const std::string map = " --csv-map " + d.string() + "/map.toml" + window;
  write_csv(d / "clean.csv", rec, BodyFrame::frd, BodyFrame::flu);
  write_csv(d / "dup.csv", rec, BodyFrame::frd, BodyFrame::flu, dup);
  write_csv(d / "swap.csv", rec, BodyFrame::frd, BodyFrame::flu, swap);
  const auto c_clean = infer(d.string() + "/clean.csv" + map, "c_clean");
  const auto c_dup = infer(d.string() + "/dup.csv" + map, "c_dup");
  CHECK((euler_of(c_dup) - euler_of(c_clean)).cwiseAbs().maxCoeff() < 1e-12);
  CHECK((euler_of(c_clean) - euler_of(clean)).cwiseAbs().maxCoeff() < 1e-6);
  out = infer.refused(d.string() + "/swap.csv" + map);
  // t = 41 s is at line 42, t = 40 s after it at line 43.
  CHECK_THAT(out, Contains("swap.csv:43: dvl: column 't': time goes backwards (40 s after 41 s at "
                           "line 42); expected non-decreasing stamps"));
  // The plain CSV layout: strictly increasing stamps, a repeat refused at its line.
  {
    std::ofstream f(d / "plain.csv");
    f << "time,dvl_x,dvl_y,dvl_z\n";
    for (int i = 0; i < 60; ++i) f << (i == 31 ? 30 : i) << ",2,0,0\n";
  }
  out = infer.refused(d.string() + "/plain.csv");
  CHECK_THAT(out, Contains("plain.csv:33:1: time: expected strictly increasing time stamps, got 30 "
                           "after 30"));
}

TEST_CASE("Log edges: files cut off mid-record", "[logs][edges]") {
  const Recording rec = recording();
  test::TempDir dir;
  const fs::path d = dir.path;
  Infer infer{d, {}};
  auto cut = [](const fs::path& from, const fs::path& to, double fraction) {
    const std::string bytes = dvlinit::test::read_file(from);
    const auto keep = static_cast<std::size_t>(fraction * static_cast<double>(bytes.size()));
    std::ofstream(to, std::ios::binary) << bytes.substr(0, keep);
  };
  SECTION("CSV, in the middle of a line: an error naming the file and the line") {
    write_map(d / "map.toml", "frd", "flu");
    write_csv(d / "full.csv", rec, BodyFrame::frd, BodyFrame::flu);
    std::vector<std::string> lines;
    {
      std::ifstream in(d / "full.csv");
      for (std::string line; std::getline(in, line);) lines.push_back(line);
    }
    // Cut at 60 %, after the first comma of a line and 3 characters: 2 of its 7 cells.
    const std::size_t at = lines.size() * 6 / 10;  // 0-based: file line at + 1
    {
      std::ofstream f(d / "cut.csv", std::ios::binary);
      for (std::size_t i = 0; i < at; ++i) f << lines[i] << '\n';
      f << lines[at].substr(0, lines[at].find(',') + 4);
    }
    const std::string out =
        infer.refused(d.string() + "/cut.csv --csv-map " + d.string() + "/map.toml");
    CHECK_THAT(out, Contains("cut.csv:" + std::to_string(at + 1) + ": expected 7 columns, got 2"));
    // The plain layout alike.
    std::ofstream(d / "plain.csv") << "time,dvl_x,dvl_y,dvl_z\n0,2,0,0\n1,2,0,0\n2,2.0";
    CHECK_THAT(infer.refused(d.string() + "/plain.csv"),
               Contains("plain.csv:4: expected 4 columns, got 2"));
  }
  SECTION("CSV, inside the last number of its last line: read, with a warning naming the line") {
    // The cut leaves every cell a number ("-0.02875936340" cut to "-0.0287593634"): only the
    // missing final newline tells it from a whole file.
    write_map(d / "map.toml", "frd", "flu");
    write_csv(d / "full.csv", rec, BodyFrame::frd, BodyFrame::flu);
    std::string text = dvlinit::test::read_file(d / "full.csv");
    REQUIRE(text.back() == '\n');
    const auto lines = static_cast<long>(std::count(text.begin(), text.end(), '\n'));
    std::ofstream(d / "cut.csv", std::ios::binary) << text.substr(0, text.size() - 3);
    LogOptions o;
    o.csv_map = d / "map.toml";
    CHECK(read_log((d / "full.csv").string(), o).warnings.empty());
    const VehicleLog cut_log = read_log((d / "cut.csv").string(), o);
    REQUIRE(cut_log.warnings.size() == 1);  // once, though the DVL and the reference share it
    CHECK_THAT(cut_log.warnings[0], Contains("cut.csv:" + std::to_string(lines) +
                                             ": the last row has no final newline"));
    infer(d.string() + "/cut.csv --csv-map " + d.string() + "/map.toml", "cut");
    CHECK_THAT(infer.out, Contains("cut.csv:" + std::to_string(lines) + ": the last row has no"));
    // The plain layout alike; a final newline, or blank lines after it, give no warning.
    std::ofstream(d / "plain.csv") << "time,dvl_x,dvl_y,dvl_z\n0,2,0,0\n1,2,0,0\n2,2,0,0.0";
    const VehicleLog plain = read_log((d / "plain.csv").string(), {});
    REQUIRE(plain.warnings.size() == 1);
    CHECK_THAT(plain.warnings[0], Contains("plain.csv:4: the last row has no final newline"));
    std::ofstream(d / "whole.csv") << "time,dvl_x,dvl_y,dvl_z\n0,2,0,0\n1,2,0,0\n2,2,0,0.05\n\n \n";
    CHECK(read_log((d / "whole.csv").string(), {}).warnings.empty());
  }
  SECTION("MCAP, in the middle of a chunk: a warning and the messages of the complete chunks") {
    // 4 kB chunks: about 60 of them; the file cut at 60 %, inside one.
    write_mcap_log(d / "full.mcap", rec, {}, 4096);
    cut(d / "full.mcap", d / "cut.mcap", 0.6);
    LogOptions o;
    o.topics.dvl = "/dvl/twist";
    o.topics.dvl_frame = "frd";
    o.topics.reference = "/nav/twist";
    const VehicleLog full = read_log((d / "full.mcap").string(), o);
    const VehicleLog log = read_log((d / "cut.mcap").string(), o);
    REQUIRE(log.warnings.size() == 1);
    CHECK_THAT(log.warnings[0], Contains("cut.mcap: cut off"));
    // A prefix of the recording: from the first message on, fewer, none altered.
    REQUIRE(log.dvl.size() > 60);
    CHECK(log.dvl.size() < full.dvl.size() - 40);
    for (std::size_t i = 0; i < log.dvl.size(); ++i) {
      CHECK(log.dvl.t_s[i] == full.dvl.t_s[i]);
      CHECK((log.dvl.v.row(static_cast<Eigen::Index>(i)) -
             full.dvl.v.row(static_cast<Eigen::Index>(i)))
                .cwiseAbs()
                .maxCoeff() == 0.0);
    }
    // dvl_infer says so, and its window (the first 25 s) gives the full file's estimate.
    const std::string topics = " --ref-topic /nav/twist --dvl-topic /dvl/twist --dvl-frame frd";
    const auto whole = infer(d.string() + "/full.mcap" + topics, "full");
    const auto part = infer(d.string() + "/cut.mcap" + topics, "cut");
    CHECK_THAT(infer.out, Contains("cut.mcap: cut off"));
    CHECK((euler_of(part) - euler_of(whole)).cwiseAbs().maxCoeff() < 1e-12);
    // Cut inside its only chunk: no message is left, an error naming the file, the topic and the
    // cut (logs/ros2/src/log_read.cpp; the warning alone is not shown when the read fails).
    write_mcap_log(d / "one_chunk.mcap", rec);
    cut(d / "one_chunk.mcap", d / "cut1.mcap", 0.5);
    const std::string out = infer.refused(d.string() + "/cut1.mcap" + topics);
    CHECK_THAT(out, Contains("cut1.mcap: topic /dvl/twist (geometry_msgs/msg/"
                             "TwistWithCovarianceStamped): expected messages, found none; ") &&
                        Contains("cut1.mcap: cut off (no footer)"));
  }
#ifdef DVLINIT_WITH_ROS1
  SECTION("ROS 1 bag of our writer, in the middle of a record: an error naming the file") {
    CorrectedLog c;
    c.time_s = rec.t;
    for (double& t : c.time_s) t += 1000;
    c.v_b = rec.v_b;
    c.covariance.assign(rec.t.size(), Mat3::Identity() * 1e-4);
    for (std::size_t i = 0; i < rec.t.size(); ++i) c.sample.push_back(i);
    {
      OutputSet outputs;
      write_corrected_bag(outputs, d / "full.bag", "/dvl/twist", "base_link", c, BodyFrame::flu);
      outputs.commit();
    }
    LogOptions o;
    o.topics.dvl = o.topics.reference = "/dvl/twist";
    REQUIRE(read_log((d / "full.bag").string(), o).dvl.size() == rec.t.size());
    cut(d / "full.bag", d / "cut.bag", 0.6);
    CHECK_THROWS_WITH(read_log((d / "cut.bag").string(), o),
                      Contains("cut.bag: cannot read the ROS 1 bag (not a bag, or truncated?)"));
  }
#endif
}
