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
#include "dvlinit/pipeline/watch.hpp"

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
  nlohmann::ordered_json models = nlohmann::ordered_json::object();  ///< the networks it ran
};
/// sweep.json: per window length, per method, the averaged VRMSE and alignment error, the median
/// 1-sigma of each term over ETCs and repeats (median_sigma: roll/pitch/yaw [deg], k, b [m/s];
/// null for a method or term without a sigma) and the networks of that length.
nlohmann::ordered_json sweep_json(const std::vector<SweepPoint>& sweep);
/// The Markdown table of the sweep.
std::string sweep_markdown(const std::vector<SweepPoint>& sweep,
                           const std::vector<std::string>& methods);
/// Time to target (issue 40): per method and target (pipeline/watch.hpp's terms and units), the
/// shortest window of the sweep whose median sigma (over ETCs and repeats; sigma (b), the
/// estimate's own) is within the target, null where none is ("not within the sweep"; the longest
/// window is `longest_s`), as {targets: [{term, sigma, unit}], longest_s, methods: {m: {term:
/// window_s | null}}}. A term the sweep does not judge (dt, the lever arm) is absent.
nlohmann::ordered_json sweep_targets_json(const std::vector<SweepPoint>& sweep,
                                          const std::vector<std::string>& methods,
                                          const pipeline::TermTargets& targets);
/// Adds sweep.json, sweep_targets.json and sweep.md in dir to outputs.
void write_sweep(OutputSet& outputs, const std::filesystem::path& dir,
                 const std::vector<SweepPoint>& sweep, const std::vector<std::string>& methods,
                 const pipeline::TermTargets& targets);

}  // namespace dvlinit::eval
