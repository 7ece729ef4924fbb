#include "dvlinit/app/tool.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <iostream>
#include <optional>
#include <sstream>

#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/core/errors.hpp"

namespace dvlinit {

namespace {

/// The first value given to an INT or FLOAT option that does not convert (CLI11's
/// ConversionError carries no option, only its message text): the option's name and the value.
std::optional<std::pair<const CLI::Option*, std::string>> unconvertible(const CLI::App& app) {
  for (const CLI::Option* o : app.get_options()) {
    const std::string type = o->get_type_name();
    for (const std::string& v : o->results()) {
      bool ok = true;
      if (type == "INT") {
        long long i = 0;
        ok = CLI::detail::lexical_cast(v, i);
      } else if (type == "UINT") {
        unsigned long long u = 0;
        ok = CLI::detail::lexical_cast(v, u);
      } else if (type == "FLOAT") {
        double d = 0;
        ok = CLI::detail::lexical_cast(v, d);
      }
      if (!ok) return std::make_pair(o, v);
    }
  }
  return std::nullopt;
}

std::string expected_of(const std::string& type) {
  return type == "INT" || type == "UINT" ? "an integer"
         : type == "FLOAT"               ? "a number"
                                         : "a value of type " + type;
}

/// The error for arguments no option took (CLI11's app.remaining()): the first unknown option
/// and the known ones it resembles.
void report_extras(const CLI::App& app, const std::vector<std::string>& extras) {
  std::string rest;
  for (const auto& w : extras) rest += (rest.empty() ? "" : " ") + w;
  std::string unknown;
  for (const auto& w : extras)
    if (w.size() > 1 && w[0] == '-') {
      unknown = w.substr(0, w.find('='));
      break;
    }
  if (unknown.empty()) {
    std::cerr << "'" << extras.front()
              << "': unexpected argument; expected options only (see --help)\n";
    return;
  }
  std::string near;
  const auto b = unknown.find_first_not_of('-');
  const std::string stem = b == std::string::npos ? std::string() : unknown.substr(b);
  for (const CLI::Option* o : app.get_options())
    for (const auto& n : o->get_lnames())
      if (!stem.empty() && (n.rfind(stem, 0) == 0 || stem.rfind(n, 0) == 0))
        near += (near.empty() ? "" : ", ") + ("--" + n);
  std::cerr << unknown << ": unknown option; expected "
            << (near.empty() ? "one of the options of --help"
                             : near + " or another option of --help")
            << " (not expected: " << rest << ")\n";
}

}  // namespace

int run_tool(CLI::App& app, int argc, char** argv, const std::function<void()>& body) {
  // Logs and progress go to stderr; stdout carries only a tool's result (tables).
  if (!spdlog::get("dvlinit")) spdlog::set_default_logger(spdlog::stderr_color_mt("dvlinit"));
  // Leftover arguments are collected (app.remaining()) and reported here, with the options
  // they resemble, rather than read back out of CLI11's ExtrasError text.
  app.allow_extras();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ConversionError& e) {
    const auto bad = unconvertible(app);
    if (!bad) return app.exit(e) == 0 ? 0 : 2;
    std::cerr << bad->first->get_name() << ": expected " << expected_of(bad->first->get_type_name())
              << ", got '" << bad->second << "'\nRun with --help for more information.\n";
    return 2;
  } catch (const CLI::ParseError& e) {
    // --help gives 0; a usage error prints the message and gives 2 (CLI11's own
    // codes, e.g. 106 for a missing required option, are not the documented contract).
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (!app.remaining().empty()) {
    report_extras(app, app.remaining());
    return 2;
  }
  try {
    body();
    return 0;
  } catch (const Interrupted& e) {
    spdlog::warn("{}", e.what());
    return e.exit_code();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}

int run_tool(ConfigBinder& cli, int argc, char** argv, const std::function<void()>& body) {
  return run_tool(cli.app(), argc, argv, body);
}

std::vector<int> parse_id_list(const std::string& text, const std::string& what) {
  constexpr long long kMaxIds = 100000;
  std::vector<int> ids;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const auto comma = text.find(',', pos);
    const std::string item =
        text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    try {
      std::size_t used = 0;
      const auto dash = item.find('-', 1);
      if (dash != std::string::npos) {
        const std::string first = item.substr(0, dash), last = item.substr(dash + 1);
        const int a = std::stoi(first, &used);
        if (used != first.size()) throw std::invalid_argument("trailing");
        const int b = std::stoi(last, &used);
        if (used != last.size()) throw std::invalid_argument("trailing");  // "1-5x", "1-2-3"
        if (a > b || a < 1) throw std::invalid_argument("range");
        // A range such as 1-2147483647 is a typo, not a list to build (nor an int overflow).
        if (static_cast<long long>(b) - a >= kMaxIds - static_cast<long long>(ids.size()))
          throw ConfigError(what + ": expected at most " + std::to_string(kMaxIds) +
                            " trajectory ids, got the range '" + item + "' in '" + text + "'");
        for (long long i = a; i <= b; ++i) ids.push_back(static_cast<int>(i));
      } else {
        ids.push_back(std::stoi(item, &used));
        if (used != item.size()) throw std::invalid_argument("trailing");
        if (ids.back() < 1) throw std::invalid_argument("ids start at 1");  // "-3", "0"
      }
    } catch (const std::logic_error&) {
      throw ConfigError(
          what + ": expected a list of trajectory ids such as 2,8,9,10 or 1-5, got '" + text + "'");
    }
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return ids;
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : text + ",")
    if (c == ',') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  return out;
}

std::string command_line(int argc, char** argv) {
  std::string c;
  for (int i = 0; i < argc; ++i) c += (i ? " " : "") + std::string(argv[i]);
  return c;
}

}  // namespace dvlinit
