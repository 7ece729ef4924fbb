#pragma once
/// Chunk compression of MCAP (spec, "Chunk: compression": "zstd", "lz4" (the LZ4 frame format)
/// or "" for none). The uncompressed size a chunk claims is checked against what its compressed
/// bytes can possibly hold before any buffer is sized by it.
#include <cstdint>
#include <string>
#include <vector>

#include "bytes.hpp"

namespace dvlinit::logs::ros2::detail {

/// Largest chunk this reader decompresses (bytes): a guard against a damaged size field.
constexpr std::uint64_t kMaxChunkBytes = std::uint64_t{1} << 31;

/// Decompresses one chunk's records into out[0, uncompressed_size) (out grows, never shrinks,
/// so one buffer serves every chunk). Returns an empty string on success, else what went wrong
/// ("unknown compression 'x'", "zstd: ...", "claims N bytes, at most M fit ...").
std::string decompress_chunk(const std::string& compression, Span in,
                             std::uint64_t uncompressed_size, std::vector<std::uint8_t>& out);

/// zstd-compresses bytes (level 3; used by the writer).
std::vector<std::uint8_t> zstd_compress(const std::uint8_t* data, std::size_t size);

}  // namespace dvlinit::logs::ros2::detail
