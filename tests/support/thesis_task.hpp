#pragma once
// The thesis' Table 5.1 task and the shipped batting config with another horizon: the fixtures
// the solver tests and benchmarks share.
#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/task.hpp"

namespace doggy::test {

/// Table 5.1 (thesis §5.5.2): t_d = 0.6 s, p_d = (0, 0, 2.023269) m (the head straight up, the
/// zero pose), v_d = (1.7629, 1.7629, 0) m/s.
inline problems::HitTask thesisTask() {
  problems::HitTask task;
  task.hit_time_s = 0.6;
  task.position_m = {0.0, 0.0, 2.023269};
  task.velocity_mps = {1.7629, 1.7629, 0.0};
  return task;
}

/// The shipped batting config (problems/batting.yaml) with the horizon set to `horizon_s`.
inline problems::BattingConfig configWithHorizon(double horizon_s) {
  problems::BattingConfig config = problems::loadBattingConfig(problems::defaultBattingConfigFile());
  config.horizon_s = horizon_s;
  return config;
}

}  // namespace doggy::test
