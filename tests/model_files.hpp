#pragma once
/// What the tests read of model and checkpoint files, without including LibTorch (model_files.cpp
/// does, compiled once): a TorchScript file's parameters and buffers as plain numbers, its
/// metadata.json, and a training checkpoint's epoch.
#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace dvlinit::test {

/// One parameter or buffer: its shape and its values (float32 and float64 widen exactly).
struct TensorValues {
  std::vector<std::int64_t> shape;
  std::vector<double> values;
};

/// Every parameter and buffer of a TorchScript file, by name.
std::map<std::string, TensorValues> model_tensors(const std::filesystem::path& model_file);

/// The largest |a - b| of two tensors of one shape; infinity where the shapes differ.
double max_difference(const TensorValues& a, const TensorValues& b);

/// torch::allclose's rule, |a - b| <= atol + rtol |b| everywhere, with equal shapes.
bool all_close(const TensorValues& a, const TensorValues& b, double rtol, double atol);

/// The metadata.json of a model file of the given kind (models::load_torchscript's checks).
nlohmann::json model_metadata(const std::filesystem::path& model_file, const std::string& kind);

/// The epoch count of a training checkpoint (it must load).
std::int64_t checkpoint_epoch(const std::filesystem::path& file);

}  // namespace dvlinit::test
