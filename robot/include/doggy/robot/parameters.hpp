#pragma once
// Robot parameters: the one in-memory form of robot/doggy.yaml.
//
// Only base quantities are stored; every derived constant (k_pwm, k_mi, τ_lim, P_max, …) is
// computed by a member function from them, so there is exactly one source for each number.
// Units are SI, link side (θ is the motor angle after the gear).

#include <array>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "doggy/fw/motor_driver.hpp"

namespace doggy::robot {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// Thrown for a parameter file that cannot be used. `what()` is one line naming the file and the
/// key, e.g. "robot/doggy.yaml: parts[2].mass_kg: must be positive, got -1".
class ParameterError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Geometry of the Appendix A chain (thesis eq. (A.4)–(A.7), (A.10)–(A.12)), in metres.
struct Geometry {
  double base_to_yaw_m = 0.0;            // W→J1 z offset, eq. (A.4)
  double yaw_to_pitch_forward_m = 0.0;   // J1→J2, −y entry of eq. (A.5)
  double yaw_to_pitch_up_m = 0.0;        // J1→J2, z entry of eq. (A.5)
  double pitch_to_roll_x_m = 0.0;        // J2→J3, x entry of eq. (A.6)
  double pitch_to_roll_z_m = 0.0;        // J2→J3, z entry of eq. (A.6)
  double roll_to_head_m = 0.0;         // J3→EOF, eq. (A.7): the head-sphere radius
};

/// The frame a rigid part moves with: the frame after the yaw, pitch or roll rotation.
enum class BodyFrame { kYaw = 0, kPitch = 1, kRoll = 2 };

/// One rigid part of a link: mass, centre of mass and inertia about the centre of mass, both in
/// the coordinates of the joint frame it moves with (after the joint rotation).
struct InertialPart {
  std::string name;
  BodyFrame frame = BodyFrame::kYaw;
  double mass_kg = 0.0;
  Vec3 com_m = Vec3::Zero();
  Mat3 inertia_about_com_kgm2 = Mat3::Zero();
};

/// Motor and driver base constants (thesis §2.3); identical for the three scooter motors.
struct MotorParameters {
  double supply_voltage_V = 0.0;                 // U_max
  double resistance_ohm = 0.0;                   // R_m
  double current_limit_A = 0.0;                   // I_max
  double back_emf_pwm_s_per_rad = 0.0;        // k_pv, eq. (2.4)
  double gear_ratio = 0.0; // r_g, eq. (2.1)
  double brake_resistance_ohm = 0.0;             // braking resistor of §2.3.2
};

/// Elastic joint (motor, belt, friction) constants per joint (yaw, pitch, roll), thesis §2.2, §3.2.
struct JointParameters {
  Vec3 motor_inertia_kgm2 = Vec3::Zero();          // b_m (link side)
  Vec3 belt_stiffness_Nm_per_rad = Vec3::Zero();  // k_s, eq. (2.2)
  Vec3 belt_damping_Nms_per_rad = Vec3::Zero();       // d_s, eq. (2.2)
  Vec3 coulomb_friction_Nm = Vec3::Zero();            // μ_fm, eq. (3.13)
  double friction_sigmoid_slope_s_per_rad = 0.0;    // eq. (3.14)
  Vec3 lower_limit_rad = Vec3::Zero();  // joint range (link side)
  Vec3 upper_limit_rad = Vec3::Zero();
};

/// The flexible yaw bearing (thesis §3.3): two unactuated spring–damper joints.
struct BearingParameters {
  Vec2 stiffness_Nm_per_rad = Vec2::Zero();  // k_b
  Vec2 damping_Nms_per_rad = Vec2::Zero();         // d_b
};

/// Effects only a plant may include, for model-mismatch studies (thesis §3.2 neglects them).
struct PlantEffectParameters {
  /// Break-away friction of the Stribeck curve τ = (μ_c + (μ_s − μ_c) e^{−(θ̇/v_s)²}) tanh(…).
  Vec3 static_friction_Nm = Vec3::Zero();
  double stribeck_velocity_rad_per_s = 0.0;
};

/// One gyroscope: mounting rotation (rotation vector from the CAD frame, rad), constant bias and
/// white noise (rad/s per sample).
struct GyroParameters {
  Vec3 mounting_rotation_rad = Vec3::Zero();
  Vec3 bias_rad_per_s = Vec3::Zero();
  double noise_std_rad_per_s = 0.0;
};

struct SensorParameters {
  int encoder_counts_per_motor_rev = 0;  // 500-line quadrature
  GyroParameters body_gyro;                 // IMU I1 on body 1 (eq. (4.5))
  GyroParameters head_gyro;                 // IMU I2 in the head (eq. (4.6))
};

/// One pinhole camera of the stereo rig (thesis §2.5): OpenCV's camera model and the camera's
/// pose on the yaw body. The camera frame C is OpenCV's: x to the right in the image, y down,
/// z along the optical axis. docs/perception.md has the equations.
struct CameraParameters {
  Eigen::Vector2i image_size_px = Eigen::Vector2i::Zero();  ///< width, height
  Vec2 focal_length_px = Vec2::Zero();                      ///< f_x, f_y
  Vec2 principal_point_px = Vec2::Zero();                   ///< c_x, c_y
  /// OpenCV's distortion coefficients in its order: radial k1, k2, tangential p1, p2, radial k3.
  Eigen::Matrix<double, 5, 1> distortion_k1_k2_p1_p2_k3 = Eigen::Matrix<double, 5, 1>::Zero();
  /// The camera centre in the yaw body frame (the frame after the yaw rotation, J1').
  Vec3 position_m = Vec3::Zero();
  /// The orientation on the yaw body: R_J1'_C = R_z(pan) R_y(−tilt) R_x(roll) R_0, where R_0
  /// looks along +x of the yaw body (forward, thesis §5.5.4) with the image's x axis along −y
  /// and its y axis along −z; tilt > 0 looks up (doggy::perception::mountRotation).
  Vec3 pan_tilt_roll_rad = Vec3::Zero();
};

/// The stereo camera on the yaw body (thesis §2.5): two synchronised cameras.
struct CameraRigParameters {
  double frame_rate_Hz = 0.0;  ///< 50 Hz, thesis §2.5
  double exposure_s = 0.0;     ///< at most one frame period
  CameraParameters left;
  CameraParameters right;
};

/// The microphones on the yaw body (thesis §6.2: a stereo microphone; docs/sound.md). They turn
/// with the yaw joint q1, like the cameras.
struct MicrophoneArrayParameters {
  /// Each microphone's position in the yaw body frame J1' (x forward, y left, z up along the yaw
  /// axis): [0] left, [1] right, optionally [2] a third one (front/back without turning).
  std::vector<Vec3> positions_m;
  double sample_rate_Hz = 0.0;
  /// The speed of sound used by eq. (6.1): as written, or from air_temperature_C.
  double speed_of_sound_mps = 0.0;
  /// Set when the file gives the air temperature instead of the speed of sound;
  /// speed_of_sound_mps is then 331.3 sqrt(1 + T/273.15) m/s (dry air).
  std::optional<double> air_temperature_C;

  /// The distance between the left and the right microphone, d of eq. (6.1).
  double pairDistance_m() const { return (positions_m.at(0) - positions_m.at(1)).norm(); }
};

/// The speed of sound in dry air at `air_temperature_C`: c = 331.3 sqrt(1 + T/273.15) m/s.
double speedOfSound_mps(double air_temperature_C);

/// All parameters. The numbers live only in the YAML file; the members start at zero.
struct RobotParameters {
  Geometry geometry;
  std::vector<InertialPart> parts;
  MotorParameters motor;
  JointParameters joints;
  BearingParameters bearing;
  PlantEffectParameters plant_effects;
  SensorParameters sensors;
  double sample_time_s = 0.0;  // T_s, thesis §2.6
  /// The stereo camera; optional in the file (parameter files without it, e.g. of older
  /// calibrations, still load). A command that needs it calls requireCameras().
  std::optional<CameraRigParameters> cameras;
  /// The microphones; optional in the file like the cameras. requireMicrophones() for a command.
  std::optional<MicrophoneArrayParameters> microphones;

  /// The camera rig; throws ParameterError "<source>: cameras: missing key (<why>)" without it.
  const CameraRigParameters& requireCameras(const std::string& source, const std::string& why) const;

  /// The microphones; throws ParameterError "<source>: microphones: missing key (<why>)" without.
  const MicrophoneArrayParameters& requireMicrophones(const std::string& source, const std::string& why) const;

  /// The driver constants (k_pwm, k_mi, Δp_max, P_max, τ_lim) derived from `motor`.
  template <typename T = double>
  fw::MotorDriverConstants<T> driver() const {
    return fw::makeMotorDriverConstants<T>(
        static_cast<T>(motor.supply_voltage_V), static_cast<T>(motor.resistance_ohm),
        static_cast<T>(motor.current_limit_A), static_cast<T>(motor.back_emf_pwm_s_per_rad));
  }
  double k_pwm() const { return driver().pwm_per_volt_torque_Nm_per_V; }
  double k_mi() const { return driver().back_emf_torque_Nm_s_per_rad; }
  double torqueLimit_Nm() const { return driver().torque_limit_Nm; }
  double maxPower_W() const { return driver().max_power_W; }
  /// Link-side angle of one encoder count: 2π / (counts per revolution · r_g).
  double encoderResolution_rad() const;
};

/// The parameter file shipped with the source tree (robot/doggy.yaml).
std::filesystem::path defaultParameterFile();

/// Loads and validates a parameter file. Every key must be present, finite and in range; unknown
/// keys are rejected too (a misspelt key would otherwise silently fall back to nothing).
/// Throws ParameterError with one line naming the file and the key.
RobotParameters loadParameters(const std::filesystem::path& file);

/// Parses YAML text; `source_name` names it in error messages.
RobotParameters parseParameters(const std::string& yaml_text, const std::string& source_name);

/// Writes parameters in the same format loadParameters reads (shortest round-trip number text, so parse(format(p)) == p exactly).
std::string formatParameters(const RobotParameters& parameters);

}  // namespace doggy::robot
