/// ros2msg parsing and comparison (msgdef.hpp).
#include "dvlinit/logs/ros2/msgdef.hpp"

#include <set>
#include <sstream>
#include <stdexcept>

namespace dvlinit::logs::ros2 {

namespace {

const std::set<std::string>& primitives() {
  static const std::set<std::string> p{"bool",   "byte",    "char",    "int8",   "uint8",
                                       "int16",  "uint16",  "int32",   "uint32", "int64",
                                       "uint64", "float32", "float64", "string", "wstring"};
  return p;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

std::string package_of(const std::string& full) { return full.substr(0, full.find('/')); }

/// The base type of a field as "pkg/Type" or a primitive (byte and char as uint8: same layout).
std::string resolve(std::string t, const std::string& package) {
  const auto bound = t.find("<=");  // string<=10
  if (bound != std::string::npos) t = t.substr(0, bound);
  if (t == "byte" || t == "char") return "uint8";
  if (primitives().count(t)) return t;
  if (t == "Header") return "std_msgs/Header";
  if (t.find('/') == std::string::npos) return package + "/" + t;
  return short_type_name(t);
}

/// The array suffix of a type token: -1, 0 ([]), n ([n]) or < -1 ([<=n]).
long array_kind(std::string& t, const std::string& where) {
  const auto open = t.find('[');
  if (open == std::string::npos) return -1;
  if (t.back() != ']') throw std::runtime_error(where + ": expected ']' closing " + t);
  const std::string inside = t.substr(open + 1, t.size() - open - 2);
  t = t.substr(0, open);
  if (inside.empty()) return 0;
  const bool bounded = inside.rfind("<=", 0) == 0;
  const std::string digits = bounded ? inside.substr(2) : inside;
  if (digits.empty() || digits.size() > 9 ||
      digits.find_first_not_of("0123456789") != std::string::npos)
    throw std::runtime_error(where + ": expected an array size in " + t + "[" + inside + "]");
  const long n = std::stol(digits);
  return bounded ? -n - 2 : n;
}

/// Adds one line of a section to fields (skips comments, blank lines, constants).
void parse_line(std::string line, const std::string& package, std::vector<MsgField>& fields,
                const std::string& where) {
  const auto hash = line.find('#');
  if (hash != std::string::npos) line = line.substr(0, hash);
  line = trim(line);
  if (line.empty()) return;
  std::istringstream in(line);
  std::string type, name;
  in >> type >> name;
  if (name.empty()) throw std::runtime_error(where + ": expected 'TYPE NAME', got '" + line + "'");
  if (name.find('=') != std::string::npos || line.find('=') != std::string::npos) {
    // A constant (TYPE NAME=VALUE) unless the '=' is only inside the type (string<=10).
    const auto after_type = line.substr(type.size());
    if (after_type.find('=') != std::string::npos) return;
  }
  MsgField f;
  f.array = array_kind(type, where);
  f.type = resolve(type, package);
  f.name = name;
  fields.push_back(std::move(f));
}

bool is_separator(const std::string& line) {
  const std::string t = trim(line);
  return t.size() >= 3 && t.find_first_not_of('=') == std::string::npos;
}

}  // namespace

std::string short_type_name(const std::string& type) {
  const auto a = type.find('/');
  const auto b = type.rfind('/');
  if (a != std::string::npos && b != a && type.compare(a, b - a + 1, "/msg/") == 0)
    return type.substr(0, a) + type.substr(b);
  return type;
}

MsgDefinition parse_msg_definition(const std::string& top_type, const std::string& text) {
  MsgDefinition d;
  d.top = short_type_name(top_type);
  std::string current = d.top;
  std::vector<MsgField>* fields = &d.types[current];
  std::istringstream in(text);
  std::string line;
  long n = 0;
  bool expect_msg = false;
  while (std::getline(in, line)) {
    ++n;
    const std::string where = "message definition of " + d.top + ", line " + std::to_string(n);
    if (is_separator(line)) {
      expect_msg = true;
      continue;
    }
    const std::string t = trim(line);
    if (expect_msg && t.empty()) continue;
    if (expect_msg || t.rfind("MSG:", 0) == 0) {
      if (t.rfind("MSG:", 0) != 0)
        throw std::runtime_error(where + ": expected 'MSG: pkg/Type' after the separator");
      current = short_type_name(trim(t.substr(4)));
      if (current.find('/') == std::string::npos || d.types.count(current))
        throw std::runtime_error(where + ": expected a new 'MSG: pkg/Type', got '" + t + "'");
      fields = &d.types[current];
      expect_msg = false;
      continue;
    }
    parse_line(line, package_of(current), *fields, where);
  }
  return d;
}

std::string to_string(const MsgField& f) {
  std::string a;
  if (f.array == 0) a = "[]";
  if (f.array > 0) a = "[" + std::to_string(f.array) + "]";
  if (f.array < -1) a = "[<=" + std::to_string(-f.array - 2) + "]";
  return f.type + a + " " + f.name;
}

std::string first_difference(const MsgDefinition& expected, const MsgDefinition& log) {
  std::vector<std::string> todo{expected.top};
  std::set<std::string> seen;
  while (!todo.empty()) {
    const std::string t = todo.back();
    todo.pop_back();
    if (!seen.insert(t).second) continue;
    const auto e = expected.types.find(t);
    const auto l = log.types.find(t);
    if (e == expected.types.end()) continue;  // a primitive
    if (l == log.types.end()) return "the log's definition has no section for " + t;
    const auto& ef = e->second;
    const auto& lf = l->second;
    for (std::size_t i = 0; i < ef.size() || i < lf.size(); ++i) {
      const std::string where = t + " field " + std::to_string(i + 1) + ": ";
      if (i >= lf.size()) return where + "expected " + to_string(ef[i]) + ", the log has none";
      if (i >= ef.size()) return where + "expected none, the log has " + to_string(lf[i]);
      if (!(ef[i] == lf[i]))
        return where + "expected " + to_string(ef[i]) + ", the log has " + to_string(lf[i]);
    }
    for (auto it = ef.rbegin(); it != ef.rend(); ++it)
      if (!primitives().count(it->type) && it->type != "uint8") todo.push_back(it->type);
  }
  return {};
}

}  // namespace dvlinit::logs::ros2
