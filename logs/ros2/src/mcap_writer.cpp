/// McapWriter (mcap_writer.hpp) and write_mcap (write.hpp). Record layouts follow the MCAP
/// specification's tables field by field; every byte goes through put(), which keeps the file
/// position and the running CRCs (data section until Data End, summary from its start).
#include "dvlinit/logs/ros2/mcap_writer.hpp"

#include <stdexcept>

#include "chunk_codec.hpp"
#include "crc32.hpp"
#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/logs/ros2/write.hpp"
#include "mcap_internal.hpp"

namespace dvlinit::logs::ros2 {

using namespace detail;

namespace {

/// A record body under construction.
struct Body {
  std::vector<std::uint8_t> b;
  void u8(std::uint8_t v) { b.push_back(v); }
  void u16(std::uint16_t v) { raw(&v, 2); }
  void u32(std::uint32_t v) { raw(&v, 4); }
  void u64(std::uint64_t v) { raw(&v, 8); }
  void raw(const void* p, std::size_t n) {
    const auto* c = static_cast<const std::uint8_t*>(p);
    b.insert(b.end(), c, c + n);
  }
  void str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size()));
    raw(s.data(), s.size());
  }
  void map(const std::map<std::string, std::string>& m) {
    Body inner;
    for (const auto& [k, v] : m) inner.str(k), inner.str(v);
    u32(static_cast<std::uint32_t>(inner.b.size()));
    raw(inner.b.data(), inner.b.size());
  }
};

/// opcode u8 | length u64 | body.
std::vector<std::uint8_t> record(std::uint8_t op, const Body& body) {
  Body r;
  r.u8(op);
  r.u64(body.b.size());
  r.raw(body.b.data(), body.b.size());
  return std::move(r.b);
}

struct ChunkIndexEntry {
  std::uint64_t start = 0, end = 0, offset = 0, length = 0;
  std::map<std::uint16_t, std::uint64_t> index_offsets;
  std::uint64_t index_length = 0, compressed = 0, uncompressed = 0;
};

}  // namespace

struct McapWriter::State {
  State(std::ostream& o, McapWriterOptions options) : out(o), opt(std::move(options)) {}
  std::ostream& out;
  McapWriterOptions opt;
  std::uint64_t pos = 0;
  std::uint32_t data_crc = 0, summary_crc = 0;
  bool in_summary = false, finished = false;
  std::map<std::uint16_t, std::vector<std::uint8_t>> schemas, channels;  // records, for the summary
  std::map<std::uint16_t, std::uint64_t> counts;
  std::uint64_t messages = 0, start = 0, end = 0;
  std::vector<std::pair<std::uint64_t, std::vector<std::uint8_t>>> metadata_index;  // (offset, rec)
  std::vector<ChunkIndexEntry> chunk_index;
  // The open chunk: its records, time span and per-channel (log time, offset) index.
  std::vector<std::uint8_t> chunk;
  std::uint64_t chunk_start = 0, chunk_end = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_msgs;

  void put(const std::vector<std::uint8_t>& bytes) {
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    if (in_summary)
      summary_crc = crc32_update(summary_crc, bytes.data(), bytes.size());
    else
      data_crc = crc32_update(data_crc, bytes.data(), bytes.size());
    pos += bytes.size();
  }
  void flush_chunk();
  void write_summary();
};

void McapWriter::State::flush_chunk() {
  if (chunk.empty()) return;
  ChunkIndexEntry e;
  e.start = chunk_start, e.end = chunk_end, e.offset = pos, e.uncompressed = chunk.size();
  std::vector<std::uint8_t> packed =
      opt.compression == "zstd" ? zstd_compress(chunk.data(), chunk.size()) : chunk;
  Body b;
  b.u64(chunk_start), b.u64(chunk_end), b.u64(chunk.size());
  b.u32(crc32(chunk.data(), chunk.size()));
  b.str(opt.compression);
  b.u64(packed.size());
  b.raw(packed.data(), packed.size());
  e.compressed = packed.size();
  put(record(kChunk, b));
  e.length = pos - e.offset;
  const std::uint64_t index_start = pos;
  for (const auto& [id, entries] : chunk_msgs) {
    Body m;
    m.u16(id);
    m.u32(static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) m.u64(t), m.u64(off);
    e.index_offsets[id] = pos;
    put(record(kMessageIndex, m));
  }
  e.index_length = pos - index_start;
  chunk_index.push_back(std::move(e));
  chunk.clear();
  chunk_msgs.clear();
}

void McapWriter::State::write_summary() {
  const std::uint64_t summary_start = pos;
  in_summary = true;
  std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>> groups;
  auto group = [&](std::uint8_t op, const std::vector<std::vector<std::uint8_t>>& recs) {
    const std::uint64_t from = pos;
    for (const auto& r : recs) put(r);
    if (pos > from) groups.emplace_back(op, from, pos - from);
  };
  std::vector<std::vector<std::uint8_t>> recs;
  for (const auto& [id, r] : schemas) recs.push_back(r);
  group(kSchema, recs);
  recs.clear();
  for (const auto& [id, r] : channels) recs.push_back(r);
  group(kChannel, recs);
  Body st;
  st.u64(messages), st.u16(static_cast<std::uint16_t>(schemas.size()));
  st.u32(static_cast<std::uint32_t>(channels.size())), st.u32(0);
  st.u32(static_cast<std::uint32_t>(metadata_index.size()));
  st.u32(static_cast<std::uint32_t>(chunk_index.size())), st.u64(start), st.u64(end);
  Body counts_body;
  for (const auto& [id, n] : counts) counts_body.u16(id), counts_body.u64(n);
  st.u32(static_cast<std::uint32_t>(counts_body.b.size()));
  st.raw(counts_body.b.data(), counts_body.b.size());
  group(kStatistics, {record(kStatistics, st)});
  recs.clear();
  for (const auto& [off, r] : metadata_index) recs.push_back(r);
  group(kMetadataIndex, recs);
  recs.clear();
  for (const ChunkIndexEntry& e : chunk_index) {
    Body c;
    c.u64(e.start), c.u64(e.end), c.u64(e.offset), c.u64(e.length);
    Body m;
    for (const auto& [id, off] : e.index_offsets) m.u16(id), m.u64(off);
    c.u32(static_cast<std::uint32_t>(m.b.size()));
    c.raw(m.b.data(), m.b.size());
    c.u64(e.index_length), c.str(opt.compression), c.u64(e.compressed), c.u64(e.uncompressed);
    recs.push_back(record(kChunkIndex, c));
  }
  group(kChunkIndex, recs);
  const std::uint64_t offsets_start = pos;
  for (const auto& [op, from, length] : groups) {
    Body o;
    o.u8(op), o.u64(from), o.u64(length);
    put(record(kSummaryOffset, o));
  }
  // Footer: its CRC covers the summary through the Footer's summary_offset_start field.
  Body f;
  f.u64(summary_start), f.u64(offsets_start);
  std::vector<std::uint8_t> footer = record(kFooter, f);
  footer[1] = 20;  // the length includes summary_crc, which follows
  summary_crc = crc32_update(summary_crc, footer.data(), footer.size());
  Body crc;
  crc.u32(summary_crc);
  footer.insert(footer.end(), crc.b.begin(), crc.b.end());
  out.write(reinterpret_cast<const char*>(footer.data()),
            static_cast<std::streamsize>(footer.size()));
  out.write(reinterpret_cast<const char*>(kMagic), sizeof kMagic);
  pos += footer.size() + sizeof kMagic;
}

McapWriter::McapWriter(std::ostream& out, McapWriterOptions options)
    : s_(new State(out, std::move(options))) {
  if (s_->opt.compression != "zstd" && !s_->opt.compression.empty())
    throw std::invalid_argument("McapWriter: compression must be zstd or none, not " +
                                s_->opt.compression);
  s_->put(std::vector<std::uint8_t>(kMagic, kMagic + sizeof kMagic));
  Body h;
  h.str(s_->opt.profile);
  h.str(s_->opt.library);
  s_->put(record(kHeader, h));
}

McapWriter::~McapWriter() = default;

std::uint16_t McapWriter::add_schema(const std::string& name, const std::string& encoding,
                                     const std::string& data) {
  const auto id = static_cast<std::uint16_t>(s_->schemas.size() + 1);
  Body b;
  b.u16(id), b.str(name), b.str(encoding), b.str(data);
  s_->schemas[id] = record(kSchema, b);
  s_->put(s_->schemas[id]);
  return id;
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema_id, const std::string& topic,
                                      const std::string& encoding,
                                      const std::map<std::string, std::string>& metadata) {
  const auto id = static_cast<std::uint16_t>(s_->channels.size());
  Body b;
  b.u16(id), b.u16(schema_id), b.str(topic), b.str(encoding), b.map(metadata);
  s_->channels[id] = record(kChannel, b);
  s_->put(s_->channels[id]);
  s_->counts[id] = 0;
  return id;
}

void McapWriter::add_message(std::uint16_t channel, std::uint64_t log_time,
                             std::uint64_t publish_time, const std::uint8_t* data,
                             std::size_t size) {
  State& s = *s_;
  if (s.finished || !s.channels.count(channel))
    throw std::logic_error("McapWriter::add_message: unknown channel or finished writer");
  if (s.chunk.empty()) s.chunk_start = s.chunk_end = log_time;
  s.chunk_start = std::min(s.chunk_start, log_time);
  s.chunk_end = std::max(s.chunk_end, log_time);
  s.start = s.messages == 0 ? log_time : std::min(s.start, log_time);
  s.end = s.messages == 0 ? log_time : std::max(s.end, log_time);
  ++s.messages;
  ++s.counts[channel];
  s.chunk_msgs[channel].emplace_back(log_time, s.chunk.size());
  Body b;
  b.u16(channel), b.u32(static_cast<std::uint32_t>(s.counts[channel])), b.u64(log_time);
  b.u64(publish_time);
  b.raw(data, size);
  const std::vector<std::uint8_t> r = record(kMessage, b);
  s.chunk.insert(s.chunk.end(), r.begin(), r.end());
  if (s.chunk.size() >= s.opt.chunk_bytes) s.flush_chunk();
}

void McapWriter::add_metadata(const std::string& name,
                              const std::map<std::string, std::string>& values) {
  s_->flush_chunk();  // Metadata records stay outside chunks
  Body b;
  b.str(name), b.map(values);
  const std::vector<std::uint8_t> r = record(kMetadata, b);
  Body index;
  index.u64(s_->pos), index.u64(r.size()), index.str(name);
  s_->metadata_index.emplace_back(s_->pos, record(kMetadataIndex, index));
  s_->put(r);
}

void McapWriter::finish() {
  State& s = *s_;
  if (s.finished) return;
  s.flush_chunk();
  Body end;
  end.u32(s.data_crc);  // CRC of every byte before the Data End record
  s.put(record(kDataEnd, end));
  s.write_summary();
  s.finished = true;
}

void write_mcap(std::ostream& out, const TwistLog& log) {
  McapWriter w(out);
  const MessageType type = MessageType::twist_with_covariance_stamped;
  const std::uint16_t schema = w.add_schema(type_name(type), "ros2msg", definition_text(type));
  const std::uint16_t channel = w.add_channel(schema, log.topic, "cdr");
  for (const TwistOut& m : log.messages) {
    const std::vector<std::uint8_t> cdr = encode_twist_with_covariance(m);
    const auto t = static_cast<std::uint64_t>(m.stamp_ns);
    w.add_message(channel, t, t, cdr.data(), cdr.size());
  }
  w.add_metadata("dvlinit_estimate", {{"estimate", log.estimate_json}});
  w.finish();
}

void write_mcap(const std::filesystem::path& target, const TwistLog& log) {
  write_file_atomic(target, [&log](std::ostream& out) { write_mcap(out, log); });
}

}  // namespace dvlinit::logs::ros2
