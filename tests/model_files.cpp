// The tests' readers of model and checkpoint files (model_files.hpp), compiled once.
#include "model_files.hpp"

#include <torch/script.h>
#include <torch/serialize.h>

#include <cmath>
#include <limits>

#include "dvlinit/models/torchscript_io.hpp"

namespace dvlinit::test {

namespace {

TensorValues values_of(const torch::Tensor& t) {
  TensorValues v;
  v.shape.assign(t.sizes().begin(), t.sizes().end());
  const torch::Tensor d = t.detach().to(torch::kFloat64).contiguous().view({-1});
  v.values.assign(d.data_ptr<double>(), d.data_ptr<double>() + d.numel());
  return v;
}

}  // namespace

std::map<std::string, TensorValues> model_tensors(const std::filesystem::path& model_file) {
  auto m = torch::jit::load(model_file.string());
  std::map<std::string, TensorValues> out;
  for (const auto& p : m.named_parameters()) out[p.name] = values_of(p.value);
  for (const auto& b : m.named_buffers()) out[b.name] = values_of(b.value);
  return out;
}

double max_difference(const TensorValues& a, const TensorValues& b) {
  if (a.shape != b.shape) return std::numeric_limits<double>::infinity();
  double m = 0.0;
  for (std::size_t i = 0; i < a.values.size(); ++i) {
    const double d = std::abs(a.values[i] - b.values[i]);
    if (std::isnan(d)) return std::numeric_limits<double>::infinity();  // a NaN is never equal
    m = std::max(m, d);
  }
  return m;
}

bool all_close(const TensorValues& a, const TensorValues& b, double rtol, double atol) {
  if (a.shape != b.shape) return false;
  for (std::size_t i = 0; i < a.values.size(); ++i)
    if (!(std::abs(a.values[i] - b.values[i]) <= atol + rtol * std::abs(b.values[i]))) return false;
  return true;
}

nlohmann::json model_metadata(const std::filesystem::path& model_file, const std::string& kind) {
  return models::load_torchscript(model_file, kind).metadata;
}

std::int64_t checkpoint_epoch(const std::filesystem::path& file) {
  torch::serialize::InputArchive archive;
  archive.load_from(file.string());
  torch::Tensor epoch;
  archive.read("epoch", epoch);
  return epoch.item<std::int64_t>();
}

}  // namespace dvlinit::test
