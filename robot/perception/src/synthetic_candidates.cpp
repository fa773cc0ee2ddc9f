// The synthetic candidate source (synthetic_candidates.hpp).

#include "doggy/perception/synthetic_candidates.hpp"

#include <cmath>
#include <numbers>
#include <utility>

#include "doggy/perception/projection.hpp"
#include "doggy/perception/triangulation.hpp"

namespace doggy::perception {
namespace {

// Two detections are one sphere only if their image radii agree this well (the cameras see a
// ball from nearly the same distance).
constexpr double kRadiusRatio = 0.3;
constexpr double kRadiusSlack_px = 1.5;
// A leaf's random walk: 2 cm per √frame, on top of its drift and flutter.
constexpr double kLeafWalk_m = 0.02;

double uniform(std::mt19937_64& random, double lower, double upper) {
  return std::uniform_real_distribution<double>(lower, upper)(random);
}

Eigen::Vector3d uniform3(std::mt19937_64& random, double lower, double upper) {
  return {uniform(random, lower, upper), uniform(random, lower, upper), uniform(random, lower, upper)};
}

}  // namespace

Eigen::Vector3d ClutterObject::position(double time_s) const {
  Eigen::Vector3d flutter;
  for (int i = 0; i < 3; ++i) flutter[i] = std::sin(flutter_rate_rad_per_s[i] * time_s + flutter_phase_rad[i]);
  return start_m + drift_mps * time_s + flutter_amplitude_m.cwiseProduct(flutter);
}

SyntheticCandidateSource::SyntheticCandidateSource(const StereoPose& rig, const ball::BallProperties& ball,
                                                   const ball::BallState& release, const Eigen::Vector3d& thrower_m,
                                                   double end_time_s, SyntheticSourceSettings settings,
                                                   std::uint64_t seed)
    : rig_(rig), ball_(ball), settings_(settings), random_(seed), truth_(release), end_time_s_(end_time_s) {
  if (settings_.scene == SyntheticScene::kClutter) makeClutter(thrower_m);
  walk_m_.assign(clutter_.size(), Eigen::Vector3d::Zero());
  time_s_ = uniform(random_, 0.0, 1.0 / settings_.frame_rate_hz);
  truth_ = ball::fly(release, time_s_, ball_);
}

void SyntheticCandidateSource::makeClutter(const Eigen::Vector3d& thrower_m) {
  const Eigen::Vector3d towards = Eigen::Vector3d(thrower_m.x(), thrower_m.y(), 0.0).normalized();
  const Eigen::Vector3d side(-towards.y(), towards.x(), 0.0);
  for (int i = 0; i < settings_.leaves; ++i) {
    // Leaves fall at 0.3–1.5 m/s (terminal speed of a leaf), drift with the wind, flutter at 1–4
    // Hz; every other one is there the whole throw, the rest come and go.
    ClutterObject leaf;
    leaf.kind = ClutterObject::Kind::kLeaf;
    leaf.radius_m = uniform(random_, 0.03, 0.06);
    leaf.start_m = towards * uniform(random_, 1.5, 6.0) + side * uniform(random_, -1.5, 1.5) +
                   Eigen::Vector3d(0, 0, uniform(random_, 1.5, 3.5));
    leaf.drift_mps = Eigen::Vector3d(uniform(random_, -0.8, 0.8), uniform(random_, -0.8, 0.8), -uniform(random_, 0.3, 1.5));
    leaf.flutter_amplitude_m = uniform3(random_, 0.02, 0.2);
    leaf.flutter_rate_rad_per_s = uniform3(random_, 2.0 * std::numbers::pi, 8.0 * std::numbers::pi);
    leaf.flutter_phase_rad = uniform3(random_, 0.0, 2.0 * std::numbers::pi);
    if (i % 2 == 1) {
      leaf.visible_from_s = uniform(random_, 0.0, 0.6);
      leaf.visible_until_s = leaf.visible_from_s + uniform(random_, 0.2, 0.8);
    }
    clutter_.push_back(leaf);
  }
  if (settings_.thrower_head) {
    // The thrower's head, 0.3 m behind and above the release hand, swaying slowly.
    ClutterObject head;
    head.kind = ClutterObject::Kind::kHead;
    head.radius_m = 0.1;
    head.start_m = Eigen::Vector3d(thrower_m.x(), thrower_m.y(), 0.0) + 0.3 * towards +
                   Eigen::Vector3d(0, 0, std::max(1.6, thrower_m.z() + 0.1));
    head.flutter_amplitude_m = Eigen::Vector3d(0.05, 0.08, 0.03);
    head.flutter_rate_rad_per_s = Eigen::Vector3d(2.0, 3.0, 4.0);
    head.flutter_phase_rad = uniform3(random_, 0.0, 2.0 * std::numbers::pi);
    head.drift_mps = towards * uniform(random_, -0.3, 0.3);
    clutter_.push_back(head);
  }
  for (int i = 0; i < settings_.static_objects; ++i) {
    ClutterObject thing;
    thing.radius_m = uniform(random_, 0.04, 0.08);
    thing.start_m = towards * uniform(random_, 2.0, 7.0) + side * uniform(random_, -2.0, 2.0) +
                    Eigen::Vector3d(0, 0, uniform(random_, 0.8, 2.5));
    clutter_.push_back(thing);
  }
}

std::optional<ImageDetection> SyntheticCandidateSource::see(const PosedCamera& camera, const Eigen::Vector3d& centre_m,
                                                            double radius_m) {
  if (uniform(random_, 0.0, 1.0) < settings_.occlusion_probability) return std::nullopt;
  const std::optional<Projection> projection = project(camera, centre_m);
  if (!projection) return std::nullopt;
  std::normal_distribution<double> noise(0.0, settings_.centroid_sigma_px);
  ImageDetection detection;
  detection.centre_px = projection->pixel_px + Eigen::Vector2d(noise(random_), noise(random_));
  const std::optional<double> radius = sphereImageRadius_px(camera, centre_m, radius_m);
  if (!radius || !isInImage(camera.parameters, detection.centre_px)) return std::nullopt;
  detection.radius_px = *radius + noise(random_);
  detection.score = 1.0;
  return detection;
}

void SyntheticCandidateSource::addObject(int object, const Eigen::Vector3d& centre_m, double radius_m,
                                         std::vector<Seen>& left, std::vector<Seen>& right) {
  if (const auto l = see(rig_.left, centre_m, radius_m)) left.push_back({object, *l});
  if (const auto r = see(rig_.right, centre_m, radius_m)) right.push_back({object, *r});
}

std::optional<StereoFrame> SyntheticCandidateSource::next() {
  if (time_s_ > end_time_s_) return std::nullopt;
  StereoFrame frame = observe(time_s_, truth_, rig_);
  const double period_s = 1.0 / settings_.frame_rate_hz;
  truth_ = ball::fly(truth_, period_s, ball_);
  time_s_ += period_s;
  return frame;
}

StereoFrame SyntheticCandidateSource::observe(double time_s, const ball::BallState& ball_truth, const StereoPose& rig) {
  rig_ = rig;
  std::vector<Seen> left, right;
  addObject(kBallOrigin, ball_truth.position_m, ball_.radius_m(), left, right);
  std::normal_distribution<double> walk(0.0, kLeafWalk_m);
  for (std::size_t i = 0; i < clutter_.size(); ++i) {
    const ClutterObject& object = clutter_[i];
    if (object.kind == ClutterObject::Kind::kLeaf) walk_m_[i] += Eigen::Vector3d(walk(random_), walk(random_), walk(random_));
    if (time_s < object.visible_from_s || time_s > object.visible_until_s) continue;
    addObject(static_cast<int>(i) + 1, object.position(time_s) + walk_m_[i], object.radius_m, left, right);
  }
  StereoFrame frame;
  frame.index = index_;
  frame.time_s = time_s;
  origins_.clear();
  for (const Seen& l : left) {
    for (const Seen& r : right) {
      const double slack = kRadiusSlack_px + kRadiusRatio * std::max(l.detection.radius_px, r.detection.radius_px);
      if (std::abs(l.detection.radius_px - r.detection.radius_px) > slack) continue;
      const std::optional<double> epipolar = epipolarDistance_px(rig_, l.detection.centre_px, r.detection.centre_px);
      if (!epipolar || *epipolar > settings_.epipolar_gate_px) continue;
      const std::optional<Triangulation> point =
          triangulate(rig_, l.detection.centre_px, r.detection.centre_px, settings_.centroid_sigma_px);
      if (!point) continue;
      frame.candidates.push_back({point->point_W_m, point->covariance_m2, l.detection, r.detection, *epipolar});
      origins_.push_back(l.object == r.object ? l.object : kGhostOrigin);
    }
  }
  ++index_;
  frame_truth_ = ball_truth;
  return frame;
}

}  // namespace doggy::perception
