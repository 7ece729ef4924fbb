#pragma once
/// Reading a pack file: read_pack validates a file against the schema (pack_schema.hpp:
/// datasets, dtypes, shapes, attributes) and loads it into plain vectors; the torch-side
/// dataset is built on PackData elsewhere (tensor_set.hpp; this library has no torch).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dvlinit/train/pack_schema.hpp"

namespace dvlinit::train {

/// Optional checks of read_pack (empty / 0: not checked).
struct PackExpect {
  PackExpect() = default;
  PackExpect(std::string kind_, int window_ = 0, std::optional<bool> verify_ = {})
      : kind(std::move(kind_)), window(window_), verify(verify_) {}
  std::string kind;  ///< required "kind" attribute
  int window = 0;    ///< required W [samples]
  /// Check the file before libhdf5 parses it in this process: the SHA-256 digest in its user
  /// block (dvl_pack's), or for a file without one a first read in a sandboxed child process
  /// (PROTOCOL section 6). Unset: the process default (set_pack_verification).
  std::optional<bool> verify;
};

/// The default of PackExpect::verify for this process (true). The training tools' --no-verify
/// (config key no_verify) sets false; read_pack then warns (spdlog) for each file it reads.
void set_pack_verification(bool verify);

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
/// message names the file, the dataset or attribute, and expected vs found. Verified (see
/// PackExpect::verify): a digest that does not match, or a sandboxed read that crashes or
/// passes its limits, is such an error too, and libhdf5 never opens the file in this process.
PackData read_pack(const std::filesystem::path& path, const PackExpect& expect = {});

}  // namespace dvlinit::train
