#pragma once
/// The pack schema (pack_schema.hpp) in HDF5's terms, and HDF5's errors as text: what the pack
/// writer and reader share of libhdf5. Private to the pack library.
#include <H5Cpp.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "dvlinit/train/pack_schema.hpp"

namespace dvlinit::train::detail {

/// The type a dataset of this element type has in the file (little-endian).
const H5::PredType& file_type(PackDtype dtype);
/// The type its values have in memory (float, std::int32_t).
const H5::PredType& memory_type(PackDtype dtype);
/// True when an HDF5 type is that element type: a 4-byte float, or a 4-byte signed integer.
bool has_dtype(const H5::DataType& type, PackDtype dtype);

/// The shape of a dataset (pack_shape) as HDF5 dimensions.
std::vector<hsize_t> h5_shape(const PackDataset& dataset, hsize_t rows, hsize_t window = 0);

/// Jenkins' lookup3 hash (hashlittle) of n bytes, initial value 0: the checksum of HDF5's
/// metadata in file format 1.10 (superblock v3, object header v2; H5_checksum_metadata).
std::uint32_t lookup3(const unsigned char* data, std::size_t n);

/// Makes the superblock of an image from H5Fget_file_image consistent again: libhdf5 1.10.8
/// clears the superblock's status flags in the image (the file is open for writing) but keeps
/// the checksum it had with the flags set, so that libhdf5 itself refuses the image ("incorrect
/// metadata checksum"). Recomputes the checksum of a version 3 superblock at the image's start;
/// throws std::logic_error for any other superblock.
void fix_image_superblock(std::vector<char>& image);

/// An HDF5 exception with the innermost entries of HDF5's error stack.
std::string describe(const H5::Exception& e);

}  // namespace dvlinit::train::detail
