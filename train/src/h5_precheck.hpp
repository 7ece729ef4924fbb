#pragma once
/// Checks of a file's bytes that read_pack makes before libhdf5 opens it, for
/// damage that HDF5 1.10 (Debian 12) does not survive by itself. Private to
/// the pack library.
#include <filesystem>
#include <string>

namespace dvlinit::train::detail {

/// The global heap collections ("GCOL", where variable-length strings such as
/// the pack's attributes live), walked object by object the way HDF5's loader
/// walks them: an object of size 0 makes HDF5 1.10.8 loop forever, and one that
/// runs past the end of its collection makes it read past its buffer. Returns
/// "" when none is damaged, else what is wrong (with the byte offset).
/// Never throws; a file it cannot map is left to HDF5. Any "GCOL" followed by
/// version 1 is walked, as the file cannot say which are collections without
/// HDF5; in a pack's float data that 5-byte pattern is vanishingly rare.
std::string damaged_global_heap(const std::filesystem::path& file);

}  // namespace dvlinit::train::detail
