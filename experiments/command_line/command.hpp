#pragma once
// The shape every `doggy` subcommand shares: how it is registered, what it may print where, and
// what its exit status means.
//
// A subcommand lives in its own file (simulate_command.cpp, later bench_command.cpp, …) and
// exposes one `add…Command(CLI::App& parent)` that declares its options on a new CLI11
// subcommand and returns the action that runs it once the command line has been parsed.

#include <functional>
#include <ostream>
#include <stdexcept>

namespace CLI {
class App;
}

namespace doggy::experiments {

/// Exit statuses of every subcommand (documented in `doggy --help`).
inline constexpr int kExitOk = 0;
/// The run happened but did not succeed (e.g. the plant reported a solver failure). Its outputs
/// were written, with the failure recorded in summary.json.
inline constexpr int kExitFailure = 1;
/// A user error (bad option value, parameter file or input file): nothing was run and nothing
/// was written; one line on stderr says what is wrong.
inline constexpr int kExitUsage = 2;

/// Where a subcommand prints: `out` for requested output (help, version), `err` for the one-line
/// error messages and the progress log. Tests pass string streams to capture both.
struct CommandStreams {
  std::ostream& out;
  std::ostream& err;
};

/// A user error found while validating a subcommand's inputs: the message is one line and the
/// subcommand exits with kExitUsage before writing anything.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One registered subcommand: its CLI11 node and the action that runs it with the parsed
/// options (returning the exit status).
struct Subcommand {
  CLI::App* app = nullptr;
  std::function<int(const CommandStreams&)> run;
};

}  // namespace doggy::experiments
