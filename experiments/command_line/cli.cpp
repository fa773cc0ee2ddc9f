#include "cli.hpp"

#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "bat_command.hpp"
#include "bench_command.hpp"
#include "calibrate_cameras_command.hpp"
#include "calibrate_command.hpp"
#include "deploy_command.hpp"
#include "export_command.hpp"
#include "command.hpp"
#include "render_boards_command.hpp"
#include "reproduce_command.hpp"
#include "simulate_command.hpp"
#include "sweep_command.hpp"
#include "tasks_command.hpp"
#include "throw_command.hpp"
#include "throw_task_command.hpp"
#include "track_command.hpp"
#include "play_command.hpp"
#include "listen_command.hpp"
#include "react_command.hpp"
#include "tune_command.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

std::string subcommandList(const std::vector<Subcommand>& subcommands) {
  std::string names;
  for (const Subcommand& subcommand : subcommands) {
    if (!names.empty()) names += ", ";
    names += subcommand.app->get_name();
  }
  return names;
}

/// The first option of a parsed (sub)command given an empty value, as "prefix: --name", or "".
/// CLI11 reads an empty value as 0 for numbers (bench --jobs '' meant one job per core) and as
/// an empty path for files; no option of doggy takes an empty value.
std::string firstEmptyValue(const CLI::App& app, const std::string& prefix) {
  for (const CLI::Option* option : app.get_options()) {
    if (option->get_items_expected_min() == 0) continue;  // a flag
    for (const std::string& value : option->results()) {
      if (value.empty()) return fmt::format("{}: {}", prefix, option->get_name());
    }
  }
  for (const CLI::App* sub : app.get_subcommands()) {
    const std::string found = firstEmptyValue(*sub, prefix + " " + sub->get_name());
    if (!found.empty()) return found;
  }
  return {};
}

}  // namespace

int runDoggy(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app(
      "doggy: model-predictive-control research platform for the ball-batting robot Doggy "
      "(D. Schüthe, 2016).",
      "doggy");
  app.set_version_flag("--version", fmt::format("doggy {}", doggyVersion()),
                       "Print the version and exit");
  app.require_subcommand(1);
  app.footer(
      "Run 'doggy <subcommand> --help' for a subcommand's options.\n"
      "Exit status: 0 success; 1 the run failed (its outputs say why); 2 usage error (bad "
      "option, parameter or input file, an --out that cannot be written; nothing written).\n"
      "A command's files in --out are one set: a failed run leaves none of an earlier run's beside its own; "
      "one stopped by SIGINT or SIGTERM, or unable to write, leaves the earlier set as it was and no temporary "
      "file (docs/file-formats.md).");

  // One line per subcommand; each lives in its own <name>_command.cpp.
  std::vector<Subcommand> subcommands;
  subcommands.push_back(addSimulateCommand(app));
  subcommands.push_back(addCalibrateCommand(app));
  subcommands.push_back(addRenderBoardsCommand(app));
  subcommands.push_back(addCalibrateCamerasCommand(app));
  subcommands.push_back(addBatCommand(app));
  subcommands.push_back(addPilCommand(app));
  subcommands.push_back(addReproduceCommand(app));
  subcommands.push_back(addTasksCommand(app));
  subcommands.push_back(addThrowTaskCommand(app));
  subcommands.push_back(addTrackCommand(app));
  subcommands.push_back(addPlayCommand(app));
  subcommands.push_back(addThrowCommand(app));
  subcommands.push_back(addListenCommand(app));
  subcommands.push_back(addReactCommand(app));
  subcommands.push_back(addBenchCommand(app));
  subcommands.push_back(addTuneCommand(app));
  subcommands.push_back(addSweepCommand(app));
  subcommands.push_back(addExportCommand(app));
  subcommands.push_back(addDeployCommand(app));

  try {
    // Catch an unknown subcommand here: CLI11 would only say that one is required.
    if (argc > 1 && argv[1][0] != '-') {
      const std::string name = argv[1];
      bool known = false;
      for (const Subcommand& subcommand : subcommands) {
        known = known || subcommand.app->check_name(name);
      }
      if (!known) {
        err << fmt::format("doggy: unknown subcommand '{}' (available: {}); see 'doggy --help'\n",
                           name, subcommandList(subcommands));
        return kExitUsage;
      }
    }
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& request) {
    return app.exit(request, out, err);
  } catch (const CLI::CallForAllHelp& request) {
    return app.exit(request, out, err);
  } catch (const CLI::CallForVersion& request) {
    return app.exit(request, out, err);
  } catch (const CLI::ParseError& error) {
    // One line, named after the (nested) subcommand being parsed, instead of CLI11's two-line
    // message.
    const std::vector<CLI::App*> parsed = app.get_subcommands();
    std::string prefix = "doggy";
    for (std::vector<CLI::App*> level = parsed; !level.empty(); level = level.front()->get_subcommands()) {
      prefix += " " + level.front()->get_name();
    }
    const std::string help = prefix + " --help";
    if (parsed.empty() && dynamic_cast<const CLI::RequiredError*>(&error) != nullptr && argc <= 1) {
      err << fmt::format("doggy: a subcommand is required ({}); see 'doggy --help'\n",
                         subcommandList(subcommands));
    } else {
      err << fmt::format("{}: {}; see '{}'\n", prefix, error.what(), help);
    }
    return kExitUsage;
  }

  if (const std::string empty = firstEmptyValue(app, "doggy"); !empty.empty()) {
    err << fmt::format("{}: expected a value, got ''\n", empty);
    return kExitUsage;
  }

  const CommandStreams streams{out, err};
  for (const Subcommand& subcommand : subcommands) {
    if (subcommand.app->parsed()) {
      try {
        return subcommand.run(streams);
      } catch (const std::exception& error) {
        err << fmt::format("doggy {}: internal error: {}\n", subcommand.app->get_name(),
                           error.what());
        return kExitFailure;
      }
    }
  }
  err << "doggy: no subcommand ran; see 'doggy --help'\n";
  return kExitUsage;
}

}  // namespace doggy::experiments
