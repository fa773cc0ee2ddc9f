#include "plant_state_columns.hpp"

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

}  // namespace doggy::experiments
