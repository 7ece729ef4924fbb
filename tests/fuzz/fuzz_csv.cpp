/// Fuzz target: the strict CSV reader (parse_csv), the regular-time check
/// (check_regular_time) and the A-KIT log reader (read_akit).
///
/// Input: CSV text. It is parsed as any CSV; a table with two or more rows has
/// its first column checked as a time column. When the input holds a form feed
/// (\f), the text before it is written as DVL_trajectory1.csv and the text after
/// it as GT_trajectory1.csv of a scratch data folder, which read_akit reads.
///
/// Contract: every failure is a DataError whose message names the file; what
/// is accepted is consistent (as many values per column as rows, all finite, a
/// finite positive rate). Anything else is a finding.
#include <cmath>
#include <cstdint>
#include <string>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/akit.hpp"
#include "fuzz_common.hpp"

using namespace dvlinit;
namespace fs = std::filesystem;

namespace {

void check_table(const CsvTable& t) {
  if (t.header.empty() || t.columns.size() != t.header.size())
    fuzz::finding("parse_csv: header and columns differ in size");
  for (const auto& c : t.columns) {
    if (c.size() != t.rows()) fuzz::finding("parse_csv: columns of different lengths");
    for (const double v : c)
      if (!std::isfinite(v)) fuzz::finding("parse_csv: accepted a non-finite value");
  }
}

void check_rate(double rate_hz, const char* what) {
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0)
    fuzz::finding(std::string(what) + ": accepted a time column with rate " +
                  format_double(rate_hz) + " Hz");
}

void check_trajectory(const Trajectory& t) {
  check_rate(t.rate_hz, "read_akit");
  const auto n = static_cast<Eigen::Index>(t.size());
  if (t.size() < 2 || t.v_b_dvl.rows() != n || t.v_n_gt.rows() != n || t.rpy_rad.rows() != n ||
      t.pos_llh.rows() != n || t.v_b_gt.rows() != n)
    fuzz::finding("read_akit: series of different lengths");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string name = "fuzz.csv";
  try {
    const CsvTable t = parse_csv(text, name);
    check_table(t);
    if (t.rows() >= 2)
      check_rate(logs::check_regular_time(t.columns[0], name, 0.01), "check_regular_time");
  } catch (const DataError& e) {
    fuzz::expect_clear(e, name);
  }

  const auto ff = text.find('\f');
  if (ff == std::string::npos) return 0;
  const fs::path root = fuzz::scratch_dir("csv");
  const fs::path dir = logs::trajectory_dir(root, 1);
  fs::create_directories(dir);
  fuzz::write_bytes(dir / "DVL_trajectory1.csv", text.data(), ff);
  fuzz::write_bytes(dir / "GT_trajectory1.csv", text.data() + ff + 1, text.size() - ff - 1);
  try {
    check_trajectory(logs::read_akit(root, 1));
  } catch (const DataError& e) {
    fuzz::expect_clear(e, dir.string());
  }
  return 0;
}
