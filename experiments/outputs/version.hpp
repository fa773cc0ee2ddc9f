#pragma once

#include <string_view>

namespace doggy::experiments {

/// The project version ("0.1.0"), from CMake's project(VERSION) via the DOGGY_VERSION definition.
std::string_view doggyVersion();

}  // namespace doggy::experiments
