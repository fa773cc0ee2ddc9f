#include "game_perception.hpp"

#include <optional>
#include <utility>

namespace doggy::experiments {
namespace {

/// The error of the detection nearest the true centre among those that are the ball, or nothing.
std::optional<Eigen::Vector2d> ballCentroidError(const std::vector<perception::ImageDetection>& detections,
                                                 const perception::BallImageTruth& truth, bool released) {
  std::optional<Eigen::Vector2d> nearest;
  for (const perception::ImageDetection& detection : detections) {
    if (!perception::detectsBall(detection, truth, released)) continue;
    const Eigen::Vector2d error = detection.centre_px - truth.centre_px;
    if (!nearest || error.norm() < nearest->norm()) nearest = error;
  }
  return nearest;
}

}  // namespace

const MeasuredCandidateModel& measuredModelOf(perception::SyntheticScene scene) {
  return scene == perception::SyntheticScene::kClutter ? kMeasuredClutterModel : kMeasuredPlainModel;
}

perception::SyntheticSourceSettings measuredCandidateModel(perception::SyntheticScene scene) {
  const MeasuredCandidateModel& measured = measuredModelOf(scene);
  perception::SyntheticSourceSettings model;
  model.scene = scene;
  model.centroid_sigma_px = measured.centroid_sigma_px;
  model.occlusion_probability = measured.miss_probability;
  if (scene == perception::SyntheticScene::kClutter) {
    model.leaves = measured.leaves;
    model.static_objects = measured.static_objects;
  }
  return model;
}

void PerceptionTally::add(const PerceptionTally& other) {
  frames += other.frames;
  false_candidates += other.false_candidates;
  whole_ball_images += other.whole_ball_images;
  missed_ball_images += other.missed_ball_images;
  centroid_errors += other.centroid_errors;
  centroid_error_squares_px2 += other.centroid_error_squares_px2;
}

ImagePerception::ImagePerception(const robot::RobotParameters& robot, const ball::BallParameters& ball,
                                 const ball::Throw& thrown, perception::SceneKind scene, std::uint64_t seed)
    : renderer_(robot, ball, thrown.release, thrown.flight_time_s, scene, seed),
      detector_(robot, ball),
      frame_period_s_(1.0 / robot.requireCameras("the game's images", "the image perception needs the camera rig")
                                .frame_rate_Hz) {}

void ImagePerception::preRoll(double first_time_s, const perception::RigMotion& motion) {
  perception::RigMotion still = motion;
  still.yaw_rate_rad_per_s = 0.0;
  still.bearing_rate_rad_per_s.setZero();
  const int frames = renderer_.settings().pre_roll_frames;
  for (int i = 0; i < frames; ++i) {
    const double time_s = first_time_s - static_cast<double>(frames - i) * frame_period_s_;
    const perception::RenderedFrame rendered = renderer_.renderFrameAt(time_s, still);
    detector_.detect(rendered.left, rendered.right, rendered.poses, i - frames, time_s);
  }
}

perception::StereoFrame ImagePerception::expose(int index, double time_s, const perception::RigMotion& motion) {
  if (!rolled_) {
    preRoll(time_s, motion);
    rolled_ = true;
  }
  perception::RenderedFrame rendered = renderer_.renderFrameAt(time_s, motion);
  perception::StereoFrame frame = detector_.detect(rendered.left, rendered.right, rendered.poses, index, time_s);
  score(rendered, frame);
  left_image_ = std::move(rendered.left);
  return frame;
}

void ImagePerception::score(const perception::RenderedFrame& rendered, const perception::StereoFrame& frame) {
  const perception::FrameTruth& truth = rendered.truth;
  ++tally_.frames;
  for (const perception::StereoCandidate& candidate : frame.candidates) {
    if (!perception::candidateIsBall(candidate, truth, rendered.poses)) ++tally_.false_candidates;
  }
  const auto scoreImage = [&](const perception::BallImageTruth& image,
                              const std::vector<perception::ImageDetection>& detections) {
    if (!image.whole_in_image) return;
    ++tally_.whole_ball_images;
    const std::optional<Eigen::Vector2d> error = ballCentroidError(detections, image, truth.released);
    if (!error) {
      ++tally_.missed_ball_images;
      return;
    }
    ++tally_.centroid_errors;
    tally_.centroid_error_squares_px2 += error->cwiseAbs2();
  };
  scoreImage(truth.left, detector_.lastLeft());
  scoreImage(truth.right, detector_.lastRight());
}

}  // namespace doggy::experiments
