// The ROS 2 log layer (dvlinit::ros2) against fixtures written by Foxglove's MCAP writer and CDR
// serializer (tests/node/make_fixtures.mjs, tests/data/ros2/README.md): every storage variant
// (zstd, lz4, uncompressed chunks; with and without a summary; cut off; a wrong chunk CRC;
// rosbag2 .db3 of Humble and Jazzy, split), the values of a known trajectory, the documented
// errors, the CDR and definition rules, and our writers read back (by us here, by Foxglove's
// reader in the [node] case, CTest ros2_node_readback).
#include <sqlite3.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "crc32.hpp"  // logs/ros2/src: the CRC's two paths are compared here
#include "dvlinit/core/errors.hpp"
#include "dvlinit/logs/ros2/cdr.hpp"
#include "dvlinit/logs/ros2/log.hpp"
#include "dvlinit/logs/ros2/mcap.hpp"
#include "dvlinit/logs/ros2/mcap_writer.hpp"
#include "dvlinit/logs/ros2/msgdef.hpp"
#include "dvlinit/logs/ros2/write.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using namespace dvlinit::logs::ros2;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

const fs::path kData = fs::path(DVLINIT_SOURCE_DIR) / "tests" / "data" / "ros2";
constexpr std::int64_t kT0 = 1700000000;

/// The fixtures' trajectory (make_fixtures.mjs): v_frd(tau).
Vec3 v_frd(double tau) { return Vec3(1 + 0.1 * std::sin(2 * kPi * tau / 10), 0.2, 0.05); }
Vec3 flu(const Vec3& v) { return Vec3(v.x(), -v.y(), -v.z()); }

/// The message of a DataError thrown by f ("" when none is thrown).
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const DataError& e) {
    return e.what();
  }
  return "";
}

bool has_warning(const Log& log, const std::string& part) {
  for (const auto& w : log.warnings())
    if (w.find(part) != std::string::npos) return true;
  return false;
}

/// The checks of /dvl/twist (TwistWithCovarianceStamped, FRD, 4 Hz): n messages from the start.
void check_dvl_twist(const std::vector<VelocitySample>& s, std::size_t n) {
  REQUIRE(s.size() == n);
  for (std::size_t k = 0; k < n; ++k) {
    INFO("message " << k);
    CHECK(s[k].stamp_ns == (kT0 + static_cast<std::int64_t>(k / 4)) * 1000000000 +
                               static_cast<std::int64_t>(k % 4) * 250000000);
    CHECK(s[k].stamp_s == Approx(kT0 + 0.25 * static_cast<double>(k)).margin(1e-6));
    CHECK(s[k].frame_id == "dvl_link");
    CHECK((s[k].linear - v_frd(0.25 * static_cast<double>(k))).norm() < 1e-12);
    CHECK(s[k].valid == (k != 30));  // covariance[0] = -1 there
    REQUIRE(s[k].angular.has_value());
    CHECK(s[k].angular->norm() == 0);
    if (k == 30) {
      CHECK_FALSE(s[k].linear_covariance.has_value());
    } else {
      REQUIRE(s[k].linear_covariance.has_value());
      CHECK(
          ((*s[k].linear_covariance) - Vec3(1e-4, 1e-4, 4e-4).asDiagonal().toDenseMatrix()).norm() <
          1e-15);
    }
  }
}

void check_odom(const std::vector<VelocitySample>& s) {
  REQUIRE(s.size() == 100);
  for (std::size_t j = 0; j < s.size(); ++j) {
    INFO("message " << j);
    CHECK(s[j].stamp_s == Approx(kT0 + 0.2 * static_cast<double>(j)).margin(1e-6));
    CHECK(s[j].frame_id == "odom");
    CHECK(s[j].child_frame_id == "base_link");
    CHECK((s[j].linear - flu(v_frd(0.2 * static_cast<double>(j)))).norm() < 1e-12);
    REQUIRE(s[j].angular.has_value());
    CHECK((*s[j].angular - Vec3(0, 0, 0.01)).norm() < 1e-15);
    REQUIRE(s[j].linear_covariance.has_value());
    CHECK(s[j].linear_covariance->diagonal().isApprox(Vec3(1e-4, 1e-4, 1e-4)));
    CHECK(s[j].valid);
  }
}

using dvlinit::test::read_file;

}  // namespace

TEST_CASE("Logs are recognized by their magic bytes", "[ros2]") {
  CHECK(is_mcap(kData / "dvl_zstd.mcap"));
  CHECK_FALSE(is_mcap(kData / "jazzy.db3"));
  CHECK(is_sqlite(kData / "jazzy.db3"));
  CHECK_FALSE(is_sqlite(kData / "dvl_zstd.mcap"));
  CHECK_FALSE(is_mcap(kData / "README.md"));
  CHECK_THAT(error_of([] { Log::open(kData / "README.md"); }),
             Contains("README.md") && Contains("expected a ROS 2 log"));
  CHECK_THAT(error_of([] { Log::open(kData / "no_such.mcap"); }), Contains("none exists"));
}

TEST_CASE("An indexed zstd MCAP of Foxglove's writer: topics and every velocity type", "[ros2]") {
  const Log log = Log::open(kData / "dvl_zstd.mcap");
  CHECK(log.storage() == Storage::mcap);
  CHECK(log.warnings().empty());
  std::map<std::string, std::pair<std::string, std::uint64_t>> topics;
  for (const TopicInfo& t : log.topics()) topics[t.name] = {t.type, t.messages};
  CHECK(topics.at("/dvl/twist") ==
        std::make_pair(std::string("geometry_msgs/msg/TwistWithCovarianceStamped"),
                       std::uint64_t{80}));
  CHECK(topics.at("/odom").second == 100);
  CHECK(topics.at("/tf_static").second == 2);
  CHECK(topics.at("/dvl/data").first == "marine_acoustic_msgs/msg/Dvl");
  CHECK(topics.at("/empty").second == 0);

  check_dvl_twist(log.read_velocities("/dvl/twist"), 80);
  check_odom(log.read_velocities("/odom"));

  const auto flu_twist = log.read_velocities("/dvl/twist_flu");
  REQUIRE(flu_twist.size() == 80);
  CHECK(flu_twist[7].frame_id == "dvl_flu");
  CHECK((flu_twist[7].linear - flu(v_frd(0.25 * 7))).norm() < 1e-12);

  const auto stamped = log.read_velocities("/dvl/twist_stamped");
  REQUIRE(stamped.size() == 80);
  CHECK((stamped[13].linear - v_frd(0.25 * 13)).norm() < 1e-12);
  CHECK_FALSE(stamped[13].linear_covariance.has_value());
  CHECK(stamped[13].valid);

  // One pass over several topics gives what separate reads give.
  const auto both = log.read_velocities(std::vector<std::string>{"/dvl/twist", "/odom"});
  check_dvl_twist(both.at("/dvl/twist"), 80);
  check_odom(both.at("/odom"));
}

TEST_CASE("marine_acoustic_msgs/Dvl: velocity, covariance and the validity rule", "[ros2]") {
  const auto s = Log::open(kData / "dvl_zstd.mcap").read_velocities("/dvl/data");
  REQUIRE(s.size() == 80);
  for (std::size_t k = 0; k < s.size(); ++k) {
    INFO("message " << k);
    const bool nan = k == 20, few_beams = k == 10 || k == 11;
    CHECK(s[k].valid == !(nan || few_beams));
    CHECK(s[k].frame_id == "dvl_link");
    CHECK_FALSE(s[k].angular.has_value());
    if (!nan) CHECK((s[k].linear - v_frd(0.25 * static_cast<double>(k))).norm() < 1e-12);
    // velocity_covar -1 ("unknown") for the first 4: no covariance, still valid.
    CHECK(s[k].linear_covariance.has_value() == (k >= 4));
    if (k >= 4) CHECK((*s[k].linear_covariance)(2, 2) == 4e-4);
  }
}

TEST_CASE("/tf_static: the last transform per parent and child", "[ros2]") {
  const auto tf = Log::open(kData / "dvl_zstd.mcap").read_static_transforms();
  REQUIRE(tf.size() == 2);
  CHECK(tf[0].parent == "base_link");
  CHECK(tf[0].child == "dvl_link");
  CHECK((tf[0].translation_m - Vec3(0.5, 0, -0.3)).norm() < 1e-15);
  // A half turn about x: FLU base_link to an FRD DVL.
  CHECK((tf[0].rotation.toRotationMatrix() - Vec3(1, -1, -1).asDiagonal().toDenseMatrix()).norm() <
        1e-12);
  CHECK(tf[1].child == "imu_link");
  CHECK((tf[1].translation_m - Vec3(0.1, 0, 0)).norm() < 1e-15);  // the second message's
  CHECK(Log::open(kData / "dvl_unsorted.mcap").read_static_transforms().empty());
}

TEST_CASE("Errors name the topic, the type and what the log has", "[ros2]") {
  const Log log = Log::open(kData / "dvl_zstd.mcap");
  const std::string missing = error_of([&] { log.read_velocities("/dvl/nope"); });
  CHECK_THAT(missing, Contains("dvl_zstd.mcap") && Contains("/dvl/nope") &&
                          Contains("/odom (nav_msgs/msg/Odometry)"));
  const std::string unsupported = error_of([&] { log.read_velocities("/chatter"); });
  CHECK_THAT(unsupported, Contains("std_msgs/msg/String") &&
                              Contains("marine_acoustic_msgs/msg/Dvl") &&
                              Contains("geometry_msgs/msg/TwistStamped"));
  CHECK_THAT(error_of([&] { log.read_velocities("/tf_static"); }),
             Contains("tf2_msgs/msg/TFMessage") && Contains("not supported"));
  CHECK_THAT(error_of([&] { log.read_velocities("/empty"); }),
             Contains("/empty") && Contains("expected messages, found none"));
  const std::string wrong =
      error_of([] { Log::open(kData / "dvl_wrongdef.mcap").read_velocities("/dvl/data"); });
  CHECK_THAT(wrong, Contains("/dvl/data") && Contains("marine_acoustic_msgs/msg/Dvl") &&
                        Contains("expected float64[9] velocity_covar") &&
                        Contains("float64[] velocity_covar"));
}

TEST_CASE("lz4, uncompressed and summary-less MCAP files read the same", "[ros2]") {
  for (const char* f : {"dvl_lz4.mcap", "dvl_none.mcap", "dvl_nosummary.mcap"}) {
    INFO(f);
    const Log log = Log::open(kData / f);
    CHECK(log.warnings().empty());
    check_dvl_twist(log.read_velocities("/dvl/twist"), 80);
    check_odom(log.read_velocities("/odom"));
    CHECK(log.read_static_transforms().size() == 2);
  }
  CHECK(McapReader::open(kData / "dvl_lz4.mcap").indexed());
  CHECK_FALSE(McapReader::open(kData / "dvl_nosummary.mcap").indexed());
}

TEST_CASE("A file cut off is read up to its last complete chunk, with a warning", "[ros2]") {
  const Log log = Log::open(kData / "dvl_truncated.mcap");
  CHECK(has_warning(log, "cut off (no footer)"));
  CHECK(has_warning(log, "dvl_truncated.mcap"));
  const auto dvl = log.read_velocities("/dvl/twist");
  CHECK(dvl.size() > 10);
  CHECK(dvl.size() < 80);
  check_dvl_twist(dvl, dvl.size());
}

TEST_CASE("A wrong chunk CRC is an error naming the file and the chunk", "[ros2]") {
  std::ifstream off(kData / "dvl_badcrc.offset");
  std::string offset;
  off >> offset;
  const std::string e =
      error_of([] { Log::open(kData / "dvl_badcrc.mcap").read_velocities("/dvl/twist"); });
  CHECK_THAT(e, Contains("dvl_badcrc.mcap") && Contains("Chunk record at offset " + offset) &&
                    Contains("wrong CRC"));
}

TEST_CASE("Stamps out of order and repeated are kept in recording order, with warnings", "[ros2]") {
  const Log log = Log::open(kData / "dvl_unsorted.mcap");
  const auto s = log.read_velocities("/dvl/twist");
  const std::vector<int> ks{0, 1, 2, 3, 3, 5, 4, 7, 8, 9, 10, 11};
  REQUIRE(s.size() == ks.size());
  for (std::size_t i = 0; i < ks.size(); ++i) {
    CHECK(s[i].stamp_s == Approx(kT0 + 0.25 * ks[i]).margin(1e-6));
    CHECK((s[i].linear - v_frd(0.25 * ks[i])).norm() < 1e-12);
  }
  CHECK(has_warning(log, "1 messages have a header stamp before the previous"));
  CHECK(has_warning(log, "1 messages repeat the previous message's header stamp"));
}

TEST_CASE("rosbag2 SQLite: a Humble folder, a Jazzy file, a split folder", "[ros2]") {
  const Log humble = Log::open(kData / "humble_db3");
  CHECK(humble.storage() == Storage::sqlite3);
  check_dvl_twist(humble.read_velocities("/dvl/twist"), 80);
  CHECK(has_warning(humble, "carries no message definition"));
  CHECK(humble.read_static_transforms().size() == 2);

  const Log jazzy = Log::open(kData / "jazzy.db3");
  check_odom(jazzy.read_velocities("/odom"));
  check_dvl_twist(jazzy.read_velocities("/dvl/twist"), 80);
  CHECK(jazzy.warnings().empty());

  const Log split = Log::open(kData / "split_db3");
  CHECK(split.files().size() == 2);
  std::uint64_t n = 0;
  for (const auto& t : split.topics()) n += t.name == "/dvl/twist" ? t.messages : 0;
  CHECK(n == 80);
  check_dvl_twist(split.read_velocities("/dvl/twist"), 80);
  CHECK_THAT(error_of([] { Log::open(kData / "split_db3").read_velocities("/x"); }),
             Contains("/dvl/twist (geometry_msgs/msg/TwistWithCovarianceStamped)"));
}

TEST_CASE("CRC-32: the check value, and the fast path equal to the tables everywhere", "[ros2]") {
  using namespace dvlinit::logs::ros2::detail;
  const std::string nine = "123456789";
  CHECK(crc32(reinterpret_cast<const std::uint8_t*>(nine.data()), 9) == 0xCBF43926u);
  std::vector<std::uint8_t> b(4096 + 64);
  std::mt19937 rng(7);
  for (auto& x : b) x = static_cast<std::uint8_t>(rng());
  for (std::size_t off = 0; off < 16; ++off)
    for (std::size_t n = 0; n <= 1200; n += (n < 300 ? 1 : 37)) {
      INFO("offset " << off << ", length " << n);
      REQUIRE(crc32_update(0x12345678u, b.data() + off, n) ==
              crc32_by_tables(0x12345678u, b.data() + off, n));
    }
  CHECK(crc32(b.data(), 4096) == crc32_update(crc32(b.data(), 1000), b.data() + 1000, 3096));
}

TEST_CASE("CDR: big-endian, alignment after the header, bounds", "[ros2]") {
  // TwistStamped, big-endian: sec 7, nanosec 5e8, frame "ab" (length 3 with the NUL), then the
  // six float64 aligned to 8 counted from the end of the 4-byte header (so at byte 4 + 16).
  std::vector<std::uint8_t> b{0x00, 0x00, 0x00, 0x00, 0, 0, 0,   7,   0x1D, 0xCD,
                              0x65, 0x00, 0,    0,    0, 3, 'a', 'b', 0,    0};
  for (const double v : {1.5, -2.0, 0.25, 0.0, 0.0, 3.0}) {
    std::uint64_t u;
    std::memcpy(&u, &v, 8);
    for (int i = 7; i >= 0; --i) b.push_back(static_cast<std::uint8_t>(u >> (8 * i)));
  }
  const VelocitySample s = decode_velocity(MessageType::twist_stamped, b.data(), b.size());
  CHECK(s.stamp_ns == 7500000000);
  CHECK(s.frame_id == "ab");
  CHECK(s.linear == Vec3(1.5, -2.0, 0.25));
  CHECK(*s.angular == Vec3(0, 0, 3.0));
  // One byte short, a wrong encapsulation, a length past the end: CdrError.
  CHECK_THROWS_AS(decode_velocity(MessageType::twist_stamped, b.data(), b.size() - 1), CdrError);
  std::vector<std::uint8_t> pl = b;
  pl[1] = 0x03;  // PL_CDR_LE
  CHECK_THROWS_WITH(decode_velocity(MessageType::twist_stamped, pl.data(), pl.size()),
                    Contains("not plain CDR"));
  std::vector<std::uint8_t> longstr = b;
  longstr[15] = 0xFF;
  CHECK_THROWS_AS(decode_velocity(MessageType::twist_stamped, longstr.data(), longstr.size()),
                  CdrError);
  // Trailing bytes beyond padding: another layout.
  std::vector<std::uint8_t> longer = b;
  longer.resize(b.size() + 16, 0);
  CHECK_THROWS_WITH(decode_velocity(MessageType::twist_stamped, longer.data(), longer.size()),
                    Contains("another layout"));
}

TEST_CASE("CDR: our TwistWithCovarianceStamped round trip for every frame id length", "[ros2]") {
  for (std::size_t n = 0; n < 12; ++n) {
    TwistOut m;
    m.stamp_ns = -1500000000 + static_cast<std::int64_t>(n);  // sec -2, nanosec 5e8 + n
    m.frame_id = std::string(n, 'f');
    m.linear = Vec3(0.1, -0.2, 0.3 * static_cast<double>(n));
    m.linear_covariance << 1, 0.1, 0.2, 0.1, 2, 0.3, 0.2, 0.3, 3;
    const auto bytes = encode_twist_with_covariance(m);
    CHECK(bytes.size() % 8 == 4);  // 4-byte header + fields aligned to 8
    const VelocitySample s =
        decode_velocity(MessageType::twist_with_covariance_stamped, bytes.data(), bytes.size());
    CHECK(s.stamp_ns == m.stamp_ns);
    CHECK(s.frame_id == m.frame_id);
    CHECK(s.linear == m.linear);
    CHECK(*s.linear_covariance == m.linear_covariance);
    CHECK(s.valid);
  }
}

TEST_CASE("Message definitions: relative names, constants, defaults, first difference", "[ros2]") {
  const std::string text =
      "# a comment\nuint8 MODE_A=1\nstd_msgs/Header header  # stamp\nVector3 v\n"
      "float64[9] c\nstring<=8 name\nint32[<=3] few\nfloat64 x 1.5\n"
      "================================================================================\n"
      "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
      "================================================================================\n"
      "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
      "================================================================================\n"
      "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";
  const MsgDefinition d = parse_msg_definition("geometry_msgs/msg/Thing", text);
  CHECK(d.top == "geometry_msgs/Thing");
  const auto& f = d.types.at("geometry_msgs/Thing");
  REQUIRE(f.size() == 6);
  CHECK(to_string(f[0]) == "std_msgs/Header header");
  CHECK(to_string(f[1]) == "geometry_msgs/Vector3 v");
  CHECK(to_string(f[2]) == "float64[9] c");
  CHECK(to_string(f[3]) == "string name");
  CHECK(to_string(f[4]) == "int32[<=3] few");
  CHECK(first_difference(d, d).empty());
  MsgDefinition other = d;
  other.types["geometry_msgs/Vector3"][2].name = "w";
  CHECK(first_difference(d, other) ==
        "geometry_msgs/Vector3 field 3: expected float64 z, the log has float64 w");
  other = d;
  other.types.erase("builtin_interfaces/Time");
  CHECK_THAT(first_difference(d, other), Contains("no section for builtin_interfaces/Time"));
  CHECK_THROWS_WITH(parse_msg_definition("a/msg/B", "float64\n"), Contains("line 1"));
  // Every definition this library writes parses and equals itself.
  for (MessageType t : {MessageType::dvl, MessageType::odometry, MessageType::tf_message,
                        MessageType::twist_with_covariance_stamped, MessageType::twist_stamped}) {
    const MsgDefinition m = parse_msg_definition(type_name(t), definition_text(t));
    CHECK(first_difference(m, m).empty());
    CHECK(m.types.count("builtin_interfaces/Time") == 1);
  }
}

TEST_CASE("Damaged MCAP bytes are errors naming the file, never a crash", "[ros2]") {
  const std::string good = read_file(kData / "dvl_nosummary.mcap");
  auto open_bytes = [](const std::string& s) {
    return error_of([&] {
      const McapReader r =
          McapReader::from_bytes("damaged.mcap", std::vector<std::uint8_t>(s.begin(), s.end()));
      r.read_messages({}, [](const McapMessage&) {});
    });
  };
  CHECK_THAT(open_bytes("not an mcap"), Contains("damaged.mcap") && Contains("magic"));
  CHECK_THAT(open_bytes(good.substr(0, 8)), Contains("Header"));
  // The first chunk claims 2^40 uncompressed bytes: refused before any allocation.
  std::string huge = good;
  std::size_t pos = 8;
  while (static_cast<std::uint8_t>(huge[pos]) != 0x06) {
    std::uint64_t len;
    std::memcpy(&len, &huge[pos + 1], 8);
    pos += 9 + len;
  }
  const std::uint64_t claim = std::uint64_t{1} << 40;
  std::memcpy(&huge[pos + 9 + 16], &claim, 8);
  CHECK_THAT(open_bytes(huge), Contains("damaged.mcap") &&
                                   Contains("Chunk record at offset " + std::to_string(pos)) &&
                                   Contains("claims"));
  // A byte of the summary changed: the footer's summary CRC; a byte of a Message Index record
  // (data section, outside chunks): the Data End's data section CRC.
  const std::string indexed = read_file(kData / "dvl_zstd.mcap");
  std::uint64_t summary_start;
  std::memcpy(&summary_start, &indexed[indexed.size() - 8 - 29 + 9], 8);
  std::string bad_summary = indexed;
  bad_summary[summary_start + 20] ^= 0x10;
  CHECK_THAT(open_bytes(bad_summary), Contains("damaged.mcap") && Contains("wrong summary CRC"));
  std::string bad_data = indexed;
  std::size_t index_at = 8;
  while (static_cast<std::uint8_t>(bad_data[index_at]) != 0x07) {
    std::uint64_t len;
    std::memcpy(&len, &bad_data[index_at + 1], 8);
    index_at += 9 + len;
  }
  bad_data[index_at + 9 + 6 + 3] ^= 0x01;  // inside the first entry's log time
  CHECK_THAT(open_bytes(bad_data), Contains("damaged.mcap") && Contains("wrong data section CRC"));
  // Cut inside the summary: every message is there, the warning says the summary is missing.
  const McapReader no_footer = McapReader::from_bytes(
      "nofooter.mcap",
      std::vector<std::uint8_t>(indexed.begin(),
                                indexed.begin() + static_cast<long>(summary_start) + 10));
  REQUIRE(no_footer.warnings().size() == 1);
  CHECK_THAT(no_footer.warnings()[0], Contains("after its data section"));
  // A record length past the end of the file: a cut-off file, read up to there.
  std::string cut = good;
  const std::uint64_t past = 1u << 30;
  std::memcpy(&cut[pos + 1], &past, 8);
  const McapReader r =
      McapReader::from_bytes("cut.mcap", std::vector<std::uint8_t>(cut.begin(), cut.end()));
  REQUIRE(r.warnings().size() == 1);
  CHECK_THAT(r.warnings()[0], Contains("cut off") && Contains("offset " + std::to_string(pos)));
}

TEST_CASE("write_mcap: our MCAP reads back with its values, summary and estimate", "[ros2]") {
  test::TempDir dir;
  TwistLog out;
  out.topic = "/dvl/corrected";
  out.estimate_json = R"({"euler_deg": [0.1, -0.2, 45.0]})";
  for (int k = 0; k < 3000; ++k) {  // several chunks
    TwistOut m;
    m.stamp_ns = kT0 * 1000000000 + k * 250000000LL;
    m.frame_id = "base_link";
    m.linear = flu(v_frd(0.25 * k));
    m.linear_covariance = Vec3(1e-4, 2e-4, 3e-4 + 1e-7 * k).asDiagonal();
    out.messages.push_back(m);
  }
  const fs::path file = dir.path / "corrected.mcap";
  write_mcap(file, out);
  const McapReader r = McapReader::open(file);
  CHECK(r.indexed());
  CHECK(r.profile() == "ros2");
  const auto meta = r.metadata();
  REQUIRE(meta.size() == 1);
  CHECK(meta[0].name == "dvlinit_estimate");
  CHECK(meta[0].values.at("estimate") == out.estimate_json);
  const Log log = Log::open(file);
  CHECK(log.warnings().empty());
  REQUIRE(log.topics().size() == 1);
  CHECK(log.topics()[0].messages == 3000);
  const auto s = log.read_velocities("/dvl/corrected");
  REQUIRE(s.size() == 3000);
  for (std::size_t k = 0; k < s.size(); k += 7) {
    CHECK(s[k].stamp_ns == out.messages[k].stamp_ns);
    CHECK(s[k].log_time_ns == static_cast<std::uint64_t>(out.messages[k].stamp_ns));
    CHECK(s[k].frame_id == "base_link");
    CHECK(s[k].linear == out.messages[k].linear);
    CHECK(*s[k].linear_covariance == out.messages[k].linear_covariance);
  }
  // A failure midway (a stamp that builtin_interfaces/Time cannot hold) leaves nothing behind.
  out.messages[2000].stamp_ns = std::int64_t{1} << 62;
  const fs::path failed = dir.path / "failed.mcap";
  CHECK_THROWS(write_mcap(failed, out));
  CHECK_FALSE(fs::exists(failed));
  CHECK(std::distance(fs::directory_iterator(dir.path), fs::directory_iterator()) == 1);
  CHECK_THROWS_WITH(write_mcap(dir.path / "no" / "folder.mcap", out), Contains("folder.mcap"));
}

TEST_CASE("write_db3: a rosbag2 folder that reads back, replaced whole, nothing left on failure",
          "[ros2]") {
  test::TempDir dir;
  TwistLog out;
  out.estimate_json = R"({"k": [1.01, 1, 1]})";
  for (int k = 0; k < 50; ++k) {
    TwistOut m;
    m.stamp_ns = kT0 * 1000000000 + k * 250000000LL;
    m.frame_id = "base_link";
    m.linear = v_frd(0.25 * k);
    m.linear_covariance = Mat3::Identity() * 1e-4;
    out.messages.push_back(m);
  }
  const fs::path bag = dir.path / "corrected_bag";
  write_db3(bag, out);
  out.messages.resize(40);
  write_db3(bag, out);  // replaces the first
  CHECK(fs::exists(bag / "metadata.yaml"));
  const Log log = Log::open(bag);
  CHECK(log.storage() == Storage::sqlite3);
  CHECK(log.warnings().empty());  // the definition is carried
  const auto s = log.read_velocities(out.topic);
  REQUIRE(s.size() == 40);
  CHECK(s[39].linear == out.messages[39].linear);
  CHECK(s[39].stamp_ns == out.messages[39].stamp_ns);
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open_v2((bag / "corrected_bag_0.db3").c_str(), &db, SQLITE_OPEN_READONLY,
                          nullptr) == SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  REQUIRE(sqlite3_prepare_v2(db,
                             "SELECT value FROM dvlinit_metadata WHERE name = 'dvlinit_estimate'",
                             -1, &st, nullptr) == SQLITE_OK);
  REQUIRE(sqlite3_step(st) == SQLITE_ROW);
  CHECK(std::string(reinterpret_cast<const char*>(sqlite3_column_text(st, 0))) ==
        out.estimate_json);
  sqlite3_finalize(st);
  sqlite3_close(db);
  out.messages[20].stamp_ns = std::int64_t{1} << 62;
  CHECK_THROWS(write_db3(dir.path / "failed_bag", out));
  CHECK(std::distance(fs::directory_iterator(dir.path), fs::directory_iterator()) == 1);
}

// Hidden from the default run; CTest runs it as ros2_node_readback: our writer's MCAP read by
// Foxglove's McapIndexedReader and CDR reader (tests/node/read_back.mjs).
TEST_CASE("Foxglove's reader reads our MCAP back", "[ros2][.node]") {
  const fs::path node_dir = fs::path(DVLINIT_SOURCE_DIR) / "tests" / "node";
  DVLINIT_NEEDS(fs::exists(node_dir / "node_modules" / "@mcap" / "core"),
                "tests/node/node_modules is missing (scripts/setup.sh runs npm ci there)");
  DVLINIT_NEEDS(test::run("node --version") == 0, "node is not installed");
  test::TempDir dir;
  TwistLog out;
  out.topic = "/dvl/corrected";
  out.estimate_json = R"({"body_frame": "flu", "euler_deg": [0.5, -1.0, 44.0]})";
  std::ostringstream expected;
  expected << "{\"topic\": \"" << out.topic
           << "\", \"estimate\": " << nlohmann::json(out.estimate_json).dump()
           << ", \"messages\": [";
  for (int k = 0; k < 6000; ++k) {  // several 1 MiB chunks
    TwistOut m;
    m.stamp_ns = kT0 * 1000000000 + k * 250000000LL + (k % 3);
    m.frame_id = k % 2 ? "base_link" : "base_link_b";
    m.linear = flu(v_frd(0.25 * k));
    m.linear_covariance << 1e-4, 1e-6, 0, 1e-6, 2e-4, 0, 0, 0, 3e-4 + 1e-8 * k;
    out.messages.push_back(m);
    expected << (k ? "," : "") << "[\"" << m.stamp_ns << "\",\"" << m.frame_id << "\","
             << std::setprecision(17) << m.linear.x() << "," << m.linear.y() << "," << m.linear.z()
             << "," << m.linear_covariance(2, 2) << "," << m.linear_covariance(0, 1) << "]";
  }
  expected << "]}";
  write_mcap(dir.path / "ours.mcap", out);
  std::ofstream(dir.path / "expected.json") << expected.str();
  std::string log;
  const int rc = test::run("cd '" + node_dir.string() + "' && node read_back.mjs '" +
                               (dir.path / "ours.mcap").string() + "' '" +
                               (dir.path / "expected.json").string() + "'",
                           &log);
  INFO(log);
  CHECK(rc == 0);
  CHECK_THAT(log, Contains("6000 messages match"));
}

TEST_CASE("rosbag2 folders of MCAP files, with and without metadata.yaml", "[ros2]") {
  test::TempDir dir;
  const fs::path bag = dir.path / "mission";
  fs::create_directories(bag);
  fs::copy_file(kData / "dvl_zstd.mcap", bag / "mission_0.mcap");
  std::ofstream(bag / "metadata.yaml") << "rosbag2_bagfile_information:\n  version: 8\n"
                                          "  storage_identifier: mcap\n  relative_file_paths:\n"
                                          "    - mission_0.mcap\n";
  const Log log = Log::open(bag);
  CHECK(log.storage() == Storage::mcap);
  CHECK(log.warnings().empty());
  check_dvl_twist(log.read_velocities("/dvl/twist"), 80);
  fs::remove(bag / "metadata.yaml");
  const Log bare = Log::open(bag);
  CHECK(has_warning(bare, "no metadata.yaml"));
  check_odom(bare.read_velocities("/odom"));
  std::ofstream(bag / "metadata.yaml") << "rosbag2_bagfile_information: [unclosed\n";
  CHECK_THAT(error_of([&] { Log::open(bag); }), Contains("metadata.yaml"));
  std::ofstream(bag / "metadata.yaml") << "rosbag2_bagfile_information:\n  relative_file_paths:\n"
                                          "    - missing_0.mcap\n";
  CHECK_THAT(error_of([&] { Log::open(bag); }), Contains("missing_0.mcap"));
}

TEST_CASE("McapWriter: messages without chunks' compression, and one type per topic", "[ros2]") {
  test::TempDir dir;
  const fs::path file = dir.path / "two.mcap";
  {
    std::ofstream out(file, std::ios::binary);
    McapWriterOptions opt;
    opt.compression = "";
    opt.chunk_bytes = 600;
    McapWriter w(out, opt);
    const MessageType a = MessageType::twist_stamped,
                      b = MessageType::twist_with_covariance_stamped;
    const auto ca =
        w.add_channel(w.add_schema(type_name(a), "ros2msg", definition_text(a)), "/v", "cdr");
    const auto cb =
        w.add_channel(w.add_schema(type_name(b), "ros2msg", definition_text(b)), "/v", "cdr");
    TwistOut m;
    m.frame_id = "x";
    const auto bytes = encode_twist_with_covariance(m);
    w.add_message(cb, 1, 1, bytes.data(), bytes.size());
    w.add_message(ca, 2, 2, bytes.data(), bytes.size());
    w.finish();
  }
  CHECK(McapReader::open(file).indexed());
  CHECK_THAT(error_of([&] { Log::open(file); }),
             Contains("/v") && Contains("channels of different types"));
}
