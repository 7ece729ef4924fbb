#include "metrics_csv.hpp"

#include <sstream>

namespace dvlinit::train::detail {

namespace {

/// The columns after the validation figures; world_size and allreduce_share were appended.
constexpr const char* kTailColumns = ",seconds,train_samples_per_s";
constexpr const char* kNewColumns = ",world_size,allreduce_share";

}  // namespace

std::string metrics_header(const std::vector<std::string>& val_names) {
  std::string header = "epoch,lr,train_loss,val_loss";
  for (const auto& n : val_names) header += "," + n;
  return header + kTailColumns + kNewColumns + "\n";
}

std::string upgrade_metrics(const std::string& csv) {
  const auto eol = csv.find('\n');
  if (csv.empty() || csv.substr(0, eol).find(kNewColumns) != std::string::npos) return csv;
  std::istringstream in(csv);
  std::string line, out;
  for (bool header = true; std::getline(in, line); header = false)
    out += line + (header ? kNewColumns : ",1,0") + "\n";
  return out;
}

}  // namespace dvlinit::train::detail
