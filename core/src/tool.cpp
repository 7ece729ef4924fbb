#include "dvlinit/core/tool.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <iostream>
#include <sstream>
#include <thread>

#include "dvlinit/core/errors.hpp"

namespace dvlinit {

int run_tool(CLI::App& app, int argc, char** argv, const std::function<void()>& body) {
  // Logs and progress go to stderr; stdout carries only a tool's result (tables).
  if (!spdlog::get("dvlinit")) spdlog::set_default_logger(spdlog::stderr_color_mt("dvlinit"));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ConversionError& e) {
    // CLI11 says "Could not convert: --rate-hz = fast"; say what the option takes.
    const std::string what = e.what(), lead = "Could not convert: ";
    const auto eq = what.find(" = ");
    const CLI::Option* opt = nullptr;
    if (what.rfind(lead, 0) == 0 && eq != std::string::npos) {
      try {
        opt = app.get_option(what.substr(lead.size(), eq - lead.size()));
      } catch (const CLI::OptionNotFound&) {
      }
    }
    if (!opt) return app.exit(e) == 0 ? 0 : 2;
    const std::string type = opt->get_type_name();
    std::cerr << what.substr(lead.size(), eq - lead.size()) << ": expected "
              << (type == "INT" ? "an integer" : type == "FLOAT" ? "a number" : "a value of type " + type)
              << ", got '" << what.substr(eq + 3) << "'\nRun with --help for more information.\n";
    return 2;
  } catch (const CLI::ExtrasError& e) {
    // CLI11 lists the leftovers ("... not expected: 3 --bogus"); name the first
    // unknown option and the known ones it resembles.
    const std::string what = e.what();
    const auto colon = what.find(": ");
    const std::string rest = colon == std::string::npos ? what : what.substr(colon + 2);
    std::istringstream words(rest);
    std::string unknown;
    for (std::string w; words >> w;)
      if (w.size() > 1 && w[0] == '-') {
        unknown = w.substr(0, w.find('='));
        break;
      }
    if (unknown.empty()) return app.exit(e) == 0 ? 0 : 2;
    std::string near;
    const auto b = unknown.find_first_not_of('-');
    const std::string stem = b == std::string::npos ? std::string() : unknown.substr(b);
    for (const CLI::Option* o : app.get_options())
      for (const auto& n : o->get_lnames())
        if (!stem.empty() && (n.rfind(stem, 0) == 0 || stem.rfind(n, 0) == 0))
          near += (near.empty() ? "" : ", ") + ("--" + n);
    std::cerr << unknown << ": unknown option; expected "
              << (near.empty() ? "one of the options of --help" : near + " or another option of --help")
              << " (not expected: " << rest << ")\n";
    return 2;
  } catch (const CLI::ParseError& e) {
    // --help gives 0; a usage error prints the message and gives 2 (CLI11's own
    // codes, e.g. 106 for a missing required option, are not the documented contract).
    return app.exit(e) == 0 ? 0 : 2;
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

int default_threads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n ? static_cast<int>(n) : 1;
}

std::vector<int> parse_id_list(const std::string& text, const std::string& what) {
  constexpr long long kMaxIds = 100000;
  std::vector<int> ids;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const auto comma = text.find(',', pos);
    const std::string item = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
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
      throw ConfigError(what + ": expected a list of trajectory ids such as 2,8,9,10 or 1-5, got '" +
                        text + "'");
    }
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return ids;
}

}  // namespace dvlinit
