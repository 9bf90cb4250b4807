#include "error.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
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

namespace {

// Edit distance of two keys (insertions, deletions, substitutions), for the suggestion.
size_t distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] != b[j - 1])});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace

std::string unknown_scene_key(const CLI::App& app, const std::string& key) {
  std::string best;
  size_t best_d = 0;
  for (const CLI::Option* o : app.get_options()) {
    if (o->get_group() != "Scene keys") continue;
    const std::string name = o->get_name().substr(2);  // "--run.threads" -> "run.threads"
    const size_t d = distance(key, name);
    if (best.empty() || d < best_d) best = name, best_d = d;
  }
  std::string m = "the scene file has a key that no scene has: " + key;
  // a typo is a few letters off; anything further is not worth naming
  if (!best.empty() && best_d <= std::max<size_t>(2, key.size() / 4))
    m += " (did you mean " + best + "?)";
  return m;
}

bool parse_cli(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
    return true;
  } catch (const CLI::ConfigError& e) {
    // CLI11 words an unknown key of the scene file as "INI was not able to parse KEY"
    const std::string prefix = "INI was not able to parse ", what = e.what();
    if (what.rfind(prefix, 0) != 0) throw;
    throw CLI::ConfigError(unknown_scene_key(app, what.substr(prefix.size())));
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
