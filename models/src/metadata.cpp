#include "dvlinit/models/metadata.hpp"

#include <cmath>
#include <cstdint>
#include <stdexcept>

#include "dvlinit/core/csv.hpp"

namespace dvlinit::models {

namespace {

using nlohmann::json;

/// A value as it appears in a message: strings as they are, anything else as
/// JSON; cut to a readable length.
std::string shown(const json& v) {
  std::string s =
      v.is_string() ? v.get<std::string>() : v.dump(-1, ' ', false, json::error_handler_t::replace);
  constexpr std::size_t kMax = 80;
  if (s.size() > kMax) s = s.substr(0, kMax) + "...";
  return s;
}

/// The string value of key, "<none>" when missing, its JSON when not a string.
std::string string_field(const json& m, const char* key) {
  const auto it = m.find(key);
  if (it == m.end()) return "<none>";
  return shown(*it);
}

}  // namespace

ModelMetadata parse_model_metadata(const std::string& text, const std::string& file,
                                   const std::string& expected_kind,
                                   std::optional<int> expected_window) {
  const std::string meta = std::string(kMetadataFile);
  ModelMetadata out;
  try {
    // Deeper nesting than any metadata.json of ours is refused while parsing:
    // copying or printing a deeply nested value recurses once per level.
    out.json = json::parse(text, [&](int depth, json::parse_event_t, json&) {
      if (depth > kMaxModelMetadataDepth)
        throw std::runtime_error(file + ": " + meta + " is nested deeper than " +
                                 std::to_string(kMaxModelMetadataDepth) +
                                 " levels (expected the object written by export_torchscript)");
      return true;
    });
  } catch (const json::exception& e) {
    throw std::runtime_error(file + ": " + meta + " is not valid JSON: " + e.what());
  }
  const json& m = out.json;
  if (!m.is_object()) throw std::runtime_error(file + ": " + meta + " is not a JSON object");

  const auto protocol = m.find("protocol");
  if (protocol == m.end() || !protocol->is_string() ||
      protocol->get_ref<const std::string&>() != kProtocol)
    throw std::runtime_error(file + ": expected protocol " + kProtocol + ", got " +
                             string_field(m, "protocol"));
  const auto kind = m.find("kind");
  if (kind == m.end() || !kind->is_string() || kind->get_ref<const std::string&>() != expected_kind)
    throw std::runtime_error(file + ": expected a " + expected_kind + " model, got " +
                             string_field(m, "kind"));
  out.kind = expected_kind;

  const auto window = m.find("window");
  if (window == m.end() || !window->is_number_integer())
    throw std::runtime_error(file + ": " + meta + " has no integer window");
  // Unsigned values above INT64_MAX and negative ones both fail the range check.
  const bool in_range =
      window->is_number_unsigned()
          ? window->get<std::uint64_t>() <= static_cast<std::uint64_t>(kMaxModelWindow) &&
                window->get<std::uint64_t>() >= 1
          : window->get<std::int64_t>() >= 1 && window->get<std::int64_t>() <= kMaxModelWindow;
  if (!in_range)
    throw std::runtime_error(file + ": " + meta + ": expected a window of 1 to " +
                             std::to_string(kMaxModelWindow) + " samples, got " + shown(*window));
  out.window = static_cast<int>(window->get<std::int64_t>());
  if (expected_window && out.window != *expected_window)
    throw std::runtime_error(file + ": expected a window of " + std::to_string(*expected_window) +
                             " samples, got a model trained on " + std::to_string(out.window));

  const auto rate = m.find("rate_hz");
  if (rate == m.end() || !rate->is_number())
    throw std::runtime_error(file + ": " + meta +
                             " has no numeric rate_hz (expected the sample rate [Hz] the model "
                             "was trained at)");
  out.rate_hz = rate->get<double>();
  if (!std::isfinite(out.rate_hz) || out.rate_hz <= 0.0)
    throw std::runtime_error(file + ": " + meta + ": expected a positive rate_hz [Hz], got " +
                             format_double(out.rate_hz));
  return out;
}

}  // namespace dvlinit::models
