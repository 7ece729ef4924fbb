#include "dvlinit/core/toml_reader.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/read_file.hpp"

namespace dvlinit {

std::string toml_line_of(const toml::node& n) {
  const auto& src = n.source();
  return src.begin.line ? " (line " + std::to_string(src.begin.line) + ")" : "";
}

std::optional<double> toml_number_of(const toml::node& n) {
  if (auto v = n.value_exact<double>()) return *v;
  if (auto v = n.value_exact<int64_t>()) return static_cast<double>(*v);
  return std::nullopt;
}

std::string toml_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20 ||
               c == 0x7f) {  // TOML: control characters escaped
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string toml_array(const Eigen::VectorXd& v) {
  std::string out = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) out += (i ? ", " : "") + format_double(v[i]);
  return out + "]";
}

toml::table parse_toml(const std::string& text, const std::string& file) {
  try {
    return toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    throw ConfigError(file + ":" + std::to_string(e.source().begin.line) + ":" +
                      std::to_string(e.source().begin.column) +
                      ": TOML syntax error: " + std::string(e.description()));
  }
}

toml::table load_toml(const std::string& path, const std::string& what) {
  const auto text = read_whole_file(path);
  if (!text) {
    std::error_code ec;
    throw ConfigError(path + (std::filesystem::exists(path, ec)
                                  ? ": cannot open " + what + " for reading"
                                  : ": expected " + what + ", none exists"));
  }
  return parse_toml(*text, path);
}

TomlTableReader::TomlTableReader(const toml::table& t, std::string where, Expectations expectations)
    : t_(t), where_(std::move(where)), expect_(std::move(expectations)) {}

const std::string* TomlTableReader::expectation(const std::string& key) const {
  for (const auto& [name, what] : expect_)
    if (name == key) return &what;
  return nullptr;
}

void TomlTableReader::fail(const std::string& key, const toml::node* n,
                           const std::string& what) const {
  throw ConfigError(where_ + ": key '" + key + "'" + (n ? toml_line_of(*n) : "") + ": " + what);
}

bool TomlTableReader::has(const std::string& key) const { return t_.get(key) != nullptr; }

const toml::node& TomlTableReader::require(const std::string& key) const {
  const toml::node* n = t_.get(key);
  if (!n) {
    const long line = t_.source().begin.line;
    const std::string* want = expectation(key);
    fail(key, nullptr,
         "missing; expected " + (want ? *want : std::string("a value")) +
             (line ? " (entry starts at line " + std::to_string(line) + ")" : ""));
  }
  return *n;
}

std::string TomlTableReader::string(const std::string& key, bool non_empty) const {
  const toml::node& n = require(key);
  auto v = n.value_exact<std::string>();
  if (!v) fail(key, &n, "expected a string");
  if (non_empty && v->empty()) fail(key, &n, "expected a non-empty string");
  return *v;
}

bool TomlTableReader::boolean(const std::string& key) const {
  const toml::node& n = require(key);
  auto v = n.value_exact<bool>();
  if (!v) fail(key, &n, "expected true or false");
  return *v;
}

double TomlTableReader::number(const std::string& key, Check check) const {
  const toml::node& n = require(key);
  auto v = toml_number_of(n);
  if (!v) fail(key, &n, "expected a number");
  const std::string e = check(*v);
  if (!e.empty()) fail(key, &n, e);
  return *v;
}

Eigen::VectorXd TomlTableReader::array(const std::string& key, int n_values, Check check) const {
  const toml::node& n = require(key);
  const toml::array* arr = n.as_array();
  const std::string want = "expected an array of " + std::to_string(n_values) + " numbers";
  if (!arr) fail(key, &n, want);
  if (arr->size() != static_cast<std::size_t>(n_values))
    fail(key, &n, want + ", got " + std::to_string(arr->size()));
  Eigen::VectorXd out(n_values);
  for (int i = 0; i < n_values; ++i) {
    const toml::node& e = (*arr)[static_cast<std::size_t>(i)];
    auto v = toml_number_of(e);
    if (!v) fail(key, &e, "element [" + std::to_string(i) + "]: expected a number");
    const std::string bad = check(*v);
    if (!bad.empty()) fail(key, &e, "element [" + std::to_string(i) + "]: " + bad);
    out[i] = *v;
  }
  return out;
}

const toml::table* TomlTableReader::table(const std::string& key, bool optional) const {
  if (optional && !has(key)) return nullptr;
  const toml::node& n = require(key);
  const toml::table* t = n.as_table();
  if (!t) fail(key, &n, "expected a table [" + key + "]");
  return t;
}

void TomlTableReader::reject_unknown_keys() const {
  for (const auto& [k, v] : t_) {
    const std::string key(k.str());
    if (expectation(key)) continue;
    std::string known;
    for (const auto& [name, _] : expect_) known += (known.empty() ? "" : ", ") + name;
    fail(key, &v, "unknown key; expected only " + known);
  }
}

std::string toml_check_finite(double v) {
  return std::isfinite(v) ? "" : "expected a finite number, got " + format_double(v);
}
std::string toml_check_non_negative(double v) {
  if (!std::isfinite(v)) return toml_check_finite(v);
  return v >= 0.0 ? "" : "expected a number >= 0, got " + format_double(v);
}
std::string toml_check_positive(double v) {
  if (!std::isfinite(v)) return toml_check_finite(v);
  return v > 0.0 ? "" : "expected a number > 0, got " + format_double(v);
}

}  // namespace dvlinit
