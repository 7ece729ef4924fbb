#pragma once
/// Strict reading of one TOML table, key by key: every check is done where the key is read, so a
/// message names the file, the table, the key, its TOML line and what was expected. Used by the
/// ETC table (noise/etc.hpp) and the stated priors (pipeline/uncertainty.hpp).
#include <toml++/toml.h>

#include <Eigen/Core>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace dvlinit {

/// " (line N)" for a node with a source position, "" otherwise.
std::string toml_line_of(const toml::node& node);
/// A number: a TOML float, or an integer read as a float ("5" means 5.0).
std::optional<double> toml_number_of(const toml::node& node);
/// TOML text of a string (quoted, escaped) and of a numeric array.
std::string toml_string(const std::string& s);
std::string toml_array(const Eigen::VectorXd& v);

/// Parses TOML text; a syntax error is a ConfigError "file:line:column: TOML syntax error: ...".
toml::table parse_toml(const std::string& text, const std::string& file);
/// Reads a TOML file whole and parses it; `what` describes the file for "cannot open" messages.
toml::table load_toml(const std::string& path, const std::string& what);

/// Reads the keys of one table; `where` prefixes every message ("file: [[etc]] entry 2 'ETC2'").
class TomlTableReader {
 public:
  /// Every allowed key, in the order messages list them, with what it must hold
  /// ("an array of 3 numbers").
  using Expectations = std::vector<std::pair<std::string, std::string>>;
  TomlTableReader(const toml::table& table, std::string where, Expectations expectations);

  using Check = std::string (*)(double);  ///< "" when valid, else what was expected

  [[noreturn]] void fail(const std::string& key, const toml::node* node,
                         const std::string& what) const;
  bool has(const std::string& key) const;
  /// The key's node; a missing key is a ConfigError with its expectation.
  const toml::node& require(const std::string& key) const;
  std::string string(const std::string& key, bool non_empty = true) const;
  bool boolean(const std::string& key) const;
  double number(const std::string& key, Check check) const;
  /// An array of exactly n numbers, each passing check.
  Eigen::VectorXd array(const std::string& key, int n, Check check) const;
  template <int N>
  Eigen::Matrix<double, N, 1> array(const std::string& key, Check check) const {
    return array(key, N, check);
  }
  /// A sub-table; a missing key is an error unless optional (then nullptr).
  const toml::table* table(const std::string& key, bool optional = false) const;
  /// Fails on the first key that has no expectation.
  void reject_unknown_keys() const;

  const std::string& where() const { return where_; }

 private:
  const toml::table& t_;
  std::string where_;
  Expectations expect_;
  const std::string* expectation(const std::string& key) const;
};

/// Common value checks for TomlTableReader::number/array.
std::string toml_check_finite(double v);
std::string toml_check_non_negative(double v);
std::string toml_check_positive(double v);

}  // namespace dvlinit
