#pragma once
// The `doggy` command line: one CLI11 app with one subcommand per user job. main() only calls
// runDoggy; tests call it in-process with string streams.

#include <ostream>

namespace doggy::experiments {

/// Parses the command line, runs the chosen subcommand and returns the exit status (command.hpp:
/// 0 ok, 1 run failed, 2 usage error). Help and --version go to `out`; errors (one line,
/// "doggy <subcommand>: message") and the progress log go to `err`.
int runDoggy(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace doggy::experiments
