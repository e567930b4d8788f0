// `rowfeed step`: the terminal stepper (PLC online mode) on a simulated feeder run.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>

#include <editline/readline.h>

#include "tools/cli/app.hpp"
#include "tools/cli/commands.hpp"
#include "tools/stepper/stepper_session.hpp"

namespace rowfeed::tools {

namespace {

struct StepOptions {
  CommonOptions common;
  StepperSession::Options session;
  std::string script;
};

// readline's completion callbacks are plain C functions without a user pointer: the one
// interactive session is reached through this file-local pointer, set only while it runs.
StepperSession* g_completing = nullptr;
std::vector<std::string> g_matches;

char* match_generator(const char* /*text*/, int state) {
  if (state >= static_cast<int>(g_matches.size())) return nullptr;
  return strdup(g_matches[static_cast<std::size_t>(state)].c_str());
}

char** complete(const char* text, int start, int /*end*/) {
  rl_attempted_completion_over = 1;
  if (!g_completing) return nullptr;
  std::string line(rl_line_buffer, static_cast<std::size_t>(start));
  line += text;
  g_matches = g_completing->complete(line);
  return rl_completion_matches(text, match_generator);
}

int interactive(StepperSession& s) {
  g_completing = &s;
  rl_attempted_completion_function = complete;
  std::printf("rowfeed step: %s; 'help' lists the commands\n", "feeder on the simulated machine");
  while (!s.quit_requested()) {
    char* raw = readline("rowfeed> ");
    if (!raw) break;
    std::string line = raw;
    std::free(raw);
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    add_history(line.c_str());
    std::fputs(s.execute(line).c_str(), stdout);
    std::fflush(stdout);
  }
  g_completing = nullptr;
  return 0;
}

}  // namespace

void register_step(CLI::App& app) {
  auto o = std::make_shared<StepOptions>();
  auto* cmd = app.add_subcommand("step", "step through the feeder sequence: scan, break, force, why");
  add_common_options(*cmd, o->common);
  add_backend_options(*cmd, o->session.backend);
  cmd->add_option("--script", o->script, "read commands from this file (default: terminal or pipe)");
  cmd->add_option("--tray", o->session.tray_cells, "tray type: 72, 105 or 128")
      ->capture_default_str()
      ->check(CLI::IsMember({72, 105, 128}));
  cmd->add_option("--trays", o->session.trays, "trays in the magazine")->capture_default_str();
  cmd->add_option("--seed", o->session.seed, "seed of the run's random generator")->capture_default_str();
  cmd->callback([o] {
    apply_log_level(o->common.log_level);
    StepperSession s(config_folder(o->common), o->session);
    if (!o->script.empty()) {
      std::ifstream f(o->script);
      if (!f) throw rowfeed::ConfigError("step: cannot read script '" + o->script + "'");
      run_script(s, f, std::cout);
    } else if (isatty(STDIN_FILENO)) {
      interactive(s);
    } else {
      run_script(s, std::cin, std::cout);
    }
  });
}

}  // namespace rowfeed::tools
