#pragma once
/// Reports of a benchmark run (PROTOCOL section 6): report.json (the protocol's
/// shape plus more keys), report.md (tables laid out like the seed paper's
/// Tables II and III, the seed's figures beside ours, the alignment errors) and
/// report.csv (one row per ETC x method). All written atomically.
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "dvlinit/pipeline/benchmark.hpp"

namespace dvlinit::pipeline {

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
/// Writes the three files into dir (created if needed), each atomically.
void write_report(const std::filesystem::path& dir, const BenchmarkResult& result,
                  const nlohmann::ordered_json& extra = nlohmann::ordered_json::object());

}  // namespace dvlinit::pipeline
