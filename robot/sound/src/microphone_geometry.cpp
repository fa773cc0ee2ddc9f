#include "doggy/sound/microphone_geometry.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace doggy::sound {

double MicrophonePair::broadsideBearing_rad() const {
  const Eigen::Vector3d right_to_left_m = left_m - right_m;
  return std::atan2(right_to_left_m.y(), right_to_left_m.x()) - 0.5 * std::numbers::pi;
}

MicrophonePair microphonePair(const robot::MicrophoneArrayParameters& microphones) {
  return {microphones.positions_m.at(0), microphones.positions_m.at(1), microphones.speed_of_sound_mps,
          microphones.sample_rate_Hz};
}

double angleFromDelay_rad(double delay_s, double distance_m, double speed_of_sound_mps) {
  const double path_ratio = std::clamp(delay_s * speed_of_sound_mps / distance_m, -1.0, 1.0);
  return 0.5 * std::numbers::pi - std::acos(path_ratio);  // thesis eq. (6.1)
}

double farFieldDelay_s(double angle_rad, double distance_m, double speed_of_sound_mps) {
  return distance_m * std::sin(angle_rad) / speed_of_sound_mps;
}

double wrapAngle_rad(double angle_rad) {
  const double wrapped = std::remainder(angle_rad, 2.0 * std::numbers::pi);
  return wrapped <= -std::numbers::pi ? wrapped + 2.0 * std::numbers::pi : wrapped;
}

Eigen::Vector3d yawBodyToBase_m(const Eigen::Vector3d& point_in_body_m, double yaw_rad, double base_to_yaw_m) {
  const double cosine = std::cos(yaw_rad);
  const double sine = std::sin(yaw_rad);
  return {cosine * point_in_body_m.x() - sine * point_in_body_m.y(),
          sine * point_in_body_m.x() + cosine * point_in_body_m.y(), point_in_body_m.z() + base_to_yaw_m};
}

double exactDelay_s(const MicrophonePair& pair, const Eigen::Vector3d& source_in_base_m, double yaw_rad,
                    double base_to_yaw_m) {
  const double left_path_m = (source_in_base_m - yawBodyToBase_m(pair.left_m, yaw_rad, base_to_yaw_m)).norm();
  const double right_path_m = (source_in_base_m - yawBodyToBase_m(pair.right_m, yaw_rad, base_to_yaw_m)).norm();
  return (right_path_m - left_path_m) / pair.speed_of_sound_mps;
}

double bearingInBase_rad(const Eigen::Vector3d& source_in_base_m) {
  return std::atan2(source_in_base_m.y(), source_in_base_m.x());
}

BearingCandidates bearingCandidates(double angle_rad, double yaw_rad, double broadside_bearing_rad) {
  // The mirror image across the microphone axis of a direction at α from the broadside is at π − α.
  return {wrapAngle_rad(yaw_rad + broadside_bearing_rad + angle_rad),
          wrapAngle_rad(yaw_rad + broadside_bearing_rad + std::numbers::pi - angle_rad)};
}

FrontBackDecision resolveFrontBack(double first_angle_rad, double first_yaw_rad, double second_angle_rad,
                                   double second_yaw_rad, double broadside_bearing_rad, double margin_rad) {
  const BearingCandidates first = bearingCandidates(first_angle_rad, first_yaw_rad, broadside_bearing_rad);
  const BearingCandidates second = bearingCandidates(second_angle_rad, second_yaw_rad, broadside_bearing_rad);
  struct Pairing {
    bool front_at_first;
    bool front_at_second;
    double first_rad;
    double second_rad;
    double disagreement_rad;
  };
  std::array<Pairing, 4> pairings{};
  int index = 0;
  for (const bool front_at_first : {true, false}) {
    for (const bool front_at_second : {true, false}) {
      const double first_rad = front_at_first ? first.front_rad : first.back_rad;
      const double second_rad = front_at_second ? second.front_rad : second.back_rad;
      pairings[static_cast<std::size_t>(index++)] = {front_at_first, front_at_second, first_rad, second_rad,
                                                     std::abs(wrapAngle_rad(second_rad - first_rad))};
    }
  }
  std::sort(pairings.begin(), pairings.end(),
            [](const Pairing& a, const Pairing& b) { return a.disagreement_rad < b.disagreement_rad; });
  const Pairing& best = pairings[0];
  FrontBackDecision decision;
  decision.bearing_rad = wrapAngle_rad(best.first_rad + 0.5 * wrapAngle_rad(best.second_rad - best.first_rad));
  decision.front_at_first = best.front_at_first;
  decision.front_at_second = best.front_at_second;
  decision.disagreement_rad = best.disagreement_rad;
  decision.rival_disagreement_rad = pairings[1].disagreement_rad;
  decision.resolved = pairings[1].disagreement_rad - best.disagreement_rad > margin_rad;
  return decision;
}

}  // namespace doggy::sound
