#pragma once
// The shipped parameters, loaded once per test binary.

#include <random>

#include "doggy/robot/parameters.hpp"

namespace doggy::test {

inline const robot::RobotParameters& shippedParameters() {
  static const robot::RobotParameters parameters = robot::loadParameters(robot::defaultParameterFile());
  return parameters;
}

/// Uniform random vector in [lower, upper], seeded by the caller's generator.
template <typename Vector>
Vector uniformVector(std::mt19937_64& generator, const Vector& lower, const Vector& upper) {
  Vector v;
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    std::uniform_real_distribution<double> d(lower(i), upper(i));
    v(i) = d(generator);
  }
  return v;
}

}  // namespace doggy::test
