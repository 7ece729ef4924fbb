/// Fuzz target: the validating reader of pack files (train::read_pack, HDF5).
///
/// Input: the bytes of a file; the seed corpus holds small valid packs written
/// by dvl_pack (tests/fuzz/make_pack_seeds.sh), so mutations are mostly damaged
/// packs. The bytes are written to a scratch file, which read_pack opens.
///
/// Contract: every failure is a std::runtime_error (DataError) naming the file;
/// an accepted pack has consistent sizes and finite inputs. A crash inside
/// libhdf5 itself is a finding too, but one in HDF5's code rather than ours
/// (see tests/fuzz/README.md).
#include <cmath>
#include <cstdint>
#include <string>

#include "dvlinit/train/pack_reader.hpp"
#include "fuzz_common.hpp"

using namespace dvlinit;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = fuzz::scratch_dir("pack") / "pack.h5";
  fuzz::write_bytes(file, reinterpret_cast<const char*>(data), size);
  try {
    const train::PackData p = train::read_pack(file);
    const std::size_t n = p.n, w = static_cast<std::size_t>(p.window);
    if (n == 0 || w == 0 || p.inputs.size() != n * 6 * w || p.euler_deg.size() != n * 3 ||
        p.scale.size() != n * 3 || p.bias_beam.size() != n * 4 || p.trajectory.size() != n ||
        p.etc_index.size() != n || p.start_index.size() != n)
      fuzz::finding("read_pack accepted inconsistent sizes");
    for (const float x : p.inputs)
      if (!std::isfinite(x)) fuzz::finding("read_pack accepted non-finite inputs");
    if (!std::isfinite(p.rate_hz) || p.rate_hz <= 0.0)
      fuzz::finding("read_pack accepted a bad rate");
  } catch (const std::runtime_error& e) {
    fuzz::expect_clear(e, file.string());
  }
  return 0;
}
