#include "doggy/perception/detection.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "doggy/perception/background_warp.hpp"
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

/// `camera_sweep_px`: how far the camera's own motion moves the image over the exposure, which
/// sweeps the ball as well.
bool isBallLike(const BlobMeasurement& blob, const DetectorSettings& settings, double camera_sweep_px) {
  const double r = blob.detection.radius_px;
  return r >= settings.min_radius_px && r <= settings.max_radius_px &&
         blob.sweep_px <= settings.max_sweep_radii * r + camera_sweep_px &&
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
  learned_frames_.release();
  frames_ = 0;
  frames_since_warp_ = settings_.settle_frames;
  blobs_.clear();
}

void ImageBallDetector::warpBackground(const cv::Mat& map_x_px, const cv::Mat& map_y_px, double camera_sweep_px) {
  camera_sweep_px_ = camera_sweep_px;
  if (background_.empty()) return;
  if (map_x_px.type() != CV_32FC1 || map_y_px.type() != CV_32FC1 || map_x_px.size() != background_.size() ||
      map_y_px.size() != background_.size()) {
    throw std::invalid_argument("ImageBallDetector::warpBackground: needs CV_32FC1 maps of the image's size");
  }
  // Cubic: the warp repeats every frame of a pan, and bilinear resampling blurs thin structure
  // (windows seen edge-on) more with every repetition.
  cv::remap(background_, warped_, map_x_px, map_y_px, cv::INTER_CUBIC, cv::BORDER_CONSTANT);
  std::swap(background_, warped_);
  cv::Mat learned;
  cv::remap(learned_frames_, learned, map_x_px, map_y_px, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
  // Seen only where the cubic interpolation's 4 × 4 neighbours are all inside the old image.
  cv::Mat inside, within;
  cv::inRange(map_x_px, 1.0, background_.cols - 2.0, inside);
  cv::inRange(map_y_px, 1.0, background_.rows - 2.0, within);
  cv::bitwise_and(inside, within, inside);
  cv::bitwise_not(inside, inside);
  learned.setTo(cv::Scalar(0), inside);
  learned_frames_ = learned;
  frames_since_warp_ = 0;
}

void ImageBallDetector::relearnUnseen(const cv::Mat& image) {
  cv::compare(learned_frames_, 0, young_, cv::CMP_EQ);
  if (cv::countNonZero(young_) == 0) return;
  image.convertTo(warped_, background_.type());
  warped_.copyTo(background_, young_);  // the first frame a pixel is seen is its background
}

void ImageBallDetector::restartDisagreeing(const cv::Mat& image) {
  // A pixel being relearned that differs from its young background (a ball or a leaf in its
  // first frames): start afresh from this frame, so that it is learned only after relearn_frames
  // frames that agree, and a body that passed leaves no ghost.
  cv::compare(learned_frames_, settings_.relearn_frames, young_, cv::CMP_LT);
  cv::bitwise_and(mask_, young_, young_);
  if (cv::countNonZero(young_) == 0) return;
  image.convertTo(warped_, background_.type());
  warped_.copyTo(background_, young_);
  learned_frames_.setTo(cv::Scalar(0), young_);
}

void ImageBallDetector::markBlob(int label, const cv::Rect& box) {
  // The blob's pixels and the rim of two pixels about it (its soft edge below the threshold).
  const cv::Rect grown = cv::Rect(box.x - 2, box.y - 2, box.width + 4, box.height + 4) & cv::Rect(0, 0, labels_.cols, labels_.rows);
  cv::Mat own;
  cv::compare(labels_(grown), label, own, cv::CMP_EQ);
  cv::dilate(own, own, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)));
  cv::bitwise_or(ball_like_(grown), own, ball_like_(grown));
}

int ImageBallDetector::tolerancePx() const {
  // The residual grows with the camera's speed: half its sweep over the exposure, 1 px at least
  // (a warp by a fraction of a pixel already moves a sharp edge's pixels by one). The tolerance
  // costs contrast where a ball crosses an edge of the background (the horizon).
  return std::clamp(static_cast<int>(std::ceil(0.5 * camera_sweep_px_)), 1, std::max(1, settings_.misregistration_px));
}

bool ImageBallDetector::settling() const { return frames_since_warp_ < settings_.settle_frames; }

void ImageBallDetector::toleratingDifference(const cv::Mat& image) {
  // How far the image is outside the range of the background within tolerancePx(), per
  // channel: the warp's residual (the parallax of structure nearer or farther than assumed, the
  // motion blur that changed with the pan's speed) moves the background's edges by a pixel or
  // two, which a plain difference would see as foreground along every edge.
  const int side = 2 * tolerancePx() + 1;
  const cv::Mat square = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(side, side));
  cv::erode(background8_, background_low_, square);
  cv::dilate(background8_, background_high_, square);
  cv::subtract(image, background_high_, difference3_);  // saturates at 0 below the range's top
  cv::subtract(background_low_, image, below_);
  cv::add(difference3_, below_, difference3_);
}

void ImageBallDetector::learn(const cv::Mat& image) {
  // Learn only where nothing moves: a ball learned in would leave a ghost that its next image
  // overlaps. Every tenth frame learns everywhere, so that what stopped moving (or the ghost of
  // a body present at the start) fades in at a tenth of the rate. While the camera moves and
  // settles, the background is off where the warp is approximate and the motion blur changes
  // with the pan's speed: everything but the ball-like blobs learns at the faster rate then, so
  // that what the warp got wrong fades within a few frames instead of staying foreground.
  const double rate = std::max(settings_.background_rate, 1.0 / frames_);
  const bool moving = settling();
  if (moving) {
    cv::bitwise_not(ball_like_, still_);
    cv::bitwise_and(still_, mature_, still_);
    cv::accumulateWeighted(image, background_, std::max(rate, settings_.moving_background_rate), still_);
    if (frames_ % 10 == 0) cv::accumulateWeighted(image, background_, rate, ball_like_);
  } else {
    cv::bitwise_not(mask_, still_);
    cv::bitwise_and(still_, mature_, still_);
    cv::accumulateWeighted(image, background_, rate, still_);
    if (frames_ % 10 == 0) cv::accumulateWeighted(image, background_, rate, mask_);  // mask_: mature only
  }
  // Newly exposed pixels that agree with their young background: at half weight.
  cv::compare(learned_frames_, settings_.relearn_frames, young_, cv::CMP_LT);
  cv::accumulateWeighted(image, background_, 0.5, young_);
  cv::add(learned_frames_, cv::Scalar(1), learned_frames_);  // saturates at 255
  if (frames_since_warp_ < settings_.settle_frames) ++frames_since_warp_;
}

std::vector<ImageDetection> ImageBallDetector::detect(const cv::Mat& image) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 3 && image.channels() != 1)) {
    throw std::invalid_argument("ImageBallDetector: needs an 8-bit BGR or grey image");
  }
  blobs_.clear();
  std::vector<ImageDetection> found;
  if (background_.empty() || background_.size() != image.size() || background_.channels() != image.channels()) {
    image.convertTo(background_, CV_MAKETYPE(CV_32F, image.channels()));
    learned_frames_ = cv::Mat(image.size(), CV_8U, cv::Scalar(255));
    frames_ = 1;
    frames_since_warp_ = settings_.settle_frames;
    return found;
  }
  relearnUnseen(image);
  cv::compare(learned_frames_, settings_.relearn_frames, mature_, cv::CMP_GE);
  // The lighting's gain moves faster than the running mean follows: scale the background to the
  // image's mean brightness first (over the pixels the background has learned).
  const double image_mean = cv::sum(cv::mean(image, mature_))[0];
  const double background_mean = cv::sum(cv::mean(background_, mature_))[0];
  const double gain = background_mean > 1.0 ? image_mean / background_mean : 1.0;
  background_.convertTo(background8_, image.type(), gain);
  if (settling()) {
    toleratingDifference(image);
  } else {
    cv::absdiff(image, background8_, difference3_);
  }
  if (image.channels() == 3) {
    cv::transform(difference3_, difference_, cv::Matx13f(1.0f, 1.0f, 1.0f));
  } else {
    difference_ = difference3_;
  }
  cv::threshold(difference_, mask_, settings_.threshold_grey, 255, cv::THRESH_BINARY);
  restartDisagreeing(image);
  cv::bitwise_and(mask_, mature_, mask_);  // pixels being relearned detect nothing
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
  ball_like_ = cv::Mat::zeros(image.size(), CV_8U);
  for (int label : labels) {
    const int* s = stats_.ptr<int>(label);
    const cv::Rect box(s[cv::CC_STAT_LEFT], s[cv::CC_STAT_TOP], s[cv::CC_STAT_WIDTH], s[cv::CC_STAT_HEIGHT]);
    BlobMeasurement blob = measureBlob(difference_, labels_, box, label, settings_);
    if (isBallLike(blob, settings_, settling() ? camera_sweep_px_ : 0.0)) {
      found.push_back(blob.detection);
      markBlob(label, box);
    }
    blobs_.push_back(blob);
  }
  ++frames_;
  learn(image);
  return found;
}

Detector::Detector(const robot::RobotParameters& parameters, const ball::BallParameters& ball, DetectorSettings settings)
    : settings_(settings), ball_radius_m_(ball.ball.radius_m()), left_(settings), right_(settings) {
  if (!parameters.cameras) throw std::invalid_argument("Detector: the parameters have no cameras section");
  exposure_per_frame_ = parameters.cameras->exposure_s * parameters.cameras->frame_rate_Hz;
}

void Detector::reset() {
  left_.reset();
  right_.reset();
  have_pose_ = false;
}

double Detector::cameraSweep_px() const {
  // The image moved by the warp's displacement between two frames (the largest of the corners'
  // and the centre's: a turn about the optical axis moves the corners most); over the exposure it
  // moves by the exposure's share of the frame period.
  double moved_px = 0.0;
  const int last_column = map_x_px_.cols - 1, last_row = map_x_px_.rows - 1;
  for (const cv::Point& at : {cv::Point(last_column / 2, last_row / 2), cv::Point(0, 0), cv::Point(last_column, 0),
                              cv::Point(0, last_row), cv::Point(last_column, last_row)}) {
    const double dx = static_cast<double>(map_x_px_.at<float>(at)) - at.x;
    const double dy = static_cast<double>(map_y_px_.at<float>(at)) - at.y;
    moved_px = std::max(moved_px, std::hypot(dx, dy));
  }
  return moved_px * exposure_per_frame_;
}

void Detector::warpBackgrounds(const StereoPose& poses) {
  const auto gridFor = [](cv::Mat& grid, const PosedCamera& camera) -> const cv::Mat& {
    const cv::Size size(camera.parameters.image_size_px.x(), camera.parameters.image_size_px.y());
    if (grid.size() != size) grid = normalisedPixelGrid(camera.parameters);
    return grid;
  };
  interpolatedViewWarpMaps(last_pose_.left, poses.left, gridFor(left_grid_, poses.left), map_x_px_, map_y_px_,
               settings_.background_distance_m);
  left_.warpBackground(map_x_px_, map_y_px_, cameraSweep_px());
  interpolatedViewWarpMaps(last_pose_.right, poses.right, gridFor(right_grid_, poses.right), map_x_px_, map_y_px_,
               settings_.background_distance_m);
  right_.warpBackground(map_x_px_, map_y_px_, cameraSweep_px());
}

StereoFrame Detector::detect(const cv::Mat& left, const cv::Mat& right, const StereoPose& poses, int index,
                             double time_s) {
  if (have_pose_ && !samePose(poses, last_pose_)) {
    if (settings_.warp_background) {
      warpBackgrounds(poses);
    } else {
      left_.reset();
      right_.reset();
    }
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
