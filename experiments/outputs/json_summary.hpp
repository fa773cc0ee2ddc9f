#pragma once
// summary.json: the machine-readable result of a run. Keys keep the order they were added in
// (nlohmann::ordered_json), so the file reads in the order its documentation lists them.

#include <string_view>

#include <vector>

#include <nlohmann/json.hpp>

#include "output_directory.hpp"

namespace doggy::experiments {

using Summary = nlohmann::ordered_json;

/// Writes `summary` as indented JSON (2 spaces, trailing newline) into `name` in `dir`,
/// atomically. Non-finite numbers are written as null (JSON has no NaN).
void writeSummary(const OutputDirectory& dir, const Summary& summary,
                  std::string_view name = "summary.json");

/// The q-quantile of `values` as the summaries report it: the element at q (n − 1) rounded down
/// of the sorted values (an observed value, no interpolation; bench_run.hpp's percentile
/// interpolates); NaN for no values.
double lowerQuantile(std::vector<double> values, double q);

}  // namespace doggy::experiments
