#pragma once
/// The digest of a pack file: SHA-256 of every byte after the HDF5 user block, stored in that
/// block with a small self-describing text header, so that read_pack sees damage before libhdf5
/// parses a byte of it (PROTOCOL section 6). Plain C++ and core's SHA-256 (sha256.hpp): no libhdf5
/// here. Private to the pack library.
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace dvlinit::train::detail {

/// The HDF5 user block of a pack (H5Pset_userblock: a power of 2, at least 512).
inline constexpr std::size_t kPackUserBlock = 512;
/// The first line of the header, with which a pack's user block begins.
inline constexpr const char* kPackDigestMagic = "dvlinit-pack-digest";

/// Turns the HDF5 part of a file created with a user block of kPackUserBlock bytes (what
/// H5Fget_file_image gives: the file without its user block) into the whole file: the block,
/// holding the header (magic, version, algorithm, the offset and length of the digested bytes and
/// their SHA-256, as text lines, padded with NULs), then those bytes.
void stamp_pack_digest(std::vector<char>& image);

/// What check_pack_digest found.
enum class PackDigest {
  absent,   ///< no header (h5py, an older dvl_pack): the file must be read in the sandbox
  verified  ///< the header's digest matches every byte after the user block
};

/// Checks a file's digest without libhdf5. Throws DataError naming the file on a damaged header,
/// a size other than the header's, or a digest that does not match (expected and found).
PackDigest check_pack_digest(const std::filesystem::path& file);

}  // namespace dvlinit::train::detail
