#pragma once
/// Every tool takes a TOML config file plus flag overrides. A ConfigBinder binds
/// one variable to both a config key and a CLI11 flag (key "window_s" <-> flag
/// "--window-s"; a key "ranges.euler_deg" of table [ranges] <-> "--ranges-euler-deg").
/// Precedence: flag > config file > the variable's in-class default. Unknown or
/// mistyped config keys are ConfigErrors naming the file and the key.
#include <toml++/toml.h>

#include <CLI/CLI.hpp>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/validation.hpp"

namespace dvlinit {

class ConfigBinder {
 public:
  /// Adds "--config FILE" to app.
  explicit ConfigBinder(CLI::App& app);

  /// Binds a scalar or vector variable (int, double, std::string, bool,
  /// std::vector<int|double|std::string>) to key and flag.
  template <class T>
  CLI::Option* bind(const std::string& key, T& value, const std::string& help);

  /// Applies the config file (if any) to the keys whose flag was not given.
  /// Call after app.parse(). Throws ConfigError.
  void apply();
  /// The resolved values, for logging and for run folders.
  nlohmann::json resolved() const;
  /// Whether the flag or the config file set the key (after apply()), so that a tool can tell
  /// its in-class default from a value given, even an empty one.
  bool given(const std::string& key) const;
  /// Path of the config file given, or empty.
  const std::string& config_file() const { return config_file_; }
  /// Flag name of a key ("ranges.euler_deg" -> "--ranges-euler-deg").
  static std::string flag_of(const std::string& key);
  /// Where the value of a key came from, for messages: "FILE: key 'k' (line N)"
  /// from the config file, "flag --k" from the command line, "FILE: key 'k' not
  /// set (nor --k)" when neither set it. Call after apply().
  std::string where(const std::string& key) const;
  /// The ConfigError for a value that failed its check: the message is prefixed with where() of
  /// its key ("FILE: key 'lr' (line 4): expected a positive learning rate").
  ConfigError error(const InvalidValue& invalid) const;

 private:
  struct Binding {
    CLI::Option* option = nullptr;
    bool from_file = false;  ///< the config file set the value
    long line = 0;           ///< its line there (0: unknown)
    std::function<void(const toml::node&, const std::string& where)> from_toml;
    std::function<nlohmann::json()> to_json;
  };
  CLI::App& app_;
  std::string config_file_;
  std::map<std::string, Binding> bindings_;
};

}  // namespace dvlinit
