// The A-KIT reader on the real data, each of its validation failures on
// corrupted copies in a temporary folder, the writer's round trip, atomic writes.
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <csignal>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/simulate.hpp"
#include "dvlinit/core/so3.hpp"
#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/models/metadata.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

using Lines = std::vector<std::string>;

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + v[i];
  return s;
}

// A small valid A-KIT trajectory as text: 10 rows at the A-KIT step of 1.0025 s.
struct Files {
  Lines dvl, gt;
  Files() {
    dvl.push_back(join(logs::akit_dvl_header()));
    gt.push_back(join(logs::akit_gt_header()));
    for (int i = 0; i < 10; ++i) {
      const std::string t = format_double(i * 1.0025);
      dvl.push_back(t + ",2.0,0.1,-0.01");
      gt.push_back(t + ",0.609,0.5733,-20.0,2.0,0.1,-0.01,0.001,-0.002,0.3");
    }
  }
};

void write_lines(const fs::path& file, const Lines& lines) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  for (const auto& l : lines) out << l << '\n';
}

fs::path dvl_file(const fs::path& data, int id) {
  return logs::trajectory_dir(data, id) / ("DVL_trajectory" + std::to_string(id) + ".csv");
}
fs::path gt_file(const fs::path& data, int id) {
  return logs::trajectory_dir(data, id) / ("GT_trajectory" + std::to_string(id) + ".csv");
}

void write_files(const fs::path& data, const Files& f, int id = 1) {
  fs::create_directories(logs::trajectory_dir(data, id));
  write_lines(dvl_file(data, id), f.dvl);
  write_lines(gt_file(data, id), f.gt);
}

// Reads trajectory 1 and returns the DataError it must throw.
DataError read_error(const fs::path& data, int id = 1) {
  try {
    logs::read_akit(data, id);
  } catch (const DataError& e) {
    return e;
  }
  FAIL("expected a DataError");
  throw std::logic_error("unreachable");
}

// "file:line:column: ..." (column only where it applies).
std::string at(const fs::path& file, long line, long column = 0) {
  return file.string() + ":" + std::to_string(line) + (column ? ":" + std::to_string(column) : "") +
         ": ";
}

// Straight, steady runs at depth: body rate < 0.3 deg/s and body acceleration
// < 0.02 m/s^2 over +-2 samples, deeper than 8 m (near the surface, trajectories 7
// and 9 show wave-driven heave of 0.1-0.3 m/s that the 1 Hz stamps do not resolve).
std::vector<Eigen::Index> straight_samples(const Trajectory& t) {
  std::vector<Eigen::Index> idx;
  const auto n = static_cast<Eigen::Index>(t.size());
  for (Eigen::Index i = 2; i + 2 < n; ++i) {
    const double span = t.time_s[i + 2] - t.time_s[i - 2];
    const Mat3 C0 = euler_to_matrix(t.rpy_rad.row(i - 2).transpose());
    const Mat3 C1 = euler_to_matrix(t.rpy_rad.row(i + 2).transpose());
    const double rate = log_so3(C0.transpose() * C1).norm() / span;
    const double accel = (t.v_b_gt.row(i + 2) - t.v_b_gt.row(i - 2)).norm() / span;
    if (rate < 0.3 * kDegToRad && accel < 0.02 && t.pos_llh(i, 2) < -8.0) idx.push_back(i);
  }
  return idx;
}

}  // namespace

TEST_CASE("A-KIT trajectories 1-10 read with the published shape", "[io][akit]") {
  DVLINIT_REQUIRE_AKIT();
  const fs::path data = test::akit_dir();
  CHECK(logs::list_trajectories(data) == std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10});
  int with_straight_run = 0;
  for (int id = 1; id <= 10; ++id) {
    CAPTURE(id);
    const Trajectory t = logs::read_akit(data, id);
    CHECK(t.id == id);
    REQUIRE(t.size() == 400);
    CHECK(t.rate_hz == Approx(0.9975).epsilon(1e-6));  // a step of 1/0.9975 = 1.0025063 s
    CHECK(t.time_s.front() == 0.0);
    double mean_speed = 0.0, max_speed = 0.0;
    for (Eigen::Index i = 0; i < 400; ++i) {
      mean_speed += t.v_b_gt.row(i).norm() / 400.0;
      max_speed = std::max(max_speed, t.v_b_gt.row(i).norm());
    }
    CHECK(mean_speed > 1.0);
    CHECK(mean_speed < 3.0);
    CHECK(max_speed < 3.5);
    // The DVL is close to the GT body velocity on straight runs.
    const auto idx = straight_samples(t);
    if (idx.size() >= 10) {
      ++with_straight_run;
      double ss = 0.0;
      for (auto i : idx) ss += (t.v_b_dvl.row(i) - t.v_b_gt.row(i)).squaredNorm();
      const double rms = std::sqrt(ss / static_cast<double>(idx.size()));
      INFO("straight samples " << idx.size() << ", DVL - GT RMS " << rms << " m/s");
      CHECK(rms < 0.1);
    }
  }
  CHECK(with_straight_run >= 8);  // 9 of 10 have one (7 turns slowly, then runs shallow)
}

TEST_CASE("a valid small trajectory reads", "[io]") {
  test::TempDir dir;
  write_files(dir.path, Files());
  const Trajectory t = logs::read_akit(dir.path, 1);
  CHECK(t.size() == 10);
  CHECK(t.rate_hz == Approx(1.0 / 1.0025));
  CHECK(t.v_b_dvl(3, 1) == 0.1);
  CHECK(t.source == logs::trajectory_dir(dir.path, 1).string());
}

TEST_CASE("each validation failure names the file, line, column and what was expected", "[io]") {
  test::TempDir dir;
  const fs::path data = dir.path;
  const fs::path dvl = dvl_file(data, 1), gt = gt_file(data, 1);

  SECTION("missing data folder") {
    const DataError e = read_error(data / "no_such_folder");
    CHECK_THAT(e.what(), Contains("no_such_folder") && Contains("expected a data folder"));
  }
  SECTION("missing trajectory folder") {
    write_files(data, Files());
    const DataError e = read_error(data, 7);
    CHECK_THAT(e.what(),
               Contains("Trajectory7") && Contains("expected the folder of trajectory 7"));
  }
  SECTION("missing file") {
    write_files(data, Files());
    fs::remove(gt);
    const DataError e = read_error(data);
    CHECK(e.file() == gt.string());
    CHECK_THAT(e.what(),
               Contains("GT_trajectory1.csv") && Contains("expected a file, none exists"));
  }
  SECTION("empty file") {
    write_files(data, Files());
    write_lines(dvl, {});
    const DataError e = read_error(data);
    CHECK_THAT(e.what(), Contains("DVL_trajectory1.csv") && Contains("expected a header line"));
  }
  SECTION("header only") {
    Files f;
    f.dvl.resize(1);
    write_files(data, f);
    const DataError e = read_error(data);
    CHECK_THAT(e.what(),
               Contains("DVL_trajectory1.csv") && Contains("expected at least 2 rows, got 0"));
  }
  SECTION("wrong header") {
    Files f;
    f.gt[0] = "Time [s],Lon,Lat,Alt,VN,VE,VD,Roll,Pitch,Yaw";
    write_files(data, f);
    const DataError e = read_error(data);
    CHECK(e.line() == 1);
    CHECK_THAT(e.what(), Contains(at(gt, 1)) &&
                             Contains("header: expected '" + join(logs::akit_gt_header())) &&
                             Contains("got 'Time [s],Lon"));
  }
  SECTION("wrong column count") {
    Files f;
    f.dvl[5] = format_double(4 * 1.0025) + ",2.0,0.1";
    write_files(data, f);
    const DataError e = read_error(data);
    CHECK(e.line() == 6);
    CHECK_THAT(e.what(), Contains(at(dvl, 6)) && Contains("expected 4 columns, got 3"));
    f = Files();
    f.gt[2] += ",0.0";
    write_files(data, f);
    CHECK_THAT(read_error(data).what(),
               Contains(at(gt, 3)) && Contains("expected 10 columns, got 11"));
  }
  SECTION("non-numeric field") {
    Files f;
    f.gt[4] = format_double(3 * 1.0025) + ",0.609,0.5733,-20.0,2.0,abc,-0.01,0.001,-0.002,0.3";
    write_files(data, f);
    const DataError e = read_error(data);
    CHECK(e.line() == 5);
    CHECK(e.column() == 6);
    CHECK_THAT(e.what(), Contains(at(gt, 5, 6)) && Contains("column 'V East [m/s]'") &&
                             Contains("expected a number, got 'abc'"));
    f.gt[4] = format_double(3 * 1.0025) + ",0.609,0.5733,-20.0,2.0,,-0.01,0.001,-0.002,0.3";
    write_files(data, f);
    CHECK_THAT(read_error(data).what(),
               Contains(at(gt, 5, 6)) && Contains("expected a number, got ''"));
    f.gt[4] = format_double(3 * 1.0025) + ",0.609,0.5733,-20.0,2.0,1.5x,-0.01,0.001,-0.002,0.3";
    write_files(data, f);
    CHECK_THAT(read_error(data).what(), Contains(at(gt, 5, 6)) && Contains("got '1.5x'"));
  }
  SECTION("NaN and Inf") {
    for (const std::string bad : {"nan", "NaN", "inf", "-inf", "Infinity"}) {
      CAPTURE(bad);
      Files f;
      f.dvl[8] = format_double(7 * 1.0025) + ",2.0," + bad + ",-0.01";
      write_files(data, f);
      const DataError e = read_error(data);
      CHECK(e.line() == 9);
      CHECK(e.column() == 3);
      CHECK_THAT(e.what(), Contains(at(dvl, 9, 3)) && Contains("column 'DVL Y [m/s]'") &&
                               Contains("expected a finite number, got '" + bad + "'"));
    }
  }
  SECTION("time not increasing") {
    Files f;
    f.dvl[6] = format_double(4 * 1.0025) + ",2.0,0.1,-0.01";  // repeats the stamp of line 6
    write_files(data, f);
    const DataError e = read_error(data);
    CHECK(e.line() == 7);
    CHECK(e.column() == 1);
    CHECK_THAT(e.what(),
               Contains(at(dvl, 7, 1)) && Contains("expected strictly increasing time stamps"));
  }
  SECTION("gap") {
    Files f;
    f.dvl.erase(f.dvl.begin() + 5);  // the row of t = 4 * 1.0025
    f.gt.erase(f.gt.begin() + 5);
    write_files(data, f);
    const DataError e = read_error(data);
    CHECK(e.line() == 6);  // the first row after the gap
    CHECK_THAT(e.what(), Contains(at(dvl, 6, 1)) &&
                             Contains("expected a regular step of 1.0025 s") && Contains("a gap"));
  }
  SECTION("irregular rate") {
    Files f;
    f.dvl[4] = format_double(3 * 1.0025 + 0.05) + ",2.0,0.1,-0.01";
    write_files(data, f);
    const DataError e = read_error(data);
    CHECK(e.line() == 5);
    CHECK_THAT(e.what(), Contains(at(dvl, 5, 1)) && Contains("expected a regular step"));
  }
  SECTION("DVL and GT stamps differ") {
    Files f;
    f.gt[7] =
        format_double(6 * 1.0025 + 0.001) + ",0.609,0.5733,-20.0,2.0,0.1,-0.01,0.001,-0.002,0.3";
    write_files(data, f);
    const DataError e = read_error(data);
    CHECK(e.file() == gt.string());
    CHECK(e.line() == 8);
    CHECK_THAT(e.what(), Contains(at(gt, 8, 1)) && Contains("expected the DVL time stamp") &&
                             Contains("DVL_trajectory1.csv"));
  }
  SECTION("GT row count differs") {
    Files f;
    f.gt.pop_back();
    write_files(data, f);
    const DataError e = read_error(data);
    CHECK(e.file() == gt.string());
    CHECK(e.line() == 11);  // where the missing row should be
    CHECK_THAT(e.what(),
               Contains(at(gt, 11)) && Contains("expected 10 rows as in") && Contains("got 9"));
  }
  SECTION("blank line inside the data") {
    Files f;
    f.dvl[3] = "";
    write_files(data, f);
    CHECK_THAT(read_error(data).what(), Contains(at(dvl, 4)) && Contains("got an empty line"));
  }
}

TEST_CASE("write_akit then read_akit is bit exact", "[io]") {
  test::TempDir dir;
  sim::SimOptions o;
  o.scenario = sim::Scenario::lawnmower;
  o.id = 3;
  o.rate_hz = 1.0 / 1.0025;
  o.duration_s = 50 * 1.0025;
  o.dvl_noise_std = 0.02;
  Trajectory t = sim::simulate(o);
  // Awkward values: tiny, huge, negative zero, many digits.
  t.v_b_dvl(0, 0) = 1e-300;
  t.v_b_dvl(1, 1) = -0.0;
  t.v_b_dvl(2, 2) = 1.2345678901234567e+200;
  t.v_n_gt(3, 0) = 0.1 + 0.2;
  t.pos_llh(4, 2) = -std::nextafter(20.0, 0.0);
  logs::write_akit(dir.path, t);
  const Trajectory r = logs::read_akit(dir.path, 3);
  REQUIRE(r.size() == t.size());
  auto same = [](const Series3& a, const Series3& b) {
    return a.rows() == b.rows() &&
           std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) ==
               0;
  };
  CHECK(std::memcmp(r.time_s.data(), t.time_s.data(), sizeof(double) * t.size()) == 0);
  CHECK(same(r.v_b_dvl, t.v_b_dvl));
  CHECK(same(r.v_n_gt, t.v_n_gt));
  CHECK(same(r.rpy_rad, t.rpy_rad));
  CHECK(same(r.pos_llh, t.pos_llh));
  CHECK(std::signbit(r.v_b_dvl(1, 1)));
  // No temporary files are left behind.
  for (const auto& e : fs::directory_iterator(logs::trajectory_dir(dir.path, 3)))
    CHECK_THAT(e.path().filename().string(), !Contains(".tmp."));
  // format_double round-trips arbitrary doubles.
  std::mt19937_64 rng(2);
  std::uniform_int_distribution<std::uint64_t> bits;
  for (int i = 0; i < 1000; ++i) {
    double v;
    do {
      const std::uint64_t b = bits(rng);
      std::memcpy(&v, &b, sizeof v);
    } while (!std::isfinite(v));
    const CsvTable tab = parse_csv("x\n" + format_double(v) + "\n", "mem");
    REQUIRE(std::memcmp(&tab.columns[0][0], &v, sizeof v) == 0);
  }
}

TEST_CASE("write_file_atomic: a failing writer leaves the previous file intact and no temp file",
          "[io]") {
  test::TempDir dir;
  const fs::path target = dir.path / "report.json";
  write_text_atomic(target, "old contents\n");
  REQUIRE(dvlinit::test::read_file(target) == "old contents\n");
  CHECK_THROWS_WITH(write_file_atomic(target,
                                      [](std::ostream& out) {
                                        out << "half of the new";
                                        throw std::runtime_error("writer failed");
                                      }),
                    "writer failed");
  CHECK(dvlinit::test::read_file(target) == "old contents\n");
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir.path)) {
    ++files;
    CHECK(e.path() == target);
  }
  CHECK(files == 1);
  // A successful write replaces the contents.
  write_file_atomic(target, [](std::ostream& out) { out << "new"; });
  CHECK(dvlinit::test::read_file(target) == "new");
  CHECK(std::distance(fs::directory_iterator(dir.path), fs::directory_iterator()) == 1);
  // A folder that does not exist is an error naming the file.
  const fs::path nowhere = dir.path / "missing" / "out.txt";
  CHECK_THROWS_WITH(write_text_atomic(nowhere, "x"), Contains(nowhere.string()));
  CHECK_FALSE(fs::exists(nowhere));
}

TEST_CASE(
    "a pending output killed with SIGKILL mid-write leaves the previous file and nothing else",
    "[io]") {
  test::TempDir dir;
  const fs::path target = dir.path / "pack.h5";
  write_text_atomic(target, "previous\n");
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    PendingFile file(target);
    std::ofstream out(file.write_path(), std::ios::binary);
    out << std::string(1 << 20, 'x');
    out.flush();
    ::raise(SIGKILL);  // before commit()
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  REQUIRE(WIFSIGNALED(status));
  CHECK(WTERMSIG(status) == SIGKILL);
  std::ifstream in(target);
  std::string line;
  std::getline(in, line);
  CHECK(line == "previous");
  std::vector<fs::path> left;
  for (const auto& e : fs::directory_iterator(dir.path)) left.push_back(e.path());
  CHECK(left == std::vector<fs::path>{target});
  // A committed one replaces it; an uncommitted one is discarded by its destructor.
  {
    PendingFile a(target);
    write_pending(a, [](std::ostream& o) { o << "new\n"; });
    a.commit();
    PendingFile b(dir.path / "other.csv");
    write_pending(b, [](std::ostream& o) { o << "never published\n"; });
  }
  left.clear();
  for (const auto& e : fs::directory_iterator(dir.path)) left.push_back(e.path());
  CHECK(left == std::vector<fs::path>{target});
}

TEST_CASE("check_regular_time refuses stamps whose step or rate is not finite (fuzz_csv)", "[io]") {
  // Each stamp finite, but -1e308 -> 1e308 is an infinite step; a span of 1e-323 s
  // an infinite rate; a span of 2e308 s (finite steps) a rate of 0.
  CHECK_THROWS_WITH(logs::check_regular_time({-1e308, 1e308}, "t.csv", 0.01),
                    Contains("t.csv:3:1") && Contains("finite time step"));
  CHECK_THROWS_WITH(logs::check_regular_time({0.0, 5e-324, 1e-323}, "t.csv", 0.01),
                    Contains("t.csv:2:1") && Contains("finite sample rate"));
  CHECK_THROWS_WITH(logs::check_regular_time({-1e308, 0.0, 1e308}, "t.csv", 0.01),
                    Contains("finite sample rate"));
  CHECK(logs::check_regular_time({0.0, 0.5, 1.0}, "t.csv", 0.01) == 2.0);
}

TEST_CASE("model metadata.json checks name the file and what was expected (fuzz_metadata)",
          "[io]") {
  const std::string good =
      R"({"protocol": "dvlinit-akit-v1", "kind": "dcnet", "window": 25, "rate_hz": 0.9975, "x": [1]})";
  const models::ModelMetadata m =
      models::parse_model_metadata(good, "m.pt", models::kKindDCNet, 25);
  CHECK(m.kind == "dcnet");
  CHECK(m.window == 25);
  CHECK(m.rate_hz == 0.9975);
  CHECK(m.json.at("x") == nlohmann::json::array({1}));
  auto with = [&](const std::string& key, const std::string& value) {
    nlohmann::json j = nlohmann::json::parse(good);
    j[key] = nlohmann::json::parse(value);
    return j.dump();
  };
  auto error = [](const std::string& text, std::optional<int> window = std::nullopt) {
    try {
      models::parse_model_metadata(text, "m.pt", models::kKindDCNet, window);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    FAIL("expected a std::runtime_error");
    return std::string();
  };
  // Fields of the wrong JSON type are ConfigErrors, not nlohmann::json::type_error.
  CHECK_THAT(error(with("protocol", "1")),
             Contains("m.pt") && Contains("expected protocol dvlinit-akit-v1, got 1"));
  CHECK_THAT(error(with("kind", R"(["dcnet"])")),
             Contains("expected a dcnet model") && Contains("[\"dcnet\"]"));
  CHECK_THAT(error(with("rate_hz", R"("1")")), Contains("m.pt") && Contains("rate_hz"));
  CHECK_THAT(error(with("rate_hz", "0")), Contains("positive rate_hz"));
  // A window that an int would wrap to 25 (2^32 + 25), and a negative one.
  CHECK_THAT(error(with("window", "4294967321"), 25),
             Contains("1 to 1000000") && Contains("4294967321"));
  CHECK_THAT(error(with("window", "-25")), Contains("-25"));
  CHECK_THAT(error(with("window", "25.0")), Contains("no integer window"));
  CHECK_THAT(error(good, 50), Contains("expected a window of 50") && Contains("25"));
  CHECK_THAT(error(R"({"protocol": "dvlinit-akit-v1")"),
             Contains("m.pt") && Contains("not valid JSON"));
  CHECK_THAT(error("[1, 2]"), Contains("not a JSON object"));
  CHECK_THAT(error(with("x", std::string(1000, '[') + std::string(1000, ']'))),
             Contains("nested deeper than 64"));
}
