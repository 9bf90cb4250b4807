#include "error.hpp"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "signals.hpp"

namespace vc {

static std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

int run_tool(const std::string& tool, const std::function<int()>& body) {
  signals::install(tool);
  try {
    return body();
  } catch (const Interrupted& e) {
    std::cerr << tool << ": " << one_line(e.what()) << "\n";
    return e.status;
  } catch (const CLI::ParseError& e) {
    // --help and --version are "errors" in CLI11 with exit code 0.
    if (e.get_exit_code() == 0) return 0;
    std::cerr << tool << ": error: " << one_line(e.what()) << " (see --help)\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << tool << ": error: " << one_line(e.what()) << "\n";
    return 1;
  }
}

bool parse_cli(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
    return true;
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() != 0) throw;
    app.exit(e);  // --help / --help-all: prints the usage on stdout
    return false;
  }
}

void warn(const std::string& tool, const std::string& message) {
  std::cerr << tool << ": warning: " << one_line(message) << "\n";
}

}  // namespace vc
