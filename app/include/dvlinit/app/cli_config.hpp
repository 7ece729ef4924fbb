#pragma once
/// Every tool takes a TOML config file plus flag overrides. A ConfigBinder binds
/// one variable to both a config key and a CLI11 flag (key "window_s" <-> flag
/// "--window-s"; a key "ranges.euler_deg" of table [ranges] <-> "--ranges-euler-deg").
/// Precedence: flag > config file > the variable's in-class default. Unknown or
/// mistyped config keys are ConfigErrors naming the file and the key.
///
/// Neither CLI11 nor toml++ appears here: their header-only code is compiled once, in
/// cli_config.cpp and tool.cpp, not in every tool (about 8 s of each tool's compile on 2 cores,
/// docs/PERFORMANCE.md "Build"). A test that drives CLI::App itself includes CLI/CLI.hpp.
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/validation.hpp"

namespace CLI {
class App;
}

namespace dvlinit {

class ConfigBinder {
 public:
  /// A tool's command line of its own (the --help text's first line), with "--config FILE".
  explicit ConfigBinder(const std::string& description);
  /// Adds "--config FILE" to an app the caller owns.
  explicit ConfigBinder(CLI::App& app);
  ~ConfigBinder();
  ConfigBinder(const ConfigBinder&) = delete;
  ConfigBinder& operator=(const ConfigBinder&) = delete;

  /// Binds a variable to its config key and flag (bool: a flag "--key" or "--key=false").
  void bind(const std::string& key, bool& value, const std::string& help);
  void bind(const std::string& key, int& value, const std::string& help);
  void bind(const std::string& key, double& value, const std::string& help);
  void bind(const std::string& key, std::string& value, const std::string& help);
  /// Vectors take "a,b,c" (or the flag repeated) and TOML arrays.
  void bind(const std::string& key, std::vector<int>& value, const std::string& help);
  void bind(const std::string& key, std::vector<double>& value, const std::string& help);
  void bind(const std::string& key, std::vector<std::string>& value, const std::string& help);

  /// Options of the command line alone, with no config key ("--out", "--quiet").
  void flag(const std::string& name, bool& value, const std::string& help);
  void option(const std::string& name, std::string& value, const std::string& help,
              bool required = false);
  void option(const std::string& name, int& value, const std::string& help);
  /// "a,b,c" (comma-separated) or the flag repeated.
  void option(const std::string& name, std::vector<double>& value, const std::string& help);

  /// The command line (run_tool parses it).
  CLI::App& app();

  /// Applies the config file (if any) to the keys whose flag was not given.
  /// Call after app.parse(). Throws ConfigError.
  void apply();
  /// The resolved values, for logging and for run folders.
  nlohmann::json resolved() const;
  /// Whether the flag or the config file set the key (after apply()), so that a tool can tell
  /// its in-class default from a value given, even an empty one.
  bool given(const std::string& key) const;
  /// Path of the config file given, or empty.
  const std::string& config_file() const;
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
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dvlinit
