// User-facing errors and the one-line-error contract of every tool (docs/DESIGN.md §10).
#pragma once
#include <functional>
#include <stdexcept>
#include <string>

namespace CLI { class App; }

namespace vc {

/// An error caused by the user's input (bad scene, bad file, failed fit). Tools print its
/// message on one line and exit non-zero; nothing else is written.
struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Runs a tool body, turning any exception into "tool: error: message" on stderr and exit 1.
/// A message is folded onto one line so scripts can grep it.
int run_tool(const std::string& tool, const std::function<int()>& body);

/// Parses the command line. --help prints the usage and returns false (the tool then exits
/// 0); any other CLI11 error is rethrown for run_tool (one line, exit 2).
bool parse_cli(CLI::App& app, int argc, char** argv);

/// Prints "tool: warning: message" on stderr (one line).
void warn(const std::string& tool, const std::string& message);

}  // namespace vc
