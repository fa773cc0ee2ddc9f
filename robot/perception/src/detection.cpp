#include "doggy/perception/detection.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "doggy/perception/stereo_matching.hpp"

namespace doggy::perception {
namespace {

constexpr double kPi = std::numbers::pi;

/// A unit disc swept over ρ radii (a stadium): its second moments along and across the sweep,
/// per unit radius squared (closed forms: rectangle 2ρ × 2 plus two half discs).
struct StadiumMoments {
  double along = 0.0;
  double across = 0.0;
  double area = 0.0;
};

StadiumMoments stadium(double rho) {
  StadiumMoments m;
  m.area = kPi + 2.0 * rho;
  m.across = (2.0 * rho / 3.0 + kPi / 4.0) / m.area;
  m.along = (rho * rho * rho / 6.0 + rho * rho * kPi / 4.0 + 4.0 * rho / 3.0 + kPi / 4.0) / m.area;
  return m;
}

/// The sweep ρ (in radii) whose stadium has the elongation sqrt(along/across) of `ratio` ≥ 1,
/// by bisection (the elongation grows with ρ); capped at `max_rho`.
double sweepForElongation(double ratio, double max_rho) {
  double low = 0.0, high = max_rho;
  const auto elongation = [](double rho) {
    const StadiumMoments m = stadium(rho);
    return std::sqrt(m.along / m.across);
  };
  if (ratio >= elongation(high)) return high;
  for (int i = 0; i < 40; ++i) {
    const double middle = 0.5 * (low + high);
    (elongation(middle) < ratio ? low : high) = middle;
  }
  return 0.5 * (low + high);
}

/// The typical contrast of a blob: the 75th percentile of the differences over its pixels.
double blobContrast(const cv::Mat& difference, const cv::Mat& labels, const cv::Rect& box, int label) {
  std::vector<unsigned char> values;
  values.reserve(static_cast<std::size_t>(box.area()));
  for (int row = box.y; row < box.y + box.height; ++row) {
    const auto* d = difference.ptr<unsigned char>(row);
    const auto* l = labels.ptr<int>(row);
    for (int column = box.x; column < box.x + box.width; ++column) {
      if (l[column] == label) values.push_back(d[column]);
    }
  }
  if (values.empty()) return 0.0;
  const auto nth = values.begin() + static_cast<std::ptrdiff_t>(values.size() * 3 / 4);
  std::nth_element(values.begin(), nth, values.end());
  return *nth;
}

/// Measures the blob `label` within `box` with soft weights clamp((d − floor)/(contrast − floor)),
/// over its own pixels and unlabelled ones next to it (the anti-aliased rim below the threshold).
BlobMeasurement measureBlob(const cv::Mat& difference, const cv::Mat& labels, cv::Rect box, int label,
                            const DetectorSettings& settings) {
  BlobMeasurement blob;
  const double contrast = blobContrast(difference, labels, box, label);
  const double floor = settings.threshold_grey / 3.0;
  box = cv::Rect(box.x - 2, box.y - 2, box.width + 4, box.height + 4) & cv::Rect(0, 0, difference.cols, difference.rows);
  if (!(contrast > floor)) return blob;
  // Saturate at 1.5 × the threshold, not at the blob's contrast: the ball's shaded side differs
  // less from the background than its lit side, and full weight for both keeps the centroid on
  // the disc's centre instead of pulling it towards the light.
  const double saturation = std::min(contrast, 1.5 * settings.threshold_grey);
  double w_sum = 0.0, x_sum = 0.0, y_sum = 0.0, xx = 0.0, yy = 0.0, xy = 0.0;
  const double scale = 1.0 / (saturation - floor);
  for (int row = box.y; row < box.y + box.height; ++row) {
    const auto* d = difference.ptr<unsigned char>(row);
    const auto* l = labels.ptr<int>(row);
    for (int column = box.x; column < box.x + box.width; ++column) {
      if (l[column] != label && l[column] != 0) continue;
      const double w = std::clamp((d[column] - floor) * scale, 0.0, 1.0);
      if (w <= 0.0) continue;
      const double x = column - box.x, y = row - box.y;  // local, for the sums' precision
      w_sum += w;
      x_sum += w * x;
      y_sum += w * y;
      xx += w * x * x;
      yy += w * y * y;
      xy += w * x * y;
    }
  }
  if (w_sum < 1.0) return blob;
  const double mx = x_sum / w_sum, my = y_sum / w_sum;
  const double cxx = xx / w_sum - mx * mx, cyy = yy / w_sum - my * my, cxy = xy / w_sum - mx * my;
  const double half_trace = 0.5 * (cxx + cyy), root = std::sqrt(0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy);
  const double major = half_trace + root, minor = std::max(half_trace - root, 1e-12);
  const double rho = sweepForElongation(std::sqrt(major / minor), 2.0 * settings.max_sweep_radii);
  const StadiumMoments model = stadium(rho);
  const double radius = std::sqrt(minor / model.across);
  blob.area_px = w_sum;
  blob.sweep_px = rho * radius;
  blob.fill = w_sum / (radius * radius * model.area);
  blob.detection.centre_px = {box.x + mx, box.y + my};
  blob.detection.radius_px = radius;
  // Confidence: how well the blob fills its stadium, and how far its contrast is above the threshold.
  const double fill_score = std::clamp(1.0 - std::abs(blob.fill - 1.0) / 0.2, 0.0, 1.0);
  const double contrast_score = std::clamp(contrast / (3.0 * settings.threshold_grey), 0.0, 1.0);
  blob.detection.score = fill_score * contrast_score;
  return blob;
}

bool isBallLike(const BlobMeasurement& blob, const DetectorSettings& settings) {
  const double r = blob.detection.radius_px;
  return r >= settings.min_radius_px && r <= settings.max_radius_px && blob.sweep_px <= settings.max_sweep_radii * r &&
         blob.fill >= settings.min_fill && blob.fill <= settings.max_fill;
}

bool samePose(const StereoPose& a, const StereoPose& b) {
  return a.left.world_from_camera.isApprox(b.left.world_from_camera, 1e-12) &&
         a.right.world_from_camera.isApprox(b.right.world_from_camera, 1e-12);
}

}  // namespace

ImageBallDetector::ImageBallDetector(DetectorSettings settings) : settings_(settings) {}

void ImageBallDetector::reset() {
  background_.release();
  frames_ = 0;
  blobs_.clear();
}

std::vector<ImageDetection> ImageBallDetector::detect(const cv::Mat& image) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 3 && image.channels() != 1)) {
    throw std::invalid_argument("ImageBallDetector: needs an 8-bit BGR or grey image");
  }
  blobs_.clear();
  std::vector<ImageDetection> found;
  if (background_.empty() || background_.size() != image.size() || background_.channels() != image.channels()) {
    image.convertTo(background_, CV_MAKETYPE(CV_32F, image.channels()));
    frames_ = 1;
    return found;
  }
  // The lighting's gain moves faster than the running mean follows: scale the background to the
  // image's mean brightness first.
  const double image_mean = cv::sum(cv::mean(image))[0], background_mean = cv::sum(cv::mean(background_))[0];
  const double gain = background_mean > 1.0 ? image_mean / background_mean : 1.0;
  background_.convertTo(background8_, image.type(), gain);
  cv::absdiff(image, background8_, difference3_);
  if (image.channels() == 3) {
    cv::transform(difference3_, difference_, cv::Matx13f(1.0f, 1.0f, 1.0f));
  } else {
    difference_ = difference3_;
  }
  cv::threshold(difference_, mask_, settings_.threshold_grey, 255, cv::THRESH_BINARY);
  const int count = cv::connectedComponentsWithStats(mask_, labels_, stats_, centroids_, 8, CV_32S);
  const double min_area = 0.5 * kPi * settings_.min_radius_px * settings_.min_radius_px;
  const double max_side = 2.0 * settings_.max_radius_px * (1.0 + settings_.max_sweep_radii) + 4.0;
  std::vector<int> labels;
  for (int label = 1; label < count; ++label) {
    const int* s = stats_.ptr<int>(label);
    if (s[cv::CC_STAT_AREA] >= min_area && s[cv::CC_STAT_WIDTH] <= max_side && s[cv::CC_STAT_HEIGHT] <= max_side) {
      labels.push_back(label);
    }
  }
  std::sort(labels.begin(), labels.end(), [this](int a, int b) {
    return stats_.ptr<int>(a)[cv::CC_STAT_AREA] > stats_.ptr<int>(b)[cv::CC_STAT_AREA];
  });
  if (labels.size() > static_cast<std::size_t>(settings_.max_blobs_per_image)) {
    labels.resize(static_cast<std::size_t>(settings_.max_blobs_per_image));
  }
  for (int label : labels) {
    const int* s = stats_.ptr<int>(label);
    const cv::Rect box(s[cv::CC_STAT_LEFT], s[cv::CC_STAT_TOP], s[cv::CC_STAT_WIDTH], s[cv::CC_STAT_HEIGHT]);
    BlobMeasurement blob = measureBlob(difference_, labels_, box, label, settings_);
    if (isBallLike(blob, settings_)) found.push_back(blob.detection);
    blobs_.push_back(blob);
  }
  ++frames_;
  // Learn only where nothing moves: a ball learned in would leave a ghost that its next image
  // overlaps. Every tenth frame learns everywhere, so that what stopped moving (or the ghost of
  // a body present at the start) fades in at a tenth of the rate.
  const double rate = std::max(settings_.background_rate, 1.0 / frames_);
  if (frames_ % 10 == 0) {
    cv::accumulateWeighted(image, background_, rate);
  } else {
    cv::bitwise_not(mask_, still_);
    cv::accumulateWeighted(image, background_, rate, still_);
  }
  return found;
}

Detector::Detector(const robot::RobotParameters& parameters, const ball::BallParameters& ball, DetectorSettings settings)
    : settings_(settings), ball_radius_m_(ball.ball.radius_m()), left_(settings), right_(settings) {
  if (!parameters.cameras) throw std::invalid_argument("Detector: the parameters have no cameras section");
}

void Detector::reset() {
  left_.reset();
  right_.reset();
  have_pose_ = false;
}

StereoFrame Detector::detect(const cv::Mat& left, const cv::Mat& right, const StereoPose& poses, int index,
                             double time_s) {
  if (have_pose_ && !samePose(poses, last_pose_)) {
    left_.reset();
    right_.reset();
  }
  last_pose_ = poses;
  have_pose_ = true;
  left_detections_ = left_.detect(left);
  right_detections_ = right_.detect(right);
  StereoFrame frame;
  frame.index = index;
  frame.time_s = time_s;
  frame.candidates = matchStereo(poses, left_detections_, right_detections_, ball_radius_m_, settings_);
  return frame;
}

}  // namespace doggy::perception
