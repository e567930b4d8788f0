// rowfeed: the one program. This file only parses the command line and turns failures into
// one clear line; each subcommand (cmd_*.cpp) is its own composition root.
#include <cstdio>
#include <cerrno>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "tools/reports/atomic_file.hpp"
#include "cmd_dem.hpp"
#include "tools/cli/commands.hpp"
#include "common/config_error.hpp"
#include "common/nearest.hpp"

namespace {

// Exit codes: 0 done, 2 bad input (usage, configuration, a refused command), 3 the run ended
// in an alarm, 4 a failed write.
constexpr int kBadInput = 2;
constexpr int kWriteFailed = 4;

// The table a run prints is an output too: stdout that cannot be written (a full disk,
// /dev/full) is a failed write, not a success. Returns rc, or 4 with one line.
int checked_stdout(int rc) {
  errno = 0;
  if (std::fflush(stdout) == 0 && !std::ferror(stdout)) return rc;
  std::fprintf(stderr, "rowfeed: stdout: cannot write%s%s\n", errno ? ": " : "", errno ? std::strerror(errno) : "");
  return kWriteFailed;
}

// CLI11's messages may span lines; ours are one.
std::string one_line(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  for (std::size_t k; (k = s.find('\n')) != std::string::npos;) s.replace(k, 1, "; ");
  return s;
}

std::string subcommand_list(const CLI::App& app) {
  std::string list;
  for (const auto* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    list += (list.empty() ? "" : ", ") + sub->get_name();
  return list;
}

// "rowfeed frob": say which word is not a subcommand, the nearest one, and list them all.
// Options before the subcommand (--help, --version) are CLI11's.
bool unknown_subcommand(const CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return false;
  std::vector<std::string> names;
  for (const auto* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    if (sub->get_name() == argv[1]) return false;
    names.push_back(sub->get_name());
  }
  const auto near = rowfeed::nearest_names(argv[1], names, 1);
  std::fprintf(stderr, "rowfeed: unknown subcommand '%s'%s; subcommands: %s\n", argv[1],
               near.empty() ? "" : (" (did you mean '" + near.front() + "'?)").c_str(),
               subcommand_list(app).c_str());
  return true;
}

// No option of rowfeed means anything with an empty value (--json "" silently wrote
// nothing, --recipe "" took the default): refuse it on every option that takes a value.
void refuse_empty_values(CLI::App& app) {
  for (CLI::Option* opt : app.get_options())
    if (opt->get_type_size_max() > 0)
      opt->check(CLI::Validator([](std::string& v) { return v.empty() ? std::string("an empty value") : std::string(); },
                                ""));
  for (CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) refuse_empty_values(*sub);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"RowFeed: PLC-style firmware simulator of a whole-row seedling-feeding device"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "rowfeed 0.1.0");
  rowfeed::tools::register_run(app);
  rowfeed::tools::register_cycletest(app);
  rowfeed::tools::register_faults(app);
  rowfeed::tools::register_step(app);
  rowfeed::tools::register_trace(app);
  rowfeed::tools::register_plot(app);
  rowfeed::tools::register_dem_commands(app);
  rowfeed::tools::register_bench(app);
  rowfeed::tools::register_plant_server(app);
  rowfeed::tools::register_sweep(app);
  rowfeed::tools::register_log(app);
  refuse_empty_values(app);
  if (unknown_subcommand(app, argc, argv)) return kBadInput;
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);  // --help, --help-all, --version: printed, exit 0
  } catch (const CLI::RuntimeError& e) {
    return checked_stdout(e.get_exit_code());  // a subcommand's own exit code (3: the run ended in an alarm)
  } catch (const CLI::RequiredError& e) {
    // The deepest subcommand given ("rowfeed bench"): if it wants one below it, list those.
    const CLI::App* given = &app;
    std::string path = "rowfeed";
    while (!given->get_subcommands().empty()) {
      given = given->get_subcommands().front();
      path += " " + given->get_name();
    }
    if (given->get_require_subcommand_min() > 0 && given->get_subcommands().empty()) {
      std::fprintf(stderr, "%s: a subcommand is required; subcommands: %s\n", path.c_str(),
                   subcommand_list(*given).c_str());
      return kBadInput;
    }
    std::fprintf(stderr, "rowfeed: %s\n", one_line(e.what()).c_str());
    return kBadInput;
  } catch (const CLI::ParseError& e) {
    // A usage error: one line, exit 2 (CLI11's own codes 105, 106, 109 … and its second line
    // "Run with --help" are not used).
    std::fprintf(stderr, "rowfeed: %s\n", one_line(e.what()).c_str());
    return kBadInput;
  } catch (const rowfeed::ConfigError& e) {
    std::fprintf(stderr, "rowfeed: %s\n", one_line(e.what()).c_str());
    return kBadInput;
  } catch (const rowfeed::tools::WriteError& e) {
    std::fprintf(stderr, "rowfeed: %s\n", one_line(e.what()).c_str());  // a run-time failure outside the machine
    return kWriteFailed;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rowfeed: error: %s\n", one_line(e.what()).c_str());
    return kBadInput;
  }
  return checked_stdout(0);
}
