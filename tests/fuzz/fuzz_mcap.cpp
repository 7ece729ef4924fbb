/// Fuzz target: the MCAP reader (dvlinit::ros2: McapReader, the definitions and CDR of the
/// messages it holds).
///
/// Input: the bytes of an MCAP file (seeds: tiny files of Foxglove's writer in every storage
/// variant, tests/node/make_fixtures.mjs), read from memory (McapReader::from_bytes): the
/// header, summary or data-section scan, every chunk (zstd, lz4, none) and its CRC, the
/// metadata records; each message on a channel of a supported type is decoded, and each
/// ros2msg schema is parsed and compared with the library's own definition.
///
/// Contract: every failure is a DataError naming the file (CdrError for one message's bytes,
/// std::runtime_error naming the definition for a schema text); a decoded velocity marked valid
/// is finite.
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/logs/ros2/cdr.hpp"
#include "dvlinit/logs/ros2/mcap.hpp"
#include "dvlinit/logs/ros2/messages.hpp"
#include "dvlinit/logs/ros2/msgdef.hpp"
#include "fuzz_common.hpp"

using namespace dvlinit;
using namespace dvlinit::logs::ros2;

namespace {

void check_messages(const McapReader& r) {
  std::vector<std::optional<MessageType>> types(65536);
  for (const auto& [id, c] : r.channels()) {
    types[id] = message_type(c.schema_name);
    if (!types[id] || c.schema_encoding != "ros2msg") continue;
    try {
      const MsgDefinition log = parse_msg_definition(c.schema_name, c.schema_data);
      first_difference(parse_msg_definition(type_name(*types[id]), definition_text(*types[id])),
                       log);
    } catch (const std::runtime_error& e) {
      fuzz::expect_clear(e, "message definition");
    }
  }
  r.read_messages({}, [&](const McapMessage& m) {
    const auto& t = types[m.channel_id];
    if (!t) return;
    try {
      if (*t == MessageType::tf_message) {
        for (const StaticTransform& tf : decode_tf_message(m.data, m.size))
          if (std::abs(tf.rotation.norm() - 1) > 1e-9) fuzz::finding("a rotation not normalized");
      } else {
        const VelocitySample s = decode_velocity(*t, m.data, m.size);
        if (s.valid && !s.linear.allFinite()) fuzz::finding("a valid sample with a NaN velocity");
      }
    } catch (const CdrError& e) {
      fuzz::expect_clear(e, "CDR");
    }
  });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string name = "fuzz.mcap";
  try {
    const McapReader r = McapReader::from_bytes(name, std::vector<std::uint8_t>(data, data + size));
    for (const std::string& w : r.warnings())
      if (w.find(name) == std::string::npos) fuzz::finding("a warning that does not name the file");
    check_messages(r);
    r.metadata();
  } catch (const DataError& e) {
    fuzz::expect_clear(e, name);
  }
  return 0;
}
