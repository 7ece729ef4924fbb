/// Fuzz target: the validating reader of pack files (train::read_pack, HDF5).
///
/// Input: the bytes of a file; the seed corpus holds small valid packs written
/// by dvl_pack (tests/fuzz/make_pack_seeds.sh), so mutations are mostly damaged
/// packs. The bytes are written to a scratch file, which read_pack opens.
///
/// read_pack is called as the tools call it (verification on): a file with dvl_pack's digest is
/// checked against it; one without (the seeds predate the digest, and a mutated digest-bearing
/// file fails its digest) is read first in a sandboxed child process, so a crash or an unbounded
/// allocation inside libhdf5 ends the child and comes back as a DataError (pack_sandbox.hpp).
/// libFuzzer does not see the child's coverage; the parent's second read, after the child
/// succeeded, is covered and must not crash either.
///
/// Contract: every failure is a std::runtime_error (DataError) naming the file;
/// an accepted pack has consistent sizes and finite inputs. A crash in this
/// process is a finding (see tests/fuzz/README.md).
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "dvlinit/train/pack_reader.hpp"
#include "fuzz_common.hpp"

using namespace dvlinit;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // read_pack's log lines (a file without a digest, --no-verify) would be one per input.
  static const bool quiet = (spdlog::set_level(spdlog::level::err), true);
  (void)quiet;
  const std::filesystem::path file = fuzz::scratch_dir("pack") / "pack.h5";
  fuzz::write_bytes(file, reinterpret_cast<const char*>(data), size);
  try {
    // DVLINIT_FUZZ_PACK_NO_VERIFY=1: as --no-verify (tests/fuzz/damage_packs.py compares).
    static const bool verify = std::getenv("DVLINIT_FUZZ_PACK_NO_VERIFY") == nullptr;
    const train::PackData p = train::read_pack(file, {"", 0, verify});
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
