#pragma once
/// Reports of a benchmark run (PROTOCOL section 6): report.json (the protocol's
/// shape plus more keys), report.md (tables laid out like the seed paper's
/// Tables II and III, the seed's figures beside ours, the alignment errors) and
/// report.csv (one row per ETC x method). All written atomically.
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "dvlinit/core/output_set.hpp"
#include "dvlinit/eval/benchmark.hpp"

namespace dvlinit::eval {

/// The seed paper's figures (PROTOCOL section 5), per ETC name and "average".
struct SeedFigures {
  std::map<std::string, double> baseline, full, resalign;
};
const SeedFigures& seed_figures();

/// report.json content.
nlohmann::ordered_json report_json(const BenchmarkResult& result);
/// report.md content.
std::string report_markdown(const BenchmarkResult& result);
/// report.csv content.
std::string report_csv(const BenchmarkResult& result);
/// Adds report.json, report.md, report.csv (and timeseries.csv) in dir to
/// outputs; they are named when the caller commits the set, together with any
/// other output of the run (all or nothing, even when killed). extra's keys are added to
/// report.json, markdown_appendix (a section of its own) to the end of report.md.
void write_report(OutputSet& outputs, const std::filesystem::path& dir,
                  const BenchmarkResult& result,
                  const nlohmann::ordered_json& extra = nlohmann::ordered_json::object(),
                  const std::string& markdown_appendix = "");

/// One run per calibration-window length (the --sweep-window-s study).
struct SweepPoint {
  double window_s = 0.0;
  BenchmarkResult result;  ///< methods that cannot run at this length are absent
};
/// sweep.json: per window length, per method, the averaged VRMSE and alignment error.
nlohmann::ordered_json sweep_json(const std::vector<SweepPoint>& sweep);
/// The Markdown table of the sweep.
std::string sweep_markdown(const std::vector<SweepPoint>& sweep,
                           const std::vector<std::string>& methods);
/// Adds sweep.json and sweep.md in dir to outputs.
void write_sweep(OutputSet& outputs, const std::filesystem::path& dir,
                 const std::vector<SweepPoint>& sweep, const std::vector<std::string>& methods);

}  // namespace dvlinit::eval
