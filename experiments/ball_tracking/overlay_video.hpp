#pragma once
// The overlay video of `doggy track` (and the ball game): the left camera's image with what
// perception made of it drawn on top, one video frame per camera frame.
//
// Drawn: every image detection (thin yellow circle of its radius); every stereo candidate (cyan
// cross at its left-image centre); every tentative track (grey dot at its projected position);
// every confirmed track (green circle of the ball's image radius); the chosen track in red with
// its trail (its last 50 positions) and its predicted flight to the first touch of the hitting
// region (a red polyline, 10 ms steps, the track's c_d), the predicted hit point as a magenta
// cross; a caption with the frame, its time, the task decision and the predicted time to
// impact. The container follows the file name: .mp4 MPEG-4 Part 2 ("mp4v"), .avi Motion JPEG,
// both through OpenCV's FFmpeg backend, at the camera's frame rate.

#include <deque>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball_task/tracked_task.hpp"
#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/stereo_frame.hpp"
#include "doggy/perception/tracker.hpp"
#include "output_directory.hpp"

namespace doggy::experiments {

/// The video cannot be written (an output error: exit status 1).
class OverlayVideoError : public OutputError {
 public:
  using OutputError::OutputError;
};

/// What one frame's overlay shows (pointers may be null: nothing of that kind is drawn).
struct OverlayContent {
  const perception::StereoFrame* frame = nullptr;
  const std::vector<perception::ImageDetection>* left_detections = nullptr;
  const perception::Tracker* tracker = nullptr;
  const ball_task::TrackedTask* task = nullptr;
  std::string caption;
};

/// Draws `content` on `image` (8-bit BGR, the left camera's) seen by `camera`; `trails` keeps
/// the chosen track's past image positions between frames.
class OverlayPainter {
 public:
  OverlayPainter(perception::PosedCamera camera, ball::BallProperties ball);
  void setCamera(const perception::PosedCamera& camera) { camera_ = camera; }
  void draw(cv::Mat& image, const OverlayContent& content);
  /// Forget the trails (a new throw).
  void reset() { trail_.clear(); trail_id_ = -1; }

 private:
  void drawTracks(cv::Mat& image, const perception::Tracker& tracker);
  void drawChosen(cv::Mat& image, const perception::Track& chosen, const ball_task::TrackedTask* task);
  std::optional<cv::Point2d> pixelOf(const Eigen::Vector3d& point_W_m) const;

  perception::PosedCamera camera_;
  ball::BallProperties ball_;
  std::deque<cv::Point2d> trail_;
  int trail_id_ = -1;
};

/// Writes the frames into `file` (in an output set's staging folder: OutputDirectory::stage).
class OverlayVideo {
 public:
  /// Throws OverlayVideoError when OpenCV cannot open a writer for the name's container, or the
  /// extension is neither .mp4 nor .avi.
  OverlayVideo(const std::filesystem::path& file, const std::string& shown_as, double frame_rate_Hz, cv::Size size);
  void write(const cv::Mat& image);
  /// Finishes the file (the container's index); call before the set is committed.
  void close() { writer_.release(); }
  int frames() const { return frames_; }

 private:
  cv::VideoWriter writer_;
  std::string shown_as_;
  cv::Size size_;
  int frames_ = 0;
};

}  // namespace doggy::experiments
