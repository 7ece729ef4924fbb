#pragma once
/// Exceptions that carry where the bad input is. Library code throws them and
/// never calls exit(); tools catch them at the top and exit non-zero.
#include <stdexcept>
#include <string>

namespace dvlinit {

/// Bad input data: the message names the file, the line and column (1-based, 0
/// when not applicable) or field, and what was expected.
class DataError : public std::runtime_error {
 public:
  DataError(std::string file, long line, long column, const std::string& what_expected);
  const std::string& file() const { return file_; }
  long line() const { return line_; }
  long column() const { return column_; }

 private:
  std::string file_;
  long line_;
  long column_;
};

/// Bad configuration (TOML or flags): names the file, the entry and the key.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace dvlinit
