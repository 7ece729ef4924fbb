/// MCAP footer and summary section (mcap.hpp): the Footer (spec, "Footer (op=0x02)"), the
/// summary CRC, and the summary's Schema, Channel, Statistics, Chunk Index and Metadata Index
/// records, which let the reader go straight to the chunks that hold the wanted channels.
#include <cstdio>

#include "crc32.hpp"
#include "mcap_internal.hpp"

namespace dvlinit::logs::ros2::detail {

namespace {

std::string hex(std::uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%08x", v);
  return b;
}

struct Footer {
  std::uint64_t at = 0;  ///< offset of the Footer record
  std::uint64_t summary_start = 0, summary_offset_start = 0;
  std::uint32_t summary_crc = 0;
};

/// The footer of a complete file; false when the file does not end with the magic and a Footer.
bool read_footer(const McapReader::State& st, Footer& f) {
  const Span s = st.bytes->span();
  if (s.size < 2 * sizeof kMagic + kFooterRecord) return false;
  const std::uint8_t* tail = s.data + s.size - sizeof kMagic;
  if (std::memcmp(tail, kMagic, sizeof kMagic) != 0) return false;
  const std::uint8_t* rec = tail - kFooterRecord;
  if (rec[0] != kFooter || load_u64(rec + 1) != 20) return false;
  f.at = static_cast<std::uint64_t>(rec - s.data);
  f.summary_start = load_u64(rec + 9);
  f.summary_offset_start = load_u64(rec + 17);
  f.summary_crc = load_u32(rec + 25);
  return true;
}

/// summary_crc covers the bytes from the summary section's start through the Footer's
/// summary_offset_start field (spec, "Footer").
void check_summary_crc(const McapReader::State& st, const Footer& f) {
  if (f.summary_crc == 0) return;
  const std::uint64_t from = f.summary_start          ? f.summary_start
                             : f.summary_offset_start ? f.summary_offset_start
                                                      : f.at;
  const std::uint8_t* p = st.bytes->span().data;
  const std::uint32_t got = crc32(p + from, static_cast<std::size_t>(f.at + 1 + 8 + 8 + 8 - from));
  if (got != f.summary_crc)
    throw DataError(st.file, 0, 0,
                    "wrong summary CRC: the footer at offset " + std::to_string(f.at) + " says " +
                        hex(f.summary_crc) + ", the summary bytes from offset " +
                        std::to_string(from) + " give " + hex(got));
}

ChunkRef chunk_index(const std::string& file, Span body, std::uint64_t offset) {
  Fields f(file, "Chunk Index", offset, body);
  f.u64("message_start_time");
  f.u64("message_end_time");
  ChunkRef c;
  c.offset = f.u64("chunk_start_offset");
  c.length = f.u64("chunk_length");
  Fields m(file, "Chunk Index", offset, f.bytes32("message_index_offsets"),
           "message_index_offsets");
  while (!m.done()) {
    c.channels.push_back(m.u16("channel id"));
    m.u64("message index offset");
  }
  return c;
}

void statistics(McapReader::State& st, Span body, std::uint64_t offset,
                std::map<std::uint16_t, std::uint64_t>& counts) {
  Fields f(st.file, "Statistics", offset, body);
  f.u64("message_count");
  f.u16("schema_count");
  f.u32("channel_count");
  f.u32("attachment_count");
  f.u32("metadata_count");
  f.u32("chunk_count");
  f.u64("message_start_time");
  f.u64("message_end_time");
  Fields m(st.file, "Statistics", offset, f.bytes32("channel_message_counts"),
           "channel_message_counts");
  while (!m.done()) {
    const std::uint16_t id = m.u16("channel id");
    counts[id] = m.u64("message count");
  }
}

/// Walks the summary section's records.
void walk_summary(McapReader::State& st, std::uint64_t from, std::uint64_t to,
                  std::map<std::uint16_t, std::uint64_t>& counts, bool& have_counts) {
  const Span s = st.bytes->span();
  Visitor v;
  v.schema = [&](std::uint16_t id, Schema sc) { st.schemas.emplace(id, std::move(sc)); };
  v.channel = [&](McapChannel c) { st.channels.emplace(c.id, std::move(c)); };
  std::uint64_t pos = from;
  while (pos < to) {
    if (to - pos < kRecordHead || load_u64(s.data + pos + 1) > to - pos - kRecordHead)
      throw DataError(st.file, 0, 0,
                      "the summary record at offset " + std::to_string(pos) +
                          " runs past the summary's end at offset " + std::to_string(to));
    const std::uint8_t op = s.data[pos];
    const Span body{s.data + pos + kRecordHead,
                    static_cast<std::size_t>(load_u64(s.data + pos + 1))};
    if (op == kChunkIndex) {
      st.chunks.push_back(chunk_index(st.file, body, pos));
    } else if (op == kStatistics) {
      statistics(st, body, pos, counts);
      have_counts = !counts.empty();
    } else if (op == kMetadataIndex) {
      Fields f(st.file, "Metadata Index", pos, body);
      const std::uint64_t off = f.u64("offset");
      st.metadata_refs.emplace_back(off, f.u64("length"));
    } else {
      visit_record(st.file, op, body, pos, v);
    }
    pos += kRecordHead + body.size;
  }
}

/// The Data End record just before the summary, when there is one of the known size.
void find_data_end(McapReader::State& st, std::uint64_t summary_start) {
  const Span s = st.bytes->span();
  st.data_end = summary_start;
  if (summary_start < sizeof kMagic + kRecordHead + 4) return;
  const std::uint8_t* p = s.data + summary_start - kRecordHead - 4;
  if (p[0] != kDataEnd || load_u64(p + 1) != 4) return;
  st.data_end_at = summary_start - kRecordHead - 4;
  st.data_end = st.data_end_at;
  st.data_crc = load_u32(p + kRecordHead);
}

}  // namespace

bool read_summary(McapReader::State& st) {
  Footer f;
  if (!read_footer(st, f)) return false;
  st.has_footer = true;
  const std::uint64_t end = f.summary_offset_start ? f.summary_offset_start : f.at;
  if (f.summary_start == 0) return false;  // no summary: the caller scans the data section
  if (f.summary_start < sizeof kMagic || f.summary_start > end || end > f.at)
    throw DataError(st.file, 0, 0,
                    "footer at offset " + std::to_string(f.at) + ": summary_start " +
                        std::to_string(f.summary_start) + " and summary_offset_start " +
                        std::to_string(f.summary_offset_start) + " are not inside the file " +
                        "before the footer");
  check_summary_crc(st, f);
  std::map<std::uint16_t, std::uint64_t> counts;
  bool have_counts = false;
  walk_summary(st, f.summary_start, end, counts, have_counts);
  find_data_end(st, f.summary_start);
  for (const ChunkRef& c : st.chunks)
    if (c.offset < sizeof kMagic || c.offset >= st.data_end || c.length > st.data_end - c.offset)
      throw DataError(st.file, 0, 0,
                      "a Chunk Index record names a chunk at offset " + std::to_string(c.offset) +
                          " (" + std::to_string(c.length) +
                          " bytes) outside the data section (which ends at offset " +
                          std::to_string(st.data_end) + ")");
  if (st.chunks.empty()) {
    // No chunk indexes (messages outside chunks): the data section is scanned, with the
    // summary's channels (a channel without messages is only there).
    st.chunks.clear();
    st.metadata_refs.clear();
    return false;
  }
  st.indexed = true;
  for (auto& [id, c] : st.channels) {
    c.counted = have_counts;
    c.messages = have_counts && counts.count(id) ? counts[id] : 0;
  }
  return true;
}

}  // namespace dvlinit::logs::ros2::detail
