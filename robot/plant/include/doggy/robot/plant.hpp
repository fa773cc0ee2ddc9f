#pragma once
// The continuous-time plant of thesis §5.5: the rigid or flexible-bearing model integrated by
// SUNDIALS CVODE between samples with the pwm command held (zero-order hold). Like the robot's
// driver, the plant applies the current limitation itself (eq. (2.6), (2.7)) continuously, at
// every right-hand-side evaluation, so the motor current never exceeds I_max while the motor
// runs below (1 + Δp_max)/k_pv ≈ 7.5 rad/s; beyond that the ±1 duty clamp wins and an
// overspeeding motor's generator current can exceed I_max, as on the hardware.
// reset() re-seeds the sensor noise, so a run depends only on options, initial state and inputs.
//
// Numerical trouble is a status, never an exception or a NaN trajectory: a non-finite command
// or state, or a CVODE failure, is reported and the plant keeps its last good state.

#include <cstdint>
#include <memory>
#include <string>

#include "doggy/robot/dynamics.hpp"
#include "doggy/robot/sensors.hpp"

namespace doggy::robot {

struct PlantOptions {
  bool bearing = true;          ///< flexible yaw bearing (16 states) or rigid (12 states)
  ModelEffects effects{};       ///< Coriolis, static friction (plant-only effects)
  bool sensor_noise = true;     ///< gyro white noise on/off (bias and quantisation stay)
  std::uint64_t seed = 1;       ///< seed of the sensor noise
  double relative_tolerance = 1e-8;
  double absolute_tolerance = 1e-10;
};

/// The plant state in the flexible-bearing layout of eq. (3.19) for both models; with the rigid
/// model the bearing coordinates stay zero.
using PlantState = BearingModel::State;

/// Converts between the plant layout and a model's layout (drops or zero-pads the bearing).
RigidModel::State toRigidState(const PlantState& x);
PlantState fromRigidState(const RigidModel::State& x);

enum class PlantStatus {
  kOk,
  kNonFiniteCommand,  ///< a pwm command was NaN or infinite; nothing was integrated
  kNonFiniteState,    ///< the initial state given to reset() was not finite
  kSolverFailure,     ///< CVODE failed (message() says why); the state was not advanced
};
const char* toString(PlantStatus status);

/// What the plant reports for each sample, at the end of the interval.
struct PlantSample {
  double time_s = 0.0;
  PlantState state = PlantState::Zero();
  Eigen::Vector3d pwm_command = Eigen::Vector3d::Zero();  ///< p_set held over the interval
  Eigen::Vector3d pwm_applied = Eigen::Vector3d::Zero();  ///< after the limitation, at time_s
  Eigen::Vector3d current_A = Eigen::Vector3d::Zero();    ///< motor current at time_s, eq. (2.3)
  Eigen::Vector3d peak_current_A = Eigen::Vector3d::Zero();  ///< largest |I| seen in the interval
  Eigen::Vector3d motor_torque_Nm = Eigen::Vector3d::Zero();  ///< τ_m at time_s, eq. (3.12)
  double electrical_power_W = 0.0;                        ///< Σ P_i at time_s, eq. (2.8)–(2.9)
  double brake_duty = 0.0;                                ///< resistor duty for −P, §2.3.2
  SensorReadings sensors;                                 ///< readings taken at time_s
};

class Plant {
 public:
  Plant(const RobotParameters& parameters, const PlantOptions& options);
  ~Plant();
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;
  Plant(Plant&&) noexcept;
  Plant& operator=(Plant&&) noexcept;

  /// Restarts at `initial` (bearing layout) and time `time_s`; takes the sensor reading there.
  PlantStatus reset(const PlantState& initial, double time_s = 0.0);

  /// Integrates one sample period T_s with `pwm_command` held. On kOk the sample is in last().
  PlantStatus step(const Eigen::Vector3d& pwm_command);

  const PlantSample& last() const;
  const std::string& message() const;  ///< detail of the last non-kOk status
  const PlantOptions& options() const;
  double sampleTime_s() const;

  /// The ODE right-hand side the plant integrates (model plus limited motor torque), exposed so
  /// tests can integrate it with another method.
  PlantState rightHandSide(const PlantState& x, const Eigen::Vector3d& pwm_command) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace doggy::robot
