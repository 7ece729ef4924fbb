/// Chunk codecs (chunk_codec.hpp) over libzstd and liblz4's frame API, each context made once per
/// thread and reused.
#include "chunk_codec.hpp"

#define ZSTD_STATIC_LINKING_ONLY  // ZSTD_decompressBound
#include <lz4frame.h>
#include <zstd.h>

#include <memory>
#include <stdexcept>

namespace dvlinit::logs::ros2::detail {

namespace {

struct ZstdD {
  ZSTD_DCtx* ctx = ZSTD_createDCtx();
  ~ZstdD() { ZSTD_freeDCtx(ctx); }
};

struct Lz4D {
  LZ4F_dctx* ctx = nullptr;
  Lz4D() { LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION); }
  ~Lz4D() { LZ4F_freeDecompressionContext(ctx); }
};

std::string too_big(std::uint64_t claimed, std::uint64_t bound) {
  return "claims " + std::to_string(claimed) + " uncompressed bytes, but its compressed bytes " +
         "hold at most " + std::to_string(bound);
}

/// What an uncompressed size claim must not exceed, checked before any buffer is sized by it.
std::string check_size(const std::string& compression, Span in, std::uint64_t size) {
  if (compression == "zstd") {
    if (in.size == 0) return size == 0 ? std::string() : "zstd: no compressed bytes";
    const unsigned long long bound = ZSTD_decompressBound(in.data, in.size);
    if (bound == ZSTD_CONTENTSIZE_ERROR) return "zstd: not a valid zstd frame";
    if (size > bound) return too_big(size, bound);
  } else if (compression == "lz4") {
    // An LZ4 sequence of k bytes expands to at most ~255 k bytes (one length byte per 255).
    const std::uint64_t bound = std::uint64_t{in.size} * 255 + 64;
    if (size > bound) return too_big(size, bound);
  }
  return {};
}

std::string zstd_chunk(Span in, std::uint64_t size, std::uint8_t* out) {
  thread_local ZstdD d;
  const std::size_t n = ZSTD_decompressDCtx(d.ctx, out, size, in.data, in.size);
  if (ZSTD_isError(n)) return std::string("zstd: ") + ZSTD_getErrorName(n);
  if (n != size)
    return "zstd: " + std::to_string(n) + " bytes decompressed, the chunk claims " +
           std::to_string(size);
  return {};
}

/// LZ4 frame: the frame must end exactly when the claimed size is reached.
std::string lz4_chunk(Span in, std::uint64_t size, std::uint8_t* out) {
  thread_local Lz4D d;
  LZ4F_resetDecompressionContext(d.ctx);
  std::size_t in_pos = 0, out_pos = 0;
  while (true) {
    std::size_t in_n = in.size - in_pos, out_n = size - out_pos;
    const std::size_t hint =
        LZ4F_decompress(d.ctx, out + out_pos, &out_n, in.data + in_pos, &in_n, nullptr);
    if (LZ4F_isError(hint)) return std::string("lz4: ") + LZ4F_getErrorName(hint);
    in_pos += in_n;
    out_pos += out_n;
    if (hint == 0) break;  // the frame is complete
    if (in_n == 0 && out_n == 0)
      return "lz4: the frame does not end at the " + std::to_string(size) +
             " bytes the chunk claims (" + std::to_string(out_pos) + " decompressed)";
  }
  if (out_pos != size)
    return "lz4: " + std::to_string(out_pos) + " bytes decompressed, the chunk claims " +
           std::to_string(size);
  return {};
}

}  // namespace

std::string decompress_chunk(const std::string& compression, Span in, std::uint64_t size,
                             std::vector<std::uint8_t>& out) {
  if (compression != "" && compression != "zstd" && compression != "lz4")
    return "unknown compression '" + compression + "' (expected zstd, lz4 or none)";
  if (size > kMaxChunkBytes)
    return "claims " + std::to_string(size) + " uncompressed bytes, more than this reader's " +
           "limit of " + std::to_string(kMaxChunkBytes);
  if (compression.empty() && size != in.size)
    return "uncompressed, but claims " + std::to_string(size) + " bytes and holds " +
           std::to_string(in.size);
  const std::string bad = check_size(compression, in, size);
  if (!bad.empty()) return bad;
  if (out.size() < size) out.resize(static_cast<std::size_t>(size));
  if (compression.empty()) {
    if (size > 0) std::memcpy(out.data(), in.data, static_cast<std::size_t>(size));
    return {};
  }
  if (size == 0 && in.size == 0) return {};
  return compression == "zstd" ? zstd_chunk(in, size, out.data()) : lz4_chunk(in, size, out.data());
}

std::vector<std::uint8_t> zstd_compress(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> out(ZSTD_compressBound(size));
  thread_local std::unique_ptr<ZSTD_CCtx, decltype(&ZSTD_freeCCtx)> ctx(ZSTD_createCCtx(),
                                                                        &ZSTD_freeCCtx);
  const std::size_t n = ZSTD_compressCCtx(ctx.get(), out.data(), out.size(), data, size, 3);
  if (ZSTD_isError(n))
    throw std::runtime_error(std::string("zstd compression failed: ") + ZSTD_getErrorName(n));
  out.resize(n);
  return out;
}

}  // namespace dvlinit::logs::ros2::detail
