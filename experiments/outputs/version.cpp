#include "version.hpp"

#ifndef DOGGY_VERSION
#error "DOGGY_VERSION must be defined (experiments/CMakeLists.txt passes the project version)"
#endif

namespace doggy::experiments {

std::string_view doggyVersion() { return DOGGY_VERSION; }

}  // namespace doggy::experiments
