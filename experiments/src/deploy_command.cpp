#include "deploy_command.hpp"

#include <chrono>
#include <memory>
#include <optional>
#include <random>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "command_support.hpp"
#include "csv_writer.hpp"
#include "doggy/fw/gain_schedule.hpp"
#include "firmware_session.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "policy_frames.hpp"
#include "serial_port.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

struct ResolvedDeploy {
  PolicyFrames frames;
  std::unique_ptr<SerialPort> port;
};

ResolvedDeploy resolveDeploy(const DeployOptions& options) {
  if (!isSupportedBaud(options.baud)) throw UsageError(fmt::format("--baud: unsupported rate {}", options.baud));
  if (options.lead_samples < 1 || options.lead_samples > 2500) {
    throw UsageError(fmt::format("--lead-samples: must be in [1, 2500], got {}", options.lead_samples));
  }
  if (!(options.state_timeout_s > 0.0 && options.state_timeout_s <= 60.0)) {
    throw UsageError(fmt::format("--state-timeout: must be in (0, 60] s, got {}", options.state_timeout_s));
  }
  if (std::string problem = OutputDirectory::problemWith(options.out_dir); !problem.empty()) throw UsageError(problem);
  ResolvedDeploy run;
  try {
    run.frames = readPolicyFrames(options.policy_file);
  } catch (const PolicyFileError& error) {
    throw UsageError(error.what());
  }
  try {
    run.port = std::make_unique<SerialPort>(options.port, options.baud);
  } catch (const SerialPortError& error) {
    throw UsageError(error.what());
  }
  return run;
}

const char* modeName(fw::Mode mode) {
  switch (mode) {
    case fw::Mode::kIdle: return "idle";
    case fw::Mode::kSchedule: return "schedule";
    case fw::Mode::kFallback: return "fallback";
  }
  return "unknown";
}

std::vector<std::string> stateColumns() {
  std::vector<std::string> columns = {"sample", "mode", "fallback_reason"};
  for (int i = 0; i < fw::kEstimatorStates; ++i) columns.push_back(fmt::format("x_{}", i + 1));
  for (int i = 1; i <= 3; ++i) columns.push_back(fmt::format("pwm_{}", i));
  columns.emplace_back("brake_duty");
  return columns;
}

int deploy(const DeployOptions& options, ResolvedDeploy& run, spdlog::logger& log, Clock::time_point started) {
  const auto timeout = std::chrono::milliseconds(static_cast<long>(options.state_timeout_s * 1000.0));
  std::mt19937 boot(static_cast<std::uint32_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
  FirmwareSession session(*run.port, static_cast<std::uint32_t>(boot()), timeout);
  std::vector<fw::StateMessage> states;
  Summary summary;
  summary["command"] = "deploy";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = "failure";
  summary["message"] = "";
  summary["device"] = options.port.string();
  summary["baud"] = options.baud;
  summary["policy"] = options.policy_file.string();
  const int steps = run.frames.steps();
  summary["steps"] = steps;

  std::string failure;
  std::uint32_t start = 0;
  std::size_t next_frame = 0;
  int in_schedule = 0, in_fallback = 0;
  try {
    std::optional<fw::StateMessage> state = session.nextState(timeout);
    if (!state) {
      throw LinkError(fmt::format("no STATE from {} within {} s: is the firmware running, is the baud rate right?",
                                  run.port->describe(), options.state_timeout_s));
    }
    states.push_back(*state);
    if (state->mode != fw::Mode::kIdle) {
      throw LinkError(fmt::format("the firmware is in mode {}; deploy starts only from idle", modeName(state->mode)));
    }
    session.configure(run.frames.config);
    start = state->sample + static_cast<std::uint32_t>(options.lead_samples);
    const std::uint32_t end = start + static_cast<std::uint32_t>(steps);
    log.info("deploy: {} is at sample {}, idle; the policy's {} steps play at samples {}..{}", run.port->describe(),
             state->sample, steps, start, end - 1);
    bool mode_sent = false;
    std::uint32_t latest = state->sample;
    std::uint32_t last_sent = latest;
    for (;;) {
      // Just in time: a frame once the device is within 2·N_up + 10 samples of its first step, so
      // the schedule reaches at most 30 samples ahead (it holds 32).
      while (next_frame < run.frames.gains.size()) {
        fw::GainsMessage frame = run.frames.gains[next_frame];
        frame.first_sample += start;
        if (static_cast<std::int32_t>(frame.first_sample - latest) > 2 * fw::kSamplesPerUpdate + 10) break;
        session.sendGains(frame);
        last_sent = latest;
        ++next_frame;
        if (!mode_sent) {
          session.setMode(fw::Mode::kSchedule);
          mode_sent = true;
        }
      }
      // The firmware's link timeout counts silence: a heartbeat every camera period keeps it
      // alive while no frame is due (before the first and after the last).
      if (static_cast<std::int32_t>(latest - last_sent) >= fw::kSamplesPerUpdate) {
        session.heartbeat(latest);
        last_sent = latest;
      }
      state = session.nextState(timeout);
      if (!state) {
        throw LinkError(fmt::format("{} fell silent for {} s at sample {}", run.port->describe(),
                                    options.state_timeout_s, latest));
      }
      // Every STATE that has arrived, so the frames go out against the device's newest sample.
      for (; state; state = session.nextState(std::chrono::milliseconds(0))) {
        states.push_back(*state);
        latest = state->sample;
        const bool playing =
            static_cast<std::int32_t>(latest - start) >= 0 && static_cast<std::int32_t>(latest - end) < 0;
        if (playing && state->mode == fw::Mode::kSchedule) ++in_schedule;
        if (playing && state->mode == fw::Mode::kFallback) ++in_fallback;
      }
      if (static_cast<std::int32_t>(latest - end) >= 0) break;
    }
    session.setMode(fw::Mode::kFallback);  // hold the rest pose after the last step
    // A few samples more, so the log shows the firmware taking the request.
    for (int i = 0; i < 10; ++i) {
      state = session.nextState(timeout);
      if (!state) break;
      states.push_back(*state);
    }
  } catch (const LinkError& error) {
    failure = error.what();
  }

  if (failure.empty() && in_schedule < steps) {
    failure = fmt::format("the firmware played only {} of the policy's {} steps in schedule mode ({} in fallback; "
                          "did it take the CONFIG frame?)",
                          in_schedule, steps, in_fallback);
  } else if (failure.empty() && in_fallback > 0) {
    failure = fmt::format("the firmware fell back during {} of the policy's {} samples (last reason {})", in_fallback,
                          steps, static_cast<int>(states.back().fallback_reason));
  }
  const OutputDirectory out = OutputDirectory::create(options.out_dir);
  {
    AtomicFile file = out.open("states.csv");
    CsvWriter csv(file, stateColumns());
    for (const fw::StateMessage& s : states) {
      csv.add(static_cast<std::int64_t>(s.sample));
      csv.add(static_cast<std::int64_t>(s.mode));
      csv.add(static_cast<std::int64_t>(s.fallback_reason));
      for (float x : s.x_estimate) csv.add(static_cast<double>(x));
      for (float p : s.pwm) csv.add(static_cast<double>(p));
      csv.add(static_cast<double>(s.brake_duty));
      csv.endRow();
    }
    file.commit();
  }
  summary["status"] = failure.empty() ? "ok" : "failure";
  summary["message"] = failure;
  summary["start_sample"] = start;
  summary["frames_sent"] = next_frame;
  summary["bytes_sent"] = session.bytesSent();
  summary["bytes_received"] = session.bytesReceived();
  summary["states_received"] = states.size();
  summary["samples_in_schedule"] = in_schedule;
  summary["samples_in_fallback"] = in_fallback;
  summary["last_fallback_reason"] = states.empty() ? 0 : static_cast<int>(states.back().fallback_reason);
  if (!states.empty()) {
    const fw::FirmwareCounters& c = states.back().counters;
    summary["counters"] = {{"frames_accepted", c.frames_accepted}, {"messages_rejected", c.messages_rejected},
                           {"gain_steps_accepted", c.gain_steps_accepted}, {"gain_steps_stale", c.gain_steps_stale},
                           {"fallbacks", c.fallbacks}, {"estimator_resets", c.estimator_resets}};
  }
  writeSummary(out, summary);
  if (!failure.empty()) {
    log.error("deploy: {}", failure);
    return kExitFailure;
  }
  log.info("deploy: played {} steps ({} frames, {} bytes sent, {} STATE received); wrote states.csv, summary.json "
           "in {} in {:.2f} s",
           steps, next_frame, session.bytesSent(), states.size(), options.out_dir.string(), secondsSince(started));
  return kExitOk;
}

}  // namespace

int runDeploy(const DeployOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<UsageError>(
      "deploy", streams, [&options] { return resolveDeploy(options); },
      [&](ResolvedDeploy& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("deploy", streams.err);
        return deploy(options, run, *log, started);
      });
}

Subcommand addDeployCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "deploy",
      "Play a policy file (doggy export) on a microcontroller running the doggy firmware over a serial device: "
      "CONFIG, then the GAINS frames just in time against the device's 250 Hz clock, then MODE fallback (hold "
      "the rest pose). Writes states.csv and summary.json into --out.");
  auto options = std::make_shared<DeployOptions>();
  command->add_option("--port", options->port, "the serial device (e.g. /dev/ttyUSB0); required")
      ->type_name("DEVICE")
      ->required();
  command->add_option("--policy", options->policy_file, "the policy file (policy.frames of doggy export); required")
      ->type_name("FILE")
      ->required();
  command->add_option("--baud", options->baud, "baud rate (8N1, no flow control); the GAINS traffic needs 1.5 Mbaud or more (docs/link-protocol.md); default: 2000000")->type_name("N");
  command
      ->add_option("--lead-samples", options->lead_samples,
                   "samples from the device's first STATE to the policy's first step, in [1, 2500]; default: 25")
      ->type_name("N");
  command
      ->add_option("--state-timeout", options->state_timeout_s,
                   "seconds without a STATE that end the deploy, in (0, 60]; default: 2")
      ->type_name("SECONDS");
  command->add_option("--out", options->out_dir, fmt::format("output folder; default: {}", kDeployDefaultOutDir.string()))
      ->type_name("DIR");
  command->footer(
      "Exit status: 0 every step played in schedule mode; 1 a link failure, a device not idle, or fallback while "
      "the policy played (states.csv and summary.json say what happened); 2 bad option, policy file or device "
      "(nothing is sent or written).");
  return Subcommand{command, [options](const CommandStreams& streams) { return runDeploy(*options, streams); }};
}

}  // namespace doggy::experiments
