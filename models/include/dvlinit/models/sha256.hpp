#pragma once
/// SHA-256 (FIPS 180-4) of model files, so that a loaded model can be identified in reports;
/// computed by OpenSSL (libcrypto).
#include <filesystem>
#include <string>

namespace dvlinit::models {

/// Lower-case hex SHA-256 of a byte string.
std::string sha256_hex(const std::string& bytes);
/// Lower-case hex SHA-256 of a file's contents; throws std::runtime_error if unreadable.
std::string sha256_file(const std::filesystem::path& file);

}  // namespace dvlinit::models
