#pragma once
/// A streaming MCAP writer (mcap.dev/spec) to any std::ostream.
///
/// Data flow: the constructor writes the magic and the Header (profile). Schema and Channel
/// records go to the data section when added; messages are collected into a chunk, which is
/// zstd-compressed (or not) once it holds chunk_bytes, written with its uncompressed CRC and
/// followed by one Message Index record per channel. finish() writes the last chunk, the Data
/// End record with the CRC of the whole data section (from the first magic byte on), the
/// summary section (Schema, Channel, Statistics, Metadata Index and Chunk Index records, grouped
/// by opcode), one Summary Offset record per group, the Footer with the summary CRC, and the
/// closing magic. The stream's failure state is the caller's to check (write_pending does).
#include <cstdint>
#include <map>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

namespace dvlinit::logs::ros2 {

struct McapWriterOptions {
  std::string profile = "ros2";           ///< Header profile
  std::string library = "dvlinit";        ///< Header library
  std::string compression = "zstd";       ///< "zstd" or "" (none)
  std::size_t chunk_bytes = 1024 * 1024;  ///< uncompressed bytes per chunk
};

class McapWriter {
 public:
  explicit McapWriter(std::ostream& out, McapWriterOptions options = {});
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// A schema (ids from 1); returns its id.
  std::uint16_t add_schema(const std::string& name, const std::string& encoding,
                           const std::string& data);
  /// A channel on a schema; returns its id (from 0).
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic,
                            const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  /// One message; log time and publish time in ns.
  void add_message(std::uint16_t channel_id, std::uint64_t log_time_ns,
                   std::uint64_t publish_time_ns, const std::uint8_t* data, std::size_t size);
  /// A Metadata record (written to the data section, indexed in the summary).
  void add_metadata(const std::string& name, const std::map<std::string, std::string>& values);
  /// Writes the rest of the file; the writer takes nothing after it.
  void finish();

  struct State;

 private:
  std::unique_ptr<State> s_;
};

}  // namespace dvlinit::logs::ros2
