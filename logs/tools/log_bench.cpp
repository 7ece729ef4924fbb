// Speed of the log readers (scripts/bench.sh --only logs runs it beside `cat` and Python's rosbag):
//   log_bench write-mcap FILE [HOURS [zstd|none]]
//                             a mission MCAP: DVL at 4 Hz (TwistWithCovarianceStamped, /dvl/twist)
//                             and odometry at 50 Hz (nav_msgs/msg/Odometry, /odom), chunks of
//                             1 MiB (zstd by default), seeded noise
//   log_bench read FILE DVL_TOPIC REF_TOPIC
//                             reads both topics of any log through logs::read_log (format by
//                             magic bytes; decompression, CRCs and decoding included) into the
//                             streams every tool uses; prints the messages, the seconds and MB/s
// Not a library tool (no CLI11, not installed): a benchmark beside the library.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>

#include "dvlinit/logs/read.hpp"
#include "dvlinit/logs/ros2/cdr.hpp"
#include "dvlinit/logs/ros2/mcap_writer.hpp"
#include "dvlinit/logs/ros2/messages.hpp"

using namespace dvlinit;
using namespace dvlinit::logs::ros2;

namespace {

void header(CdrWriter& w, std::int64_t t_ns, const std::string& frame) {
  w.i32(static_cast<std::int32_t>(t_ns / 1000000000));
  w.u32(static_cast<std::uint32_t>(t_ns % 1000000000));
  w.string(frame);
}

std::vector<std::uint8_t> odometry(std::int64_t t_ns, const Vec3& p, const Vec3& v,
                                   double yaw_rate) {
  CdrWriter w;
  header(w, t_ns, "odom");
  w.string("base_link");
  for (int i = 0; i < 3; ++i) w.f64(p[i]);
  for (const double q : {0.0, 0.0, 0.0, 1.0}) w.f64(q);
  for (int i = 0; i < 36; ++i) w.f64(i % 7 == 0 ? 0.01 : 0.0);
  for (int i = 0; i < 3; ++i) w.f64(v[i]);
  for (const double a : {0.0, 0.0, yaw_rate}) w.f64(a);
  for (int i = 0; i < 36; ++i) w.f64(i % 7 == 0 ? 1e-4 : 0.0);
  return w.bytes();
}

int write(const std::string& file, double hours, const std::string& compression) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  McapWriterOptions options;
  options.compression = compression == "none" ? "" : compression;
  McapWriter w(out, options);
  const MessageType tc = MessageType::twist_with_covariance_stamped, od = MessageType::odometry;
  const auto dvl = w.add_channel(w.add_schema(type_name(tc), "ros2msg", definition_text(tc)),
                                 "/dvl/twist", "cdr");
  const auto odom =
      w.add_channel(w.add_schema(type_name(od), "ros2msg", definition_text(od)), "/odom", "cdr");
  std::mt19937 rng(2026);
  std::normal_distribution<double> noise(0.0, 0.01);
  const std::int64_t t0 = 1700000000LL * 1000000000LL, step = 20000000;  // 50 Hz
  const auto n = static_cast<std::int64_t>(hours * 3600 * 50);
  for (std::int64_t i = 0; i < n; ++i) {
    const std::int64_t t = t0 + i * step;
    const double tau = static_cast<double>(i) / 50.0;
    const Vec3 v(1.5 + 0.2 * std::sin(tau / 60), 0.1 * std::cos(tau / 45), 0.02);
    const auto o = odometry(t, v * tau, v + Vec3(noise(rng), noise(rng), noise(rng)), 0.001);
    w.add_message(odom, static_cast<std::uint64_t>(t), static_cast<std::uint64_t>(t), o.data(),
                  o.size());
    if (i % 12 == 0) {  // 4 Hz (every 12.5th sample, rounded down to every 12th: 4.17 Hz)
      TwistOut m;
      m.stamp_ns = t;
      m.frame_id = "dvl_link";
      m.linear = Vec3(v.x(), -v.y(), -v.z()) + Vec3(noise(rng), noise(rng), noise(rng));
      m.linear_covariance = Mat3::Identity() * 1e-4;
      const auto d = encode_twist_with_covariance(m);
      w.add_message(dvl, static_cast<std::uint64_t>(t), static_cast<std::uint64_t>(t), d.data(),
                    d.size());
    }
  }
  w.finish();
  out.close();
  if (!out) {
    std::fprintf(stderr, "log_bench: writing %s failed\n", file.c_str());
    return 1;
  }
  return 0;
}

int read(const std::string& file, const std::string& dvl_topic, const std::string& ref_topic) {
  const auto start = std::chrono::steady_clock::now();
  logs::LogOptions options;
  options.topics.dvl = dvl_topic;
  options.topics.reference = ref_topic;
  const logs::VehicleLog log = logs::read_log(file, options);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double mb = static_cast<double>(std::filesystem::file_size(file)) / 1e6;
  std::printf(
      "{\"format\": \"%s\", \"dvl_messages\": %zu, \"ref_messages\": %zu, "
      "\"mb\": %.3f, \"read_s\": %.4f}\n",
      log.format.c_str(), log.dvl.t_s.size(), log.ref ? log.ref->t_s.size() : std::size_t{0}, mb,
      s);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  try {
    if (mode == "write-mcap" && argc >= 3 && argc <= 5)
      return write(argv[2], argc >= 4 ? std::stod(argv[3]) : 1.0, argc == 5 ? argv[4] : "zstd");
    if (mode == "read" && argc == 5) return read(argv[2], argv[3], argv[4]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "log_bench: %s\n", e.what());
    return 1;
  }
  std::fprintf(
      stderr,
      "usage: log_bench write-mcap FILE [HOURS [zstd|none]] | read FILE DVL_TOPIC REF_TOPIC\n");
  return 2;
}
