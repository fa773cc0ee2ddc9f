#include "delay_prediction.hpp"

#include <stdexcept>

#include <fmt/format.h>

namespace doggy::experiments {

robot::RigidModel::State predictDelayedState(const robot::RigidDiscreteModel& model,
                                             const robot::RigidModel::State& x_read, int read_sample,
                                             int samples, const ScheduledLaw& law) {
  if (samples < 0) throw std::invalid_argument(fmt::format("predictDelayedState: negative delay {}", samples));
  robot::RigidModel::State x = x_read;
  for (int s = read_sample; s < read_sample + samples; ++s) x = model.step(x, law(s, x));
  return x;
}

}  // namespace doggy::experiments
