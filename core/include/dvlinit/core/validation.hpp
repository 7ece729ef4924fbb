#pragma once
/// The result of checking an options struct: the first value that fails, as the config key it is
/// bound to and what was expected. A tool names where that value came from (the config file and
/// its line, or the flag) from the key (ConfigBinder::error in app/cli_config.hpp), not from the
/// text of the message.
#include <optional>
#include <string>

namespace dvlinit {

struct InvalidValue {
  std::string key;       ///< config key as the tools bind it ("lr", "etc_ranges.euler_deg")
  std::string expected;  ///< what was expected, and what was given ("expected at least 1, got 0")
  /// "key: expected ...", for a message with no config file behind it.
  std::string message() const { return key + ": " + expected; }
};

/// What the check() of an options struct returns: nothing when every value is valid.
using Validity = std::optional<InvalidValue>;

}  // namespace dvlinit
