#include "plant_variant.hpp"

#include <algorithm>
#include <stdexcept>

#include "closed_loop.hpp"

namespace doggy::experiments {

const std::vector<std::string>& plantVariantNames() {
  static const std::vector<std::string> names = {"nominal", "bearing", "coriolis", "bearing+coriolis"};
  return names;
}

robot::PlantOptions plantVariantOptions(const std::string& name, std::uint64_t seed) {
  const std::vector<std::string>& names = plantVariantNames();
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    throw std::invalid_argument("unknown plant variant '" + name + "'");
  }
  robot::PlantOptions options = nominalPlantOptions();
  options.bearing = name == "bearing" || name == "bearing+coriolis";
  options.effects.coriolis = name == "coriolis" || name == "bearing+coriolis";
  options.seed = seed;
  return options;
}

}  // namespace doggy::experiments
