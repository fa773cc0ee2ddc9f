#pragma once
// Recorded camera images, the input of `doggy calibrate-cameras` and `doggy track --left/--right`.
//
// A recording is a folder of PNG or JPEG files (8-bit, grey or colour), or DIR/PREFIX for the
// files in DIR whose names start with PREFIX, taken in name order; or a video file (.avi, .mp4,
// .mkv, .mov, .webm) read with OpenCV's FFmpeg backend. A stereo recording pairs the left and
// right recordings frame by frame, in order. Against the camera rig of the parameter file
// (robot/doggy.yaml `cameras`) every image must have the camera's image_size_px, a video its
// frame rate (within 1 %), and both recordings the same number of frames.
//
// Errors are one line naming the path (RecordingError), e.g.
// "rec/left/0007.png: 320x240 px, but cameras.left.image_size_px in robot/doggy.yaml is 640x480".

#include <cstddef>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "doggy/robot/parameters.hpp"

namespace doggy::experiments {

class RecordingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The PNG and JPEG files of `path`, sorted by name: every such file of a folder, or, for
/// DIR/PREFIX, those in DIR whose names start with PREFIX. Throws RecordingError naming `option`
/// and `path` when it is neither or holds none.
std::vector<std::filesystem::path> listImageFiles(const std::filesystem::path& path, const std::string& option);

/// Whether `path` is a regular file with a video extension (else it is read as images).
bool isVideoFile(const std::filesystem::path& path);

/// One camera's recording, read frame by frame.
class Recording {
 public:
  /// Opens `path` (`option` and `key`, e.g. "--left" and "cameras.left", name it in messages)
  /// and checks it against `camera` and `frame_rate_Hz` of `params_file`. An image folder is
  /// checked whole here (every file read once), a video by its header. Throws RecordingError.
  Recording(const std::filesystem::path& path, const std::string& option, const robot::CameraParameters& camera,
            double frame_rate_Hz, const std::string& key, const std::filesystem::path& params_file);
  ~Recording();
  Recording(Recording&&) noexcept;
  Recording& operator=(Recording&&) noexcept;

  std::size_t frames() const { return frames_; }
  const std::filesystem::path& path() const { return path_; }
  /// The next frame as 8-bit BGR; false after the last. Throws RecordingError when a frame
  /// cannot be read (or a video frame has another size).
  bool read(cv::Mat& image);

 private:
  struct Video;
  std::filesystem::path path_;
  std::vector<std::filesystem::path> files_;
  std::unique_ptr<Video> video_;
  std::size_t frames_ = 0, next_ = 0;
  cv::Size size_;
};

/// Both cameras' recordings, paired in order.
class StereoRecording {
 public:
  /// Opens and checks both (see Recording), and that they hold as many frames. Throws RecordingError.
  StereoRecording(const std::filesystem::path& left, const std::filesystem::path& right,
                  const robot::CameraRigParameters& rig, const std::filesystem::path& params_file);
  std::size_t frames() const { return left_.frames(); }
  double frameRate_Hz() const { return frame_rate_Hz_; }
  /// The next pair; false after the last. Throws RecordingError.
  bool read(cv::Mat& left, cv::Mat& right);

 private:
  Recording left_, right_;
  double frame_rate_Hz_;
};

}  // namespace doggy::experiments
