#pragma once
/// The shared frame of every command-line tool: parse, run, and turn any error
/// into a clear message on stderr and a non-zero exit. Library code throws; only
/// run_tool decides the exit code.
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace dvlinit {

class ConfigBinder;

/// A run stopped by a signal after saving its state: run_tool logs the message
/// as a warning and exits with 128 + signal, as a shell reports a killed command.
class Interrupted : public std::runtime_error {
 public:
  Interrupted(int signal, const std::string& what) : std::runtime_error(what), signal_(signal) {}
  int exit_code() const { return 128 + signal_; }

 private:
  int signal_;
};

/// Parses argv into app, then calls body(). Returns the process exit code:
/// 0 on success, 2 on a usage error, 128 + signal for Interrupted, 1 on any other error.
int run_tool(CLI::App& app, int argc, char** argv, const std::function<void()>& body);
/// The same for the command line a ConfigBinder made (ConfigBinder(description)).
int run_tool(ConfigBinder& cli, int argc, char** argv, const std::function<void()>& body);

/// Parses "1,3,4" or "1-5" style lists of trajectory ids; throws ConfigError naming flag.
std::vector<int> parse_id_list(const std::string& text, const std::string& what);

/// "a,b,,c" -> {"a", "b", "c"}: the non-empty items of a comma-separated list.
std::vector<std::string> split_list(const std::string& text);

/// argv joined by spaces, as the reports record the command that made them.
std::string command_line(int argc, char** argv);

}  // namespace dvlinit
