#include "recorded_images.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>
#include <system_error>
#include <utility>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace doggy::experiments {
namespace fs = std::filesystem;
namespace {

std::string lowerExtension(const fs::path& file) {
  std::string extension = file.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension;
}

bool isImageName(const fs::path& file) {
  const std::string extension = lowerExtension(file);
  return extension == ".png" || extension == ".jpg" || extension == ".jpeg";
}

RecordingError sizeError(const std::string& file, const cv::Size& size, const robot::CameraParameters& camera,
                         const std::string& key, const fs::path& params_file) {
  return RecordingError(fmt::format("{}: {}x{} px, but {}.image_size_px in {} is {}x{}", file, size.width, size.height,
                                    key, params_file.string(), camera.image_size_px.x(), camera.image_size_px.y()));
}

/// 8-bit BGR, whatever the file held (grey, BGRA).
cv::Mat toBgr(const cv::Mat& image) {
  if (image.channels() == 3) return image;
  cv::Mat bgr;
  cv::cvtColor(image, bgr, image.channels() == 4 ? cv::COLOR_BGRA2BGR : cv::COLOR_GRAY2BGR);
  return bgr;
}

}  // namespace

std::vector<fs::path> listImageFiles(const fs::path& path, const std::string& option) {
  std::error_code error;
  fs::path folder = path;
  std::string prefix;
  if (!fs::is_directory(path, error)) {
    folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
    prefix = path.filename().string();
    if (!fs::is_directory(folder, error)) {
      throw RecordingError(fmt::format("{} {}: neither a folder nor a folder and a file-name prefix", option, path.string()));
    }
  }
  std::vector<fs::path> images;
  for (const auto& entry : fs::directory_iterator(folder, error)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_regular_file(error) && isImageName(entry.path()) && name.starts_with(prefix)) {
      images.push_back(entry.path());
    }
  }
  if (error) throw RecordingError(fmt::format("{} {}: cannot list the folder: {}", option, folder.string(), error.message()));
  if (images.empty()) throw RecordingError(fmt::format("{} {}: no PNG or JPEG images", option, path.string()));
  std::sort(images.begin(), images.end());
  return images;
}

bool isVideoFile(const fs::path& path) {
  static const std::set<std::string> kVideo = {".avi", ".mp4", ".mkv", ".mov", ".webm"};
  std::error_code error;
  return fs::is_regular_file(path, error) && kVideo.contains(lowerExtension(path));
}

struct Recording::Video {
  cv::VideoCapture capture;
};

Recording::Recording(const fs::path& path, const std::string& option, const robot::CameraParameters& camera,
                     double frame_rate_Hz, const std::string& key, const fs::path& params_file)
    : path_(path), size_(camera.image_size_px.x(), camera.image_size_px.y()) {
  if (isVideoFile(path)) {
    video_ = std::make_unique<Video>();
    if (!video_->capture.open(path.string(), cv::CAP_FFMPEG)) {
      throw RecordingError(fmt::format("{}: cannot open the video ({})", path.string(), option));
    }
    const cv::Size size(static_cast<int>(video_->capture.get(cv::CAP_PROP_FRAME_WIDTH)),
                        static_cast<int>(video_->capture.get(cv::CAP_PROP_FRAME_HEIGHT)));
    if (size != size_) throw sizeError(path.string(), size, camera, key, params_file);
    const double fps = video_->capture.get(cv::CAP_PROP_FPS);
    if (!(std::abs(fps - frame_rate_Hz) <= 0.01 * frame_rate_Hz)) {
      throw RecordingError(fmt::format("{}: {} frames/s, but cameras.frame_rate_Hz in {} is {}", path.string(), fps,
                                       params_file.string(), frame_rate_Hz));
    }
    frames_ = static_cast<std::size_t>(std::max(0.0, video_->capture.get(cv::CAP_PROP_FRAME_COUNT)));
    if (frames_ == 0) throw RecordingError(fmt::format("{}: the video has no frames ({})", path.string(), option));
    return;
  }
  files_ = listImageFiles(path, option);
  for (const fs::path& file : files_) {
    const cv::Mat image = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
    if (image.empty() || image.depth() != CV_8U) {
      throw RecordingError(fmt::format("{}: cannot read an 8-bit image (not a PNG or JPEG file?)", file.string()));
    }
    if (image.size() != size_) throw sizeError(file.string(), image.size(), camera, key, params_file);
  }
  frames_ = files_.size();
}

Recording::~Recording() = default;
Recording::Recording(Recording&&) noexcept = default;
Recording& Recording::operator=(Recording&&) noexcept = default;

bool Recording::read(cv::Mat& image) {
  if (next_ >= frames_) return false;
  const std::size_t index = next_++;
  if (video_) {
    if (!video_->capture.read(image) || image.empty()) {
      throw RecordingError(fmt::format("{}: frame {} of {} cannot be read", path_.string(), index, frames_));
    }
    if (image.size() != size_) {
      throw RecordingError(fmt::format("{}: frame {} is {}x{} px, not {}x{}", path_.string(), index, image.cols,
                                       image.rows, size_.width, size_.height));
    }
  } else {
    image = cv::imread(files_[index].string(), cv::IMREAD_UNCHANGED);
    // Checked when opened; a file changed since then is refused, not guessed at.
    if (image.empty() || image.depth() != CV_8U || image.size() != size_) {
      throw RecordingError(fmt::format("{}: cannot read the image again as an 8-bit {}x{} image",
                                       files_[index].string(), size_.width, size_.height));
    }
  }
  image = toBgr(image);
  return true;
}

StereoRecording::StereoRecording(const fs::path& left, const fs::path& right, const robot::CameraRigParameters& rig,
                                 const fs::path& params_file)
    : left_(left, "--left", rig.left, rig.frame_rate_Hz, "cameras.left", params_file),
      right_(right, "--right", rig.right, rig.frame_rate_Hz, "cameras.right", params_file),
      frame_rate_Hz_(rig.frame_rate_Hz) {
  if (left_.frames() != right_.frames()) {
    throw RecordingError(fmt::format("{}: {} frames, but {} has {} (frames are paired in order)", left.string(),
                                     left_.frames(), right.string(), right_.frames()));
  }
}

bool StereoRecording::read(cv::Mat& left, cv::Mat& right) {
  const bool have_left = left_.read(left);
  const bool have_right = right_.read(right);
  return have_left && have_right;
}

}  // namespace doggy::experiments
