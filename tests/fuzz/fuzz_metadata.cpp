/// Fuzz target: the metadata.json checks of a model file (parse_model_metadata,
/// torch-free; models/torchscript_io calls it on the text it reads out of the
/// TorchScript archive).
///
/// Input: the text of a metadata.json. It is checked for both model kinds, with
/// and without an expected window; what is accepted is then used the way the
/// inference side uses it (pipeline/neural.cpp reads kind, window and rate_hz
/// with json::value; dvl_infer copies and prints the object into estimate.json).
///
/// Contract: every failure is a std::runtime_error naming the file; an
/// accepted object has the checked fields in range.
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

#include "dvlinit/models/metadata.hpp"
#include "fuzz_common.hpp"

using namespace dvlinit;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string name = "fuzz/model.pt";
  for (const char* kind : {models::kKindResAlignNet, models::kKindDCNet})
    for (const std::optional<int> window : {std::optional<int>(), std::optional<int>(25)}) {
      try {
        const models::ModelMetadata m = models::parse_model_metadata(text, name, kind, window);
        if (m.kind != kind || m.window < 1 || m.window > models::kMaxModelWindow ||
            (window && m.window != *window) || !std::isfinite(m.rate_hz) || m.rate_hz <= 0.0 ||
            !m.json.is_object())
          fuzz::finding("parse_model_metadata accepted fields out of range");
        // What the inference side does with an accepted object.
        const nlohmann::json copy = m.json;
        if (copy.value("kind", "") != kind || copy.value("window", 0) != m.window ||
            copy.value("rate_hz", 0.0) != m.rate_hz)
          fuzz::finding("json::value disagrees with the checked fields");
        nlohmann::json estimate;
        estimate["metadata"] = copy;
        (void)estimate.dump(2);
      } catch (const std::runtime_error& e) {
        fuzz::expect_clear(e, name);
      }
    }
  return 0;
}
