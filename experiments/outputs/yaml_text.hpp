#pragma once
// Small helpers for the config.yaml every subcommand writes (the same rules `doggy simulate`
// follows): quoted strings, indented embedded documents, absolute paths.

#include <filesystem>
#include <string>
#include <string_view>

namespace doggy::experiments {

/// `text` as a double-quoted YAML scalar (quotes, backslashes and control bytes escaped).
std::string yamlString(std::string_view text);

/// Every non-empty line of `text` prefixed with `prefix` (to nest a formatted document).
std::string indentLines(std::string_view text, std::string_view prefix);

/// `path` made absolute and normalised, or as given if that fails.
std::filesystem::path absoluteOrAsGiven(const std::filesystem::path& path);

}  // namespace doggy::experiments
