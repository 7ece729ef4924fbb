#pragma once
/// The state of an opened MCAP file (mcap.hpp) and the record walk shared by the summary reader
/// (mcap_summary.cpp) and the data reader (mcap_reader.cpp).
#include <functional>
#include <future>
#include <mutex>

#include "dvlinit/logs/ros2/mcap.hpp"
#include "mapped_file.hpp"

namespace dvlinit::logs::ros2 {

namespace detail {

/// MCAP opcodes (spec, "Records").
enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
constexpr std::size_t kRecordHead = 9;                   ///< opcode u8 + length u64
constexpr std::size_t kFooterRecord = kRecordHead + 20;  ///< summary_start, offset_start, crc

/// A schema as read (spec, "Schema (op=0x03)").
struct Schema {
  std::string name, encoding, data;
};

/// Where a chunk is and which channels it holds (empty: not indexed, read it).
struct ChunkRef {
  std::uint64_t offset = 0, length = 0;
  std::vector<std::uint16_t> channels;
};

/// Callbacks of a walk over records; unset ones are skipped.
struct Visitor {
  std::function<void(std::uint16_t id, Schema)> schema;
  std::function<void(McapChannel)> channel;
  std::function<void(const McapMessage&)> message;
  std::function<void(McapMetadata)> metadata;
  const std::vector<char>* wanted = nullptr;  ///< per channel id; null: every channel
};

/// Parses the record body of a Schema / Channel / Message / Metadata and hands it to v.
void visit_record(const std::string& file, std::uint8_t op, Span body, std::uint64_t offset,
                  const Visitor& v);
/// Decompresses a Chunk record body (checking sizes and the CRC) into scratch (or returns the
/// body's own bytes when uncompressed): the chunk's records.
Span unpack_chunk(const std::string& file, Span body, std::uint64_t offset,
                  std::vector<std::uint8_t>& scratch);
/// Walks the records of an unpacked chunk (errors name the chunk's offset).
void walk_chunk(const std::string& file, Span records, std::uint64_t offset, const Visitor& v);
/// unpack_chunk then walk_chunk.
/// `scratch` is the decompression buffer, reused across chunks.
void visit_chunk(const std::string& file, Span body, std::uint64_t offset, const Visitor& v,
                 std::vector<std::uint8_t>& scratch);
/// Reads the footer and summary into st; false when the file has no usable summary (the caller
/// then scans the data section). Throws on a wrong summary CRC or a damaged summary.
bool read_summary(McapReader::State& st);

}  // namespace detail

struct McapReader::State {
  std::string file;
  std::shared_ptr<const detail::FileBytes> bytes;
  std::string profile;
  std::map<std::uint16_t, McapChannel> channels;
  std::map<std::uint16_t, detail::Schema> schemas;
  bool indexed = false;
  bool has_footer = false;               ///< the file ends with a Footer record and the magic
  std::vector<detail::ChunkRef> chunks;  ///< indexed: from the Chunk Index records
  std::vector<std::pair<std::uint64_t, std::uint64_t>> metadata_refs;  ///< (offset, length)
  std::uint64_t data_end = 0;     ///< end of the complete part of the data section
  std::uint64_t data_end_at = 0;  ///< offset of the Data End record (0: none found)
  std::uint32_t data_crc = 0;     ///< its data_section_crc (0: not available)
  std::vector<std::string> warnings;
  /// The data section CRC of an indexed file, checked beside its first read (last member: its
  /// destruction waits for a check still running).
  mutable std::once_flag data_crc_once;
  mutable std::shared_future<std::string> data_crc_result;
};

}  // namespace dvlinit::logs::ros2
