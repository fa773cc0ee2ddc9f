#include "tasks_command.hpp"

#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "command_support.hpp"
#include "common_options.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/random_tasks.hpp"
#include "doggy/problems/task_set.hpp"
#include "doggy/robot/parameters.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

/// Large enough for any study, small enough that a typo (--n 1e9) fails at once.
constexpr int kMaxGeneratedTasks = 100000;

struct ResolvedTasksGenerate {
  std::filesystem::path out_file;
  std::string text;
};

std::filesystem::path orDefault(const std::filesystem::path& given, const std::filesystem::path& fallback) {
  return given.empty() ? fallback : given;
}

ResolvedTasksGenerate resolveTasksGenerate(const TasksGenerateOptions& options) {
  if (options.count < 1 || options.count > kMaxGeneratedTasks) {
    throw UsageError(fmt::format("--n: must be in [1, {}], got {}", kMaxGeneratedTasks, options.count));
  }
  const std::filesystem::path& out = options.out_file;
  if (out.empty()) throw UsageError("--out: the task-set file name is empty");
  // --force replaces a regular file only: never a link (even to a regular file), device, fifo,
  // socket or folder, whatever it points to.
  if (const std::string kind = nonRegularKind(out); kind == "a folder") {
    throw UsageError(fmt::format("--out: {} is a folder; name the task-set file to write", out.string()));
  } else if (!kind.empty()) {
    throw UsageError(fmt::format("--out: {} is {}, not a regular file; --force replaces regular files only",
                                 out.string(), kind));
  }
  std::error_code error;
  if (std::filesystem::exists(out, error) && !options.force) {
    throw UsageError(fmt::format("--out: {} exists; pass --force to replace it", out.string()));
  }
  const std::filesystem::path parent = out.parent_path().empty() ? std::filesystem::path(".") : out.parent_path();
  if (std::string problem = OutputDirectory::problemWith(parent); !problem.empty()) throw UsageError("--out: " + problem);

  const std::filesystem::path params_file = orDefault(options.params_file, robot::defaultParameterFile());
  const std::filesystem::path config_file = orDefault(options.config_file, problems::defaultBattingConfigFile());
  const robot::RobotParameters parameters = robot::loadParameters(params_file);
  const problems::BattingConfig config = problems::loadBattingConfig(config_file);
  const problems::RandomTaskRanges ranges{};
  const problems::TaskSet tasks = problems::randomTaskSet(parameters, options.count, options.seed, ranges);
  for (const problems::TaskSetEntry& entry : tasks) {
    try {
      problems::validateTask(entry.task, parameters.geometry, config.horizon_s, parameters.sample_time_s,
                             config.task_tolerances);
    } catch (const problems::TaskError& problem) {
      throw UsageError(fmt::format("{}: generated task '{}' does not fit this batting config: {}",
                                   config_file.string(), entry.id, problem.what()));
    }
  }
  // The non-default files are named, so the comment says what the tasks were drawn against.
  std::string sources;
  if (!options.params_file.empty()) sources += fmt::format(" --params {}", options.params_file.string());
  if (!options.config_file.empty()) sources += fmt::format(" --config {}", options.config_file.string());
  const std::string comment = fmt::format(
      "doggy task set, written by: doggy tasks generate --n {} --seed {}{}\n"
      "Random feasible batting tasks (problems/random_tasks.hpp): joint angles uniform in {} % of each\n"
      "joint's range mapped to p_d on the head sphere, v_d tangent to it with a speed uniform in\n"
      "[{}, {}] m/s, t_d uniform in [{}, {}] s; every task starts at rest at the zero pose.\n"
      "Columns: id, t_d (s), p_d (m, world frame), v_d (m/s); see problems/task_set.hpp.",
      options.count, options.seed, sources, 100.0 * ranges.joint_range_fraction, ranges.min_speed_mps,
      ranges.max_speed_mps, ranges.min_hit_time_s, ranges.max_hit_time_s);
  return ResolvedTasksGenerate{out, problems::formatTaskSet(tasks, comment)};
}

}  // namespace

int runTasksGenerate(const TasksGenerateOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, problems::ConfigError, UsageError>(
      "tasks generate", streams, [&options] { return resolveTasksGenerate(options); },
      [&](const ResolvedTasksGenerate& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("tasks", streams.err);
        // One file, not an output set: written aside and renamed over --out, nothing else touched.
        const std::filesystem::path parent = run.out_file.parent_path();
        std::error_code error;
        if (!parent.empty()) std::filesystem::create_directories(parent, error);
        if (error) {
          throw OutputError(fmt::format("{}: cannot create the folder: {}", parent.string(), error.message()));
        }
        AtomicFile file(run.out_file);
        file.write(run.text);
        file.commit();
        log->info("tasks generate: wrote {} tasks (seed {}) to {} in {:.2f} s", options.count, options.seed,
                 run.out_file.string(), secondsSince(started));
        return kExitOk;
      });
}

Subcommand addTasksCommand(CLI::App& parent) {
  CLI::App* tasks = parent.add_subcommand("tasks", "Task-set files (the input of 'doggy bench --tasks').");
  tasks->require_subcommand(1);
  CLI::App* generate = tasks->add_subcommand(
      "generate",
      "Write a task-set file of random feasible batting tasks (thesis §5.5.1 ranges: joint angles uniform in "
      "70 % of each joint range mapped to p_d, v_d tangent to the head sphere at 0.5-2 m/s, t_d in "
      "0.3-0.7 s), ids task-001..., every task from rest.");
  auto options = std::make_shared<TasksGenerateOptions>();
  generate->add_option("--n", options->count, fmt::format("number of tasks, in [1, {}]; default: {}",
                                                          kMaxGeneratedTasks, options->count))
      ->type_name("N");
  generate
      ->add_option("--seed", options->seed, "seed of the generator, a non-negative integer; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  generate
      ->add_option("--out", options->out_file,
                   "the task-set file to write (CSV, see problems/task_set.hpp); its folder is created if "
                   "missing; required")
      ->type_name("FILE")
      ->required();
  generate->add_flag("--force", options->force,
                    "replace --out if it exists and is a regular file (never a link, folder, device, fifo or "
                    "socket); default: refuse");
  generate
      ->add_option("--params", options->params_file,
                   fmt::format("robot parameter file (geometry and joint limits the tasks are drawn from); "
                               "default: {}",
                               robot::defaultParameterFile().string()))
      ->type_name("FILE");
  generate
      ->add_option("--config", options->config_file,
                   fmt::format("batting config whose horizon and tolerances every task must satisfy; default: {}",
                               problems::defaultBattingConfigFile().string()))
      ->type_name("FILE");
  generate->footer(
      "Exit status: 0 success; 1 the file could not be written; 2 bad option value, --out exists (without "
      "--force) or is not a regular file (a folder, link, device, fifo or socket), a folder that cannot be "
      "written, bad parameter file or batting config (nothing is written).");

  return Subcommand{tasks, [options, generate](const CommandStreams& streams) {
                      if (!generate->parsed()) {
                        streams.err << "doggy tasks: a subcommand is required (generate); see 'doggy tasks --help'\n";
                        return kExitUsage;
                      }
                      return runTasksGenerate(*options, streams);
                    }};
}

}  // namespace doggy::experiments
