#pragma once
// summary.json: the machine-readable result of a run. Keys keep the order they were added in
// (nlohmann::ordered_json), so the file reads in the order its documentation lists them.

#include <string_view>

#include <nlohmann/json.hpp>

#include "output_directory.hpp"

namespace doggy::experiments {

using Summary = nlohmann::ordered_json;

/// Writes `summary` as indented JSON (2 spaces, trailing newline) into `name` in `dir`,
/// atomically. Non-finite numbers are written as null (JSON has no NaN).
void writeSummary(const OutputDirectory& dir, const Summary& summary,
                  std::string_view name = "summary.json");

}  // namespace doggy::experiments
