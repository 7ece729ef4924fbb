#pragma once
/// The shared frame of every command-line tool: parse, run, and turn any error
/// into a clear message on stderr and a non-zero exit. Library code throws; only
/// run_tool decides the exit code.
#include <CLI/CLI.hpp>
#include <functional>

namespace dvlinit {

/// Parses argv into app, then calls body(). Returns the process exit code:
/// 0 on success, 2 on a usage error, 1 on any other error.
int run_tool(CLI::App& app, int argc, char** argv, const std::function<void()>& body);

/// Default thread count: all cores.
int default_threads();

/// Parses "1,3,4" or "1-5" style lists of trajectory ids; throws ConfigError naming flag.
std::vector<int> parse_id_list(const std::string& text, const std::string& what);

}  // namespace dvlinit
