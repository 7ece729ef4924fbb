/// The pack digest (pack_digest.hpp): the header in the user block, written and checked.
#include "pack_digest.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <stdexcept>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/sha256.hpp"

namespace fs = std::filesystem;

namespace dvlinit::train::detail {

namespace {

constexpr int kVersion = 1;
constexpr const char* kAlgorithm = "sha256";

[[noreturn]] void fail(const fs::path& file, const std::string& what) {
  throw DataError(file.string(), 0, 0, "pack file: " + what);
}

/// The header's "key=value" lines (up to the first NUL); "" for a malformed line.
std::map<std::string, std::string> header_fields(const std::string& block, std::string* bad) {
  std::map<std::string, std::string> fields;
  const std::string text = block.substr(0, block.find('\0'));
  std::size_t pos = text.find('\n') + 1;  // after the magic line
  while (pos < text.size()) {
    const std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) {
      *bad = "a line without its newline at byte " + std::to_string(pos);
      return fields;
    }
    const std::string line = text.substr(pos, end - pos);
    const std::size_t eq = line.find('=');
    if (eq == std::string::npos || eq == 0) {
      *bad = "line '" + line + "' is not key=value";
      return fields;
    }
    fields[line.substr(0, eq)] = line.substr(eq + 1);
    pos = end + 1;
  }
  return fields;
}

bool all_digits(const std::string& s, std::size_t max_len) {
  if (s.empty() || s.size() > max_len) return false;
  for (const char c : s)
    if (c < '0' || c > '9') return false;
  return true;
}

bool is_hex(const std::string& s) {
  for (const char c : s)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  return true;
}

/// The digested length the header states, its fields checked; throws on a damaged header.
std::uintmax_t header_length(const fs::path& file, const std::string& block, std::string* digest) {
  std::string bad;
  const auto fields = header_fields(block, &bad);
  auto field = [&](const char* key) {
    const auto it = fields.find(key);
    if (bad.empty() && it == fields.end()) bad = std::string("no '") + key + "' field";
    return it == fields.end() ? std::string() : it->second;
  };
  const std::string version = field("version"), algorithm = field("algorithm"),
                    offset = field("offset"), length = field("length");
  *digest = field("digest");
  if (bad.empty() && version != std::to_string(kVersion))
    bad = "version '" + version + "', expected " + std::to_string(kVersion);
  if (bad.empty() && algorithm != kAlgorithm)
    bad = "algorithm '" + algorithm + "', expected " + kAlgorithm;
  if (bad.empty() && offset != std::to_string(kPackUserBlock))
    bad = "offset '" + offset + "', expected " + std::to_string(kPackUserBlock);
  if (bad.empty() && !all_digits(length, 19)) bad = "length '" + length + "' is not a byte count";
  if (bad.empty() && (digest->size() != 64 || !is_hex(*digest)))
    bad = "digest '" + *digest + "' is not 64 lower-case hex digits";
  if (!bad.empty())
    fail(file, "damaged digest header in the HDF5 user block (" + bad +
                   "); the file was not opened with libhdf5");
  return std::stoull(length);
}

}  // namespace

void stamp_pack_digest(std::vector<char>& image) {
  const std::size_t length = image.size();
  const std::string header =
      std::string(kPackDigestMagic) + "\nversion=" + std::to_string(kVersion) +
      "\nalgorithm=" + kAlgorithm + "\noffset=" + std::to_string(kPackUserBlock) +
      "\nlength=" + std::to_string(length) + "\ndigest=" + sha256_hex(image.data(), length) + "\n";
  image.insert(image.begin(), kPackUserBlock, '\0');
  std::memcpy(image.data(), header.data(), header.size());
}

PackDigest check_pack_digest(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) fail(file, "cannot open it for reading");
  std::string block(kPackUserBlock, '\0');
  in.read(block.data(), static_cast<std::streamsize>(block.size()));
  const std::string magic = std::string(kPackDigestMagic) + "\n";
  if (static_cast<std::size_t>(in.gcount()) < magic.size() || block.compare(0, magic.size(), magic))
    return PackDigest::absent;
  std::string expected;
  const std::uintmax_t length = header_length(file, block, &expected);
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(file, ec);
  if (ec || size != kPackUserBlock + length)
    fail(file, "the digest header covers " + std::to_string(length) +
                   " bytes after the user block, the file has " +
                   (ec ? std::string("an unknown size")
                       : std::to_string(size < kPackUserBlock ? 0 : size - kPackUserBlock)) +
                   ": a truncated file, or one appended to; it was not opened with libhdf5");
  Sha256 h;
  std::array<char, 1 << 16> buf;
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h.update(buf.data(), static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) fail(file, "read error while checking its digest");
  const std::string found = h.hex();
  if (found != expected)
    fail(file, "the SHA-256 digest does not match (expected " + expected +
                   " from the user block, found " + found + " over the " + std::to_string(length) +
                   " bytes after it): the file is damaged; it was not opened with libhdf5");
  return PackDigest::verified;
}

}  // namespace dvlinit::train::detail
