#pragma once
/// CRC-32 as MCAP uses it (the ISO-HDLC / zlib CRC: reflected polynomial 0xEDB88320, initial
/// value and final XOR 0xFFFFFFFF; MCAP spec, "Chunk: uncompressed_crc", "Data End",
/// "Footer: summary_crc"): carry-less multiplication where the CPU has it, else tables.
#include <cstddef>
#include <cstdint>

namespace dvlinit::logs::ros2::detail {

/// Continues a CRC over more bytes: crc32_update(crc32_update(0, a), b) == crc32 of a then b.
std::uint32_t crc32_update(std::uint32_t crc, const std::uint8_t* data, std::size_t size);

/// The same by tables only (what the fast path is checked against).
std::uint32_t crc32_by_tables(std::uint32_t crc, const std::uint8_t* data, std::size_t size);

/// The CRC-32 of one buffer.
inline std::uint32_t crc32(const std::uint8_t* data, std::size_t size) {
  return crc32_update(0, data, size);
}

}  // namespace dvlinit::logs::ros2::detail
