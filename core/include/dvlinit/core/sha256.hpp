#pragma once
/// SHA-256 (FIPS 180-4), computed by OpenSSL (libcrypto): the checksums of model files (so that
/// a loaded model can be identified in reports) and the digest of pack files.
#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>

namespace dvlinit {

/// An incremental SHA-256.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void update(const void* data, std::size_t n);
  /// Lower-case hex of the bytes so far; the object is used up.
  std::string hex();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Lower-case hex SHA-256 of n bytes.
std::string sha256_hex(const void* data, std::size_t n);
/// Lower-case hex SHA-256 of a byte string.
std::string sha256_hex(const std::string& bytes);
/// Lower-case hex SHA-256 of a file's contents; throws std::runtime_error if unreadable.
std::string sha256_file(const std::filesystem::path& file);

}  // namespace dvlinit
