#include "game_video.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <system_error>
#include <utility>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "doggy/robot/dynamics.hpp"
#include "doggy/robot/kinematics.hpp"

namespace doggy::experiments {
namespace {

namespace fs = std::filesystem;
using JointVector = robot::BearingChain::JointVector;

// The plant state's layout (eq. (3.19)): the two bearing angles, then q1..q3.
constexpr Eigen::Index kBearingQ = robot::BearingModel::kQ;
constexpr Eigen::Index kLinkQ = robot::BearingModel::kQ + robot::BearingModel::kBearingDof;
// JPEG of the per-throw temporaries: the frames are encoded twice (here and by mp4v), so high.
constexpr int kTemporaryJpegQuality = 95;
// The renderer draws both cameras; the video shows the left one, so the right camera it is given
// is this small (its cost is then nothing; its pose, the rig's, is unchanged).
const Eigen::Vector2i kUnshownRightCamera_px(8, 6);
// The right panel: a text band, the side view, the top view; metres to pixels alike in both views.
constexpr int kPanelWidth_px = 640;
constexpr int kTextBand_px = 62;
constexpr double kViewScale_px_per_m = 70.0;
constexpr double kViewNearest_m = -0.9;  ///< the side and top views' left edge, along the thrower line

const cv::Scalar kPanelColour(245, 245, 245), kGridColour(222, 222, 222), kGroundColour(90, 140, 90);
const cv::Scalar kLinkColour(60, 60, 60), kHeadColour(80, 170, 240), kBallColour(0, 0, 230);
const cv::Scalar kIncomingColour(60, 120, 255), kReboundColour(220, 120, 0), kHitColour(255, 0, 255);
const cv::Scalar kContactColour(0, 200, 255), kTargetColour(0, 150, 0), kTextColour(20, 20, 20);

/// One video frame while the throw is played: what the panels need (drawn at the end, when the
/// outcome is known) and the left image with its overlay, JPEG-encoded to keep the throw small.
struct FrameRecord {
  int sample = 0;
  double time_s = 0.0;
  JointVector joints_rad = JointVector::Zero();  ///< (q_b1, q_b2, yaw, pitch, roll)
  std::size_t trail_samples = 0;                 ///< the ball's trail up to this frame
  std::optional<Eigen::Vector3d> predicted_hit_m;  ///< the ball at the latest predicted hit
  std::optional<Eigen::Vector3d> planned_head_m;   ///< the head centre the latest task plans
  std::string decision;
  std::vector<uchar> left_jpeg;
};

perception::SceneKind sceneOf(perception::SyntheticScene scene) {
  return scene == perception::SyntheticScene::kClutter ? perception::SceneKind::kClutter : perception::SceneKind::kPlain;
}

robot::RobotParameters withUnshownRightCamera(robot::RobotParameters robot) {
  if (robot.cameras) robot.cameras->right.image_size_px = kUnshownRightCamera_px;
  return robot;
}

/// The left camera's image at any camera frame of a throw, by SceneRenderer. The renderer draws
/// the frames of one ball flight on a grid of camera periods from that flight's start (its
/// "release"); the game's frames start at a random phase after the release, and after the contact
/// the ball flies its rebound. So each flight segment gets a renderer whose release is the ball at
/// the segment's first frame (frame pre_roll + n is then n camera periods later): the release
/// state moves by at most one camera period (16 ms at the most, so the clutter scene's thrower and
/// leaves run that much late), and the rebound's renderer draws the plain scene (the clutter scene
/// would put its thrower behind the contact point).
class SegmentRenderer {
 public:
  SegmentRenderer(const GameVideoSetup& setup, std::uint64_t seed)
      : setup_(setup), robot_(withUnshownRightCamera(setup.models.robot)), seed_(seed) {}

  cv::Mat render(double time_s, const ball::BallState& ball, bool rebound, const perception::RigMotion& motion) {
    if (!renderer_ || rebound != rebound_ || !onGrid(time_s)) anchor(time_s, ball, rebound);
    const int periods = static_cast<int>(std::lround((time_s - anchor_time_s_) / setup_.camera_period_s));
    return renderer_->renderFrame(renderer_->settings().pre_roll_frames + periods, motion).left;
  }

 private:
  bool onGrid(double time_s) const {
    const double periods = (time_s - anchor_time_s_) / setup_.camera_period_s;
    return periods >= -1e-9 && std::abs(periods - std::round(periods)) < 1e-6;
  }

  void anchor(double time_s, const ball::BallState& ball, bool rebound) {
    // The renderer's frame count follows the flight time; frames are asked by index, so any
    // valid flight time does.
    constexpr double kAnyFlightTime_s = 1.0;
    const perception::SceneKind scene = rebound ? perception::SceneKind::kPlain : setup_.scene;
    renderer_.emplace(robot_, setup_.models.ball, ball, kAnyFlightTime_s, scene, seed_);
    anchor_time_s_ = time_s;
    rebound_ = rebound;
  }

  const GameVideoSetup& setup_;
  robot::RobotParameters robot_;
  std::uint64_t seed_;
  std::optional<perception::SceneRenderer> renderer_;
  double anchor_time_s_ = 0.0;
  bool rebound_ = false;
};

/// The views' frame: along the horizontal line from the yaw axis to the thrower, sideways (to its
/// left, seen from the robot), up.
struct ThrowerLine {
  Eigen::Vector2d along = Eigen::Vector2d::UnitX();
  Eigen::Vector2d sideways = Eigen::Vector2d::UnitY();

  explicit ThrowerLine(const Eigen::Vector3d& thrower_m) {
    const Eigen::Vector2d horizontal = thrower_m.head<2>();
    if (horizontal.norm() > 1e-9) along = horizontal.normalized();
    sideways = Eigen::Vector2d(-along.y(), along.x());
  }
  double alongOf(const Eigen::Vector3d& p) const { return along.dot(p.head<2>()); }
  double sidewaysOf(const Eigen::Vector3d& p) const { return sideways.dot(p.head<2>()); }
};

/// One view's rectangle in the panel and its metres-to-pixels map.
struct View {
  cv::Rect box;
  bool side = true;  ///< side: (along, up); top: (along, sideways)
  const ThrowerLine* line = nullptr;

  cv::Point pixel(const Eigen::Vector3d& p) const {
    const double x = box.x + (line->alongOf(p) - kViewNearest_m) * kViewScale_px_per_m;
    const double y = side ? box.y + box.height - p.z() * kViewScale_px_per_m
                          : box.y + 0.5 * box.height - line->sidewaysOf(p) * kViewScale_px_per_m;
    return {static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y))};
  }
  int radius(double metres) const { return std::max(2, static_cast<int>(std::lround(metres * kViewScale_px_per_m))); }
};

void putLine(cv::Mat& image, const std::string& text, cv::Point origin, double scale = 0.5) {
  cv::putText(image, text, origin, cv::FONT_HERSHEY_SIMPLEX, scale, kTextColour, 1, cv::LINE_AA);
}

void drawGrid(cv::Mat& panel, const View& view) {
  cv::rectangle(panel, view.box, kGridColour, 1);
  for (int metre = 0; metre * kViewScale_px_per_m < view.box.width; ++metre) {
    const int x = view.box.x + static_cast<int>(std::lround((metre - kViewNearest_m) * kViewScale_px_per_m));
    cv::line(panel, {x, view.box.y}, {x, view.box.y + view.box.height - 1}, kGridColour, 1);
  }
  if (view.side) {
    const int ground = view.box.y + view.box.height - 1;
    cv::line(panel, {view.box.x, ground}, {view.box.x + view.box.width - 1, ground}, kGroundColour, 2);
  }
  putLine(panel, view.side ? "side view (towards the thrower, 1 m grid)" : "top view",
          {view.box.x + 6, view.box.y + 16}, 0.42);
}

/// What the panels show of one throw beyond the frame's own record.
struct ThrowPicture {
  const std::vector<Eigen::Vector3d>* trail = nullptr;  ///< the ball at every sample
  std::optional<std::size_t> contact_sample;            ///< the trail's first sample after the contact
  const ball::SphereContact* contact = nullptr;  ///< null: no touch
  const ThrowOutcome* outcome = nullptr;
  Eigen::Vector3d thrower_m = Eigen::Vector3d::Zero();
  double head_radius_m = 0.2;
};

void drawRobot(cv::Mat& panel, const View& view, const robot::BearingChain& chain, const JointVector& q,
               double head_radius_m) {
  const robot::BearingChain::Poses poses = chain.poses(q);
  const std::vector<Eigen::Vector3d> points = {Eigen::Vector3d::Zero(), poses.origin_m[2], poses.origin_m[3],
                                               poses.origin_m[4], poses.head.translation()};
  for (std::size_t i = 1; i < points.size(); ++i) {
    cv::line(panel, view.pixel(points[i - 1]), view.pixel(points[i]), kLinkColour, 3, cv::LINE_AA);
  }
  for (std::size_t i = 1; i + 1 < points.size(); ++i) cv::circle(panel, view.pixel(points[i]), 3, kLinkColour, cv::FILLED);
  cv::circle(panel, view.pixel(points.back()), view.radius(head_radius_m), kHeadColour, 2, cv::LINE_AA);
}

void drawTrail(cv::Mat& panel, const View& view, const ThrowPicture& picture, std::size_t samples) {
  const std::vector<Eigen::Vector3d>& trail = *picture.trail;
  const std::size_t rebound_from = picture.contact_sample.value_or(trail.size());
  for (std::size_t i = 1; i < std::min(samples, trail.size()); ++i) {
    const cv::Scalar colour = i >= rebound_from ? kReboundColour : kIncomingColour;
    cv::line(panel, view.pixel(trail[i - 1]), view.pixel(trail[i]), colour, 1, cv::LINE_AA);
  }
}

void drawMarks(cv::Mat& panel, const View& view, const FrameRecord& record, const ThrowPicture& picture) {
  cv::drawMarker(panel, view.pixel(picture.outcome->target_m), kTargetColour, cv::MARKER_CROSS, 12, 2, cv::LINE_AA);
  const bool after_contact = picture.contact != nullptr && record.time_s >= picture.contact->time_s;
  if (!after_contact && record.planned_head_m) {
    cv::circle(panel, view.pixel(*record.planned_head_m), view.radius(picture.head_radius_m), kHitColour, 1, cv::LINE_AA);
  }
  if (!after_contact && record.predicted_hit_m) {
    cv::drawMarker(panel, view.pixel(*record.predicted_hit_m), kHitColour, cv::MARKER_TILTED_CROSS, 12, 2, cv::LINE_AA);
  }
  if (after_contact) {
    cv::drawMarker(panel, view.pixel(picture.contact->ball.position_m), kContactColour, cv::MARKER_STAR, 18, 2,
                   cv::LINE_AA);
    if (picture.outcome->landed) {
      cv::drawMarker(panel, view.pixel(picture.outcome->landing_m), kReboundColour, cv::MARKER_DIAMOND, 10, 2,
                     cv::LINE_AA);
    }
  }
}

std::string outcomeText(const ThrowOutcome& outcome) {
  const std::string reach = outcome.reachable ? "reachable" : "not reachable";
  if (outcome.hit) {
    return outcome.landed ? fmt::format("outcome: HIT at {:.3f} s, lands {:.2f} m from the thrower ({})",
                                        outcome.contact_time_s, outcome.landing_error_m, reach)
                          : fmt::format("outcome: HIT at {:.3f} s, no landing ({})", outcome.contact_time_s, reach);
  }
  if (outcome.touched) return fmt::format("outcome: touched while waiting at {:.3f} s ({})", outcome.contact_time_s, reach);
  return fmt::format("outcome: miss ({}, {} tasks)", reach, outcome.tasks_issued);
}

void drawText(cv::Mat& panel, const FrameRecord& record, const ThrowPicture& picture) {
  putLine(panel, fmt::format("throw {}   t = {:.3f} s", picture.outcome->index, record.time_s), {8, 18}, 0.55);
  putLine(panel, "decision: " + record.decision, {8, 38});
  putLine(panel, outcomeText(*picture.outcome), {8, 56});
}

cv::Mat drawPanel(const FrameRecord& record, const ThrowPicture& picture, const robot::BearingChain& chain, int height_px) {
  cv::Mat panel(height_px, kPanelWidth_px, CV_8UC3, kPanelColour);
  const ThrowerLine line(picture.thrower_m);
  const int views_px = height_px - kTextBand_px;
  const int side_px = views_px * 4 / 7;
  const View side{cv::Rect(0, kTextBand_px, kPanelWidth_px, side_px), true, &line};
  const View top{cv::Rect(0, kTextBand_px + side_px, kPanelWidth_px, views_px - side_px), false, &line};
  for (const View* view : {&side, &top}) {
    drawGrid(panel, *view);
    cv::drawMarker(panel, view->pixel(picture.thrower_m), kLinkColour, cv::MARKER_SQUARE, 8, 1);
    drawTrail(panel, *view, picture, record.trail_samples);
    drawMarks(panel, *view, record, picture);
    drawRobot(panel, *view, chain, record.joints_rad, picture.head_radius_m);
    if (record.trail_samples > 0) {
      cv::circle(panel, view->pixel((*picture.trail)[record.trail_samples - 1]), 4, kBallColour, cv::FILLED, cv::LINE_AA);
    }
  }
  drawText(panel, record, picture);
  return panel;
}

/// The cameras where the yaw and the bearing put them, held still over the exposure: the camera's
/// own motion blur (RigMotion's rates) would double the video's cost (18 s against 8 s a throw)
/// for a smear the viewer hardly sees; the ball's own blur stays.
perception::RigMotion rigPose(const robot::PlantState& x) {
  perception::RigMotion motion;
  motion.yaw_rad = x[kLinkQ];
  motion.bearing_rad = x.segment<2>(kBearingQ);
  return motion;
}

void writeFrame(std::ofstream& stream, const std::vector<uchar>& jpeg) {
  const auto length = static_cast<std::uint32_t>(jpeg.size());
  stream.write(reinterpret_cast<const char*>(&length), sizeof(length));
  stream.write(reinterpret_cast<const char*>(jpeg.data()), static_cast<std::streamsize>(jpeg.size()));
}

}  // namespace

std::string gameVideoNameProblem(const std::string& name) {
  const fs::path path(name);
  if (name.empty()) return "the video's file name is empty";
  if (path.has_parent_path() || path.filename() != path) {
    return fmt::format("'{}': a bare file name, without a folder (the video goes into --out)", name);
  }
  if (path.extension() != ".mp4" || path.stem().empty()) return fmt::format("'{}': the video must be a .mp4 file", name);
  if (name.front() == '.') return fmt::format("'{}': a hidden name is not an output set's file", name);
  return "";
}

GameVideoSetup gameVideoSetup(const GameModels& models, const GameSettings& settings, std::uint64_t seed) {
  GameVideoSetup setup;
  setup.models = models;
  setup.scene = sceneOf(settings.model.scene);
  setup.render_seed = seed;
  setup.camera_period_s = 1.0 / models.robot.requireCameras("doggy play", "the video needs the camera rig").frame_rate_Hz;
  setup.sample_time_s = models.robot.sample_time_s;
  return setup;
}

struct ThrowVideoRecorder::State {
  State(const GameVideoSetup& video_setup, fs::path file)
      : setup(video_setup),
        temporary(std::move(file)),
        chain(robot::makeBearingChain(video_setup.models.robot)),
        period_samples(static_cast<int>(std::lround(video_setup.camera_period_s / video_setup.sample_time_s))) {}

  void record(int k, const GameFrameView* view) {
    FrameRecord record;
    record.sample = k;
    record.time_s = last_sample.time_s;
    record.joints_rad = last_sample.state.segment<5>(kBearingQ);
    record.trail_samples = trail.size();
    const ball_task::TrackedTask* task = view != nullptr ? view->task : nullptr;
    if (task != nullptr && task->prediction) predicted_hit_m = task->prediction->ball.position_m;
    if (task != nullptr && task->plan && task->plan->contact && task->decision == ball_task::TaskDecision::kIssued) {
      planned_head_m = task->plan->contact->head_centre_m;
    }
    record.predicted_hit_m = predicted_hit_m;
    record.planned_head_m = planned_head_m;
    record.decision = task != nullptr ? std::string(ball_task::decisionName(task->decision)) : "(after the contact)";
    cv::Mat left = leftImage(view);
    paint(left, view, record);
    cv::imencode(".jpg", left, record.left_jpeg, {cv::IMWRITE_JPEG_QUALITY, kTemporaryJpegQuality});
    frames.push_back(std::move(record));
    last_frame_sample = k;
  }

  cv::Mat leftImage(const GameFrameView* view) {
    if (view != nullptr && view->left_image != nullptr && !view->left_image->empty()) {
      // The overlay's colours need BGR; a grey camera image is shown as grey.
      cv::Mat left;
      if (view->left_image->channels() == 1) {
        cv::cvtColor(*view->left_image, left, cv::COLOR_GRAY2BGR);
      } else {
        left = view->left_image->clone();
      }
      return left;
    }
    return renderer->render(last_sample.time_s, last_ball, contact.has_value(), rigPose(last_sample.state));
  }

  void paint(cv::Mat& left, const GameFrameView* view, const FrameRecord& record) {
    const perception::PosedCamera camera =
        view != nullptr ? view->poses->left : kinematics->cameraPoses(record.joints_rad[2], record.joints_rad.head<2>()).left;
    painter->setCamera(camera);
    OverlayContent content;
    if (view != nullptr) {
      content.frame = view->frame;
      content.left_detections = view->left_detections;
      content.tracker = view->tracker;
      content.task = view->task;
    }
    content.caption = fmt::format("left camera  t = {:.3f} s  {}", record.time_s, record.decision);
    painter->draw(left, content);
  }

  void write(const ThrowOutcome& outcome) {
    std::ofstream stream(temporary, std::ios::binary | std::ios::trunc);
    ThrowPicture picture;
    picture.trail = &trail;
    picture.contact_sample = contact_sample;
    picture.contact = contact ? &*contact : nullptr;
    picture.outcome = &outcome;
    picture.thrower_m = thrower_m;
    picture.head_radius_m = setup.models.ball.impact.head_radius_m;
    std::vector<uchar> jpeg;
    for (const FrameRecord& record : frames) {
      const cv::Mat left = cv::imdecode(record.left_jpeg, cv::IMREAD_COLOR);
      cv::Mat canvas;
      cv::hconcat(left, drawPanel(record, picture, chain, left.rows), canvas);
      cv::imencode(".jpg", canvas, jpeg, {cv::IMWRITE_JPEG_QUALITY, kTemporaryJpegQuality});
      writeFrame(stream, jpeg);
    }
    stream.close();
    if (!stream) throw OverlayVideoError(fmt::format("{}: cannot write the throw's video frames", temporary.string()));
  }

  const GameVideoSetup& setup;
  fs::path temporary;
  robot::BearingChain chain;
  int period_samples = 5;
  std::optional<perception::RigKinematics> kinematics;
  std::optional<OverlayPainter> painter;
  std::optional<SegmentRenderer> renderer;
  Eigen::Vector3d thrower_m = Eigen::Vector3d::Zero();
  ClosedLoopSample last_sample;
  ball::BallState last_ball;
  std::vector<Eigen::Vector3d> trail;
  std::optional<std::size_t> contact_sample;
  std::optional<ball::SphereContact> contact;
  std::optional<Eigen::Vector3d> predicted_hit_m, planned_head_m;
  std::optional<int> phase_samples;
  int last_frame_sample = -1;
  std::vector<FrameRecord> frames;
  int written_frames = 0;
};

ThrowVideoRecorder::ThrowVideoRecorder(const GameVideoSetup& setup, fs::path temporary)
    : state_(std::make_unique<State>(setup, std::move(temporary))) {}

ThrowVideoRecorder::~ThrowVideoRecorder() = default;

void ThrowVideoRecorder::begin(const ball::Throw& thrown, int index, const Eigen::Vector3d&) {
  State& s = *state_;
  s.thrower_m = thrown.thrower_m;
  s.kinematics.emplace(s.setup.models.robot);
  const perception::StereoPose rest = s.kinematics->cameraPoses(0.0, Eigen::Vector2d::Zero());
  s.painter.emplace(rest.left, s.setup.models.ball.ball);
  s.renderer.emplace(s.setup, s.setup.render_seed * 1000003U + static_cast<std::uint64_t>(index));
}

void ThrowVideoRecorder::sample(int k, const ClosedLoopSample& sample, const ball::BallState& ball) {
  State& s = *state_;
  s.last_sample = sample;
  s.last_ball = ball;
  s.trail.push_back(ball.position_m);
  // The game exposes no frame after the contact: the video keeps the camera's clock to the end.
  if (s.contact && s.phase_samples && k % s.period_samples == *s.phase_samples && k > s.last_frame_sample) {
    s.record(k, nullptr);
  }
}

void ThrowVideoRecorder::frame(const GameFrameView& view) {
  State& s = *state_;
  if (!s.phase_samples) s.phase_samples = view.sample % s.period_samples;
  s.record(view.sample, &view);
}

void ThrowVideoRecorder::contact(const ball::SphereContact& contact, bool) {
  State& s = *state_;
  s.contact = contact;
  s.contact_sample = s.trail.size();  // the sample reported next is the first after the touch
}

void ThrowVideoRecorder::end(const ThrowOutcome& outcome) {
  State& s = *state_;
  s.write(outcome);
  s.written_frames = static_cast<int>(s.frames.size());
  s.frames.clear();
  s.frames.shrink_to_fit();
}

int ThrowVideoRecorder::frames() const { return state_->written_frames; }

namespace {

cv::Size videoSize(const GameModels& models) {
  const robot::CameraParameters& left = models.robot.requireCameras("doggy play", "the video needs the camera rig").left;
  return {left.image_size_px.x() + kPanelWidth_px, left.image_size_px.y()};
}

}  // namespace

GameVideo::GameVideo(const fs::path& file, const std::string& shown_as, GameVideoSetup setup, int throws)
    : file_(file),
      shown_as_(shown_as),
      setup_(std::move(setup)),
      throws_(throws),
      size_(videoSize(setup_.models)),
      video_(file, shown_as, 1.0 / setup_.camera_period_s, size_) {}

GameVideo::~GameVideo() {
  // Temporaries of throws never appended (a run that stopped): the staging folder goes too, but
  // a video outside an output set should not leave them.
  for (int index = next_; index < throws_; ++index) {
    std::error_code ignored;
    fs::remove(temporary(index), ignored);
  }
}

fs::path GameVideo::temporary(int index) const {
  return file_.parent_path() / fmt::format(".{}.throw-{}.jpegs", file_.filename().string(), index);
}

std::unique_ptr<ThrowVideoRecorder> GameVideo::recorder(int index) const {
  return std::make_unique<ThrowVideoRecorder>(setup_, temporary(index));
}

void GameVideo::finished(int index) {
  waiting_.insert(index);
  while (!waiting_.empty() && *waiting_.begin() == next_) {
    waiting_.erase(waiting_.begin());
    append(next_);
    ++next_;
  }
}

void GameVideo::append(int index) {
  const fs::path path = temporary(index);
  std::ifstream stream(path, std::ios::binary);
  if (!stream) throw OverlayVideoError(fmt::format("{}: throw {}'s frames are missing", shown_as_, index));
  std::vector<uchar> jpeg;
  for (std::uint32_t length = 0; stream.read(reinterpret_cast<char*>(&length), sizeof(length));) {
    jpeg.resize(length);
    if (!stream.read(reinterpret_cast<char*>(jpeg.data()), static_cast<std::streamsize>(length))) {
      throw OverlayVideoError(fmt::format("{}: throw {}'s frames are cut short", shown_as_, index));
    }
    video_.write(cv::imdecode(jpeg, cv::IMREAD_COLOR));
  }
  stream.close();
  fs::remove(path);
}

void GameVideo::close() {
  if (next_ != throws_) throw std::logic_error(fmt::format("GameVideo: {} of {} throws appended", next_, throws_));
  video_.close();
}

}  // namespace doggy::experiments
