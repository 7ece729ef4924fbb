#pragma once
/// The MCAP reader under Log (log.hpp), after the public MCAP specification (mcap.dev/spec).
///
/// Data flow: the file's bytes (mapped) are checked for the magic `\x89MCAP0\r\n` at the start,
/// then the Header record. When the file ends with the magic and a Footer whose summary_start
/// is non-zero, the summary section is read (its CRC checked when non-zero): Schema, Channel,
/// Statistics and Chunk Index records; messages are then read chunk by chunk through the chunk
/// indexes, skipping chunks whose message indexes name none of the wanted channels. Otherwise
/// (no summary, or a file cut off without a footer) the data section is scanned record by
/// record from the Header to Data End; a file cut off is read up to its last complete record,
/// with a warning that says where. Every chunk's records are decompressed (zstd, lz4 frame or
/// none) and their CRC checked when non-zero; the Data End's data section CRC is checked when
/// non-zero. Every record is `opcode u8 | length u64 LE | body`, and every length is checked
/// against the bytes that hold it before use: a damaged file is a DataError naming the file and
/// the record (chunk) offset.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace dvlinit::logs::ros2 {

/// A channel of an MCAP file with its schema (empty schema fields for schema id 0).
struct McapChannel {
  std::uint16_t id = 0;
  std::string topic;
  std::string message_encoding;  ///< "cdr" for ROS 2
  std::uint16_t schema_id = 0;
  std::string schema_name;      ///< e.g. "geometry_msgs/msg/TwistWithCovarianceStamped"
  std::string schema_encoding;  ///< "ros2msg", "ros2idl", or "" (none)
  std::string schema_data;      ///< the definition text
  std::uint64_t messages = 0;   ///< from Statistics, or counted by the scan
  bool counted = false;         ///< messages is known
};

/// One message as it is stored.
struct McapMessage {
  std::uint16_t channel_id;
  std::uint64_t log_time_ns;
  const std::uint8_t* data;
  std::size_t size;
};

/// A Metadata record (name and key/value pairs).
struct McapMetadata {
  std::string name;
  std::map<std::string, std::string> values;
};

class McapReader {
 public:
  /// Maps and indexes a file; DataError naming it when it is not a readable MCAP file.
  static McapReader open(const std::filesystem::path& file);
  /// The same over bytes in memory (`name` names them in errors).
  static McapReader from_bytes(const std::string& name, std::vector<std::uint8_t> bytes);

  const std::string& file() const;
  const std::string& profile() const;
  /// Channels by id.
  const std::map<std::uint16_t, McapChannel>& channels() const;
  /// True when the file was read through its summary (chunk indexes).
  bool indexed() const;
  /// Warnings (file cut off, summary unusable): for the caller to log.
  const std::vector<std::string>& warnings() const;
  /// Calls visit for every message on the wanted channels (all when empty), chunk by chunk in
  /// file order; DataError on a damaged chunk (naming its offset) or a wrong CRC.
  void read_messages(const std::vector<std::uint16_t>& channel_ids,
                     const std::function<void(const McapMessage&)>& visit) const;
  /// Every Metadata record (read from the data section through the summary's indexes, or by
  /// the scan).
  std::vector<McapMetadata> metadata() const;

  struct State;

 private:
  explicit McapReader(std::shared_ptr<const State> state) : state_(std::move(state)) {}
  std::shared_ptr<const State> state_;
};

/// True when the file starts with the MCAP magic.
bool is_mcap(const std::filesystem::path& file);

}  // namespace dvlinit::logs::ros2
