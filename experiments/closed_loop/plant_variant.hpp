#pragma once
// The simulated plants a closed-loop command can run against (`--plant` of `doggy bat` and
// `doggy bench`): nominal (rigid, no Coriolis: the thesis' §5.5 plant), bearing (the flexible
// yaw bearing of eq. (3.20), Table 5.2), coriolis (rigid with the Coriolis terms) and
// bearing+coriolis. No static friction, no sensor noise in any of them (the controller reads the
// ideal state).

#include <cstdint>
#include <string>
#include <vector>

#include "doggy/robot/plant.hpp"

namespace doggy::experiments {

/// nominal, bearing, coriolis, bearing+coriolis.
const std::vector<std::string>& plantVariantNames();

/// The plant options of the variant `name` (one of plantVariantNames(); others are
/// std::invalid_argument), with `seed` for the sensor noise.
robot::PlantOptions plantVariantOptions(const std::string& name, std::uint64_t seed);

}  // namespace doggy::experiments
