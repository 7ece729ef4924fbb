// Tests of the noise module (PROTOCOL section 3): the ETC table loader, the
// Janus beam model, apply_etc / invert_etc, seeds, the training sampler, and the
// dvl_noise tool end to end.
#include <CLI/CLI.hpp>
#include <Eigen/QR>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/noise/etc.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using namespace dvlinit::noise;
namespace fs = std::filesystem;

namespace {

const std::string kPaperTable = std::string(DVLINIT_SOURCE_DIR) + "/configs/etc_paper.toml";

/// A synthetic trajectory that excites all three axes (varied speed, heading,
/// sway, heave and attitude), at 1 Hz; the recorded DVL is the GT body velocity
/// plus a small deterministic offset so that base dvl and gt differ.
Trajectory make_traj(int n, int id) {
  Trajectory t;
  t.id = id;
  t.source = "synthetic";
  t.rate_hz = 1.0;
  t.pos_llh.resize(n, 3);
  t.v_n_gt.resize(n, 3);
  t.rpy_rad.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    const double s = i;
    t.time_s.push_back(s);
    t.pos_llh.row(i) << 0.6 + 1e-7 * s, 0.57 + 1e-7 * s, -10.0 - 0.1 * s;
    t.v_n_gt.row(i) << 2.0 * std::cos(0.05 * s) + 0.3 * std::sin(0.31 * s),
        1.5 * std::sin(0.07 * s) - 0.2 * std::cos(0.23 * s), 0.4 * std::sin(0.11 * s + 0.3);
    t.rpy_rad.row(i) << 0.05 * std::sin(0.13 * s), 0.04 * std::cos(0.17 * s), wrap_rad(0.03 * s);
  }
  t.update_body_velocity();
  t.v_b_dvl = t.v_b_gt;
  for (int i = 0; i < n; ++i)
    t.v_b_dvl.row(i) += Eigen::RowVector3d(0.01, -0.02, 0.005) * std::sin(0.2 * i);
  return t;
}

Etc noiseless(Etc e) {
  e.dvl_std = 0.0;
  e.gnss_std = 0.0;
  return e;
}

using dvlinit::test::read_file;

bool same_bits(const Series3& a, const Series3& b) {
  return a.rows() == b.rows() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

const char* const kGoodEntry = R"([[etc]]
name = "A1"
euler_deg = [1.0, -2.0, 3.0]
scale_pct = [0.1, 0.2, 0.3]
bias_beam = [0.0001, 0.0002, 0.0003, 0.0004]
dvl_std = 0.001
gnss_std = 0.002
)";

/// A table whose second entry "B2" has the given body (keys after the name).
std::string table_with_second(const std::string& body) {
  return std::string(kGoodEntry) + "\n[[etc]]\nname = \"B2\"\n" + body;
}

const char* const kGoodBody = R"(euler_deg = [-179.9, 0.5, 180.0]
scale_pct = [0.1, 0.2, 0.3]
bias_beam = [0.0001, 0.0002, 0.0003, 0.0004]
dvl_std = 0.001
gnss_std = 0.002
)";

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  REQUIRE(pos != std::string::npos);
  return s.replace(pos, from.size(), to);
}

/// Message of the ConfigError thrown by parsing text as "bad.toml" (fails if none).
std::string load_error(const std::string& text) {
  try {
    parse_etc_table(text, "bad.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  FAIL("expected a ConfigError for:\n" << text);
  return {};
}

void require_mentions(const std::string& msg, std::initializer_list<const char*> words) {
  INFO(msg);
  for (const char* w : words) CHECK(msg.find(w) != std::string::npos);
}

}  // namespace

// ---------------------------------------------------------------------------
// ETC table

TEST_CASE("etc_paper.toml holds exactly the PROTOCOL section 3 ETCs", "[noise]") {
  const auto etcs = load_etc_table(kPaperTable);
  REQUIRE(etcs.size() == 5);
  struct Row {
    const char* name;
    Vec3 euler, scale;
    Eigen::Vector4d bias;
    double dvl_std;
  };
  const Row rows[] = {
      {"ETC1", {5.0, 4.5, 3.6}, {0.5, 0.1, 0.2}, {0.0005, 0.0002, 0.0001, 0.0005}, 0.0050},
      {"ETC2", {4.2, 5.0, 3.0}, {0.2, 0.1, 0.3}, {0.0003, 0.0001, 0.0002, 0.0005}, 0.0030},
      {"ETC3", {3.0, 4.2, 0.2}, {0.2, 0.3, 0.4}, {0.0004, 0.0002, 0.0001, 0.0003}, 0.0001},
      {"ETC4", {3.5, 4.5, 5.0}, {0.4, 0.1, 0.2}, {0.0006, 0.0004, 0.0005, 0.0001}, 0.0020},
      {"ETC5", {0.5, 5.0, 4.6}, {0.2, 0.5, 0.4}, {0.0001, 0.0002, 0.0003, 0.0005}, 0.0040},
  };
  for (std::size_t i = 0; i < 5; ++i) {
    INFO(rows[i].name);
    CHECK(etcs[i].name == rows[i].name);
    CHECK(etcs[i].euler_deg == rows[i].euler);  // exact: same decimal literals
    CHECK(etcs[i].scale_pct == rows[i].scale);
    CHECK(etcs[i].bias_beam == rows[i].bias);
    CHECK(etcs[i].dvl_std == rows[i].dvl_std);
    CHECK(etcs[i].gnss_std == 0.005);
    CHECK(etcs[i].is_valid(nullptr));
  }
  CHECK(etcs[0].k().isApprox(Vec3(0.005, 0.001, 0.002), 1e-15));
  CHECK(etcs[0].T_d_to_b().isApprox(euler_deg_to_matrix(Vec3(5.0, 4.5, 3.6)), 1e-15));
}

TEST_CASE("ETC table round-trips through format_etc_table bit for bit", "[noise]") {
  auto etcs = load_etc_table(kPaperTable);
  etcs[1].euler_deg << -179.9, 1.0 / 3.0, 180.0;
  etcs[1].name = "odd \"name\"";
  etcs[2].name = "del\x7f tab\t newline\n";  // control characters, DEL included (fuzz_etc)
  const auto back = parse_etc_table(format_etc_table(etcs), "roundtrip.toml");
  REQUIRE(back.size() == etcs.size());
  for (std::size_t i = 0; i < etcs.size(); ++i) {
    CHECK(back[i].name == etcs[i].name);
    CHECK(back[i].euler_deg == etcs[i].euler_deg);
    CHECK(back[i].scale_pct == etcs[i].scale_pct);
    CHECK(back[i].bias_beam == etcs[i].bias_beam);
    CHECK(back[i].dvl_std == etcs[i].dvl_std);
    CHECK(back[i].gnss_std == etcs[i].gnss_std);
  }
}

TEST_CASE("ETC loader accepts integers, negative angles and 180 deg", "[noise]") {
  const auto etcs = parse_etc_table(
      table_with_second(replace(kGoodBody, "dvl_std = 0.001", "dvl_std = 0")), "ok.toml");
  REQUIRE(etcs.size() == 2);
  CHECK(etcs[1].euler_deg == Vec3(-179.9, 0.5, 180.0));
  CHECK(etcs[1].dvl_std == 0.0);
  const auto ints = parse_etc_table(
      replace(kGoodEntry, "euler_deg = [1.0, -2.0, 3.0]", "euler_deg = [1, -2, 3]"), "ok.toml");
  CHECK(ints[0].euler_deg == Vec3(1.0, -2.0, 3.0));
}

TEST_CASE("ETC loader errors name the file, the entry and the key", "[noise]") {
  SECTION("missing key") {
    const auto msg = load_error(table_with_second(replace(kGoodBody, "dvl_std = 0.001\n", "")));
    require_mentions(msg, {"bad.toml", "entry 2", "B2", "dvl_std", "missing", "line"});
  }
  SECTION("unknown key in an entry") {
    const auto msg = load_error(table_with_second(std::string(kGoodBody) + "dvl_stdd = 0.1\n"));
    require_mentions(msg, {"bad.toml", "B2", "dvl_stdd", "unknown", "line 16"});
  }
  SECTION("unknown top-level key") {
    const auto msg = load_error("foo = 1\n" + std::string(kGoodEntry));
    require_mentions(msg, {"bad.toml", "foo", "unknown", "line 1"});
  }
  SECTION("wrong type: string for a number") {
    const auto msg =
        load_error(table_with_second(replace(kGoodBody, "gnss_std = 0.002", "gnss_std = \"x\"")));
    require_mentions(msg, {"bad.toml", "B2", "gnss_std", "expected a number", "line 15"});
  }
  SECTION("wrong type: scalar for an array") {
    const auto msg = load_error(
        table_with_second(replace(kGoodBody, "scale_pct = [0.1, 0.2, 0.3]", "scale_pct = 0.1")));
    require_mentions(msg, {"bad.toml", "B2", "scale_pct", "array of 3 numbers"});
  }
  SECTION("wrong type: string inside an array") {
    const auto msg =
        load_error(table_with_second(replace(kGoodBody, "[0.1, 0.2, 0.3]", "[0.1, \"a\", 0.3]")));
    require_mentions(msg, {"bad.toml", "B2", "scale_pct", "[1]", "expected a number"});
  }
  SECTION("wrong array length") {
    const auto msg = load_error(table_with_second(
        replace(kGoodBody, "[0.0001, 0.0002, 0.0003, 0.0004]", "[0.0001, 0.0002, 0.0003]")));
    require_mentions(msg, {"bad.toml", "B2", "bias_beam", "4 numbers", "got 3"});
  }
  SECTION("negative STD") {
    const auto msg =
        load_error(table_with_second(replace(kGoodBody, "dvl_std = 0.001", "dvl_std = -0.001")));
    require_mentions(msg, {"bad.toml", "B2", "dvl_std", ">= 0"});
  }
  SECTION("angle 180.5") {
    const auto msg = load_error(table_with_second(replace(kGoodBody, "180.0]", "180.5]")));
    require_mentions(msg, {"bad.toml", "B2", "euler_deg", "[2]", "(-180, 180]"});
  }
  SECTION("angle -180") {
    const auto msg = load_error(table_with_second(replace(kGoodBody, "-179.9", "-180")));
    require_mentions(msg, {"bad.toml", "B2", "euler_deg", "[0]", "(-180, 180]"});
  }
  SECTION("scale of -100 %") {
    const auto msg =
        load_error(table_with_second(replace(kGoodBody, "[0.1, 0.2, 0.3]", "[0.1, -100, 0.3]")));
    require_mentions(msg, {"bad.toml", "B2", "scale_pct", "-100"});
  }
  SECTION("empty table") {
    require_mentions(load_error(""), {"bad.toml", "empty"});
    require_mentions(load_error("etc = []\n"), {"bad.toml", "empty"});
  }
  SECTION("duplicate name") {
    const auto msg = load_error(std::string(kGoodEntry) + "\n" + kGoodEntry);
    require_mentions(msg, {"bad.toml", "entry 2", "A1", "name", "duplicate", "entry 1"});
  }
  SECTION("TOML syntax error gives line and column") {
    const auto msg = load_error("[[etc]]\nname = \"A\"\neuler_deg = [1, 2,\n");
    require_mentions(msg, {"bad.toml:", "TOML syntax error"});
    CHECK(msg.rfind("bad.toml:0:", 0) != 0);
  }
  SECTION("missing file") {
    CHECK_THROWS_AS(load_etc_table("/nonexistent/etcs.toml"), ConfigError);
  }
}

TEST_CASE("Etc::is_valid gives the reason", "[noise]") {
  Etc e;
  e.name = "X";
  std::string why;
  CHECK(e.is_valid(&why));
  e.gnss_std = -1e-9;
  CHECK_FALSE(e.is_valid(&why));
  CHECK(why.find("gnss_std") != std::string::npos);
  e.gnss_std = 0.0;
  e.euler_deg[1] = -180.0;
  CHECK_FALSE(e.is_valid(&why));
  CHECK(why.find("euler_deg") != std::string::npos);
  e.euler_deg[1] = std::nan("");
  CHECK_FALSE(e.is_valid(&why));
  e.euler_deg[1] = 0.0;
  e.name.clear();
  CHECK_FALSE(e.is_valid(&why));
}

// ---------------------------------------------------------------------------
// Beam model and noising

TEST_CASE("Janus H: unit rows, 20 deg tilt, pinv(H) H = I", "[noise]") {
  const BeamMatrix& H = janus_H();
  for (int i = 0; i < 4; ++i) {
    CHECK(H.row(i).norm() == Approx(1.0).margin(1e-15));
    CHECK(std::acos(H(i, 2)) * kRadToDeg == Approx(20.0).margin(1e-12));
    const double az = std::atan2(H(i, 1), H(i, 0)) * kRadToDeg;
    CHECK(wrap_deg(az - (45.0 + 90.0 * i)) == Approx(0.0).margin(1e-12));
  }
  CHECK((janus_pinv() * H - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-12);
  // The one direction of beam space that pinv(H) cannot see (Janus "error velocity").
  CHECK((janus_pinv() * Eigen::Vector4d(1, -1, 1, -1)).norm() < 1e-15);
}

TEST_CASE("without noise invert_etc recovers the base velocity exactly", "[noise]") {
  const Trajectory t = make_traj(120, 1);
  const auto etcs = load_etc_table(kPaperTable);
  for (const Etc& etc : etcs) {
    const Etc e = noiseless(etc);
    const NoisedInputs dvl = apply_etc(t, e, 1);
    CHECK((invert_etc(dvl.v_d_meas, e) - t.v_b_dvl).cwiseAbs().maxCoeff() < 1e-9);
    CHECK(same_bits(dvl.v_b_ref, t.v_b_gt));
    const NoisedInputs gt = apply_etc(t, e, 1, BaseVelocity::gt);
    CHECK((invert_etc(gt.v_d_meas, e) - t.v_b_gt).cwiseAbs().maxCoeff() < 1e-9);
    // The ETC really changes the measurement (a broken apply_etc that copies fails here).
    CHECK((gt.v_d_meas - t.v_b_gt).cwiseAbs().maxCoeff() > 1e-3);
  }
}

TEST_CASE("simulate-then-recover: least squares on noiseless data gives T, k, bias", "[noise]") {
  const Trajectory t = make_traj(300, 1);
  Etc e;
  e.name = "S";
  e.euler_deg << -35.0, 12.5, 170.0;
  e.scale_pct << 0.8, -0.6, 0.3;
  e.bias_beam << 0.004, -0.002, 0.001, 0.003;
  const NoisedInputs out = apply_etc(t, e, 9, BaseVelocity::gt);

  // Model: v_d_meas = diag(1 + k) T_b^d v_b + pinv(H) bias_beam = A v_b + b.
  const Eigen::Index n = t.v_b_gt.rows();
  Eigen::MatrixXd X(n, 4);
  X << t.v_b_gt, Eigen::VectorXd::Ones(n);
  const Eigen::MatrixXd B = X.colPivHouseholderQr().solve(Eigen::MatrixXd(out.v_d_meas));  // 4 x 3
  const Mat3 A = B.topRows(3).transpose();
  const Vec3 b = B.row(3).transpose();
  // Rows of T_b^d have unit norm, so row j of A has norm 1 + k_j.
  const Vec3 k_hat = A.rowwise().norm() - Vec3::Ones();
  const Mat3 T_hat = (k_hat + Vec3::Ones()).cwiseInverse().asDiagonal() * A;
  CHECK((k_hat - e.k()).cwiseAbs().maxCoeff() < 1e-9);
  CHECK((T_hat.transpose() - e.T_d_to_b()).cwiseAbs().maxCoeff() < 1e-9);
  CHECK((matrix_to_euler_deg(T_hat.transpose()) - e.euler_deg).cwiseAbs().maxCoeff() < 1e-7);
  CHECK((b - janus_pinv() * e.bias_beam).cwiseAbs().maxCoeff() < 1e-9);
  // The beam bias is recovered up to the unobservable (1, -1, 1, -1) direction:
  // H b reproduces it exactly after removing that component.
  const Eigen::Vector4d w(0.5, -0.5, 0.5, -0.5);
  const Eigen::Vector4d seen = e.bias_beam - w * w.dot(e.bias_beam);
  CHECK((janus_H() * b - seen).cwiseAbs().maxCoeff() < 1e-9);
  Etc shifted = e;
  shifted.bias_beam += 0.01 * w;
  CHECK((apply_etc(t, shifted, 9, BaseVelocity::gt).v_d_meas - out.v_d_meas).cwiseAbs().maxCoeff() <
        1e-12);
}

TEST_CASE("beam and reference noise statistics match the ETC over 1e5 samples", "[noise]") {
  const Eigen::Index n = 100000;
  Trajectory t;
  t.v_b_dvl = Series3::Zero(n, 3);
  t.v_b_gt = Series3::Zero(n, 3);
  Etc e;
  e.name = "STAT";
  e.euler_deg << 5.0, -4.0, 30.0;
  e.bias_beam << 0.0005, 0.0002, 0.0001, 0.0005;
  e.dvl_std = 0.005;
  e.gnss_std = 0.003;
  const NoisedInputs out = apply_etc(t, e, 42);

  // v_d_meas = pinv(H) (bias + n): mean pinv(H) bias, covariance pinv(H) pinv(H)^T dvl_std^2.
  const Vec3 mean_expected = janus_pinv() * e.bias_beam;
  const Mat3 cov_expected = janus_pinv() * janus_pinv().transpose() * e.dvl_std * e.dvl_std;
  const Eigen::RowVector3d mean = out.v_d_meas.colwise().mean();
  const Series3 centred = out.v_d_meas.rowwise() - mean;
  const Mat3 cov = centred.transpose() * centred / static_cast<double>(n - 1);
  // Tolerances: STD within 2 % (its sampling error is 1/sqrt(2N) = 0.22 %), mean
  // within 5 sigma/sqrt(N), covariance entries within 2 % of the largest variance.
  for (int c = 0; c < 3; ++c) {
    const double sd = std::sqrt(cov_expected(c, c));
    CHECK(std::sqrt(cov(c, c)) == Approx(sd).epsilon(0.02));
    CHECK(std::abs(mean[c] - mean_expected[c]) < 5.0 * sd / std::sqrt(double(n)));
  }
  CHECK((cov - cov_expected).cwiseAbs().maxCoeff() < 0.02 * cov_expected.maxCoeff());

  const Eigen::RowVector3d ref_mean = out.v_b_ref.colwise().mean();
  const Series3 ref_c = out.v_b_ref.rowwise() - ref_mean;
  for (int c = 0; c < 3; ++c) {
    CHECK(std::sqrt(ref_c.col(c).squaredNorm() / double(n - 1)) ==
          Approx(e.gnss_std).epsilon(0.02));
    CHECK(std::abs(ref_mean[c]) < 5.0 * e.gnss_std / std::sqrt(double(n)));
  }
  // Beam and reference noise are independent draws.
  const double corr = (centred.col(0).array() * ref_c.col(0).array()).mean() /
                      std::sqrt(cov(0, 0) * ref_c.col(0).squaredNorm() / double(n));
  CHECK(std::abs(corr) < 0.02);
}

TEST_CASE("seeds: same inputs give the same bits, any change gives new noise", "[noise]") {
  const Trajectory t = make_traj(200, 7);
  const Etc etc = load_etc_table(kPaperTable)[0];
  CHECK(derive_seed(1, "ETC1", 7, Role::calib) == derive_seed(1, "ETC1", 7, Role::calib));

  const auto a = apply_etc(t, etc, derive_seed(1, "ETC1", 7, Role::calib));
  const auto b = apply_etc(t, etc, derive_seed(1, "ETC1", 7, Role::calib));
  CHECK(same_bits(a.v_d_meas, b.v_d_meas));
  CHECK(same_bits(a.v_b_ref, b.v_b_ref));

  std::set<std::uint64_t> seeds;
  for (const Role r : {Role::train, Role::calib, Role::eval})
    for (const char* name : {"ETC1", "ETC2", "ETC3", "ETC4", "ETC5"})
      for (int id = 1; id <= 10; ++id)
        for (std::uint64_t run = 0; run < 5; ++run) seeds.insert(derive_seed(run, name, id, r));
  CHECK(seeds.size() == 3u * 5u * 10u * 5u);

  const auto other_role = apply_etc(t, etc, derive_seed(1, "ETC1", 7, Role::eval));
  const auto other_id = apply_etc(t, etc, derive_seed(1, "ETC1", 8, Role::calib));
  const auto other_name = apply_etc(t, etc, derive_seed(1, "ETC2", 7, Role::calib));
  for (const auto* o : {&other_role, &other_id, &other_name}) {
    CHECK((o->v_d_meas - a.v_d_meas).cwiseAbs().maxCoeff() > 1e-4);
    CHECK((o->v_b_ref - a.v_b_ref).cwiseAbs().maxCoeff() > 1e-4);
  }
  CHECK(std::string(role_name(Role::calib)) == "calib");
}

// ---------------------------------------------------------------------------
// Training sampler

TEST_CASE("base velocity names: one spelling each, both ways, and a clear refusal", "[noise]") {
  for (const BaseVelocity b : {BaseVelocity::recorded_dvl, BaseVelocity::gt}) {
    REQUIRE(base_velocity_of(base_velocity_name(b)));
    CHECK(*base_velocity_of(base_velocity_name(b)) == b);
    CHECK(parse_base_velocity(base_velocity_name(b), "--base") == b);
  }
  CHECK(std::string(base_velocity_name(BaseVelocity::recorded_dvl)) == "dvl");
  CHECK(std::string(base_velocity_name(BaseVelocity::gt)) == "gt");
  CHECK_FALSE(base_velocity_of("DVL"));
  CHECK_FALSE(base_velocity_of(""));
  CHECK_THROWS_WITH(parse_base_velocity("ins", "--base"), "--base: expected dvl or gt, got 'ins'");
}

TEST_CASE("EtcRanges validation and config binding", "[noise]") {
  const EtcRanges r;
  CHECK_FALSE(r.check());
  // Each impossible range is named by its config key, so that a tool can say where it was set.
  auto key_of = [](const EtcRanges& e) { return e.check() ? e.check()->key : std::string(); };
  EtcRanges bad = r;
  bad.scale_pct = {1.0, -1.0};
  CHECK(key_of(bad) == "etc_ranges.scale_pct");
  bad = r;
  bad.bias_beam = {0.0, 0.1, 0.2};
  CHECK(key_of(bad) == "etc_ranges.bias_beam");
  CHECK_THAT(bad.check()->expected, Catch::Contains("got 3 values"));
  bad = r;
  bad.dvl_std = {-0.1, 0.1};
  CHECK(key_of(bad) == "etc_ranges.dvl_std");
  bad = r;
  bad.euler_deg = {-180.0, 10.0};
  CHECK(key_of(bad) == "etc_ranges.euler_deg");
  bad = r;
  bad.exclusion_deg = -0.1;
  CHECK(key_of(bad) == "etc_ranges.exclusion_deg");
  CHECK(bad.check()->message().rfind("etc_ranges.exclusion_deg: expected", 0) == 0);

  test::TempDir dir;
  const fs::path cfg = dir.path / "ranges.toml";
  std::ofstream(cfg)
      << "[etc_ranges]\neuler_deg = [-3, 3]\nexclusion_deg = 0.1\ndvl_std = [0.001, 0.002]\n";
  CLI::App app;
  ConfigBinder binder(app);
  EtcRanges bound;
  bind_etc_ranges(binder, bound);
  app.parse(
      "--config " + cfg.string() + " --etc-ranges-exclusion-deg 0.5 --etc-ranges-scale-pct -2,2",
      false);
  binder.apply();
  CHECK(bound.euler_deg == std::vector<double>{-3.0, 3.0});
  CHECK(bound.dvl_std == std::vector<double>{0.001, 0.002});
  CHECK(bound.exclusion_deg == 0.5);  // the flag wins over the file
  CHECK(bound.scale_pct == std::vector<double>{-2.0, 2.0});
  CHECK(bound.gnss_std == EtcRanges{}.gnss_std);
}

TEST_CASE("sampler draws within the ranges and never near an evaluation ETC", "[noise]") {
  const auto paper = load_etc_table(kPaperTable);
  const EtcRanges r;
  EtcSampler s(r, paper, 7);
  Vec3 lo = Vec3::Constant(1e9), hi = Vec3::Constant(-1e9);
  for (int i = 0; i < 2000; ++i) {
    const Etc e = s.draw("T" + std::to_string(i));
    REQUIRE(e.name == "T" + std::to_string(i));
    REQUIRE(e.is_valid(nullptr));
    CHECK_FALSE(s.is_excluded(e));
    for (int a = 0; a < 3; ++a) {
      CHECK((e.euler_deg[a] >= -7.0 && e.euler_deg[a] <= 7.0));
      CHECK((e.scale_pct[a] >= -1.0 && e.scale_pct[a] <= 1.0));
      lo[a] = std::min(lo[a], e.euler_deg[a]);
      hi[a] = std::max(hi[a], e.euler_deg[a]);
    }
    for (int b = 0; b < 4; ++b) CHECK((e.bias_beam[b] >= -0.001 && e.bias_beam[b] <= 0.001));
    CHECK((e.dvl_std >= 0.0001 && e.dvl_std <= 0.01));
    CHECK((e.gnss_std >= 0.001 && e.gnss_std <= 0.01));
  }
  // The draws actually spread over the range (a constant sampler fails here).
  CHECK((lo.array() < -6.5).all());
  CHECK((hi.array() > 6.5).all());
  // Same seed, same sequence.
  EtcSampler s1(r, paper, 3), s2(r, paper, 3);
  CHECK(s1.draw("x").euler_deg == s2.draw("x").euler_deg);
}

TEST_CASE("exclusion rule: within 0.25 deg on all three angles, wrapped", "[noise]") {
  const auto paper = load_etc_table(kPaperTable);
  const EtcSampler s(EtcRanges{}, paper, 1);
  Etc e = paper[0];
  e.name = "near";
  e.euler_deg += Vec3(0.2, -0.2, 0.24);
  e.scale_pct.setZero();  // only the angles matter
  CHECK(s.is_excluded(e));
  for (int a = 0; a < 3; ++a) {
    Etc off = e;
    off.euler_deg[a] = paper[0].euler_deg[a] + 0.3;
    CHECK_FALSE(s.is_excluded(off));
  }
  Etc wrap_x;
  wrap_x.name = "W";
  wrap_x.euler_deg << 179.9, 0.0, -179.95;
  const EtcSampler sw(EtcRanges{}, {wrap_x}, 1);
  Etc across = wrap_x;
  across.euler_deg << -179.9, 0.1, 179.9;  // 0.2, 0.1 and 0.15 deg away across the wrap
  CHECK(sw.is_excluded(across));
}

TEST_CASE("sampler rejects draws in a tight range around ETC1 and returns only accepted ones",
          "[noise]") {
  const auto paper = load_etc_table(kPaperTable);
  EtcRanges r;
  r.euler_deg = {3.4, 5.2};  // ETC1's exclusion cube is (0.5 / 1.8)^3 = 2 % of this box
  EtcSampler s(r, {paper[0]}, 11);
  for (int i = 0; i < 3000; ++i) {
    const Etc e = s.draw("T");
    const Vec3 d = (e.euler_deg - paper[0].euler_deg).cwiseAbs();
    CHECK_FALSE((d.array() < 0.25).all());
  }
  CHECK(s.rejected() > 0);
  CHECK(s.rejected() < 300);
}

TEST_CASE("sampler ranges inside the exclusion zone throw instead of looping", "[noise]") {
  Etc centre;
  centre.name = "C";
  EtcRanges r;
  r.euler_deg = {-0.1, 0.1};
  EtcSampler s(r, {centre}, 5);
  CHECK_THROWS_WITH(s.draw("x"), Catch::Contains("covered by the exclusion"));
  CHECK(s.rejected() >= 100000);
  r.euler_deg = {1.0, -1.0};
  CHECK_THROWS_AS(EtcSampler(r, {}, 1), ConfigError);
}

// ---------------------------------------------------------------------------
// dvl_noise tool

TEST_CASE("dvl_noise writes a readable noised folder with the truth, reproducibly",
          "[noise][cli]") {
  test::TempDir dir;
  const fs::path data = dir.path / "data";
  logs::write_akit(data, make_traj(40, 3));
  logs::write_akit(data, make_traj(40, 5));
  const std::string base_cmd = test::tool("dvl_noise") + " --data '" + data.string() +
                               "' --etcs '" + kPaperTable + "' --etc ETC2 --seed 4 --role calib";
  std::string log;
  const fs::path out1 = dir.path / "out1", out2 = dir.path / "out2";
  REQUIRE(test::run(base_cmd + " --trajectories 3,5 --out '" + out1.string() + "'", &log) == 0);
  INFO(log);
  CHECK(log.find("ETC2") != std::string::npos);

  const Trajectory in = logs::read_akit(data, 3);
  const Trajectory noised = logs::read_akit(out1, 3);
  const Etc etc2 = load_etc_table(kPaperTable)[1];
  const std::uint64_t seed = derive_seed(4, "ETC2", 3, Role::calib);
  const NoisedInputs expected = apply_etc(in, etc2, seed);
  CHECK(same_bits(noised.v_b_dvl, expected.v_d_meas));  // %.17g round-trips exactly
  CHECK(same_bits(noised.v_b_gt, in.v_b_gt));

  const CsvTable ref = read_csv(logs::trajectory_dir(out1, 3) / "REF_trajectory3.csv",
                                {"Time [s]", "Ref X [m/s]", "Ref Y [m/s]", "Ref Z [m/s]"});
  REQUIRE(ref.rows() == 40);
  for (int c = 0; c < 3; ++c)
    for (Eigen::Index i = 0; i < 40; ++i) CHECK(ref.columns[1 + c][i] == expected.v_b_ref(i, c));

  const auto truth =
      nlohmann::json::parse(read_file(logs::trajectory_dir(out1, 3) / "TRUTH_trajectory3.json"));
  CHECK(truth.at("etc") == "ETC2");
  CHECK(truth.at("euler_deg") == nlohmann::json({4.2, 5.0, 3.0}));
  CHECK(truth.at("scale_pct") == nlohmann::json({0.2, 0.1, 0.3}));
  CHECK(truth.at("bias_beam") == nlohmann::json({0.0003, 0.0001, 0.0002, 0.0005}));
  CHECK(truth.at("dvl_std") == 0.003);
  CHECK(truth.at("gnss_std") == 0.005);
  CHECK(truth.at("seed").get<std::uint64_t>() == seed);
  CHECK(truth.at("role") == "calib");
  CHECK(truth.at("base") == "dvl");
  const Mat3 T = etc2.T_d_to_b();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) CHECK(truth.at("T_d_to_b")[r][c].get<double>() == T(r, c));
  const Vec3 bias_d = janus_pinv() * etc2.bias_beam;
  for (int c = 0; c < 3; ++c) {
    CHECK(truth.at("k")[c].get<double>() == etc2.k()[c]);
    CHECK(truth.at("bias_dvl_frame")[c].get<double>() == bias_d[c]);
  }

  // Same command (default: all trajectories) into another folder, and again into
  // the first: identical bytes.
  REQUIRE(test::run(base_cmd + " --out '" + out2.string() + "'") == 0);
  REQUIRE(test::run(base_cmd + " --out '" + out1.string() + "'") == 0);
  for (const int id : {3, 5})
    for (const char* f : {"DVL", "GT", "REF"}) {
      const std::string name = std::string(f) + "_trajectory" + std::to_string(id) + ".csv";
      CHECK(read_file(logs::trajectory_dir(out1, id) / name) ==
            read_file(logs::trajectory_dir(out2, id) / name));
      CHECK(!read_file(logs::trajectory_dir(out1, id) / name).empty());
    }
  CHECK(read_file(logs::trajectory_dir(out1, 5) / "TRUTH_trajectory5.json") ==
        read_file(logs::trajectory_dir(out2, 5) / "TRUTH_trajectory5.json"));
  // The two trajectories got different seeds.
  CHECK(read_file(logs::trajectory_dir(out1, 3) / "TRUTH_trajectory3.json") !=
        read_file(logs::trajectory_dir(out1, 5) / "TRUTH_trajectory5.json"));
}

TEST_CASE("dvl_noise: --config with flag overrides, and the GT base", "[noise][cli]") {
  test::TempDir dir;
  const fs::path data = dir.path / "data", out = dir.path / "out";
  logs::write_akit(data, make_traj(30, 2));
  const fs::path cfg = dir.path / "noise.toml";
  std::ofstream(cfg) << "data = '" << data.string() << "'\netcs = '" << kPaperTable
                     << "'\netc = 'ETC4'\nseed = 9\nrole = 'train'\nbase = 'gt'\nout = '"
                     << out.string() << "'\n";
  std::string log;
  REQUIRE(test::run(test::tool("dvl_noise") + " --config '" + cfg.string() + "' --seed 10", &log) ==
          0);
  INFO(log);
  const auto truth =
      nlohmann::json::parse(read_file(logs::trajectory_dir(out, 2) / "TRUTH_trajectory2.json"));
  CHECK(truth.at("seed").get<std::uint64_t>() == derive_seed(10, "ETC4", 2, Role::train));
  CHECK(truth.at("base") == "gt");
  const Trajectory in = logs::read_akit(data, 2);
  const Trajectory noised = logs::read_akit(out, 2);
  CHECK(
      same_bits(noised.v_b_dvl, apply_etc(in, load_etc_table(kPaperTable)[3],
                                          derive_seed(10, "ETC4", 2, Role::train), BaseVelocity::gt)
                                    .v_d_meas));
}

TEST_CASE("dvl_noise refuses a bad ETC name, --out equal to --data, and a bad role",
          "[noise][cli]") {
  test::TempDir dir;
  const fs::path data = dir.path / "data";
  logs::write_akit(data, make_traj(20, 1));
  const std::string cmd =
      test::tool("dvl_noise") + " --data '" + data.string() + "' --etcs '" + kPaperTable + "'";
  std::string log;
  const fs::path out = dir.path / "out";
  CHECK(test::run(cmd + " --etc ETC9 --out '" + out.string() + "'", &log) != 0);
  CHECK(log.find("ETC9") != std::string::npos);
  CHECK(log.find("ETC1, ETC2, ETC3, ETC4, ETC5") != std::string::npos);
  CHECK_FALSE(fs::exists(out));

  CHECK(test::run(cmd + " --etc ETC1 --out '" + data.string() + "/.'", &log) != 0);
  CHECK(log.find("--out") != std::string::npos);
  CHECK(fs::exists(logs::trajectory_dir(data, 1) / "DVL_trajectory1.csv"));
  CHECK_FALSE(fs::exists(logs::trajectory_dir(data, 1) / "TRUTH_trajectory1.json"));

  CHECK(test::run(cmd + " --etc ETC1 --role test --out '" + out.string() + "'", &log) != 0);
  CHECK(log.find("--role") != std::string::npos);
  CHECK(test::run(cmd + " --etc ETC1 --trajectories 4 --out '" + out.string() + "'", &log) != 0);
  CHECK_FALSE(fs::exists(out));
}

TEST_CASE("A-KIT trajectory 7: the oracle inverse removes the ETC down to the noise",
          "[noise][akit]") {
  DVLINIT_REQUIRE_AKIT();
  const Trajectory t = logs::read_akit(test::akit_dir(), 7);
  const Etc etc = load_etc_table(kPaperTable)[0];
  const NoisedInputs out = apply_etc(t, etc, derive_seed(1, etc.name, 7, Role::calib));
  const Series3 err = invert_etc(out.v_d_meas, etc) - t.v_b_dvl;
  const double rms = std::sqrt(err.squaredNorm() / double(err.rows()));
  // err = T_d^b ((pinv(H) n) ./ (1 + k)) per row, white with covariance C, so E|err|^2 = tr(C)
  // (about (2.07^2 + 2.07^2 + 0.53^2) dvl_std^2: the RMS is about 2.97 dvl_std) and, for
  // Gaussian n, Var|err|^2 = 2 tr(C^2); over n rows the RMS spreads by about
  // sqrt(2 tr(C^2)) / (2 sqrt(tr C) sqrt(n)) (2.4 % of it for the 401 rows here). Bound: 4 of that.
  const Eigen::Matrix3d D = (Vec3::Ones() + etc.k()).cwiseInverse().asDiagonal();
  const Eigen::Matrix<double, 3, 4> A = etc.T_d_to_b() * D * janus_pinv();
  const Eigen::Matrix3d C = etc.dvl_std * etc.dvl_std * A * A.transpose();
  const double expected = std::sqrt(C.trace());
  const double spread =
      std::sqrt(2.0 * (C * C).trace()) / (2.0 * expected * std::sqrt(double(err.rows())));
  CHECK(std::abs(rms - expected) < 4.0 * spread);
  CHECK((invert_etc(apply_etc(t, noiseless(etc), 1).v_d_meas, etc) - t.v_b_dvl)
            .cwiseAbs()
            .maxCoeff() < 1e-9);
}
