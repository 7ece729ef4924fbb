#include "dvlinit/core/tool.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <thread>

#include "dvlinit/core/errors.hpp"

namespace dvlinit {

int run_tool(CLI::App& app, int argc, char** argv, const std::function<void()>& body) {
  // Logs and progress go to stderr; stdout carries only a tool's result (tables).
  if (!spdlog::get("dvlinit")) spdlog::set_default_logger(spdlog::stderr_color_mt("dvlinit"));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help gives 0; a usage error prints the message and gives 2 (CLI11's own
    // codes, e.g. 106 for a missing required option, are not the documented contract).
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    body();
    return 0;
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
        for (int i = a; i <= b; ++i) ids.push_back(i);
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
