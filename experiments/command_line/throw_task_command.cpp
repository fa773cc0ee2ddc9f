#include "throw_task_command.hpp"

#include <algorithm>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "command_support.hpp"
#include "csv_writer.hpp"
#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/throws.hpp"
#include "doggy/ball_task/ball_task.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

/// Large enough for any study, small enough that a typo (--throws 1e9) fails at once.
constexpr int kMaxThrows = 100000;
constexpr double kNotDefined = std::numeric_limits<double>::quiet_NaN();

/// One throw and what became of it.
struct ThrowOutcome {
  ball::Throw thrown;
  ball_task::HitPlan plan;
};

struct ResolvedThrowTask {
  std::filesystem::path ball_file;
  std::filesystem::path out_dir;
  std::vector<ThrowOutcome> outcomes;
};

/// Every throw and its plan, computed before anything is written: ranges that admit no throw of
/// a kind are the ball file's fault (a usage error), found before the output folder is touched.
std::vector<ThrowOutcome> planThrows(const ThrowTaskOptions& options, const robot::RobotParameters& robot,
                                     const ball::BallParameters& ball, const problems::BattingConfig& batting,
                                     const std::filesystem::path& ball_file) {
  const ball::ThrowGenerator generator(ball, robot);
  const ball_task::HitPlanner planner(ball, robot, batting);
  std::vector<ThrowOutcome> outcomes;
  outcomes.reserve(static_cast<std::size_t>(options.throws));
  try {
    for (int i = 0; i < options.throws; ++i) {
      ball::Throw thrown = generator.generate(options.seed, i);
      ball_task::HitPlan plan = planner.plan(thrown.release, thrown.return_target_m);
      outcomes.push_back(ThrowOutcome{std::move(thrown), std::move(plan)});
    }
  } catch (const ball::ThrowError& error) {
    throw UsageError(fmt::format("{}: {}", ball_file.string(), error.what()));
  }
  return outcomes;
}

ResolvedThrowTask resolveThrowTask(const ThrowTaskOptions& options) {
  if (options.throws < 1 || options.throws > kMaxThrows) {
    throw UsageError(fmt::format("--throws: must be in [1, {}], got {}", kMaxThrows, options.throws));
  }
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
  const std::filesystem::path ball_file = options.ball_file.empty() ? ball::defaultBallFile() : options.ball_file;
  const std::filesystem::path config_file =
      options.config_file.empty() ? problems::defaultBattingConfigFile() : options.config_file;
  const robot::RobotParameters robot = robot::loadParameters(options.common.params_file);
  const ball::BallParameters ball = ball::loadBallParameters(ball_file);
  const problems::BattingConfig batting = problems::loadBattingConfig(config_file);
  // The planner's own check: the horizon must hold the shortest lead time.
  try {
    const ball_task::HitPlanner planner(ball, robot, batting);
  } catch (const std::invalid_argument& error) {
    throw UsageError(fmt::format("{}: horizon_s: {}", config_file.string(), error.what()));
  }
  return ResolvedThrowTask{ball_file, options.common.out_dir, planThrows(options, robot, ball, batting, ball_file)};
}

std::vector<std::string> throwsColumns() {
  return {"throw", "aimed", "thrower_x_m", "thrower_y_m", "thrower_z_m", "release_vx_m_per_s", "release_vy_m_per_s",
          "release_vz_m_per_s", "flight_time_s", "status", "contact_time_s", "issue_time_s", "t_d_s", "p_d_x_m",
          "p_d_y_m", "p_d_z_m", "v_d_x_mps", "v_d_y_mps", "v_d_z_mps", "target_x_m", "target_y_m", "target_z_m",
          "landing_x_m", "landing_y_m", "landing_z_m", "landing_error_m", "normal_dot_radial", "sticking", "reason"};
}

/// The CSV has no quoting: a reason's commas become semicolons.
std::string csvText(std::string text) {
  std::replace(text.begin(), text.end(), ',', ';');
  std::replace(text.begin(), text.end(), '"', '\'');
  return text.empty() ? "-" : text;
}

void writeRow(CsvWriter& csv, const ball::Throw& t, const ball_task::HitPlan& plan) {
  const Eigen::Vector3d nan3 = Eigen::Vector3d::Constant(kNotDefined);
  const bool timed = plan.contact.has_value();
  const bool chosen = plan.choice.has_value();
  csv.add(static_cast<std::int64_t>(t.index)).add(static_cast<std::int64_t>(t.aimed ? 1 : 0));
  csv.add(t.thrower_m).add(t.release.velocity_m_per_s).add(t.flight_time_s);
  csv.addText(ball_task::statusName(plan.status));
  csv.add(plan.contact ? plan.contact->time_s : kNotDefined);
  csv.add(timed ? plan.issue_time_s : kNotDefined).add(timed ? plan.task.hit_time_s : kNotDefined);
  csv.add(plan.contact ? plan.contact->head_centre_m : nan3);
  csv.add(chosen ? plan.task.velocity_mps : nan3);
  csv.add(t.return_target_m);
  csv.add(chosen && plan.choice->landing ? plan.choice->landing->state.position_m : nan3);
  csv.add(chosen ? plan.choice->landing_error_m : kNotDefined);
  csv.add(timed ? plan.contact->normal_dot_radial : kNotDefined);
  csv.add(chosen ? static_cast<std::int64_t>(plan.choice->rebound.sticking ? 1 : 0) : std::int64_t{-1});
  csv.addText(csvText(plan.reason));
  csv.endRow();
}


/// What the issued tasks add up to.
struct TaskFigures {
  std::vector<double> landing_errors_m;
  std::vector<double> head_speeds_mps;
  std::vector<double> needed_speeds_mps;  ///< head_too_slow: the |v_d| the nearest landing on target needs
  int aimed_tasks = 0;
};

Summary makeSummary(const ThrowTaskOptions& options, const ResolvedThrowTask& run,
                    const std::map<ball_task::HitStatus, int>& counts, int aimed, const TaskFigures& tasks) {
  Summary summary;
  summary["command"] = "throw-task";
  summary["version"] = doggyVersion();
  summary["seed"] = options.seed;
  summary["throws"] = options.throws;
  summary["aimed"] = aimed;
  summary["ball_file"] = run.ball_file.string();
  Summary by_status = Summary::object();
  for (int s = 0; s <= static_cast<int>(ball_task::HitStatus::kTaskCheckFailed); ++s) {
    const auto status = static_cast<ball_task::HitStatus>(s);
    by_status[std::string(ball_task::statusName(status))] = counts.contains(status) ? counts.at(status) : 0;
  }
  summary["statuses"] = by_status;
  summary["tasks"] = tasks.landing_errors_m.size();
  summary["aimed_tasks"] = tasks.aimed_tasks;
  summary["aimed_task_rate"] = aimed > 0 ? static_cast<double>(tasks.aimed_tasks) / aimed : kNotDefined;
  summary["landing_error_median_m"] = lowerQuantile(tasks.landing_errors_m, 0.5);
  summary["landing_error_p95_m"] = lowerQuantile(tasks.landing_errors_m, 0.95);
  summary["landing_error_max_m"] = lowerQuantile(tasks.landing_errors_m, 1.0);
  summary["head_speed_min_mps"] = lowerQuantile(tasks.head_speeds_mps, 0.0);
  summary["head_speed_median_mps"] = lowerQuantile(tasks.head_speeds_mps, 0.5);
  summary["head_speed_p95_mps"] = lowerQuantile(tasks.head_speeds_mps, 0.95);
  summary["head_speed_max_mps"] = lowerQuantile(tasks.head_speeds_mps, 1.0);
  summary["too_slow_needed_speed_median_mps"] = lowerQuantile(tasks.needed_speeds_mps, 0.5);
  summary["status"] = "ok";
  return summary;
}

int throwTask(const ThrowTaskOptions& options, const ResolvedThrowTask& run, spdlog::logger& log,
              Clock::time_point started) {
  OutputDirectory out = OutputDirectory::create(run.out_dir, {"throws.csv", "summary.json"});
  AtomicFile csv_file = out.open("throws.csv");
  CsvWriter csv(csv_file, throwsColumns());
  std::map<ball_task::HitStatus, int> counts;
  TaskFigures tasks;
  int aimed = 0;
  for (const auto& [t, plan] : run.outcomes) {
    writeRow(csv, t, plan);
    ++counts[plan.status];
    aimed += t.aimed ? 1 : 0;
    if (plan.status == ball_task::HitStatus::kHeadTooSlow) tasks.needed_speeds_mps.push_back(plan.task.velocity_mps.norm());
    if (plan.status != ball_task::HitStatus::kHit) continue;
    tasks.landing_errors_m.push_back(plan.choice->landing_error_m);
    tasks.head_speeds_mps.push_back(plan.task.velocity_mps.norm());
    tasks.aimed_tasks += t.aimed ? 1 : 0;
  }
  csv_file.commit();
  writeSummary(out, makeSummary(options, run, counts, aimed, tasks));
  out.commit();
  log.info("throw-task: {} throws ({} aimed), {} tasks issued; wrote {} (throws.csv, summary.json) in {:.2f} s",
           options.throws, aimed, tasks.landing_errors_m.size(), out.path().string(), secondsSince(started));
  return kExitOk;
}

}  // namespace

int runThrowTask(const ThrowTaskOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, ball::BallFileError, problems::ConfigError, UsageError>(
      "throw-task", streams, [&options] { return resolveThrowTask(options); },
      [&](const ResolvedThrowTask& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("throw-task", streams.err);
        return throwTask(options, run, *log, started);
      });
}

Subcommand addThrowTaskCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "throw-task",
      "Generate throws (robot/ball: thrower, release, flight with drag) and turn each into a batting task "
      "(t_d, p_d, v_d) or the reason it gets none; write throws.csv and summary.json.");
  auto options = std::make_shared<ThrowTaskOptions>();
  addCommonOptions(*command, options->common, "doggy-out/throw-task");
  command->add_option("--seed", options->seed, "seed of the throw generator, a non-negative integer; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  command
      ->add_option("--throws", options->throws,
                   fmt::format("number of throws, in [1, {}]; default: {}", kMaxThrows, options->throws))
      ->type_name("N");
  addBallOption(*command, options->ball_file);
  addBattingConfigOption(*command, options->config_file, "whose horizon and tolerances every task must satisfy");
  command->footer(
      "Exit status: 0 success; 1 an output could not be written; 2 bad option value, a folder that cannot be "
      "written, bad ball file (or throw ranges that admit no throw), parameter file or batting config "
      "(nothing is written).");
  return Subcommand{command, [options](const CommandStreams& streams) { return runThrowTask(*options, streams); }};
}

}  // namespace doggy::experiments
