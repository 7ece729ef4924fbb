/// MCAP data section (mcap.hpp): the Header, the records of the data section and of chunks, the
/// scan of a file without a usable summary, and message reading through the chunk indexes.
#include <cstdio>
#include <fstream>
#include <future>

#include "chunk_codec.hpp"
#include "crc32.hpp"
#include "mcap_internal.hpp"

namespace dvlinit::logs::ros2 {

using namespace detail;

namespace {

std::string hex32(std::uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%08x", v);
  return b;
}

std::map<std::string, std::string> string_map(const std::string& file, const char* record,
                                              std::uint64_t offset, Fields& f, const char* field) {
  const Span body = f.bytes32(field);
  Fields m(file, record, offset, body, field);
  std::map<std::string, std::string> out;
  while (!m.done()) {
    std::string k = m.string(field);
    out[std::move(k)] = m.string(field);
  }
  return out;
}

/// The record at `pos` of `s`: opcode and body; false when it does not fit (cut off).
bool record_at(Span s, std::size_t pos, std::uint8_t& op, Span& body) {
  if (s.size - pos < kRecordHead) return false;
  const std::uint64_t len = load_u64(s.data + pos + 1);
  if (len > s.size - pos - kRecordHead) return false;
  op = s.data[pos];
  body = Span{s.data + pos + kRecordHead, static_cast<std::size_t>(len)};
  return true;
}

}  // namespace

namespace detail {

void visit_record(const std::string& file, std::uint8_t op, Span body, std::uint64_t offset,
                  const Visitor& v) {
  if (op == kMessage && v.message) {
    Fields f(file, "Message", offset, body);
    McapMessage m{};
    m.channel_id = f.u16("channel_id");
    if (v.wanted && (m.channel_id >= v.wanted->size() || !(*v.wanted)[m.channel_id])) return;
    f.u32("sequence");
    m.log_time_ns = f.u64("log_time");
    f.u64("publish_time");
    const Span data = f.rest();
    m.data = data.data;
    m.size = data.size;
    v.message(m);
  } else if (op == kSchema && v.schema) {
    Fields f(file, "Schema", offset, body);
    const std::uint16_t id = f.u16("id");
    Schema s;
    s.name = f.string("name");
    s.encoding = f.string("encoding");
    const Span d = f.bytes32("data");
    s.data.assign(reinterpret_cast<const char*>(d.data), d.size);
    if (id != 0) v.schema(id, std::move(s));  // id 0 is invalid and ignored (spec)
  } else if (op == kChannel && v.channel) {
    Fields f(file, "Channel", offset, body);
    McapChannel c;
    c.id = f.u16("id");
    c.schema_id = f.u16("schema_id");
    c.topic = f.string("topic");
    c.message_encoding = f.string("message_encoding");
    string_map(file, "Channel", offset, f, "metadata");
    v.channel(std::move(c));
  } else if (op == kMetadata && v.metadata) {
    Fields f(file, "Metadata", offset, body);
    McapMetadata m;
    m.name = f.string("name");
    m.values = string_map(file, "Metadata", offset, f, "metadata");
    v.metadata(std::move(m));
  }
}

Span unpack_chunk(const std::string& file, Span body, std::uint64_t offset,
                  std::vector<std::uint8_t>& scratch) {
  Fields f(file, "Chunk", offset, body);
  f.u64("message_start_time");
  f.u64("message_end_time");
  const std::uint64_t size = f.u64("uncompressed_size");
  const std::uint32_t crc = f.u32("uncompressed_crc");
  const std::string compression = f.string("compression");
  const Span packed = f.bytes64("records");
  Span records = packed;
  if (!compression.empty()) {
    const std::string bad = decompress_chunk(compression, packed, size, scratch);
    if (!bad.empty()) f.fail(bad);
    records = Span{scratch.data(), static_cast<std::size_t>(size)};
  } else if (size != packed.size) {
    f.fail("uncompressed, but claims " + std::to_string(size) + " bytes and holds " +
           std::to_string(packed.size));
  }
  if (crc != 0) {
    const std::uint32_t got = crc32(records.data, records.size);
    if (got != crc)
      f.fail("wrong CRC of the uncompressed records: the chunk says " + hex32(crc) +
             ", its records give " + hex32(got));
  }
  return records;
}

void walk_chunk(const std::string& file, Span records, std::uint64_t offset, const Visitor& v) {
  std::size_t pos = 0;
  while (pos < records.size) {
    std::uint8_t op;
    Span inner;
    if (!record_at(records, pos, op, inner))
      throw DataError(file, 0, 0,
                      "Chunk record at offset " + std::to_string(offset) + ": the record at byte " +
                          std::to_string(pos) + " of the uncompressed records runs past their " +
                          "end (" + std::to_string(records.size) + " bytes)");
    // Records inside a chunk are named by the chunk's offset.
    visit_record(file, op, inner, offset, v);
    pos += kRecordHead + inner.size;
  }
}

void visit_chunk(const std::string& file, Span body, std::uint64_t offset, const Visitor& v,
                 std::vector<std::uint8_t>& scratch) {
  walk_chunk(file, unpack_chunk(file, body, offset, scratch), offset, v);
}

}  // namespace detail

namespace {

/// Scans the data section from the Header on: registers schemas and channels, counts messages,
/// notes metadata records, the Data End, and where a cut-off file stops.
void scan_data(McapReader::State& st) {
  const Span s = st.bytes->span();
  std::vector<std::uint8_t> scratch;
  std::map<std::uint16_t, std::uint64_t> counts;
  Visitor v;
  v.schema = [&](std::uint16_t id, Schema sc) { st.schemas.emplace(id, std::move(sc)); };
  v.channel = [&](McapChannel c) { st.channels.emplace(c.id, std::move(c)); };
  v.message = [&](const McapMessage& m) { ++counts[m.channel_id]; };
  std::size_t pos = sizeof kMagic, last_good = pos, chunks = 0;
  bool ended = false;
  while (pos < s.size) {
    std::uint8_t op;
    Span body;
    if (!record_at(s, pos, op, body)) break;
    if (op == kDataEnd) {
      Fields f(st.file, "Data End", pos, body);
      st.data_crc = f.u32("data_section_crc");
      st.data_end_at = pos;
      ended = true;
      break;
    }
    if (op == kFooter) {  // a writer without Data End
      ended = true;
      st.data_end_at = 0;
      st.data_crc = 0;
      break;
    }
    if (op == kChunk) {
      visit_chunk(st.file, body, pos, v, scratch);
      ++chunks;
    } else if (op == kMetadata) {
      st.metadata_refs.emplace_back(pos, kRecordHead + body.size);
    } else {
      visit_record(st.file, op, body, pos, v);
    }
    pos += kRecordHead + body.size;
    last_good = pos;
  }
  st.data_end = ended && st.data_end_at ? st.data_end_at : last_good;
  if (!ended && pos < s.size)
    st.warnings.push_back(st.file + ": cut off (no footer): the record at offset " +
                          std::to_string(pos) + " runs past the end of the file (" +
                          std::to_string(s.size) + " bytes); read up to the last complete " +
                          "record, ending at offset " + std::to_string(last_good) + " (" +
                          std::to_string(chunks) + " chunks)");
  else if (ended && !st.has_footer)
    st.warnings.push_back(st.file + ": cut off after its data section (no footer): every " +
                          "message was read, the summary is missing");
  else if (!ended)
    st.warnings.push_back(st.file + ": cut off (no Data End record and no footer): read up to " +
                          "the end of the file (" + std::to_string(chunks) + " chunks)");
  for (auto& [id, c] : st.channels) {
    c.messages = counts.count(id) ? counts[id] : 0;
    c.counted = true;
  }
}

/// What is wrong with the data section CRC ("" when it matches or is not available).
std::string data_crc_error(const McapReader::State& st) {
  if (st.data_crc == 0 || st.data_end_at == 0) return {};
  const std::uint32_t got = crc32(st.bytes->span().data, static_cast<std::size_t>(st.data_end_at));
  if (got == st.data_crc) return {};
  return "wrong data section CRC: the Data End record at offset " + std::to_string(st.data_end_at) +
         " says " + hex32(st.data_crc) + ", the bytes before it give " + hex32(got);
}

void attach_schemas(McapReader::State& st) {
  for (auto& [id, c] : st.channels) {
    const auto it = st.schemas.find(c.schema_id);
    if (c.schema_id == 0 || it == st.schemas.end()) continue;
    c.schema_name = it->second.name;
    c.schema_encoding = it->second.encoding;
    c.schema_data = it->second.data;
  }
}

McapReader::State& make(std::shared_ptr<McapReader::State>& st) {
  const Span s = st->bytes->span();
  if (s.size < sizeof kMagic || std::memcmp(s.data, kMagic, sizeof kMagic) != 0)
    throw DataError(st->file, 0, 0, "expected an MCAP file (magic \\x89MCAP0\\r\\n), found none");
  std::uint8_t op;
  Span body;
  if (!record_at(s, sizeof kMagic, op, body) || op != kHeader)
    throw DataError(st->file, 0, 0, "expected the Header record at offset 8, found none");
  Fields h(st->file, "Header", 8, body);
  st->profile = h.string("profile");
  if (!read_summary(*st)) {
    st->indexed = false;
    scan_data(*st);
    const std::string bad = data_crc_error(*st);
    if (!bad.empty()) throw DataError(st->file, 0, 0, bad);
  }
  attach_schemas(*st);
  return *st;
}

}  // namespace

namespace {

/// The chunks at `offsets` (named by Chunk Index records), each decompressed and CRC-checked
/// while the previous one's messages are visited (on a second thread when `parallel`).
void read_chunks(const McapReader::State& st, const std::vector<std::size_t>& offsets,
                 const Visitor& v, bool parallel) {
  const Span s = st.bytes->span();
  std::vector<std::uint8_t> buffers[2];
  auto unpack = [&st, &s, &buffers, &offsets](std::size_t i) {
    const std::size_t pos = offsets[i];
    std::uint8_t op;
    Span body;
    if (!record_at(s, pos, op, body) || op != kChunk || pos + kRecordHead + body.size > st.data_end)
      throw DataError(st.file, 0, 0,
                      "expected a Chunk record at offset " + std::to_string(pos) +
                          " (named by a Chunk Index record), found none");
    return unpack_chunk(st.file, body, pos, buffers[i % 2]);
  };
  const auto policy = parallel ? std::launch::async : std::launch::deferred;
  std::future<Span> next;
  if (!offsets.empty()) next = std::async(policy, unpack, 0);
  for (std::size_t i = 0; i < offsets.size(); ++i) {
    const Span records = next.get();
    if (i + 1 < offsets.size()) next = std::async(policy, unpack, i + 1);
    walk_chunk(st.file, records, offsets[i], v);
  }
}

}  // namespace

McapReader McapReader::open(const std::filesystem::path& file) {
  auto st = std::make_shared<State>();
  st->file = file.string();
  st->bytes = FileBytes::map(file);
  make(st);
  return McapReader(st);
}

McapReader McapReader::from_bytes(const std::string& name, std::vector<std::uint8_t> bytes) {
  auto st = std::make_shared<State>();
  st->file = name;
  st->bytes = FileBytes::hold(std::move(bytes));
  make(st);
  return McapReader(st);
}

const std::string& McapReader::file() const { return state_->file; }
const std::string& McapReader::profile() const { return state_->profile; }
const std::map<std::uint16_t, McapChannel>& McapReader::channels() const {
  return state_->channels;
}
bool McapReader::indexed() const { return state_->indexed; }
const std::vector<std::string>& McapReader::warnings() const { return state_->warnings; }

void McapReader::read_messages(const std::vector<std::uint16_t>& ids,
                               const std::function<void(const McapMessage&)>& visit) const {
  const State& st = *state_;
  const Span s = st.bytes->span();
  std::vector<char> wanted(65536, ids.empty() ? 1 : 0);
  for (const std::uint16_t id : ids) wanted[id] = 1;
  Visitor v;
  v.message = visit;
  v.wanted = &wanted;
  // The data section CRC of an indexed file is checked once, beside the first read (its own
  // thread for a large file: it covers every byte, the chunks read may be few).
  if (st.indexed)
    std::call_once(st.data_crc_once, [&st, &s] {
      st.data_crc_result =
          std::async(s.size > (8u << 20) ? std::launch::async : std::launch::deferred, [&st] {
            return data_crc_error(st);
          }).share();
    });
  std::vector<std::uint8_t> scratch;
  if (st.indexed) {
    std::vector<std::size_t> todo;
    for (const ChunkRef& c : st.chunks) {
      bool any = c.channels.empty();
      for (const std::uint16_t id : c.channels) any = any || wanted[id];
      if (any) todo.push_back(static_cast<std::size_t>(c.offset));
    }
    read_chunks(st, todo, v, s.size > (8u << 20));
  } else {
    std::size_t pos = sizeof kMagic;
    std::uint8_t op;
    Span body;
    while (pos < st.data_end && record_at(s, pos, op, body)) {
      if (op == kChunk)
        visit_chunk(st.file, body, pos, v, scratch);
      else
        visit_record(st.file, op, body, pos, v);
      pos += kRecordHead + body.size;
    }
  }
  if (st.indexed) {
    const std::string bad = st.data_crc_result.get();
    if (!bad.empty()) throw DataError(st.file, 0, 0, bad);
  }
}

std::vector<McapMetadata> McapReader::metadata() const {
  const State& st = *state_;
  std::vector<McapMetadata> out;
  Visitor v;
  v.metadata = [&out](McapMetadata m) { out.push_back(std::move(m)); };
  for (const auto& [offset, length] : st.metadata_refs) {
    std::uint8_t op;
    Span body;
    if (!record_at(st.bytes->span(), static_cast<std::size_t>(offset), op, body) ||
        op != kMetadata || kRecordHead + body.size != length)
      throw DataError(st.file, 0, 0,
                      "expected a Metadata record at offset " + std::to_string(offset) +
                          " (named by a Metadata Index record), found none");
    visit_record(st.file, op, body, offset, v);
  }
  return out;
}

bool is_mcap(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  char head[8] = {};
  in.read(head, sizeof head);
  return in.gcount() == 8 && std::memcmp(head, kMagic, 8) == 0;
}

}  // namespace dvlinit::logs::ros2
