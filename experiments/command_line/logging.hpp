#pragma once
// The progress log of a subcommand: spdlog lines on the command's error stream (stderr in the
// program, a string stream in tests), flushed line by line so progress shows while it runs.

#include <memory>
#include <ostream>
#include <string>

#include <spdlog/logger.h>

namespace doggy::experiments {

/// A logger named `name` writing "[HH:MM:SS.mmm] [level] message" lines to `stream`. It is not
/// registered with spdlog's global registry, so concurrent commands (tests) do not collide.
std::shared_ptr<spdlog::logger> makeCommandLogger(const std::string& name, std::ostream& stream);

}  // namespace doggy::experiments
