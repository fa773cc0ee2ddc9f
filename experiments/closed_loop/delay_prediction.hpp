#pragma once
// Delay compensation, the first item of the thesis' future work (ch. 7): the PC reads the state
// of sample k, but its new policy can only act from sample k + d (d samples of computation and
// transfer). Over those d samples the robot runs the policy already scheduled, which the PC knows,
// so the PC predicts x̂_{k+d} by rolling a discrete model F of f_dyn (eq. (3.6)) under that
// policy, and solves from x̂_{k+d} instead of x_k. The loop passes the controllers' F with the
// pwm held over each sample, as the motors hold it (closed_loop.cpp, predictionModel): the
// solvers' torque-held F would leave the back EMF's torque drop over the d samples uncorrected.

#include <functional>

#include <Eigen/Core>

#include "doggy/robot/discrete_model.hpp"
#include "doggy/robot/dynamics.hpp"

namespace doggy::experiments {

/// The torque the scheduled policy commands at sample s from the state x (N m).
using ScheduledLaw = std::function<Eigen::Vector3d(int s, const robot::RigidModel::State& x)>;

/// x̂_{k+d}: from x_read (the state of sample `read_sample` = k) `samples` = d steps of `model`,
/// x̂_{s+1} = F(x̂_s, law(s, x̂_s)) for s = k … k+d−1. d = 0 returns x_read unchanged. Throws
/// std::invalid_argument for a negative d.
robot::RigidModel::State predictDelayedState(const robot::RigidDiscreteModel& model,
                                             const robot::RigidModel::State& x_read, int read_sample,
                                             int samples, const ScheduledLaw& law);

}  // namespace doggy::experiments
