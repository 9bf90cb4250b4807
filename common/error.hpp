// User-facing errors and the one-line-error contract of every tool (docs/DESIGN.md §10).
#pragma once
#include <functional>
#include <stdexcept>
#include <string>

namespace CLI {
class App;
}

namespace vc {

/// An error caused by the user's input (bad scene, bad file, failed fit). Tools print its
/// message on one line and exit non-zero; nothing else is written.
struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Exit statuses of every tool (docs/DESIGN.md §10): 0 done, 1 error (bad input, failed
/// write), 2 bad command line, kExitInterrupted: stopped by SIGINT/SIGTERM/SIGHUP with its
/// state saved (simulate run --checkpoint: rerun with --resume); a signal that leaves nothing
/// to resume ends the process with the signal itself (shell status 128 + signal number).
inline constexpr int kExitInterrupted = 75;  // EX_TEMPFAIL of sysexits.h: "try again"

/// A run stopped by a signal; what() is the one line to print, status the exit status.
struct Interrupted : std::runtime_error {
  Interrupted(const std::string& message, int exit_status)
      : std::runtime_error(message), status(exit_status) {}
  int status;
};

/// Runs a tool body, turning any exception into "tool: error: message" on stderr and exit 1.
/// A message is folded onto one line so scripts can grep it.
int run_tool(const std::string& tool, const std::function<int()>& body);

/// Parses the command line. --help prints the usage and returns false (the tool then exits
/// 0); any other CLI11 error is rethrown for run_tool (one line, exit 2).
bool parse_cli(CLI::App& app, int argc, char** argv);

/// The message for a key of a scene file that is none of app's scene keys: the key, the scene
/// key nearest to it when it looks like a typo.
std::string unknown_scene_key(const CLI::App& app, const std::string& key);

/// Prints "tool: warning: message" on stderr (one line).
void warn(const std::string& tool, const std::string& message);

}  // namespace vc
