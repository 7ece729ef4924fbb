#include "dvlinit/models/torchscript_io.hpp"

#include <stdexcept>

#include "dvlinit/models/sha256.hpp"

namespace dvlinit::models {

LoadedModel load_torchscript(const std::filesystem::path& file, const std::string& expected_kind,
                             std::optional<int> expected_window) {
  const std::string name = file.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw std::runtime_error(name + ": no such model file (expected a " + expected_kind +
                             " TorchScript model)");

  LoadedModel out;
  out.sha256 = sha256_file(file);
  torch::jit::ExtraFilesMap extra{{kMetadataFile, ""}};
  try {
    out.module = torch::jit::load(name, torch::kCPU, extra);
  } catch (const std::exception& e) {
    // c10::Error messages run to many lines of C++ backtrace: keep the first.
    std::string why = e.what();
    why = why.substr(0, why.find('\n'));
    throw std::runtime_error(name + ": not a TorchScript model (expected a " + expected_kind +
                             " model saved by export_torchscript): " + why);
  }
  const std::string& text = extra[kMetadataFile];
  if (text.empty())
    throw std::runtime_error(name + ": TorchScript file without " + std::string(kMetadataFile) +
                             " (expected a " + expected_kind +
                             " model saved by export_torchscript)");
  try {
    out.metadata = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(name + ": " + kMetadataFile + " is not valid JSON: " + e.what());
  }
  const auto& m = out.metadata;
  if (!m.is_object())
    throw std::runtime_error(name + ": " + kMetadataFile + " is not a JSON object");

  const std::string protocol = m.value("protocol", std::string("<none>"));
  if (protocol != kModelProtocol)
    throw std::runtime_error(name + ": expected protocol " + kModelProtocol + ", got " + protocol);
  const std::string kind = m.value("kind", std::string("<none>"));
  if (kind != expected_kind)
    throw std::runtime_error(name + ": expected a " + expected_kind + " model, got " + kind);
  if (!m.contains("window") || !m["window"].is_number_integer())
    throw std::runtime_error(name + ": " + kMetadataFile + " has no integer window");
  const int window = m["window"].get<int>();
  if (expected_window && window != *expected_window)
    throw std::runtime_error(name + ": expected a window of " + std::to_string(*expected_window) +
                             " samples, got a model trained on " + std::to_string(window));
  if (!out.module.find_method("forward"))
    throw std::runtime_error(name + ": the " + kind + " model has no forward method");
  out.module.eval();
  return out;
}

}  // namespace dvlinit::models
