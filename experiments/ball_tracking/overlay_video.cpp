#include "overlay_video.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "doggy/ball/flight.hpp"
#include "doggy/perception/ball_ekf.hpp"
#include "doggy/perception/projection.hpp"

namespace doggy::experiments {
namespace {

// BGR colours.
const cv::Scalar kDetectionColour(0, 220, 255);
const cv::Scalar kCandidateColour(255, 255, 0);
const cv::Scalar kTentativeColour(160, 160, 160);
const cv::Scalar kConfirmedColour(0, 200, 0);
const cv::Scalar kChosenColour(0, 0, 255);
const cv::Scalar kHitColour(255, 0, 255);
constexpr std::size_t kTrailLength = 50;
constexpr double kFlightDrawStep_s = 0.01;

cv::Point rounded(const cv::Point2d& p) { return {static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y))}; }
cv::Point rounded(const Eigen::Vector2d& p) { return rounded(cv::Point2d(p.x(), p.y())); }

void drawCaption(cv::Mat& image, const std::string& caption) {
  if (caption.empty()) return;
  const cv::Point origin(8, 20);
  cv::putText(image, caption, origin, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(image, caption, origin, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

}  // namespace

OverlayPainter::OverlayPainter(perception::PosedCamera camera, ball::BallProperties ball)
    : camera_(std::move(camera)), ball_(ball) {}

std::optional<cv::Point2d> OverlayPainter::pixelOf(const Eigen::Vector3d& point_W_m) const {
  const auto projection = perception::project(camera_, point_W_m);
  if (!projection) return std::nullopt;
  return cv::Point2d(projection->pixel_px.x(), projection->pixel_px.y());
}

void OverlayPainter::draw(cv::Mat& image, const OverlayContent& content) {
  if (content.left_detections != nullptr) {
    for (const perception::ImageDetection& d : *content.left_detections) {
      cv::circle(image, rounded(d.centre_px), std::max(2, static_cast<int>(std::lround(d.radius_px))), kDetectionColour, 1,
                 cv::LINE_AA);
    }
  }
  if (content.frame != nullptr) {
    for (const perception::StereoCandidate& c : content.frame->candidates) {
      cv::drawMarker(image, rounded(c.left.centre_px), kCandidateColour, cv::MARKER_CROSS, 9, 1, cv::LINE_AA);
    }
  }
  if (content.tracker != nullptr) {
    drawTracks(image, *content.tracker);
    if (const perception::Track* chosen = content.tracker->chosen(); chosen != nullptr) {
      drawChosen(image, *chosen, content.task);
    }
  }
  drawCaption(image, content.caption);
}

void OverlayPainter::drawTracks(cv::Mat& image, const perception::Tracker& tracker) {
  for (const perception::Track& track : tracker.tracks()) {
    const Eigen::Vector3d position = track.estimate.mean.head<3>();
    const auto pixel = pixelOf(position);
    if (!pixel) continue;
    if (track.status != perception::TrackStatus::kConfirmed) {
      cv::circle(image, rounded(*pixel), 2, kTentativeColour, cv::FILLED, cv::LINE_AA);
      continue;
    }
    const double radius_px = perception::sphereImageRadius_px(camera_, position, ball_.radius_m()).value_or(4.0);
    cv::circle(image, rounded(*pixel), std::max(3, static_cast<int>(std::lround(radius_px)) + 3), kConfirmedColour, 1,
               cv::LINE_AA);
  }
}

void OverlayPainter::drawChosen(cv::Mat& image, const perception::Track& chosen, const ball_task::TrackedTask* task) {
  if (chosen.id != trail_id_) {
    trail_.clear();
    trail_id_ = chosen.id;
  }
  if (const auto pixel = pixelOf(chosen.estimate.mean.head<3>()); pixel) {
    trail_.push_back(*pixel);
    if (trail_.size() > kTrailLength) trail_.pop_front();
  }
  for (std::size_t i = 1; i < trail_.size(); ++i) cv::line(image, rounded(trail_[i - 1]), rounded(trail_[i]), kChosenColour, 2, cv::LINE_AA);
  if (task == nullptr || !task->prediction) return;
  // The predicted flight from the estimate now to the predicted first touch.
  const ball::BallProperties properties = perception::withDrag(ball_, chosen.estimate.dragCoefficient());
  ball::BallState state = chosen.estimate.state();
  std::optional<cv::Point2d> previous = pixelOf(state.position_m);
  for (double t = chosen.estimate.time_s; t < task->prediction->time_s; t += kFlightDrawStep_s) {
    state = ball::fly(state, std::min(kFlightDrawStep_s, task->prediction->time_s - t), properties);
    const std::optional<cv::Point2d> next = pixelOf(state.position_m);
    if (previous && next) cv::line(image, rounded(*previous), rounded(*next), kChosenColour, 1, cv::LINE_AA);
    previous = next;
  }
  if (const auto hit = pixelOf(task->prediction->ball.position_m); hit) {
    cv::drawMarker(image, rounded(*hit), kHitColour, cv::MARKER_TILTED_CROSS, 15, 2, cv::LINE_AA);
  }
}

OverlayVideo::OverlayVideo(const std::filesystem::path& file, const std::string& shown_as, double frame_rate_Hz,
                           cv::Size size)
    : shown_as_(shown_as), size_(size) {
  const std::string extension = file.extension().string();
  int fourcc = 0;
  if (extension == ".mp4") {
    fourcc = cv::VideoWriter::fourcc('m', 'p', '4', 'v');
  } else if (extension == ".avi") {
    fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
  } else {
    throw OverlayVideoError(fmt::format("{}: a video must be .mp4 or .avi", shown_as));
  }
  if (!writer_.open(file.string(), cv::CAP_FFMPEG, fourcc, frame_rate_Hz, size, true)) {
    throw OverlayVideoError(fmt::format("{}: OpenCV cannot open a {} writer", shown_as, extension));
  }
}

void OverlayVideo::write(const cv::Mat& image) {
  if (image.size() != size_ || image.type() != CV_8UC3) {
    throw OverlayVideoError(fmt::format("{}: frame {} is not an 8-bit BGR image of {}x{} px", shown_as_, frames_,
                                        size_.width, size_.height));
  }
  writer_.write(image);
  ++frames_;
}

}  // namespace doggy::experiments
