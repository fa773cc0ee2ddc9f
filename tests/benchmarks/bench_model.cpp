// Timing of the model evaluations the solvers and the plant are built from.
// Run: build/release/bin/doggy_benchmarks
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>

#include "doggy/robot/discrete_model.hpp"
#include "doggy/robot/plant.hpp"

namespace {

using namespace doggy::robot;

const RobotParameters& parameters() {
  static const RobotParameters p = loadParameters(defaultParameterFile());
  return p;
}

template <typename Model>
typename Model::State benchState() {
  typename Model::State x = Model::State::Constant(0.1);
  for (int i = 0; i < Model::kBearingDof; ++i) x(i) = 0.002;
  return x;
}

template <typename Model>
void BM_Dynamics(benchmark::State& state) {
  const Model model(parameters());
  const auto x = benchState<Model>();
  const Eigen::Vector3d u(1.0, -2.0, 0.5);
  for (auto _ : state) benchmark::DoNotOptimize(model.derivative(x, u));
}

template <typename Model>
void BM_DynamicsJacobians(benchmark::State& state) {
  const Model model(parameters());
  const auto x = benchState<Model>();
  const Eigen::Vector3d u(1.0, -2.0, 0.5);
  typename Model::State f;
  typename Model::StateMatrix a;
  typename Model::InputMatrix b;
  for (auto _ : state) {
    model.derivativeAndJacobians(x, u, f, a, b);
    benchmark::DoNotOptimize(a.data());
  }
}

template <int NL>
void BM_DiscreteStep(benchmark::State& state) {
  const DiscreteModel<NL> f(FlexibleJointModel<NL>(parameters()), parameters().sample_time_s);
  const auto x = benchState<FlexibleJointModel<NL>>();
  const Eigen::Vector3d u(1.0, -2.0, 0.5);
  for (auto _ : state) benchmark::DoNotOptimize(f.step(x, u));
}

template <int NL>
void BM_DiscreteStepWithJacobians(benchmark::State& state) {
  const DiscreteModel<NL> f(FlexibleJointModel<NL>(parameters()), parameters().sample_time_s);
  const auto x = benchState<FlexibleJointModel<NL>>();
  const Eigen::Vector3d u(1.0, -2.0, 0.5);
  typename DiscreteModel<NL>::StateMatrix a;
  typename DiscreteModel<NL>::InputMatrix b;
  for (auto _ : state) {
    benchmark::DoNotOptimize(f.stepWithJacobians(x, u, a, b));
    benchmark::DoNotOptimize(a.data());
  }
}

// One second of plant simulation (250 samples) under the default-like chirp excitation.
void BM_PlantOneSecond(benchmark::State& state) {
  PlantOptions options;
  options.bearing = state.range(0) != 0;
  options.effects.coriolis = state.range(1) != 0;
  Plant plant(parameters(), options);
  for (auto _ : state) {
    plant.reset(PlantState::Zero());
    for (int n = 0; n < 250; ++n) {
      const double t = n * 0.004;
      const double s = 0.15 * std::sin(2 * std::numbers::pi * (1.0 + 2.0 * t) * t);
      benchmark::DoNotOptimize(plant.step(Eigen::Vector3d(s, 0.8 * s, -0.6 * s)));
    }
  }
  state.SetLabel(std::string(options.bearing ? "bearing" : "rigid") + (options.effects.coriolis ? "+coriolis" : ""));
}

BENCHMARK(BM_Dynamics<RigidModel>);
BENCHMARK(BM_Dynamics<BearingModel>);
BENCHMARK(BM_DynamicsJacobians<RigidModel>);
BENCHMARK(BM_DynamicsJacobians<BearingModel>);
BENCHMARK(BM_DiscreteStep<3>);
BENCHMARK(BM_DiscreteStep<5>);
BENCHMARK(BM_DiscreteStepWithJacobians<3>);
BENCHMARK(BM_DiscreteStepWithJacobians<5>);
BENCHMARK(BM_PlantOneSecond)->Args({0, 0})->Args({1, 0})->Args({1, 1})->Unit(benchmark::kMillisecond);

}  // namespace
