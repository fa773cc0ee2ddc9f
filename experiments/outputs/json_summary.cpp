#include "json_summary.hpp"

#include <algorithm>
#include <limits>

namespace doggy::experiments {

void writeSummary(const OutputDirectory& dir, const Summary& summary, std::string_view name) {
  // nlohmann::json already writes NaN and infinity as null; `replace` keeps a stray invalid
  // UTF-8 byte (e.g. from a file name) from aborting the write.
  std::string text = summary.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
  text += '\n';
  dir.writeFile(name, text);
}

double lowerQuantile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  return values.empty() ? std::numeric_limits<double>::quiet_NaN()
                        : values[static_cast<std::size_t>(q * static_cast<double>(values.size() - 1))];
}

}  // namespace doggy::experiments
