#include "dvlinit/app/cli_config.hpp"

#include <limits>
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

ConfigBinder::ConfigBinder(CLI::App& app) : app_(app) {
  app_.add_option("--config", config_file_,
                  "TOML config file; flags given on the command line override it")
      ->check(CLI::ExistingFile);
}

std::string ConfigBinder::flag_of(const std::string& key) {
  std::string f = "--" + key;
  for (auto& c : f)
    if (c == '_' || c == '.') c = '-';
  return f;
}

template <class T>
CLI::Option* ConfigBinder::bind(const std::string& key, T& value, const std::string& help) {
  Binding b;
  if constexpr (std::is_same_v<T, bool>) {
    b.option = app_.add_flag(flag_of(key) + "{true}", value, help);
  } else if constexpr (is_vector<T>::value) {
    b.option = app_.add_option(flag_of(key), value, help)->delimiter(',')->capture_default_str();
  } else {
    b.option = app_.add_option(flag_of(key), value, help)->capture_default_str();
  }
  b.from_toml = [&value](const toml::node& n, const std::string& where) {
    value = toml_value<T>(n, where);
  };
  b.to_json = [&value]() { return nlohmann::json(value); };
  CLI::Option* opt = b.option;
  bindings_[key] = std::move(b);
  return opt;
}

template CLI::Option* ConfigBinder::bind<bool>(const std::string&, bool&, const std::string&);
template CLI::Option* ConfigBinder::bind<int>(const std::string&, int&, const std::string&);
template CLI::Option* ConfigBinder::bind<double>(const std::string&, double&, const std::string&);
template CLI::Option* ConfigBinder::bind<std::string>(const std::string&, std::string&,
                                                      const std::string&);
template CLI::Option* ConfigBinder::bind<std::vector<int>>(const std::string&, std::vector<int>&,
                                                           const std::string&);
template CLI::Option* ConfigBinder::bind<std::vector<double>>(const std::string&,
                                                              std::vector<double>&,
                                                              const std::string&);
template CLI::Option* ConfigBinder::bind<std::vector<std::string>>(const std::string&,
                                                                   std::vector<std::string>&,
                                                                   const std::string&);

void ConfigBinder::apply() {
  if (config_file_.empty()) return;
  toml::table root;
  try {
    root = toml::parse_file(config_file_);
  } catch (const toml::parse_error& e) {
    throw ConfigError(config_file_ + ":" + std::to_string(e.source().begin.line) + ":" +
                      std::to_string(e.source().begin.column) + ": " +
                      std::string(e.description()));
  }
  std::vector<std::pair<std::string, const toml::node*>> entries;
  flatten(root, "", entries);
  for (const auto& [key, node] : entries) {
    const auto it = bindings_.find(key);
    const std::string where = config_file_ + ": key '" + key + "'";
    if (node->is_table()) {
      std::string keys;
      for (const auto& [k, _] : bindings_)
        if (k.rfind(key + ".", 0) == 0) keys += (keys.empty() ? "" : ", ") + k;
      if (!keys.empty())
        throw ConfigError(config_file_ + ": table [" + key + "]" + toml_line_of(*node) +
                          ": empty; expected one or more of its keys: " + keys);
    }
    if (it == bindings_.end()) {
      std::string known;
      for (const auto& [k, _] : bindings_) known += (known.empty() ? "" : ", ") + k;
      throw ConfigError(where + toml_line_of(*node) + ": unknown key; expected one of: " + known);
    }
    if (it->second.option->count() > 0) continue;  // the flag wins
    it->second.from_toml(*node, where);
    it->second.from_file = true;
    it->second.line = node->source().begin.line;
  }
}

bool ConfigBinder::given(const std::string& key) const {
  const auto it = bindings_.find(key);
  if (it == bindings_.end())
    throw std::logic_error("ConfigBinder::given: key '" + key + "' is not bound");
  return it->second.option->count() > 0 || it->second.from_file;
}

std::string ConfigBinder::where(const std::string& key) const {
  const auto it = bindings_.find(key);
  if (it == bindings_.end()) return "key '" + key + "'";
  if (it->second.option->count() > 0) return "flag " + flag_of(key);
  if (it->second.from_file)
    return config_file_ + ": key '" + key + "'" +
           (it->second.line > 0 ? " (line " + std::to_string(it->second.line) + ")" : "");
  return (config_file_.empty() ? "" : config_file_ + ": ") + "key '" + key + "' not set (nor " +
         flag_of(key) + ")";
}

ConfigError ConfigBinder::error(const InvalidValue& invalid) const {
  return ConfigError(where(invalid.key) + ": " + invalid.expected);
}

nlohmann::json ConfigBinder::resolved() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, b] : bindings_) j[k] = b.to_json();
  return j;
}

}  // namespace dvlinit
