// The ball detector on the synthetic clutter scene (robot/perception): one stereo pair's
// detection (both backgrounds, blobs, stereo gates and triangulation) at 640 × 480, the target
// being ≤ 6 ms so that detection and tracking together keep up with 100 pairs per second on one
// core (docs/perception.md).

#include <vector>

#include <benchmark/benchmark.h>

#include "doggy/ball/throws.hpp"
#include "doggy/perception/detection.hpp"
#include "doggy/perception/scene_renderer.hpp"

namespace {

using namespace doggy;

void BM_DetectStereoPairClutter(benchmark::State& state) {
  const robot::RobotParameters parameters = robot::loadParameters(robot::defaultParameterFile());
  const ball::BallParameters ball = ball::loadBallParameters(ball::defaultBallFile());
  const ball::Throw thrown = ball::ThrowGenerator(ball, parameters).generate(1, 0);
  perception::SceneRenderer renderer(parameters, ball, thrown.release, thrown.flight_time_s,
                                     perception::SceneKind::kClutter, 1);
  std::vector<perception::RenderedFrame> frames;
  for (int index = 0; index < renderer.frameCount(); ++index) frames.push_back(renderer.renderFrame(index));
  perception::Detector detector(parameters, ball);
  std::size_t next = 0;
  for (auto _ : state) {
    const perception::RenderedFrame& frame = frames[next];
    benchmark::DoNotOptimize(detector.detect(frame.left, frame.right, frame.poses, static_cast<int>(next)));
    next = (next + 1) % frames.size();
    if (next == 0) detector.reset();
  }
  state.counters["pairs_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DetectStereoPairClutter)->Unit(benchmark::kMillisecond);

}  // namespace
