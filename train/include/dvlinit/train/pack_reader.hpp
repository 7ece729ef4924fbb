#pragma once
/// Reading a pack file: read_pack validates a file against the schema (pack_schema.hpp:
/// datasets, dtypes, shapes, attributes) and loads it into plain vectors; the torch-side
/// dataset is built on PackData elsewhere (tensor_set.hpp; this library has no torch).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "dvlinit/train/pack_schema.hpp"

namespace dvlinit::train {

/// Optional checks of read_pack (empty / 0: not checked).
struct PackExpect {
  std::string kind;  ///< required "kind" attribute
  int window = 0;    ///< required W [samples]
};

/// A pack file in memory (row-major).
struct PackData {
  int window = 0;        ///< W [samples]
  double rate_hz = 0.0;  ///< sample rate [Hz]
  std::string kind, protocol, source;
  std::int64_t seed = 0;
  std::vector<float> inputs;                                     ///< N * 6 * W
  std::vector<float> euler_deg;                                  ///< N * 3 [deg]
  std::vector<float> scale;                                      ///< N * 3 [fraction]
  std::vector<float> bias_beam;                                  ///< N * 4 [m/s]
  std::vector<std::int32_t> trajectory, etc_index, start_index;  ///< N each
  std::size_t n = 0;                                             ///< N
};

/// Reads and validates a pack file; every failure is a std::runtime_error whose
/// message names the file, the dataset or attribute, and expected vs found.
PackData read_pack(const std::filesystem::path& path, const PackExpect& expect = {});

}  // namespace dvlinit::train
