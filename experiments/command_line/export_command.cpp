#include "export_command.hpp"

#include <algorithm>
#include <memory>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include "command_support.hpp"
#include "csv_writer.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/dynamics.hpp"
#include "doggy/robot/kinematics.hpp"
#include "doggy/solvers/firmware_export.hpp"
#include "doggy/solvers/policy_guard.hpp"
#include "doggy/solvers/solver.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "policy_frames.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

struct ResolvedExport {
  robot::RobotParameters parameters;
  problems::BattingConfig config;
  problems::Task task;
  std::filesystem::path out_dir;
};

ResolvedExport resolveExport(const ExportOptions& options) {
  const std::vector<std::string> solvers = solvers::registeredSolverNames();
  if (std::find(solvers.begin(), solvers.end(), options.solver) == solvers.end()) {
    throw UsageError(fmt::format("--solver: unknown solver '{}'", options.solver));
  }
  if (options.format != "frames" && options.format != "header") {
    throw UsageError(fmt::format("--format: must be frames or header, got '{}'", options.format));
  }
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
  problems::Task task = resolveTask(options.task);
  robot::RobotParameters parameters = loadCommonParameters(options.common);
  problems::BattingConfig config = problems::loadBattingConfig(
      options.config_file.empty() ? problems::defaultBattingConfigFile() : options.config_file);
  if (task) {
    problems::validateTask(*task, parameters.geometry, config.horizon_s, parameters.sample_time_s,
                           config.task_tolerances);
  }
  return ResolvedExport{std::move(parameters), std::move(config), std::move(task), options.common.out_dir};
}

void writePolicyCsv(const OutputDirectory& out, const solvers::AffinePolicy& policy) {
  std::vector<std::string> columns = {"step"};
  for (int i = 1; i <= 3; ++i) columns.push_back(fmt::format("u_ff_{}_Nm", i));
  for (int i = 1; i <= 3; ++i) {
    for (int j = 1; j <= fw::kControlStates; ++j) columns.push_back(fmt::format("K_{}_{}", i, j));
  }
  for (int j = 1; j <= fw::kControlStates; ++j) columns.push_back(fmt::format("x_ref_{}", j));
  AtomicFile file = out.open("policy.csv");
  CsvWriter csv(file, columns);
  for (int n = 0; n < policy.steps(); ++n) {
    const fw::GainStep step = solvers::gainStep(policy, n);
    csv.add(static_cast<std::int64_t>(n));
    for (float u : step.u_ff_Nm) csv.add(static_cast<double>(u));
    for (const auto& row : step.gain) {
      for (float k : row) csv.add(static_cast<double>(k));
    }
    for (float x : step.x_ref) csv.add(static_cast<double>(x));
    csv.endRow();
  }
  file.commit();
}

/// Every file doggy export can write (either format): the output set.
const std::vector<std::string> kExportOutputs = {"policy.frames", "doggy_config.h", "doggy_gains.h", "policy.csv",
                                                 "summary.json"};

/// A run with no policy to export: a set of summary.json alone, so that no policy file of an
/// earlier export stays in the folder for doggy deploy to play.
int commitWithoutPolicy(OutputDirectory& out, Summary& summary) {
  summary["steps"] = 0;
  summary["files"] = nlohmann::ordered_json::array();
  writeSummary(out, summary);
  out.commit();
  return kExitFailure;
}

int exportPolicy(const ExportOptions& options, const ResolvedExport& run, spdlog::logger& log, Clock::time_point started) {
  problems::BattingProblem problem(run.parameters, run.config, run.task);
  const std::unique_ptr<solvers::Solver> solver = solvers::makeSolver(options.solver);
  solver->setup(problem);
  const solvers::SolveResult& solved = solver->solve(solvers::State::Zero());

  Summary summary;
  summary["command"] = "export";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = solvers::toString(solved.status);
  summary["message"] = solved.message;
  summary["solver"] = options.solver;
  summary["task"] = describeTask(run.task);
  summary["format"] = options.format;

  OutputDirectory out = OutputDirectory::create(run.out_dir, kExportOutputs);
  if (!solvers::hasPolicy(solved.status)) {
    log.error("export: {} returned no policy: {}: {}", options.solver, solvers::toString(solved.status), solved.message);
    return commitWithoutPolicy(out, summary);
  }
  // The firmware plays the whole policy: every step is held to the guard's tight bounds.
  const solvers::PolicyAssessment guard = solvers::assessPolicy(problem.hardConstraints(), solved, 0);
  summary["policy_guard"] = {{"verdict", solvers::toString(guard.refusal)},
                             {"joint_excess_rad", guard.played_joint_excess_rad},
                             {"feed_forward_max_Nm", guard.played_feed_forward_Nm}};
  if (!guard.accepted()) {
    summary["status"] = "policy refused";
    summary["message"] = "the policy guard refused the policy: " + guard.detail;
    log.error("export: the policy guard refused {}'s policy: {}", options.solver, guard.detail);
    return commitWithoutPolicy(out, summary);
  }
  const solvers::AffinePolicy& policy = solved.policy;
  const fw::FirmwareConfig config = solvers::firmwareConfig(run.parameters);
  std::vector<std::string> files;
  std::size_t bytes = 0;
  if (options.format == "frames") {
    const std::string frames = encodePolicyFrames(policyFrames(config, policy), 0xD0C0E7U);
    out.writeFile("policy.frames", frames);
    files.emplace_back("policy.frames");
    bytes = frames.size();
  } else {
    const std::string config_header = solvers::firmwareConfigHeader(config, "compiledInConfig");
    const std::string gains_header = solvers::gainScheduleHeader(policy, "doggy_gains");
    out.writeFile("doggy_config.h", config_header);
    out.writeFile("doggy_gains.h", gains_header);
    files = {"doggy_config.h", "doggy_gains.h"};
    bytes = config_header.size() + gains_header.size();
  }
  writePolicyCsv(out, policy);
  files.emplace_back("policy.csv");
  summary["steps"] = policy.steps();
  summary["sample_time_s"] = policy.sample_time_s;
  summary["files"] = files;
  summary["bytes"] = bytes;
  summary["predicted_cost"] = solved.cost;
  if (run.task) {
    const int hit = problems::hitStep(*run.task, run.parameters.sample_time_s);
    const solvers::State& x = solved.states[static_cast<std::size_t>(hit)];
    const robot::RigidChain chain = robot::makeRigidChain(run.parameters);
    summary["predicted_position_error_m"] =
        (chain.headPosition(x.segment<3>(robot::RigidModel::kQ)) - run.task->position_m).norm();
  } else {
    summary["predicted_position_error_m"] = nullptr;
  }
  files.emplace_back("summary.json");
  writeSummary(out, summary);
  out.commit();
  log.info("export: {} {} ({} steps, {}); wrote {} in {} ({} bytes) in {:.2f} s", options.solver,
           solvers::toString(solved.status), policy.steps(), describeTask(run.task), fmt::join(files, ", "),
           run.out_dir.string(), bytes, secondsSince(started));
  return kExitOk;
}

}  // namespace

int runExport(const ExportOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, problems::ConfigError, problems::TaskError, UsageError>(
      "export", streams, [&options] { return resolveExport(options); },
      [&](const ResolvedExport& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("export", streams.err);
        return exportPolicy(options, run, *log, started);
      });
}

Subcommand addExportCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "export",
      "Solve one batting task from rest and write the policy for the firmware: policy.frames (the link's "
      "CONFIG and GAINS frames, played by 'doggy deploy') or C++ headers the firmware compiles in "
      "(--format header, the thesis' hard-coded gains, §5.5.4), plus policy.csv and summary.json.");
  auto options = std::make_shared<ExportOptions>();
  addCommonOptions(*command, options->common, kExportDefaultOutDir);
  addTaskOptions(*command, options->task);
  command
      ->add_option("--config", options->config_file,
                   fmt::format("batting config file; default: {}", problems::defaultBattingConfigFile().string()))
      ->type_name("FILE");
  addChoiceOption(*command, "--solver", options->solver, solvers::registeredSolverNames(),
                  "solver whose policy is exported (every solver yields TVLQR feedback gains); default: tloc-ls "
                  "(converged: an open-loop policy gains nothing from MPC's repeated solves)");
  addChoiceOption(*command, "--format", options->format, {"frames", "header"},
                  "frames: policy.frames for doggy deploy; header: doggy_config.h and doggy_gains.h; default: frames");
  command->footer(
      "Exit status: 0 success; 1 the solver returned no policy or the policy guard refused it (summary.json alone "
      "says why: no policy file is written, and none of an earlier export stays in --out) or an output could not "
      "be written; 2 bad option value, parameter file, batting config or task, or an --out that cannot be "
      "written (nothing is written).");
  return Subcommand{command, [options](const CommandStreams& streams) { return runExport(*options, streams); }};
}

}  // namespace doggy::experiments
