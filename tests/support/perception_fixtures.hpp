#pragma once
// The shipped ball file and a renderer of one of its throws, shared by the perception suites
// (test_ball_detection, test_moving_camera).

#include <cstdint>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/throws.hpp"
#include "doggy/perception/scene_renderer.hpp"
#include "support/test_parameters.hpp"

namespace doggy::test {

inline const ball::BallParameters& shippedBall() {
  static const ball::BallParameters ball = ball::loadBallParameters(ball::defaultBallFile());
  return ball;
}

/// The renderer of throw 0 of `seed` (the throw generator's), seen by the shipped rig.
inline perception::SceneRenderer makeRenderer(std::uint64_t seed, perception::SceneKind scene,
                                              perception::SceneSettings settings = {}) {
  const ball::Throw thrown = ball::ThrowGenerator(shippedBall(), shippedParameters()).generate(seed, 0);
  return perception::SceneRenderer(shippedParameters(), shippedBall(), thrown.release, thrown.flight_time_s, scene,
                                   seed, settings);
}

}  // namespace doggy::test
