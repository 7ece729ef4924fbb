/// Fuzz target: rosbag2 SQLite files through Log (dvlinit::ros2: Log::open, topics,
/// read_velocities of every topic of a velocity type, read_static_transforms).
///
/// Input: the bytes of a .db3 file, written to a scratch file (SQLite reads a path); the seeds
/// are tiny Humble and Jazzy files (tests/node/make_db3.py --seeds), so mutations are mostly
/// damaged databases and rows. libsqlite3 (Debian's) is not instrumented: coverage guides the
/// mutations through our code, but its crashes are still seen.
///
/// Contract: every failure is a DataError naming the file; a valid sample is finite.
#include <cstdint>
#include <string>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/logs/ros2/log.hpp"
#include "fuzz_common.hpp"

using namespace dvlinit;
using namespace dvlinit::logs::ros2;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = fuzz::scratch_dir("db3") / "fuzz.db3";
  fuzz::write_bytes(file, reinterpret_cast<const char*>(data), size);
  try {
    const Log log = Log::open(file);
    for (const TopicInfo& t : log.topics()) {
      const auto type = message_type(t.type);
      if (!type || *type == MessageType::tf_message) continue;
      try {
        for (const VelocitySample& s : log.read_velocities(t.name))
          if (s.valid && !s.linear.allFinite()) fuzz::finding("a valid sample with a NaN velocity");
      } catch (const DataError& e) {
        fuzz::expect_clear(e, file.string());
      }
    }
    log.read_static_transforms();
  } catch (const DataError& e) {
    fuzz::expect_clear(e, file.string());
  }
  return 0;
}
