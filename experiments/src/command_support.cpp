#include "command_support.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace doggy::experiments {

std::vector<std::string> timeAndPlantStateColumns() {
  return {"time_s",           "q_b1_rad",      "q_b2_rad",          "q1_rad",
          "q2_rad",           "q3_rad",        "dq_b1_rad_per_s",   "dq_b2_rad_per_s",
          "dq1_rad_per_s",    "dq2_rad_per_s", "dq3_rad_per_s",     "theta1_rad",
          "theta2_rad",       "theta3_rad",    "dtheta1_rad_per_s", "dtheta2_rad_per_s",
          "dtheta3_rad_per_s"};
}

const std::string& jointStatePanelsGnuplot() {
  static const std::string panels =
      R"gp(set ylabel "position (deg)"
do for [j = 1:3] {
  set title sprintf("%s position", joint_name[j])
  plot data_file using 1:(column(1 + j)) with lines lw 1.5 lc rgb joint_color[j] title "link q", \
       data_file using 1:(column(4 + j)) with lines lw 1.5 dt 2 lc rgb joint_color[j] title "motor θ"
}
set ylabel "velocity (deg/s)"
do for [j = 1:3] {
  set title sprintf("%s velocity", joint_name[j])
  plot data_file using 1:(column(7 + j)) with lines lw 1.5 lc rgb joint_color[j] title "link dq/dt", \
       data_file using 1:(column(10 + j)) with lines lw 1.5 dt 2 lc rgb joint_color[j] title "motor dθ/dt"
}
)gp";
  return panels;
}

std::string distinctLines(std::string_view text) {
  std::vector<std::string_view> lines;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.remove_suffix(1);
    if (!line.empty() && std::find(lines.begin(), lines.end(), line) == lines.end()) lines.push_back(line);
    start = end + 1;
  }
  std::string joined;
  for (const std::string_view line : lines) {
    if (!joined.empty()) joined += "; ";
    joined += line;
  }
  return joined;
}

std::string durationText(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0.0) return "?";
  const auto total = static_cast<long>(std::lround(seconds));
  if (total < 60) return fmt::format("{} s", total);
  if (total < 3600) return fmt::format("{} min {:02} s", total / 60, total % 60);
  return fmt::format("{} h {:02} min", total / 3600, (total % 3600) / 60);
}

}  // namespace doggy::experiments
