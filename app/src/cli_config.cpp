#include "dvlinit/app/cli_config.hpp"

#include <toml++/toml.h>

#include <CLI/CLI.hpp>
#include <functional>
#include <limits>
#include <map>
#include <stdexcept>
#include <type_traits>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/toml_reader.hpp"

namespace dvlinit {

namespace {

template <class T>
struct is_vector : std::false_type {};
template <class T>
struct is_vector<std::vector<T>> : std::true_type {};

template <class T>
const char* type_name() {
  if constexpr (std::is_same_v<T, bool>)
    return "a boolean";
  else if constexpr (std::is_same_v<T, int>)
    return "an integer";
  else if constexpr (std::is_same_v<T, double>)
    return "a number";
  else if constexpr (std::is_same_v<T, std::string>)
    return "a string";
  else
    return "an array";
}

template <class T>
T scalar(const toml::node& n, const std::string& where) {
  if constexpr (std::is_same_v<T, bool>) {
    if (auto v = n.value_exact<bool>()) return *v;
  } else if constexpr (std::is_same_v<T, int>) {
    if (auto v = n.value_exact<int64_t>()) {
      // TOML integers are 64-bit: refuse what an int cannot hold rather than wrap it.
      if (*v < std::numeric_limits<int>::min() || *v > std::numeric_limits<int>::max())
        throw ConfigError(where + toml_line_of(n) + ": expected an integer in [" +
                          std::to_string(std::numeric_limits<int>::min()) + ", " +
                          std::to_string(std::numeric_limits<int>::max()) + "], got " +
                          std::to_string(*v));
      return static_cast<int>(*v);
    }
  } else if constexpr (std::is_same_v<T, double>) {
    if (auto v = n.value_exact<double>()) return *v;
    if (auto v = n.value_exact<int64_t>()) return static_cast<double>(*v);
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (auto v = n.value_exact<std::string>()) return *v;
  }
  throw ConfigError(where + toml_line_of(n) + ": expected " + type_name<T>());
}

// Leaves are (key, value); an empty table is kept as (key, the table) so that
// apply() can reject it: a table header with no keys under it is a mistake
// (keys put elsewhere, or the table misspelt), never a setting.
void flatten(const toml::table& t, const std::string& prefix,
             std::vector<std::pair<std::string, const toml::node*>>& out) {
  for (const auto& [k, v] : t) {
    const std::string key =
        prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    const auto* sub = v.as_table();
    if (sub && !sub->empty())
      flatten(*sub, key, out);
    else
      out.emplace_back(key, &v);
  }
}

/// Reads one TOML value of type T; throws ConfigError "where: expected ...".
template <class T>
T toml_value(const toml::node& node, const std::string& where) {
  if constexpr (is_vector<T>::value) {
    using E = typename T::value_type;
    const auto* arr = node.as_array();
    if (!arr)
      throw ConfigError(where + toml_line_of(node) + ": expected an array of " +
                        std::string(type_name<E>()).substr(type_name<E>()[1] == 'n' ? 3 : 2) + "s");
    T out;
    for (std::size_t i = 0; i < arr->size(); ++i)
      out.push_back(scalar<E>((*arr)[i], where + "[" + std::to_string(i) + "]"));
    return out;
  } else {
    return scalar<T>(node, where);
  }
}

}  // namespace

struct ConfigBinder::Impl {
  struct Binding {
    CLI::Option* option = nullptr;
    bool from_file = false;  ///< the config file set the value
    long line = 0;           ///< its line there (0: unknown)
    std::function<void(const toml::node&, const std::string& where)> from_toml;
    std::function<nlohmann::json()> to_json;
  };
  std::unique_ptr<CLI::App> own_app;  ///< the tool's, when the binder made it
  CLI::App& app;
  std::string config_file;
  std::map<std::string, Binding> bindings;

  Impl(std::unique_ptr<CLI::App> own, CLI::App& a) : own_app(std::move(own)), app(a) {
    app.add_option("--config", config_file,
                   "TOML config file; flags given on the command line override it")
        ->check(CLI::ExistingFile);
  }
  template <class T>
  void bind(const std::string& key, T& value, const std::string& help);
};

ConfigBinder::ConfigBinder(const std::string& description) {
  auto app = std::make_unique<CLI::App>(description);
  CLI::App& ref = *app;
  impl_ = std::make_unique<Impl>(std::move(app), ref);
}

ConfigBinder::ConfigBinder(CLI::App& app) : impl_(std::make_unique<Impl>(nullptr, app)) {}

ConfigBinder::~ConfigBinder() = default;

CLI::App& ConfigBinder::app() { return impl_->app; }

const std::string& ConfigBinder::config_file() const { return impl_->config_file; }

std::string ConfigBinder::flag_of(const std::string& key) {
  std::string f = "--" + key;
  for (auto& c : f)
    if (c == '_' || c == '.') c = '-';
  return f;
}

template <class T>
void ConfigBinder::Impl::bind(const std::string& key, T& value, const std::string& help) {
  Binding b;
  if constexpr (std::is_same_v<T, bool>) {
    b.option = app.add_flag(flag_of(key) + "{true}", value, help);
  } else if constexpr (is_vector<T>::value) {
    b.option = app.add_option(flag_of(key), value, help)->delimiter(',')->capture_default_str();
  } else {
    b.option = app.add_option(flag_of(key), value, help)->capture_default_str();
  }
  b.from_toml = [&value](const toml::node& n, const std::string& where) {
    value = toml_value<T>(n, where);
  };
  b.to_json = [&value]() { return nlohmann::json(value); };
  bindings[key] = std::move(b);
}

void ConfigBinder::bind(const std::string& key, bool& value, const std::string& help) {
  impl_->bind(key, value, help);
}
void ConfigBinder::bind(const std::string& key, int& value, const std::string& help) {
  impl_->bind(key, value, help);
}
void ConfigBinder::bind(const std::string& key, double& value, const std::string& help) {
  impl_->bind(key, value, help);
}
void ConfigBinder::bind(const std::string& key, std::string& value, const std::string& help) {
  impl_->bind(key, value, help);
}
void ConfigBinder::bind(const std::string& key, std::vector<int>& value, const std::string& help) {
  impl_->bind(key, value, help);
}
void ConfigBinder::bind(const std::string& key, std::vector<double>& value,
                        const std::string& help) {
  impl_->bind(key, value, help);
}
void ConfigBinder::bind(const std::string& key, std::vector<std::string>& value,
                        const std::string& help) {
  impl_->bind(key, value, help);
}

void ConfigBinder::flag(const std::string& name, bool& value, const std::string& help) {
  impl_->app.add_flag(name, value, help);
}
void ConfigBinder::option(const std::string& name, std::string& value, const std::string& help,
                          bool required) {
  CLI::Option* o = impl_->app.add_option(name, value, help);
  if (required) o->required();
}
void ConfigBinder::option(const std::string& name, int& value, const std::string& help) {
  impl_->app.add_option(name, value, help);
}
void ConfigBinder::option(const std::string& name, std::vector<double>& value,
                          const std::string& help) {
  impl_->app.add_option(name, value, help)->delimiter(',');
}

void ConfigBinder::apply() {
  if (impl_->config_file.empty()) return;
  toml::table root;
  try {
    root = toml::parse_file(impl_->config_file);
  } catch (const toml::parse_error& e) {
    throw ConfigError(impl_->config_file + ":" + std::to_string(e.source().begin.line) + ":" +
                      std::to_string(e.source().begin.column) + ": " +
                      std::string(e.description()));
  }
  std::vector<std::pair<std::string, const toml::node*>> entries;
  flatten(root, "", entries);
  for (const auto& [key, node] : entries) {
    const auto it = impl_->bindings.find(key);
    const std::string where = impl_->config_file + ": key '" + key + "'";
    if (node->is_table()) {
      std::string keys;
      for (const auto& [k, _] : impl_->bindings)
        if (k.rfind(key + ".", 0) == 0) keys += (keys.empty() ? "" : ", ") + k;
      if (!keys.empty())
        throw ConfigError(impl_->config_file + ": table [" + key + "]" + toml_line_of(*node) +
                          ": empty; expected one or more of its keys: " + keys);
    }
    if (it == impl_->bindings.end()) {
      std::string known;
      for (const auto& [k, _] : impl_->bindings) known += (known.empty() ? "" : ", ") + k;
      throw ConfigError(where + toml_line_of(*node) + ": unknown key; expected one of: " + known);
    }
    if (it->second.option->count() > 0) continue;  // the flag wins
    it->second.from_toml(*node, where);
    it->second.from_file = true;
    it->second.line = node->source().begin.line;
  }
}

bool ConfigBinder::given(const std::string& key) const {
  const auto it = impl_->bindings.find(key);
  if (it == impl_->bindings.end())
    throw std::logic_error("ConfigBinder::given: key '" + key + "' is not bound");
  return it->second.option->count() > 0 || it->second.from_file;
}

std::string ConfigBinder::where(const std::string& key) const {
  const auto it = impl_->bindings.find(key);
  if (it == impl_->bindings.end()) return "key '" + key + "'";
  if (it->second.option->count() > 0) return "flag " + flag_of(key);
  if (it->second.from_file)
    return impl_->config_file + ": key '" + key + "'" +
           (it->second.line > 0 ? " (line " + std::to_string(it->second.line) + ")" : "");
  return (impl_->config_file.empty() ? "" : impl_->config_file + ": ") + "key '" + key +
         "' not set (nor " + flag_of(key) + ")";
}

ConfigError ConfigBinder::error(const InvalidValue& invalid) const {
  return ConfigError(where(invalid.key) + ": " + invalid.expected);
}

nlohmann::json ConfigBinder::resolved() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, b] : impl_->bindings) j[k] = b.to_json();
  return j;
}

}  // namespace dvlinit
