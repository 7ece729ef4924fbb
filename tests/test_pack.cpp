/// HDF5 window packing (PROTOCOL section 6): round trip against apply_etc and the
/// sampler, reproducibility, the exclusion rule, the forbidden split, malformed
/// files, the digest and the sandboxed first read of a file without one, the dvl_pack tool end
/// to end and h5py interop.
#include <H5Cpp.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <thread>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/geometry.hpp"
#include "dvlinit/core/so3.hpp"
#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/noise/etc.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/train/pack.hpp"
#include "test_helpers.hpp"
#include "test_skip.hpp"

namespace fs = std::filesystem;
using namespace dvlinit;
using Catch::Matchers::Contains;
using dvlinit::test::TempDir;

namespace {

const std::string kPaperEtcs = std::string(DVLINIT_SOURCE_DIR) + "/configs/etc_paper.toml";

/// A hand-built turning trajectory at 1 Hz: 2 m/s forward, a small sway and
/// heave, heading rate 1.5 deg/s, a slow pitch/roll oscillation; DVL = GT body.
Trajectory turning_trajectory(int id, std::size_t n) {
  Trajectory t;
  t.id = id;
  t.rate_hz = 1.0;
  t.pos_llh.resize(static_cast<Eigen::Index>(n), 3);
  t.v_n_gt.resize(static_cast<Eigen::Index>(n), 3);
  t.rpy_rad.resize(static_cast<Eigen::Index>(n), 3);
  for (std::size_t i = 0; i < n; ++i) {
    const double ts = static_cast<double>(i);
    const auto r = static_cast<Eigen::Index>(i);
    t.time_s.push_back(ts);
    const Vec3 rpy(0.02 * std::sin(0.1 * ts + id), 0.01 * std::cos(0.07 * ts),
                   wrap_rad(0.3 * id + 1.5 * kDegToRad * ts));
    t.rpy_rad.row(r) = rpy.transpose();
    const Vec3 v_b(2.0, 0.1 * std::sin(0.05 * ts), 0.05);
    t.v_n_gt.row(r) = (euler_to_matrix(rpy) * v_b).transpose();
    t.pos_llh.row(r) << 0.6 + 1e-7 * ts, 0.57 + 1e-7 * ts, -20.0;
  }
  t.update_body_velocity();
  t.v_b_dvl = t.v_b_gt;
  return t;
}

/// Writes trajectories 1 and 3 (n samples each) into dir.
void write_synthetic(const fs::path& dir, std::size_t n = 60) {
  logs::write_akit(dir, turning_trajectory(1, n));
  logs::write_akit(dir, turning_trajectory(3, n));
}

train::PackConfig small_config(const fs::path& dir) {
  train::PackConfig cfg;
  cfg.data_dirs = {dir.string()};
  cfg.trajectories = {1, 3};
  cfg.window_s = 10.0;
  cfg.stride_s = 3.0;
  cfg.draws_per_trajectory = 3;
  cfg.exclude_etcs = kPaperEtcs;
  cfg.seed = 7;
  return cfg;
}

std::size_t temp_files_in(const fs::path& dir) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) ++n;
  return n;
}

}  // namespace

TEST_CASE("pack round trip: shapes, attributes, targets = sampler draws, inputs = apply_etc",
          "[io][pack]") {
  TempDir dir;
  write_synthetic(dir.path);
  for (const std::string kind : {"resalign", "dcnet"}) {
    DYNAMIC_SECTION(kind) {
      train::PackConfig cfg = small_config(dir.path);
      cfg.kind = kind;
      const fs::path out = dir.path / (kind + ".h5");
      const train::PackSummary s = train::pack_windows(cfg, out);
      // W = 10, stride 3, 60 samples: (60 - 10) / 3 + 1 = 17 windows per draw.
      const std::size_t per_draw = 17;
      CHECK(s.window == 10);
      CHECK(s.stride == 3);
      CHECK(s.n_draws == 6);
      REQUIRE(s.n_windows == 2 * 3 * per_draw);
      CHECK(temp_files_in(dir.path) == 0);

      const train::PackData p = train::read_pack(out, {kind, 10});
      REQUIRE(p.n == s.n_windows);
      CHECK(p.window == 10);
      CHECK(p.rate_hz == Approx(1.0));
      CHECK(p.kind == kind);
      CHECK(p.protocol == "dvlinit-akit-v1");
      CHECK(p.seed == 7);
      CHECK_THAT(p.source, Contains(dir.path.string()) && Contains("1,3"));
      REQUIRE(p.inputs.size() == p.n * 6 * 10);
      REQUIRE(p.euler_deg.size() == p.n * 3);
      REQUIRE(p.scale.size() == p.n * 3);
      REQUIRE(p.bias_beam.size() == p.n * 4);

      // An independent sampler with the same seed and exclusion gives the targets.
      noise::EtcSampler sampler(cfg.ranges, noise::load_etc_table(kPaperEtcs), 7);
      const Trajectory trajs[2] = {logs::read_akit(dir.path, 1), logs::read_akit(dir.path, 3)};
      std::size_t row = 0;
      for (int ti = 0; ti < 2; ++ti) {
        const Trajectory& traj = trajs[ti];
        for (int j = 0; j < 3; ++j) {
          const int d = ti * 3 + j;
          const noise::Etc etc =
              sampler.draw("train" + std::to_string(traj.id) + "_" + std::to_string(d));
          const auto noised = noise::apply_etc(
              traj, etc, noise::derive_seed(7, etc.name, traj.id, noise::Role::train));
          Series3 dvl = noised.v_d_meas;
          if (kind == "dcnet") {
            const Vec3 r = train::align_perturbation_deg(7, etc.name, traj.id, 0.5);
            CHECK(r.norm() > 0.0);
            CHECK(r.cwiseAbs().maxCoeff() < 5 * 0.5);
            dvl = noised.v_d_meas * (etc.T_d_to_b() * exp_so3(r * kDegToRad)).transpose();
          }
          for (std::size_t w = 0; w < per_draw; ++w, ++row) {
            INFO("row " << row << " draw " << d << " window " << w);
            REQUIRE(p.trajectory[row] == traj.id);
            REQUIRE(p.etc_index[row] == d);
            REQUIRE(p.start_index[row] == static_cast<std::int32_t>(3 * w));
            for (int a = 0; a < 3; ++a) {
              REQUIRE(p.euler_deg[row * 3 + a] == static_cast<float>(etc.euler_deg[a]));
              REQUIRE(p.scale[row * 3 + a] == static_cast<float>(etc.scale_pct[a] / 100.0));
            }
            for (int a = 0; a < 4; ++a)
              REQUIRE(p.bias_beam[row * 4 + a] == static_cast<float>(etc.bias_beam[a]));
            bool exact = true;
            for (int c = 0; c < 3; ++c)
              for (int k = 0; k < 10; ++k) {
                const auto src = static_cast<Eigen::Index>(3 * w + k);
                exact = exact &&
                        p.inputs[(row * 6 + c) * 10 + k] ==
                            static_cast<float>(noised.v_b_ref(src, c)) &&
                        p.inputs[(row * 6 + 3 + c) * 10 + k] == static_cast<float>(dvl(src, c));
              }
            REQUIRE(exact);
          }
        }
      }
      CHECK(row == p.n);
    }
  }
}

TEST_CASE("stagger: draw j's windows start at sample j mod stride, one count per draw",
          "[io][pack]") {
  TempDir dir;
  write_synthetic(dir.path);
  train::PackConfig cfg = small_config(dir.path);
  cfg.stagger = true;
  const train::PackSummary s = train::pack_windows(cfg, dir.path / "s.h5");
  // 60 samples, the last stride - 1 = 2 dropped: (58 - 10) / 3 + 1 = 17 windows per draw.
  const std::size_t per_draw = 17;
  REQUIRE(s.n_windows == 2 * 3 * per_draw);
  const train::PackData p = train::read_pack(dir.path / "s.h5", {"resalign", 10});
  const train::PackData plain = train::read_pack([&] {
    train::PackConfig c = small_config(dir.path);
    train::pack_windows(c, dir.path / "p.h5");
    return dir.path / "p.h5";
  }());
  std::set<std::int32_t> starts;
  for (std::size_t row = 0; row < p.n; ++row) {
    const int d = p.etc_index[row];
    const std::size_t w = row % per_draw;
    INFO("row " << row << " draw " << d);
    REQUIRE(p.start_index[row] == static_cast<std::int32_t>(d % 3 + 3 * w));
    REQUIRE(p.start_index[row] + 10 <= 60);
    starts.insert(p.start_index[row]);
  }
  // Three draws per trajectory at stride 3: every start 0..50 is used.
  CHECK(starts.size() == 51);
  // Draw 0 starts at 0 as without stagger: its windows are the same samples.
  for (std::size_t i = 0; i < per_draw * 6 * 10; ++i) REQUIRE(p.inputs[i] == plain.inputs[i]);
  // Draw 1's first window is the plain pack's draw 1 window shifted by one sample.
  const std::size_t r1 = per_draw;  // first row of draw 1
  CHECK(p.start_index[r1] == 1);
  CHECK(p.inputs[(r1 * 6) * 10] == plain.inputs[(r1 * 6) * 10 + 1]);
}

TEST_CASE("dcnet pack with an alignment model aligns every window with it", "[io][pack]") {
  TempDir dir;
  write_synthetic(dir.path);
  train::PackConfig cfg = small_config(dir.path);
  cfg.kind = "dcnet";
  // A stand-in model that is 1 deg off in yaw from the truth it is given, and
  // counts its calls: one per window.
  int calls = 0;
  Mat3 T_true = Mat3::Identity();
  noise::EtcSampler sampler(cfg.ranges, noise::load_etc_table(kPaperEtcs), 7);
  const noise::Etc first = sampler.draw("train1_0");
  T_true = first.T_d_to_b();
  const Mat3 off = rot_z(1.0 * kDegToRad);
  const train::AlignModel model = [&](const Series3& ref, const Series3& dvl) {
    ++calls;
    CHECK(ref.rows() == 10);
    CHECK(dvl.rows() == 10);
    return Mat3(T_true * off);
  };
  const fs::path out = dir.path / "aligned.h5";
  const train::PackSummary s = train::pack_windows(cfg, out, model);
  CHECK(calls == static_cast<int>(s.n_windows));
  const train::PackData p = train::read_pack(out, {"dcnet", 10});
  const Trajectory traj = logs::read_akit(dir.path, 1);
  const auto noised =
      noise::apply_etc(traj, first, noise::derive_seed(7, first.name, 1, noise::Role::train));
  const Mat3 T_hat = T_true * off;
  bool exact = true;
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 10; ++k)  // row 0: the first window of the first draw
      exact = exact &&
              std::abs(p.inputs[(3 + c) * 10 + k] -
                       static_cast<float>((T_hat * noised.v_d_meas.row(k).transpose())[c])) < 1e-6f;
  CHECK(exact);
}

TEST_CASE("pack is reproducible: same config, the same bytes; another seed differs", "[io][pack]") {
  TempDir dir;
  write_synthetic(dir.path);
  train::PackConfig cfg = small_config(dir.path);
  cfg.kind = "dcnet";
  train::pack_windows(cfg, dir.path / "a.h5");
  // In another second: HDF5 would record object creation times, pack_windows must not.
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  train::pack_windows(cfg, dir.path / "b.h5");
  CHECK(dvlinit::test::read_file(dir.path / "a.h5") ==
        dvlinit::test::read_file(dir.path / "b.h5"));  // the same file, byte for byte
  cfg.seed = 8;
  train::pack_windows(cfg, dir.path / "c.h5");
  const auto a = train::read_pack(dir.path / "a.h5");
  const auto b = train::read_pack(dir.path / "b.h5");
  const auto c = train::read_pack(dir.path / "c.h5");
  CHECK(a.inputs == b.inputs);
  CHECK(a.euler_deg == b.euler_deg);
  CHECK(a.scale == b.scale);
  CHECK(a.bias_beam == b.bias_beam);
  CHECK(a.trajectory == b.trajectory);
  CHECK(a.etc_index == b.etc_index);
  CHECK(a.start_index == b.start_index);
  CHECK(a.inputs != c.inputs);
  CHECK(a.euler_deg != c.euler_deg);
}

TEST_CASE("pack excludes the evaluation ETCs (0.25 deg on all three angles)", "[io][pack]") {
  const auto table = noise::load_etc_table(kPaperEtcs);
  auto near_any = [&](const float* e) {
    for (const auto& x : table) {
      bool near = true;
      for (int a = 0; a < 3; ++a) near = near && std::abs(e[a] - x.euler_deg[a]) < 0.25;
      if (near) return true;
    }
    return false;
  };
  // Narrow ranges around ETC1, ETC2 and ETC4 make rejections frequent.
  train::PackConfig cfg;
  cfg.data_dirs = {"unused"};
  cfg.trajectories = {1};
  cfg.draws_per_trajectory = 3000;
  cfg.ranges.euler_deg = {3.0, 5.5};
  cfg.exclude_etcs = kPaperEtcs;
  std::size_t rejected = 0;
  const auto draws = train::pack_draws(cfg, &rejected);
  REQUIRE(draws.size() == 3000);
  CHECK(rejected > 0);
  for (const auto& e : draws) {
    const float ef[3] = {static_cast<float>(e.euler_deg[0]), static_cast<float>(e.euler_deg[1]),
                         static_cast<float>(e.euler_deg[2])};
    REQUIRE_FALSE(near_any(ef));
  }
  // Without the table the same seed does draw inside the zone (the check can fail).
  cfg.exclude_etcs = "";
  std::size_t inside = 0;
  for (const auto& e : train::pack_draws(cfg)) {
    const float ef[3] = {static_cast<float>(e.euler_deg[0]), static_cast<float>(e.euler_deg[1]),
                         static_cast<float>(e.euler_deg[2])};
    inside += near_any(ef) ? 1 : 0;
  }
  CHECK(inside > 0);

  // And in a packed file.
  TempDir dir;
  write_synthetic(dir.path, 20);
  train::PackConfig pc = small_config(dir.path);
  pc.ranges.euler_deg = {3.0, 5.5};
  pc.draws_per_trajectory = 200;
  pc.stride_s = 10.0;
  train::pack_windows(pc, dir.path / "x.h5");
  const auto p = train::read_pack(dir.path / "x.h5");
  for (std::size_t i = 0; i < p.n; ++i) REQUIRE_FALSE(near_any(&p.euler_deg[i * 3]));
}

TEST_CASE("PackConfig::check names the key of the first bad value", "[io][pack]") {
  const train::PackConfig good = small_config(fs::path("data"));
  REQUIRE_FALSE(good.check());
  auto key_of = [](const train::PackConfig& c) { return c.check() ? c.check()->key : ""; };
  train::PackConfig c = good;
  c.base = "ins";
  CHECK(key_of(c) == "base");
  CHECK(c.check()->expected == "expected dvl or gt, got 'ins'");
  c = good;
  c.kind = "resalignnet";
  CHECK(key_of(c) == "kind");
  CHECK(c.check()->expected == "expected resalign or dcnet, got 'resalignnet'");
  c = good;
  c.window_s = 0;
  CHECK(key_of(c) == "window_s");
  c = good;
  c.ranges.gnss_std = {0.01, 0.001};
  CHECK(key_of(c) == "etc_ranges.gnss_std");  // the nested ranges keep their own key
  c = good;
  c.trajectories = {3, 3};
  CHECK(key_of(c) == "trajectories");
  CHECK(c.check()->message() == "trajectories: 3 is listed twice");
}

TEST_CASE("pack refuses the calibration/evaluation trajectories unless allowed", "[io][pack]") {
  TempDir dir;
  write_synthetic(dir.path);
  train::PackConfig cfg = small_config(dir.path);
  cfg.trajectories = {1, 2, 7};
  const Validity bad = cfg.check();
  REQUIRE(bad);
  CHECK(bad->key == "trajectories");
  CHECK_THAT(bad->expected, Contains("2,7") && Contains("calibration/evaluation") &&
                                Contains("--allow-eval-trajectories"));
  REQUIRE_THROWS_AS(train::pack_windows(cfg, dir.path / "x.h5"), ConfigError);
  CHECK_FALSE(fs::exists(dir.path / "x.h5"));
  cfg.allow_eval_trajectories = true;
  CHECK_FALSE(cfg.check());

  std::string out;
  const int rc = test::run(test::tool("dvl_pack") + " --data '" + dir.path.string() +
                               "' --trajectories 1,8 --out '" + (dir.path / "y.h5").string() + "'",
                           &out);
  CHECK(rc == 1);
  CHECK_THAT(out, Contains("trajectories: 8 is") && Contains("--allow-eval-trajectories"));
  CHECK_FALSE(fs::exists(dir.path / "y.h5"));
}

namespace {

/// Writes a pack-shaped file by hand with one defect at a time (N = 4, W = 5).
struct Fake {
  bool skip_scale = false;                   ///< no /targets/scale
  bool inputs_f64 = false;                   ///< /inputs as float64
  bool scale_wrong_shape = false;            ///< /targets/scale [N, 2]
  bool meta_f32 = false;                     ///< /meta/trajectory as float32
  std::string protocol = "dvlinit-akit-v1";  ///< "" = no attribute
  int window_attr = 5;
};

void write_fake(const fs::path& path, const Fake& o) {
  const hsize_t N = 4, W = 5;
  H5::H5File f(path.string(), H5F_ACC_TRUNC);
  f.createGroup("/targets");
  f.createGroup("/meta");
  auto ds = [&](const std::string& name, const H5::PredType& type, std::vector<hsize_t> dims) {
    H5::DataSpace sp(static_cast<int>(dims.size()), dims.data());
    H5::DataSet d = f.createDataSet(name, type, sp);
    std::size_t n = 1;
    for (auto x : dims) n *= x;
    std::vector<double> v(n, 1.0);
    d.write(v.data(), H5::PredType::NATIVE_DOUBLE);
  };
  ds("/inputs", o.inputs_f64 ? H5::PredType::IEEE_F64LE : H5::PredType::IEEE_F32LE, {N, 6, W});
  ds("/targets/euler_deg", H5::PredType::IEEE_F32LE, {N, 3});
  if (!o.skip_scale)
    ds("/targets/scale", H5::PredType::IEEE_F32LE, {N, o.scale_wrong_shape ? 2u : 3u});
  ds("/targets/bias_beam", H5::PredType::IEEE_F32LE, {N, 4});
  ds("/meta/trajectory", o.meta_f32 ? H5::PredType::IEEE_F32LE : H5::PredType::STD_I32LE, {N});
  ds("/meta/etc_index", H5::PredType::STD_I32LE, {N});
  ds("/meta/start_index", H5::PredType::STD_I32LE, {N});
  H5::StrType str(H5::PredType::C_S1, H5T_VARIABLE);
  H5::DataSpace scalar(H5S_SCALAR);
  if (!o.protocol.empty()) f.createAttribute("protocol", str, scalar).write(str, o.protocol);
  f.createAttribute("source", str, scalar).write(str, std::string("hand-made"));
  f.createAttribute("kind", str, scalar).write(str, std::string("resalign"));
  const int w = o.window_attr;
  f.createAttribute("window", H5::PredType::STD_I32LE, scalar).write(H5::PredType::NATIVE_INT, &w);
  const double rate = 1.0;
  f.createAttribute("rate_hz", H5::PredType::IEEE_F64LE, scalar)
      .write(H5::PredType::NATIVE_DOUBLE, &rate);
  const long long seed = 3;
  f.createAttribute("seed", H5::PredType::STD_I64LE, scalar)
      .write(H5::PredType::NATIVE_LLONG, &seed);
}

}  // namespace

TEST_CASE("read_pack rejects malformed files with a message naming the problem", "[io][pack]") {
  H5::Exception::dontPrint();
  TempDir dir;
  const fs::path p = dir.path / "fake.h5";
  const std::string f = p.string();
  auto with = [&](const Fake& o) {
    write_fake(p, o);
    return p;
  };

  SECTION("the hand-made file without a defect reads (the control)") {
    const auto d = train::read_pack(with(Fake{}));
    CHECK(d.n == 4);
    CHECK(d.window == 5);
    CHECK(d.seed == 3);
    CHECK(d.inputs.size() == 4 * 6 * 5);
  }
  SECTION("missing dataset") {
    Fake o;
    o.skip_scale = true;
    REQUIRE_THROWS_WITH(train::read_pack(with(o)),
                        Contains(f) && Contains("/targets/scale") && Contains("missing"));
  }
  SECTION("wrong shape") {
    Fake o;
    o.scale_wrong_shape = true;
    REQUIRE_THROWS_WITH(train::read_pack(with(o)), Contains(f) && Contains("/targets/scale") &&
                                                       Contains("[4, 3]") && Contains("[4, 2]"));
  }
  SECTION("wrong dtype: float64 inputs") {
    Fake o;
    o.inputs_f64 = true;
    REQUIRE_THROWS_WITH(train::read_pack(with(o)), Contains(f) && Contains("/inputs") &&
                                                       Contains("float32") && Contains("float64"));
  }
  SECTION("wrong dtype: float32 meta") {
    Fake o;
    o.meta_f32 = true;
    REQUIRE_THROWS_WITH(train::read_pack(with(o)),
                        Contains("/meta/trajectory") && Contains("int32") && Contains("float32"));
  }
  SECTION("wrong protocol") {
    Fake o;
    o.protocol = "dvlinit-akit-v0";
    REQUIRE_THROWS_WITH(train::read_pack(with(o)), Contains(f) && Contains("protocol") &&
                                                       Contains("dvlinit-akit-v1") &&
                                                       Contains("dvlinit-akit-v0"));
  }
  SECTION("missing protocol") {
    Fake o;
    o.protocol = "";
    REQUIRE_THROWS_WITH(train::read_pack(with(o)),
                        Contains(f) && Contains("protocol") && Contains("missing"));
  }
  SECTION("window attribute disagrees with /inputs") {
    Fake o;
    o.window_attr = 25;
    REQUIRE_THROWS_WITH(train::read_pack(with(o)),
                        Contains("window") && Contains("5") && Contains("25"));
  }
  SECTION("expectations: kind and window") {
    with(Fake{});
    REQUIRE_THROWS_WITH(train::read_pack(p, {"dcnet", 0}),
                        Contains("kind") && Contains("dcnet") && Contains("resalign"));
    REQUIRE_THROWS_WITH(train::read_pack(p, {"", 25}), Contains("window") && Contains("25"));
    CHECK(train::read_pack(p, {"resalign", 5}).n == 4);
  }
  SECTION("truncated file") {
    TempDir data;
    write_synthetic(data.path);
    const fs::path good = dir.path / "good.h5";
    train::pack_windows(small_config(data.path), good);
    const std::string bytes = dvlinit::test::read_file(good);
    REQUIRE(bytes.size() > 1000);
    std::ofstream(p, std::ios::binary)
        .write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
    REQUIRE_THROWS_WITH(train::read_pack(p), Contains(f) && Contains("truncated file"));
  }
  SECTION("not an HDF5 file") {
    std::ofstream(p) << "Time [s],a,b\n0,1,2\n";
    REQUIRE_THROWS_WITH(train::read_pack(p), Contains(f) && Contains("HDF5"));
  }
  SECTION("no file") {
    REQUIRE_THROWS_WITH(train::read_pack(dir.path / "none.h5"),
                        Contains("none.h5") && Contains("no such file"));
  }
  SECTION("every failure is a std::runtime_error") {
    Fake o;
    o.skip_scale = true;
    REQUIRE_THROWS_AS(train::read_pack(with(o)), std::runtime_error);
  }
}

TEST_CASE("read_pack refuses damage that libhdf5 1.10 would hang on or allocate for (fuzz_pack)",
          "[io][pack]") {
  H5::Exception::dontPrint();
  TempDir dir, data;
  SECTION("a global heap collection (the string attributes) with a free-space object of size 0") {
    write_synthetic(data.path);
    const fs::path good = dir.path / "good.h5";
    train::pack_windows(small_config(data.path), good);
    std::string bytes = dvlinit::test::read_file(good);
    REQUIRE_NOTHROW(train::read_pack(good));
    // "GCOL", version, 3 reserved, size (8 bytes); objects: index u16, refcount u16,
    // 4 reserved, size (8 bytes), data padded to 8. Object 0 is the free space.
    auto le = [&](std::size_t at, int n) {
      std::uint64_t v = 0;
      for (int i = 0; i < n; ++i)
        v |= std::uint64_t(static_cast<unsigned char>(bytes[at + i])) << (8 * i);
      return v;
    };
    const std::size_t at = bytes.find("GCOL");
    REQUIRE(at != std::string::npos);
    const std::size_t end = at + le(at + 8, 8);
    std::size_t p = at + 16;
    while (p + 16 <= end && le(p, 2) != 0) p += 16 + (le(p + 8, 8) + 7) / 8 * 8;
    REQUIRE(p + 16 <= end);  // the free-space object
    for (int i = 0; i < 8; ++i) bytes[p + 8 + i] = '\0';
    const fs::path bad = dir.path / "bad.h5";
    std::ofstream(bad, std::ios::binary)
        .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    // The digest sees the damage first; without it (verify off), the heap walk: without that,
    // libhdf5 loops forever reading the protocol attribute.
    REQUIRE_THROWS_WITH(train::read_pack(bad), Contains(bad.string()) && Contains("digest"));
    REQUIRE_THROWS_WITH(train::read_pack(bad, {"", 0, false}),
                        Contains(bad.string()) && Contains("global heap") && Contains("size 0"));
  }
  SECTION("a dataset shape that the file does not store") {
    // /inputs [100000, 6, 100] (240 MB) chunked, with no chunk written.
    const fs::path p = dir.path / "hollow.h5";
    {
      H5::H5File f(p.string(), H5F_ACC_TRUNC);
      H5::StrType str(H5::PredType::C_S1, H5T_VARIABLE);
      H5::DataSpace scalar(H5S_SCALAR);
      f.createAttribute("protocol", str, scalar).write(str, std::string(train::kPackProtocol));
      f.createAttribute("source", str, scalar).write(str, std::string("hand-made"));
      const int w = 100;
      f.createAttribute("window", H5::PredType::STD_I32LE, scalar)
          .write(H5::PredType::NATIVE_INT, &w);
      const double rate = 1.0;
      f.createAttribute("rate_hz", H5::PredType::IEEE_F64LE, scalar)
          .write(H5::PredType::NATIVE_DOUBLE, &rate);
      const long long seed = 1;
      f.createAttribute("seed", H5::PredType::STD_I64LE, scalar)
          .write(H5::PredType::NATIVE_LLONG, &seed);
      const hsize_t dims[3] = {100000, 6, 100}, chunk[3] = {256, 6, 100};
      H5::DSetCreatPropList plist;
      plist.setChunk(3, chunk);
      f.createDataSet("/inputs", H5::PredType::IEEE_F32LE, H5::DataSpace(3, dims), plist);
    }
    REQUIRE_THROWS_WITH(train::read_pack(p), Contains(p.string()) && Contains("/inputs") &&
                                                 Contains("240000000 bytes") &&
                                                 Contains("stores only 0"));
  }
}

namespace {

using dvlinit::test::read_file;

void put_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

/// The value of a "key=value" line of the digest header in the user block.
std::string header_field(const std::string& bytes, const std::string& key) {
  const std::string block = bytes.substr(0, std::min<std::size_t>(512, bytes.size()));
  const std::size_t at = block.find("\n" + key + "=");
  if (at == std::string::npos) return "";
  const std::size_t from = at + key.size() + 2;
  return block.substr(from, block.find('\n', from) - from);
}

/// Captures what spdlog's default logger writes while it lives.
struct LogCapture {
  std::ostringstream text;
  std::shared_ptr<spdlog::logger> saved = spdlog::default_logger();
  LogCapture() {
    auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(text);
    spdlog::set_default_logger(std::make_shared<spdlog::logger>("capture", sink));
  }
  ~LogCapture() { spdlog::set_default_logger(saved); }
};

}  // namespace

TEST_CASE("pack digest: written in the user block, checked before libhdf5 opens the file",
          "[io][pack][digest]") {
  H5::Exception::dontPrint();
  TempDir dir, data;
  write_synthetic(data.path, 400);
  train::PackConfig cfg = small_config(data.path);
  cfg.draws_per_trajectory = 8;
  const fs::path good = dir.path / "good.h5";
  train::pack_windows(cfg, good);
  const std::string bytes = read_file(good);
  REQUIRE(bytes.size() > 20000);
  const fs::path bad = dir.path / "bad.h5";
  const std::string b = bad.string();

  SECTION("the header: magic, version, algorithm, offset, length; the file reads back") {
    CHECK(bytes.compare(0, 20, "dvlinit-pack-digest\n") == 0);
    CHECK(header_field(bytes, "version") == "1");
    CHECK(header_field(bytes, "algorithm") == "sha256");
    CHECK(header_field(bytes, "offset") == "512");
    CHECK(header_field(bytes, "length") == std::to_string(bytes.size() - 512));
    CHECK(header_field(bytes, "digest").size() == 64);
    CHECK(bytes.compare(512, 8, "\x89HDF\r\n\x1a\n") == 0);  // the superblock after the block
    std::string sum;
    REQUIRE(test::run("tail -c +513 '" + good.string() + "' | sha256sum", &sum) == 0);
    CHECK(sum.substr(0, 64) == header_field(bytes, "digest"));
    const train::PackData p = train::read_pack(good, {"resalign", 10});
    CHECK(p.n > 100);
    // Format 1.10 (checksummed metadata), Fletcher32 on the chunked datasets.
    const H5::H5File f(good.string(), H5F_ACC_RDONLY);
    H5F_libver_t low, high;
    H5Pget_libver_bounds(f.getAccessPlist().getId(), &low, &high);
    CHECK(f.getCreatePlist().getUserblock() == 512);
    unsigned super = 0, freelist = 0, stab = 0, shhdr = 0;
    H5Pget_version(f.getCreatePlist().getId(), &super, &freelist, &stab, &shhdr);
    CHECK(super == 3);
    const H5::DSetCreatPropList dcpl = f.openDataSet("/inputs").getCreatePlist();
    CHECK(H5Pget_filter_by_id2(dcpl.getId(), H5Z_FILTER_FLETCHER32, nullptr, nullptr, nullptr, 0,
                               nullptr, nullptr) >= 0);
  }
  SECTION("one byte flipped in the data, in the metadata or in the header: the digest error") {
    const std::string sb = "superblock";
    for (const auto& [where, at] : {std::pair<std::string, std::size_t>{"data", bytes.size() / 2},
                                    {sb, 512 + 20},
                                    {"object header", bytes.find("OHDR") + 6},
                                    {"digest hex", bytes.find("digest=") + 10}}) {
      INFO(where << " at byte " << at);
      REQUIRE(at < bytes.size());
      std::string damaged = bytes;
      damaged[at] = where == "digest hex" ? (damaged[at] == '0' ? '1' : '0')
                                          : static_cast<char>(damaged[at] ^ 0x10);
      put_bytes(bad, damaged);
      REQUIRE_THROWS_WITH(train::read_pack(bad), Contains(b) &&
                                                     Contains("SHA-256 digest does not match") &&
                                                     Contains("expected ") && Contains("found ") &&
                                                     Contains("not opened with libhdf5"));
      // Without the digest, libhdf5's own checksum finds the superblock's damage (format 1.10).
      if (where == sb)
        REQUIRE_THROWS_WITH(train::read_pack(bad, {"", 0, false}),
                            Contains(b) && Contains("checksum"));
    }
  }
  SECTION("a truncated file and a damaged header are refused by the digest check") {
    put_bytes(bad, bytes.substr(0, bytes.size() - 100));
    REQUIRE_THROWS_WITH(train::read_pack(bad), Contains(b) && Contains("truncated file"));
    std::string damaged = bytes;
    damaged.replace(damaged.find("algorithm=sha256"), 16, "algorithm=sha512");
    put_bytes(bad, damaged);
    REQUIRE_THROWS_WITH(train::read_pack(bad),
                        Contains(b) && Contains("damaged digest header") && Contains("sha512"));
  }
  SECTION("--no-verify (verify off) reads a pack whose digest does not match, with a warning") {
    std::string damaged = bytes;
    const std::size_t at = damaged.find("digest=") + 7;
    damaged[at] = damaged[at] == '0' ? '1' : '0';
    put_bytes(bad, damaged);
    REQUIRE_THROWS_WITH(train::read_pack(bad), Contains("digest does not match"));
    LogCapture log;
    CHECK(train::read_pack(bad, {"resalign", 10, false}).n == train::read_pack(good).n);
    train::set_pack_verification(false);  // what the training tools' --no-verify does
    const train::PackData p = train::read_pack(bad);
    train::set_pack_verification(true);
    CHECK(p.n > 100);
    CHECK_THAT(log.text.str(), Contains("[warning]") && Contains(b) && Contains("--no-verify") &&
                                   Contains("not checked"));
  }
}

TEST_CASE("pack without a digest: read first in a sandboxed child, whose crash is an error",
          "[io][pack][digest]") {
  H5::Exception::dontPrint();
  TempDir dir;
  SECTION(
      "a pack written by h5py reads through the sandbox, the same as dvl_pack's; sealed, by "
      "its digest") {
    DVLINIT_NEEDS(test::run("/usr/bin/python3 -c 'import h5py'") == 0,
                  "/usr/bin/python3 cannot import h5py");
    TempDir data;
    write_synthetic(data.path);
    const fs::path ours = dir.path / "ours.h5", theirs = dir.path / "h5py.h5";
    train::pack_windows(small_config(data.path), ours);
    const std::string copy =
        "import h5py, sys\n"
        "src = h5py.File(sys.argv[1], 'r')\n"
        "dst = h5py.File(sys.argv[2], 'w')\n"
        "for k in src: src.copy(k, dst)\n"
        "for k, v in src.attrs.items(): dst.attrs[k] = v\n"
        "dst.close()\n";
    std::ofstream(dir.path / "rewrite.py") << copy;  // not copy.py: the module copy
    std::string out;
    REQUIRE(test::run("/usr/bin/python3 '" + (dir.path / "rewrite.py").string() + "' '" +
                          ours.string() + "' '" + theirs.string() + "'",
                      &out) == 0);
    INFO(out);
    REQUIRE(read_file(theirs).compare(0, 8, "\x89HDF\r\n\x1a\n") == 0);  // no user block
    const train::PackData a = train::read_pack(ours), p = train::read_pack(theirs);
    CHECK(p.n == a.n);
    CHECK(p.inputs == a.inputs);
    CHECK(p.trajectory == a.trajectory);
    // scripts/seal_pack.py gives it dvl_pack's digest (copied into a file with a user block):
    // read by its digest now, so a flipped byte is the digest's error, before libhdf5.
    const std::string seal = "/usr/bin/python3 '" DVLINIT_SOURCE_DIR "/scripts/seal_pack.py' ";
    const fs::path sealed = dir.path / "sealed.h5";
    REQUIRE(test::run(seal + "'" + theirs.string() + "' --out '" + sealed.string() + "'", &out) ==
            0);
    CHECK_THAT(out, Contains("sealed (copied into a file with a 512-byte user block)"));
    REQUIRE(read_file(sealed).compare(0, 20, "dvlinit-pack-digest\n") == 0);
    const train::PackData q = train::read_pack(sealed);
    CHECK(q.n == a.n);
    CHECK(q.inputs == a.inputs);
    CHECK(q.trajectory == a.trajectory);
    CHECK(test::run(seal + "--check '" + sealed.string() + "'", &out) == 0);
    std::string bytes = read_file(sealed);
    bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 0x01);
    std::ofstream(sealed, std::ios::binary | std::ios::trunc) << bytes;
    CHECK_THROWS_WITH(train::read_pack(sealed), Contains("the SHA-256 digest does not match"));
    CHECK(test::run(seal + "--check '" + sealed.string() + "'", &out) == 1);
    CHECK_THAT(out, Contains("the SHA-256 digest does not match"));
    // A file h5py created with an empty 512-byte user block is sealed in place.
    REQUIRE(test::run("/usr/bin/python3 -c \"import h5py, sys; s = h5py.File(sys.argv[1], 'r'); "
                      "d = h5py.File(sys.argv[2], 'w', userblock_size=512); "
                      "[s.copy(k, d) for k in s]; [d.attrs.create(k, s.attrs[k], "
                      "dtype=s.attrs.get_id(k).dtype) for k in s.attrs]; d.close()\" '" +
                          theirs.string() + "' '" + sealed.string() + "'",
                      &out) == 0);
    REQUIRE(test::run(seal + "'" + sealed.string() + "'", &out) == 0);
    CHECK_THAT(out, Contains("sealed (its empty user block filled)"));
    CHECK(train::read_pack(sealed).inputs == a.inputs);
    // Not HDF5: refused, naming the file; nothing written.
    std::ofstream(dir.path / "text.h5") << "not a pack\n";
    CHECK(test::run(seal + "'" + (dir.path / "text.h5").string() + "'", &out) == 1);
    CHECK_THAT(out, Contains("text.h5: expected an HDF5 file"));
    CHECK(read_file(dir.path / "text.h5") == "not a pack\n");
  }
  SECTION("the inputs that crash or overflow libhdf5 1.10.8 give clear errors, never a crash") {
    const fs::path regressions = fs::path(DVLINIT_SOURCE_DIR) / "tests/fuzz/regressions/pack";
    for (const char* name : {"hdf5-global-heap-read-segv.h5", "hdf5-object-header-overflow.h5",
                             "hdf5-object-header-segv.h5", "hdf5-vlen-length-3gb.h5"}) {
      INFO(name);
      const fs::path p = dir.path / name;
      fs::copy_file(regressions / name, p);
      REQUIRE_THROWS_AS(train::read_pack(p), DataError);
      REQUIRE_THROWS_WITH(train::read_pack(p), Contains(p.string()));
    }
    // The global-heap one crashes libhdf5 in this build (a SIGSEGV in the child; under ASan, the
    // sanitizer's report and exit).
    const fs::path segv = dir.path / "hdf5-global-heap-read-segv.h5";
    REQUIRE_THROWS_WITH(train::read_pack(segv),
                        Contains("libhdf5 crashed reading it in the sandbox (signal 11") ||
                            Contains("the sandboxed read ended with exit code"));
  }
}

TEST_CASE("dvl_pack end to end; a failing run leaves no output", "[io][pack][cli]") {
  TempDir dir;
  write_synthetic(dir.path);
  const std::string data = " --data '" + dir.path.string() + "' --trajectories 1,3";
  SECTION("flags") {
    const fs::path out = dir.path / "flags.h5";
    std::string log;
    const int rc = test::run(test::tool("dvl_pack") + data +
                                 " --draws-per-trajectory 2 --window-s 10 --stride-s 5 --kind dcnet"
                                 " --out '" +
                                 out.string() + "'",
                             &log);
    INFO(log);
    REQUIRE(rc == 0);
    REQUIRE(fs::exists(out));
    CHECK(temp_files_in(dir.path) == 0);
    const auto p = train::read_pack(out, {"dcnet", 10});
    CHECK(p.n == 2 * 2 * 11);  // (60 - 10) / 5 + 1 = 11
    CHECK_THAT(log, Contains("44 windows"));
  }
  for (const std::string name : {"pack_resalign", "pack_dcnet"}) {
    DYNAMIC_SECTION("the shipped config " << name) {
      const fs::path out = dir.path / (name + ".h5");
      std::string log;
      const int rc = test::run(test::tool("dvl_pack") + " --config '" + DVLINIT_SOURCE_DIR +
                                   "/configs/" + name + ".toml'" + data +
                                   " --draws-per-trajectory 1 --out '" + out.string() + "'",
                               &log);
      INFO(log);
      REQUIRE(rc == 0);
      const auto p = train::read_pack(out, {name == "pack_dcnet" ? "dcnet" : "resalign", 25});
      // dcnet: stride 2 s, (60 - 25) / 2 + 1 = 18 windows; resalign: stride 25 s staggered, the
      // last 24 samples dropped for every draw, (60 - 24 - 25) / 25 + 1 = 1 window.
      CHECK(p.n == (name == "pack_dcnet" ? 2 * 18 : 2 * 1));
    }
  }
  SECTION("a bad --kind fails and writes nothing") {
    const fs::path out = dir.path / "bad.h5";
    std::string log;
    const int rc = test::run(
        test::tool("dvl_pack") + data + " --kind resnet --out '" + out.string() + "'", &log);
    CHECK(rc == 1);
    CHECK_THAT(log, Contains("kind") && Contains("resnet"));
    CHECK_FALSE(fs::exists(out));
    CHECK(temp_files_in(dir.path) == 0);
  }
  SECTION("a missing trajectory fails before writing") {
    const fs::path out = dir.path / "bad.h5";
    const int rc = test::run(test::tool("dvl_pack") + " --data '" + dir.path.string() +
                             "' --trajectories 1,4 --out '" + out.string() + "'");
    CHECK(rc == 1);
    CHECK_FALSE(fs::exists(out));
    CHECK(temp_files_in(dir.path) == 0);
  }
}

TEST_CASE("pack vehicle logs: a CSV log packs as its A-KIT folder does; an MCAP mission packs",
          "[io][pack]") {
  TempDir dir;
  write_synthetic(dir.path);
  // The same recording as a plain CSV log (the DVL and the reference, at full precision).
  const Trajectory t1 = logs::read_akit(dir.path, 1);
  const fs::path csv = dir.path / "recording.csv";
  {
    std::ofstream f(csv);
    f << "time,dvl_x,dvl_y,dvl_z,ref_x,ref_y,ref_z\n";
    for (std::size_t i = 0; i < t1.size(); ++i) {
      const auto r = static_cast<Eigen::Index>(i);
      f << format_double(t1.time_s[i]);
      for (int k = 0; k < 3; ++k) f << "," << format_double(t1.v_b_dvl(r, k));
      for (int k = 0; k < 3; ++k) f << "," << format_double(t1.v_b_gt(r, k));
      f << "\n";
    }
  }
  // A TrajectoryN folder given as a log is that trajectory (its number, its noise); a CSV log is
  // trajectory 2001, packed as the same recording in a data folder under that number.
  train::PackConfig cfg = small_config(dir.path);
  cfg.trajectories = {1};
  train::pack_windows(cfg, dir.path / "ids.h5");
  cfg.data_dirs.clear();
  cfg.trajectories.clear();
  cfg.logs = {(dir.path / "Trajectory1").string()};
  train::pack_windows(cfg, dir.path / "folder.h5");
  Trajectory t2001 = t1;
  t2001.id = 2001;
  logs::write_akit(dir.path / "as2001", t2001);
  cfg.logs.clear();
  cfg.data_dirs = {(dir.path / "as2001").string()};
  cfg.trajectories = {2001};
  train::pack_windows(cfg, dir.path / "folder2001.h5");
  cfg.data_dirs.clear();
  cfg.trajectories.clear();
  cfg.logs = {csv.string()};
  train::pack_windows(cfg, dir.path / "csv.h5");
  const auto ids = train::read_pack(dir.path / "ids.h5", {"resalign", 10});
  const auto a = train::read_pack(dir.path / "folder.h5", {"resalign", 10});
  const auto a2001 = train::read_pack(dir.path / "folder2001.h5", {"resalign", 10});
  const auto b = train::read_pack(dir.path / "csv.h5", {"resalign", 10});
  REQUIRE(a.n == 3 * 17);  // (60 - 10) / 3 + 1 = 17 windows per draw
  CHECK(a.inputs == ids.inputs);
  CHECK(a.trajectory == std::vector<std::int32_t>(a.n, 1));
  REQUIRE(b.n == a.n);
  CHECK(b.inputs == a2001.inputs);
  CHECK(b.euler_deg == a2001.euler_deg);
  CHECK(b.inputs != a.inputs);  // another number, other noise
  CHECK(b.trajectory == std::vector<std::int32_t>(b.n, train::PackConfig::kLogIdOffset + 1));
  CHECK_THAT(b.source, Contains("else 2000 + i): " + csv.string()));

  // log_bench's MCAP mission (180 s: odometry at 50 Hz on /odom, the DVL twist at 4 Hz in FRD),
  // resampled at 1 Hz: one span, one grid step in from the reference's ends.
  const fs::path mcap = dir.path / "mission.mcap";
  REQUIRE(test::run(test::tool("log_bench") + " write-mcap '" + mcap.string() + "' 0.05") == 0);
  cfg.logs = {mcap.string()};
  cfg.log_options.topics.reference = "/odom";
  cfg.log_options.topics.dvl_frame = "frd";
  cfg.log_rate_hz = 1.0;
  train::pack_windows(cfg, dir.path / "mcap.h5");
  const auto m = train::read_pack(dir.path / "mcap.h5", {"resalign", 10});
  CHECK(m.rate_hz == Approx(1.0));
  CHECK(m.n >= 3 * 55);  // about 177 samples: (177 - 10) / 3 + 1 = 56 windows per draw
  // The reference channel of each window is the mission's forward speed (1.5 m/s), noised.
  double mean_ref_x = 0;
  for (std::size_t w = 0; w < m.n; ++w)
    for (int i = 0; i < 10; ++i) mean_ref_x += m.inputs[(w * 6 + 0) * 10 + i];
  mean_ref_x /= static_cast<double>(m.n * 10);
  CHECK(mean_ref_x > 1.0);
  // Topics that are not there: the error names the log and what it has.
  cfg.log_options.topics.reference = "/nav/odom";
  CHECK_THROWS_WITH(train::pack_windows(cfg, dir.path / "x.h5"),
                    Contains("/nav/odom") && Contains("/odom"));
  CHECK_FALSE(fs::exists(dir.path / "x.h5"));
}

TEST_CASE("pack files read with h5py give every dataset and attribute of our reader",
          "[io][pack][python]") {
  DVLINIT_NEEDS(test::run("/usr/bin/python3 -c 'import h5py'") == 0,
                "/usr/bin/python3 cannot import h5py");
  TempDir dir;
  write_synthetic(dir.path);
  train::PackConfig cfg = small_config(dir.path);
  cfg.kind = "dcnet";
  const fs::path file = dir.path / "x.h5";
  train::pack_windows(cfg, file);
  const auto p = train::read_pack(file);
  const fs::path seen = dir.path / "h5py";
  fs::create_directories(seen);
  std::string out;
  const int rc = test::run(std::string("/usr/bin/python3 '") + DVLINIT_SOURCE_DIR +
                               "/tests/python/check_pack_h5py.py' '" + file.string() + "' '" +
                               seen.string() + "'",
                           &out);
  INFO(out);
  REQUIRE(rc == 0);
  // The bytes h5py read, against ours (both little-endian C order on this machine).
  const auto same_bytes = [&](const std::string& name, const auto& ours) {
    const std::string theirs = dvlinit::test::read_file(seen / (name + ".bin"));
    INFO(name);
    REQUIRE(theirs.size() == ours.size() * sizeof(ours[0]));
    CHECK(std::memcmp(theirs.data(), ours.data(), theirs.size()) == 0);
  };
  REQUIRE(p.n > 0);
  same_bytes("inputs", p.inputs);
  same_bytes("targets.euler_deg", p.euler_deg);
  same_bytes("targets.scale", p.scale);
  same_bytes("targets.bias_beam", p.bias_beam);
  same_bytes("meta.trajectory", p.trajectory);
  same_bytes("meta.etc_index", p.etc_index);
  same_bytes("meta.start_index", p.start_index);
  const std::string a = dvlinit::test::read_file(seen / "attrs.json");
  CHECK(a.find("\"protocol\": \"" + std::string(train::kPackProtocol) + "\"") != std::string::npos);
  CHECK(a.find("\"kind\": \"" + p.kind + "\"") != std::string::npos);
  CHECK(a.find("\"n\": " + std::to_string(p.n) + ",") != std::string::npos);
  CHECK(a.find("\"window\": " + std::to_string(p.window) + ",") != std::string::npos);
  CHECK(a.find("\"seed\": " + std::to_string(p.seed)) != std::string::npos);
}

TEST_CASE("A-KIT trajectory 1 packs into 2 x 376 windows at stride 1", "[io][pack][akit]") {
  DVLINIT_REQUIRE_AKIT();
  TempDir dir;
  train::PackConfig cfg;
  cfg.data_dirs = {test::akit_dir().string()};
  cfg.trajectories = {1};
  cfg.draws_per_trajectory = 2;
  cfg.exclude_etcs = kPaperEtcs;
  const auto s = train::pack_windows(cfg, dir.path / "akit.h5");
  CHECK(s.window == 25);
  CHECK(s.stride == 1);
  const auto p = train::read_pack(dir.path / "akit.h5", {"resalign", 25});
  CHECK(p.n == 2 * (400 - 25 + 1));
  CHECK(p.trajectory.front() == 1);
  CHECK(p.start_index.back() == 400 - 25);
}
