#include "dvlinit/models/torchscript_io.hpp"

#include <stdexcept>
#include <utility>

#include "dvlinit/core/sha256.hpp"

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
  ModelMetadata meta = parse_model_metadata(text, name, expected_kind, expected_window);
  out.metadata = std::move(meta.json);
  if (!out.module.find_method("forward"))
    throw std::runtime_error(name + ": the " + meta.kind + " model has no forward method");
  out.module.eval();
  return out;
}

}  // namespace dvlinit::models
