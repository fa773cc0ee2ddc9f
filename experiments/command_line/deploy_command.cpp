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

/// What the device did while the policy played: every STATE received, and how many of the
/// policy's samples it spent in schedule and in fallback mode.
struct Playback {
  std::vector<fw::StateMessage> states;
  std::uint32_t start = 0;  ///< the device sample of the policy's first step
  std::uint32_t end = 0;    ///< one past its last
  std::size_t next_frame = 0;
  int in_schedule = 0;
  int in_fallback = 0;
};

/// Plays the policy against the device's own 250 Hz clock: waits for it to be idle, sends the
/// CONFIG, then each GAINS frame just in time, then MODE fallback. Throws LinkError.
class PolicyPlayer {
 public:
  PolicyPlayer(const DeployOptions& options, ResolvedDeploy& run, FirmwareSession& session, spdlog::logger& log)
      : options_(options),
        run_(run),
        session_(session),
        log_(log),
        timeout_(std::chrono::milliseconds(static_cast<long>(options.state_timeout_s * 1000.0))) {}

  void play(Playback& playback) {
    const fw::StateMessage idle = awaitIdle(playback);
    session_.configure(run_.frames.config);
    playback.start = idle.sample + static_cast<std::uint32_t>(options_.lead_samples);
    playback.end = playback.start + static_cast<std::uint32_t>(run_.frames.steps());
    log_.info("deploy: {} is at sample {}, idle; the policy's {} steps play at samples {}..{}", run_.port->describe(),
              idle.sample, run_.frames.steps(), playback.start, playback.end - 1);
    latest_ = idle.sample;
    last_sent_ = latest_;
    for (;;) {
      sendDueFrames(playback);
      // The firmware's link timeout counts silence: a heartbeat every camera period keeps it
      // alive while no frame is due (before the first and after the last).
      if (static_cast<std::int32_t>(latest_ - last_sent_) >= fw::kSamplesPerUpdate) {
        session_.heartbeat(latest_);
        last_sent_ = latest_;
      }
      readArrivedStates(playback);
      if (static_cast<std::int32_t>(latest_ - playback.end) >= 0) break;
    }
    session_.setMode(fw::Mode::kFallback);  // hold the rest pose after the last step
    // A few samples more, so the log shows the firmware taking the request.
    for (int i = 0; i < 10; ++i) {
      const std::optional<fw::StateMessage> state = session_.nextState(timeout_);
      if (!state) break;
      playback.states.push_back(*state);
    }
  }

 private:
  fw::StateMessage awaitIdle(Playback& playback) {
    const std::optional<fw::StateMessage> state = session_.nextState(timeout_);
    if (!state) {
      throw LinkError(fmt::format("no STATE from {} within {} s: is the firmware running, is the baud rate right?",
                                  run_.port->describe(), options_.state_timeout_s));
    }
    playback.states.push_back(*state);
    if (state->mode != fw::Mode::kIdle) {
      throw LinkError(fmt::format("the firmware is in mode {}; deploy starts only from idle", modeName(state->mode)));
    }
    return *state;
  }

  // Just in time: a frame once the device is within 2·N_up + 10 samples of its first step, so
  // the schedule reaches at most 30 samples ahead (it holds 32).
  void sendDueFrames(Playback& playback) {
    while (playback.next_frame < run_.frames.gains.size()) {
      fw::GainsMessage frame = run_.frames.gains[playback.next_frame];
      frame.first_sample += playback.start;
      if (static_cast<std::int32_t>(frame.first_sample - latest_) > 2 * fw::kSamplesPerUpdate + 10) break;
      session_.sendGains(frame);
      last_sent_ = latest_;
      ++playback.next_frame;
      if (!mode_sent_) {
        session_.setMode(fw::Mode::kSchedule);
        mode_sent_ = true;
      }
    }
  }

  // Every STATE that has arrived, so the frames go out against the device's newest sample.
  void readArrivedStates(Playback& playback) {
    std::optional<fw::StateMessage> state = session_.nextState(timeout_);
    if (!state) {
      throw LinkError(fmt::format("{} fell silent for {} s at sample {}", run_.port->describe(),
                                  options_.state_timeout_s, latest_));
    }
    for (; state; state = session_.nextState(std::chrono::milliseconds(0))) {
      playback.states.push_back(*state);
      latest_ = state->sample;
      const bool playing = static_cast<std::int32_t>(latest_ - playback.start) >= 0 &&
                           static_cast<std::int32_t>(latest_ - playback.end) < 0;
      if (playing && state->mode == fw::Mode::kSchedule) ++playback.in_schedule;
      if (playing && state->mode == fw::Mode::kFallback) ++playback.in_fallback;
    }
  }

  const DeployOptions& options_;
  ResolvedDeploy& run_;
  FirmwareSession& session_;
  spdlog::logger& log_;
  const std::chrono::milliseconds timeout_;
  std::uint32_t latest_ = 0;     ///< the device's newest sample
  std::uint32_t last_sent_ = 0;  ///< the device's sample when the PC last sent a frame
  bool mode_sent_ = false;
};

/// Why the playback failed when the link held: too few steps in schedule mode, or a fallback.
std::string playbackFailure(const Playback& playback, int steps) {
  if (playback.in_schedule < steps) {
    return fmt::format("the firmware played only {} of the policy's {} steps in schedule mode ({} in fallback; "
                       "did it take the CONFIG frame?)",
                       playback.in_schedule, steps, playback.in_fallback);
  }
  if (playback.in_fallback > 0) {
    return fmt::format("the firmware fell back during {} of the policy's {} samples (last reason {})",
                       playback.in_fallback, steps, static_cast<int>(playback.states.back().fallback_reason));
  }
  return {};
}

void writeStates(const OutputDirectory& out, const std::vector<fw::StateMessage>& states) {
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

Summary deploySummary(const DeployOptions& options, int steps, const Playback& playback,
                      const FirmwareSession& session, const std::string& failure) {
  Summary summary;
  summary["command"] = "deploy";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = failure.empty() ? "ok" : "failure";
  summary["message"] = failure;
  summary["device"] = options.port.string();
  summary["baud"] = options.baud;
  summary["policy"] = options.policy_file.string();
  summary["steps"] = steps;
  summary["start_sample"] = playback.start;
  summary["frames_sent"] = playback.next_frame;
  summary["bytes_sent"] = session.bytesSent();
  summary["bytes_received"] = session.bytesReceived();
  summary["states_received"] = playback.states.size();
  summary["samples_in_schedule"] = playback.in_schedule;
  summary["samples_in_fallback"] = playback.in_fallback;
  summary["last_fallback_reason"] = playback.states.empty() ? 0 : static_cast<int>(playback.states.back().fallback_reason);
  if (!playback.states.empty()) {
    const fw::FirmwareCounters& c = playback.states.back().counters;
    summary["counters"] = {{"frames_accepted", c.frames_accepted}, {"messages_rejected", c.messages_rejected},
                           {"gain_steps_accepted", c.gain_steps_accepted}, {"gain_steps_stale", c.gain_steps_stale},
                           {"fallbacks", c.fallbacks}, {"estimator_resets", c.estimator_resets},
                           {"joint_range_activations", c.joint_range_activations}};
  }
  return summary;
}

int deploy(const DeployOptions& options, ResolvedDeploy& run, spdlog::logger& log, Clock::time_point started) {
  const auto timeout = std::chrono::milliseconds(static_cast<long>(options.state_timeout_s * 1000.0));
  std::mt19937 boot(static_cast<std::uint32_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
  FirmwareSession session(*run.port, static_cast<std::uint32_t>(boot()), timeout);
  const int steps = run.frames.steps();
  Playback playback;
  std::string failure;
  try {
    PolicyPlayer(options, run, session, log).play(playback);
    failure = playbackFailure(playback, steps);
  } catch (const LinkError& error) {
    failure = error.what();
  }
  OutputDirectory out = OutputDirectory::create(options.out_dir, {"states.csv", "summary.json"});
  writeStates(out, playback.states);
  writeSummary(out, deploySummary(options, steps, playback, session, failure));
  out.commit();  // a failed deploy's set too: summary.json says what happened
  if (!failure.empty()) {
    log.error("deploy: {}", failure);
    return kExitFailure;
  }
  log.info("deploy: played {} steps ({} frames, {} bytes sent, {} STATE received); wrote states.csv, summary.json "
           "in {} in {:.2f} s",
           steps, playback.next_frame, session.bytesSent(), playback.states.size(), options.out_dir.string(),
           secondsSince(started));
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
      "the policy played (states.csv and summary.json say what happened); 2 bad option, policy file or device, "
      "or an --out that cannot be written (nothing is sent or written).");
  return Subcommand{command, [options](const CommandStreams& streams) { return runDeploy(*options, streams); }};
}

}  // namespace doggy::experiments
