#include "doggy/perception/scene_renderer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "doggy/perception/background_warp.hpp"
#include "doggy/perception/projection.hpp"
#include "pixel_rays.hpp"

namespace doggy::perception {
namespace {

using detail::interpolate;
using detail::Random;
using Colour = Eigen::Vector3d;  // linear BGR in [0, 1]

constexpr double kPi = std::numbers::pi;

// --- procedural textures ----------------------------------------------------------------------

double latticeValue(int x, int y, std::uint32_t salt) {
  std::uint32_t h = static_cast<std::uint32_t>(x) * 0x8da6b343u ^ static_cast<std::uint32_t>(y) * 0xd8163841u ^ salt;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return static_cast<double>(h & 0xffffffu) / static_cast<double>(0x1000000u);
}

/// Smooth value noise in [0, 1): bilinear in a hashed lattice with smoothstep weights.
double valueNoise(double x, double y, std::uint32_t salt) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
  const double tx = x - fx, ty = y - fy;
  const double sx = tx * tx * (3.0 - 2.0 * tx), sy = ty * ty * (3.0 - 2.0 * ty);
  const double top = latticeValue(ix, iy, salt) * (1.0 - sx) + latticeValue(ix + 1, iy, salt) * sx;
  const double bottom = latticeValue(ix, iy + 1, salt) * (1.0 - sx) + latticeValue(ix + 1, iy + 1, salt) * sx;
  return top * (1.0 - sy) + bottom * sy;
}

/// Three octaves of value noise, in [0, 1).
double fractalNoise(double x, double y, std::uint32_t salt) {
  return 0.55 * valueNoise(x, y, salt) + 0.3 * valueNoise(2.03 * x, 2.03 * y, salt + 1) +
         0.15 * valueNoise(4.1 * x, 4.1 * y, salt + 2);
}

// --- the static background ----------------------------------------------------------------------

struct Box {
  Eigen::Vector3d low;
  Eigen::Vector3d high;
  Colour colour;
  bool windows = false;
};

/// The nearest entry of a ray into a box (slab method), or nothing; `normal` the face's.
std::optional<double> hitBox(const Box& box, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                             Eigen::Vector3d& normal) {
  double near = 0.0, far = std::numeric_limits<double>::infinity();
  int near_axis = -1;
  double near_sign = 0.0;
  for (int axis = 0; axis < 3; ++axis) {
    if (std::abs(direction[axis]) < 1e-12) {
      if (origin[axis] < box.low[axis] || origin[axis] > box.high[axis]) return std::nullopt;
      continue;
    }
    double t0 = (box.low[axis] - origin[axis]) / direction[axis];
    double t1 = (box.high[axis] - origin[axis]) / direction[axis];
    double sign = -1.0;  // entering through the low face
    if (t0 > t1) {
      std::swap(t0, t1);
      sign = 1.0;
    }
    if (t0 > near) {
      near = t0;
      near_axis = axis;
      near_sign = sign;
    }
    far = std::min(far, t1);
    if (near > far) return std::nullopt;
  }
  if (near_axis < 0) return std::nullopt;  // the camera is inside
  normal = Eigen::Vector3d::Zero();
  normal[near_axis] = near_sign;
  return near;
}

struct Background {
  std::vector<Box> boxes;
  bool lamp = false;
  Eigen::Vector3d lamp_centre_m{6.5, 2.2, 2.6};
  double lamp_radius_m = 0.12;
  Eigen::Vector3d sun_W = Eigen::Vector3d::UnitZ();
  std::uint32_t salt = 0;
};

Colour skyColour(const Eigen::Vector3d& direction, std::uint32_t salt) {
  const double elevation = std::asin(std::clamp(direction.z(), -1.0, 1.0));
  const double azimuth = std::atan2(direction.y(), direction.x());
  const double up = std::clamp(elevation / (kPi / 3.0), 0.0, 1.0);
  const Colour horizon(0.90, 0.88, 0.84), zenith(0.82, 0.58, 0.38);
  Colour sky = (1.0 - up) * horizon + up * zenith;
  const double cloud = fractalNoise(3.0 * azimuth, 6.0 * elevation, salt);
  const double cover = std::clamp((cloud - 0.5) * 4.0, 0.0, 1.0);
  return (1.0 - 0.8 * cover) * sky + 0.8 * cover * Colour(0.95, 0.95, 0.95);
}

Colour groundColour(const Eigen::Vector3d& point, double distance_m, std::uint32_t salt) {
  const double grass = fractalNoise(1.7 * point.x(), 1.7 * point.y(), salt + 10);
  const double fine = valueNoise(9.0 * point.x(), 9.0 * point.y(), salt + 20);
  const Colour base(0.22, 0.42, 0.30);
  const Colour textured = base * (0.65 + 0.5 * grass + 0.2 * fine);
  const double haze = 1.0 - std::exp(-distance_m / 60.0);
  return (1.0 - haze) * textured + haze * Colour(0.88, 0.86, 0.82);
}

Colour boxColour(const Box& box, const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                 const Eigen::Vector3d& sun_W) {
  Colour colour = box.colour;
  if (box.windows) {
    // Windows in a 2 m × 3 m grid on the vertical faces.
    const double across = std::abs(normal.x()) > 0.5 ? point.y() : point.x();
    const double u = std::fmod(std::abs(across), 2.0), v = std::fmod(point.z(), 3.0);
    if (u > 0.6 && u < 1.5 && v > 1.0 && v < 2.2) colour = Colour(0.30, 0.25, 0.22);
  }
  return colour * (0.55 + 0.45 * std::max(0.0, normal.dot(sun_W)));
}

/// What a ray of the static background meets first; the box's face normal when it is a box.
struct BackgroundHit {
  enum class Kind { kSky, kGround, kBox, kLamp } kind = Kind::kSky;
  double distance_m = std::numeric_limits<double>::infinity();
  const Box* box = nullptr;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
};

/// Whether a ray certainly misses `box` or meets it no nearer than `nearest_m`: the slab test by
/// multiplications with the direction's reciprocals (hitBox's six divisions per box were most of
/// a background ray's cost), with a margin far above their rounding (1 ulp), so that a box it
/// does not rule out goes to hitBox and the result is hitBox's to the bit.
bool certainlyMisses(const Box& box, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                     const Eigen::Vector3d& inverse_direction, double nearest_m) {
  constexpr double kRelativeMargin = 1e-9;
  double near = 0.0, far = std::numeric_limits<double>::infinity();
  for (int axis = 0; axis < 3; ++axis) {
    if (std::abs(direction[axis]) < 1e-12) continue;  // hitBox's own case: left to it
    double t0 = (box.low[axis] - origin[axis]) * inverse_direction[axis];
    double t1 = (box.high[axis] - origin[axis]) * inverse_direction[axis];
    if (t0 > t1) std::swap(t0, t1);
    near = std::max(near, t0);
    far = std::min(far, t1);
  }
  const double margin = kRelativeMargin * (near + (std::isfinite(far) ? std::abs(far) : 0.0)) + 1e-12;
  return near > far + margin || near > nearest_m + margin;
}

BackgroundHit nearestBackground(const Background& scene, const Eigen::Vector3d& origin,
                                const Eigen::Vector3d& direction) {
  BackgroundHit hit;
  if (direction.z() < -1e-9) {
    hit.kind = BackgroundHit::Kind::kGround;
    hit.distance_m = -origin.z() / direction.z();
  }
  const Eigen::Vector3d inverse_direction = direction.cwiseInverse();
  for (const Box& box : scene.boxes) {
    if (certainlyMisses(box, origin, direction, inverse_direction, hit.distance_m)) continue;
    Eigen::Vector3d normal;
    const std::optional<double> t = hitBox(box, origin, direction, normal);
    if (t && *t < hit.distance_m) hit = {BackgroundHit::Kind::kBox, *t, &box, normal};
  }
  if (scene.lamp) {
    const Eigen::Vector3d to_centre = scene.lamp_centre_m - origin;
    const double along = to_centre.dot(direction);
    const double miss2 = to_centre.squaredNorm() - along * along;
    if (along > 0.0 && miss2 < scene.lamp_radius_m * scene.lamp_radius_m && along < hit.distance_m) {
      hit.kind = BackgroundHit::Kind::kLamp;
    }
  }
  return hit;
}

/// The colour of the static background along a ray: only what it meets first is shaded (the
/// sky's and the ground's noise are most of a ray's cost).
Colour backgroundAlong(const Background& scene, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) {
  const BackgroundHit hit = nearestBackground(scene, origin, direction);
  switch (hit.kind) {
    case BackgroundHit::Kind::kGround:
      return groundColour(origin + hit.distance_m * direction, hit.distance_m, scene.salt);
    case BackgroundHit::Kind::kBox:
      return boxColour(*hit.box, origin + hit.distance_m * direction, hit.normal, scene.sun_W);
    case BackgroundHit::Kind::kLamp:
      return Colour(0.80, 0.95, 1.0);  // a glowing globe: warm white, no shading
    case BackgroundHit::Kind::kSky:
      break;
  }
  return skyColour(direction, scene.salt);
}

// --- the bodies that move ------------------------------------------------------------------------

/// A body at one instant, in camera coordinates: an ellipsoid {p : |M (p − c)| ≤ 1} (M the
/// inverse of the semi-axes matrix), or a flat leaf in the plane through c spanned by e1, e2.
struct Body {
  enum class Kind { kEllipsoid, kLeaf } kind = Kind::kEllipsoid;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inverse_axes = Eigen::Matrix3d::Identity();  // ellipsoid
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitX(), e2 = Eigen::Vector3d::UnitY();  // leaf plane
  double half_length_m = 0.0, half_width_m = 0.0, lobe_amplitude = 0.0, lobe_phase = 0.0;
  int lobes = 5;
  double bound_m = 0.0;  ///< radius of a sphere about `centre` that holds the body
  Colour colour = Colour::Ones();
  bool flat = false;  ///< the colour without shading (coverage masks)
};

/// The colour a ray (x, y, 1) sees on `body`, or nothing when it misses.
std::optional<Colour> shade(const Body& body, const Eigen::Vector3d& ray, const Eigen::Vector3d& light) {
  if (body.kind == Body::Kind::kEllipsoid) {
    const Eigen::Vector3d d = body.inverse_axes * ray, c = body.inverse_axes * body.centre;
    const double a = d.squaredNorm(), b = d.dot(c), discriminant = b * b - a * (c.squaredNorm() - 1.0);
    if (discriminant < 0.0) return std::nullopt;
    const double t = (b - std::sqrt(discriminant)) / a;
    if (t <= 0.0) return std::nullopt;
    const Eigen::Vector3d q = t * d - c;  // on the unit sphere
    if (body.flat) return body.colour;
    const Eigen::Vector3d normal = (body.inverse_axes.transpose() * q).normalized();
    return body.colour * (0.35 + 0.65 * std::max(0.0, normal.dot(light)));
  }
  const Eigen::Vector3d normal = body.e1.cross(body.e2);
  const double along = normal.dot(ray);
  if (std::abs(along) < 1e-9) return std::nullopt;
  const double t = normal.dot(body.centre) / along;
  if (t <= 0.0) return std::nullopt;
  const Eigen::Vector3d offset = t * ray - body.centre;
  const double s = offset.dot(body.e1) / body.half_length_m, w = offset.dot(body.e2) / body.half_width_m;
  const double angle = std::atan2(w, s);
  const double edge = 1.0 + body.lobe_amplitude * std::sin(body.lobes * angle + body.lobe_phase);
  if (s * s + w * w > edge * edge) return std::nullopt;
  return body.colour * (0.45 + 0.55 * std::abs(normal.dot(light)));
}

/// A body over the exposure: its instants and how finely to sample it.
struct Smear {
  std::vector<Body> instants;
  int supersampling = 2;
};

/// The pixel box a smear can cover, or nothing when it is behind or too near the camera.
std::optional<cv::Rect> imageBox(const Smear& smear, const robot::CameraParameters& camera) {
  double left = 1e9, top = 1e9, right = -1e9, bottom = -1e9;
  const double focal = camera.focal_length_px.maxCoeff();
  for (const Body& body : smear.instants) {
    const double depth = body.centre.z() - body.bound_m;
    if (depth < 0.05) return std::nullopt;
    const Eigen::Vector2d centre =
        distortToPixel(camera, Eigen::Vector2d(body.centre.x(), body.centre.y()) / body.centre.z());
    // The undistorted bound, grown by 10 % and 2 px for the mild distortion's local stretch.
    const double radius = 1.1 * focal * body.bound_m / depth + 2.0;
    left = std::min(left, centre.x() - radius);
    right = std::max(right, centre.x() + radius);
    top = std::min(top, centre.y() - radius);
    bottom = std::max(bottom, centre.y() + radius);
  }
  const cv::Rect image(0, 0, camera.image_size_px.x(), camera.image_size_px.y());
  if (!(right > 0.0 && bottom > 0.0 && left < image.width && top < image.height)) return std::nullopt;
  const cv::Rect box(cv::Point(static_cast<int>(std::floor(std::max(left, 0.0))),
                               static_cast<int>(std::floor(std::max(top, 0.0)))),
                     cv::Point(static_cast<int>(std::ceil(std::min(right, image.width - 1.0))) + 1,
                               static_cast<int>(std::ceil(std::min(bottom, image.height - 1.0))) + 1));
  const cv::Rect clipped = box & image;
  if (clipped.empty()) return std::nullopt;
  return clipped;
}

/// Blends a smear into `image` (CV_32FC3): per pixel, the share of (sample, instant) rays that
/// hit the body, with their mean colour, over what is there.
void composite(cv::Mat& image, const cv::Mat& map, const robot::CameraParameters& camera, const Smear& smear,
               const Eigen::Vector3d& light_C) {
  const std::optional<cv::Rect> box = imageBox(smear, camera);
  if (!box) return;
  const int n = smear.supersampling;
  const double total = static_cast<double>(n * n) * static_cast<double>(smear.instants.size());
  for (int row = box->y; row < box->y + box->height; ++row) {
    auto* pixel = image.ptr<cv::Vec3f>(row);
    for (int column = box->x; column < box->x + box->width; ++column) {
      Colour sum = Colour::Zero();
      int hits = 0;
      for (int sy = 0; sy < n; ++sy) {
        for (int sx = 0; sx < n; ++sx) {
          const cv::Vec2d x = interpolate(map, column + (sx + 0.5) / n - 0.5, row + (sy + 0.5) / n - 0.5);
          const Eigen::Vector3d ray(x[0], x[1], 1.0);
          for (const Body& body : smear.instants) {
            if (const std::optional<Colour> c = shade(body, ray, light_C)) {
              sum += *c;
              ++hits;
            }
          }
        }
      }
      if (hits == 0) continue;
      const double cover = hits / total;
      const Colour mean = sum / hits;
      cv::Vec3f& out = pixel[column];
      for (int k = 0; k < 3; ++k) out[k] = static_cast<float>((1.0 - cover) * static_cast<double>(out[k]) + cover * mean[k]);
    }
  }
}

Colour hsvColour(double hue, double saturation, double value) {
  // HSV to linear BGR.
  const double h = std::fmod(hue, 1.0) * 6.0;
  const double c = value * saturation, x = c * (1.0 - std::abs(std::fmod(h, 2.0) - 1.0)), m = value - c;
  Eigen::Vector3d rgb;
  if (h < 1) rgb = {c, x, 0};
  else if (h < 2) rgb = {x, c, 0};
  else if (h < 3) rgb = {0, c, x};
  else if (h < 4) rgb = {0, x, c};
  else if (h < 5) rgb = {x, 0, c};
  else rgb = {c, 0, x};
  return Colour(rgb.z() + m, rgb.y() + m, rgb.x() + m);
}

/// A leaf's fixed draw: where it starts, how it drifts, flutters and looks.
struct Leaf {
  Eigen::Vector3d start_m, drift_m_per_s, spin_axis;
  double spin_rad_per_s = 0.0, flutter_rad = 0.0, flutter_rad_per_s = 0.0, phase = 0.0;
  double half_length_m = 0.0, half_width_m = 0.0, lobe_amplitude = 0.0, lobe_phase = 0.0;
  int lobes = 5;
  Colour colour;
};

// Leaves stay in this box in front of the robot, wrapping around as they drift out.
const Eigen::Vector3d kLeafBoxLow(1.5, -4.0, 0.2), kLeafBoxHigh(7.5, 4.0, 4.2);

double wrapInto(double value, double low, double high) {
  const double span = high - low;
  return low + (value - low) - span * std::floor((value - low) / span);
}

/// The thrower's fixed draw (clutter): where they stand and how they sway.
struct Thrower {
  Eigen::Vector3d foot_m, outward, lateral;  ///< outward: away from the robot; lateral: their right
  Eigen::Vector3d shoulder_m, release_m;
  double sway_m = 0.04, sway_rad_per_s = 4.0, arm_rad_per_s = 9.0;
  Colour shirt, trousers, skin;
};

Eigen::Matrix3d axesInverse(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& semi_axes_m) {
  return semi_axes_m.cwiseInverse().asDiagonal() * rotation.transpose();
}

/// An ellipsoid in W (rotation's columns its axes, semi-axes along them) as a camera body.
Body ellipsoidBody(const Eigen::Isometry3d& camera_from_world, const Eigen::Vector3d& centre_W,
                   const Eigen::Matrix3d& axes_W, const Eigen::Vector3d& semi_axes_m, const Colour& colour) {
  Body body;
  body.centre = camera_from_world * centre_W;
  body.inverse_axes = axesInverse(camera_from_world.linear() * axes_W, semi_axes_m);
  body.bound_m = semi_axes_m.maxCoeff();
  body.colour = colour;
  return body;
}

Body sphereBody(const Eigen::Isometry3d& camera_from_world, const Eigen::Vector3d& centre_W, double radius_m,
                const Colour& colour) {
  return ellipsoidBody(camera_from_world, centre_W, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Constant(radius_m),
                       colour);
}

/// Axes whose first column is `along` (unit), the others completing a right-handed frame.
Eigen::Matrix3d axesAlong(const Eigen::Vector3d& along) {
  const Eigen::Vector3d helper = std::abs(along.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d second = helper.cross(along).normalized();
  Eigen::Matrix3d axes;
  axes << along, second, along.cross(second);
  return axes;
}

/// The camera over one exposure: its pose at mid-exposure and its velocities there (first order
/// is exact enough over 4 ms: at 3 rad/s the rotation's second-order term is 1e-4 rad).
struct CameraPath {
  Eigen::Isometry3d world_from_camera_mid = Eigen::Isometry3d::Identity();
  double mid_time_s = 0.0;
  Eigen::Vector3d angular_velocity_W_rad_per_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_W_m_per_s = Eigen::Vector3d::Zero();

  bool moving() const { return angular_velocity_W_rad_per_s.norm() > 0.0 || velocity_W_m_per_s.norm() > 0.0; }

  Eigen::Isometry3d worldFromCamera(double time_s) const {
    const double dt = time_s - mid_time_s;
    Eigen::Isometry3d pose = world_from_camera_mid;
    const double angle_rad = angular_velocity_W_rad_per_s.norm() * dt;
    if (angle_rad != 0.0) {
      pose.linear() = Eigen::AngleAxisd(angle_rad, angular_velocity_W_rad_per_s.normalized()).toRotationMatrix() *
                      world_from_camera_mid.linear();
    }
    pose.translation() += dt * velocity_W_m_per_s;
    return pose;
  }
  Eigen::Isometry3d cameraFromWorld(double time_s) const { return worldFromCamera(time_s).inverse(); }
};

}  // namespace

bool detectsBall(const ImageDetection& detection, const BallImageTruth& truth, bool released) {
  if (!released || !truth.in_front) return false;
  return (detection.centre_px - truth.centre_px).norm() <= std::max(2.0, 0.5 * truth.radius_px);
}

bool candidateIsBall(const StereoCandidate& candidate, const FrameTruth& truth, const StereoPose& poses) {
  if (!truth.released) return false;
  const double distance = (truth.ball.position_m - poses.left.world_from_camera.translation()).norm();
  return (candidate.position_W_m - truth.ball.position_m).norm() <= std::max(0.1, 0.05 * distance);
}

std::string_view sceneName(SceneKind scene) { return scene == SceneKind::kPlain ? "plain" : "clutter"; }

std::optional<SceneKind> sceneKindFromName(std::string_view name) {
  if (name == "plain") return SceneKind::kPlain;
  if (name == "clutter") return SceneKind::kClutter;
  return std::nullopt;
}

struct SceneRenderer::State {
  robot::CameraRigParameters rig;
  RigKinematics kinematics;
  ball::BallProperties ball;
  ball::BallState release;
  double flight_time_s = 0.0;
  SceneKind scene = SceneKind::kPlain;
  std::uint64_t seed = 0;
  SceneSettings settings;
  SceneLighting lighting;
  double drift_phase = 0.0;
  std::array<cv::Mat, 2> maps;
  Background background;
  std::vector<Leaf> leaves;
  Thrower thrower;
  Eigen::Vector3d rolling_start_m{4.5, -2.0, 0.15}, rolling_velocity_m_per_s{0.0, 0.35, 0.0};
  double rolling_radius_m = 0.15;
  Colour rolling_colour;
  // The background traced for the last pose of each camera.
  std::array<Eigen::Isometry3d, 2> cached_pose;
  std::array<cv::Mat, 2> cached_background;
  // A frame's working images, kept from frame to frame: allocating them afresh cost more than
  // filling them (page faults on every new megabyte).
  struct Buffers {
    cv::Mat image, noise, warped, map_x_px, map_y_px;
  } buffers;

  State(const robot::RobotParameters& parameters, const ball::BallParameters& ball_parameters)
      : rig(parameters.requireCameras("SceneRenderer", "the scene renderer needs the camera rig")),
        kinematics(parameters),
        ball(ball_parameters.ball) {}

  void drawScene(Random& random);
  void drawClutter(Random& random);
  Eigen::Vector3d ballAt(double time_s) const { return ball::fly(release, time_s, ball).position_m; }
  Smear ballSmear(double time_s, const CameraPath& path) const;
  std::vector<Smear> smears(double time_s, const CameraPath& path) const;
  void addThrower(std::vector<Smear>& out, double time_s, const CameraPath& path) const;
  const cv::Mat& backgroundFor(int camera, const PosedCamera& pose);
  /// The background over the exposure into `image` (CV_32FC3).
  void smearedBackground(int camera, const PosedCamera& pose, const CameraPath& path, cv::Mat& image);
  /// How many sub-exposures the background smear averages (SceneSettings::fewer_slow_sub_exposures).
  int backgroundSubExposures(int camera, const PosedCamera& pose, const CameraPath& path) const;
  /// The largest displacement (px) of the background seen at mid-exposure in the camera at
  /// `world_from_instant` (directions only, as the smear).
  double backgroundDisplacement_px(int camera, const PosedCamera& pose, const Eigen::Isometry3d& world_from_instant) const;
  /// `noise_key`: which noise stream the frame draws (frameNoiseKey / timedNoiseKey).
  cv::Mat render(int camera, const PosedCamera& pose, const CameraPath& path, std::uint64_t noise_key);
  RenderedFrame renderAt(FrameTruth truth, const RigMotion& motion, std::uint64_t noise_key);
  BallImageTruth ballTruth(const PosedCamera& pose, const FrameTruth& frame) const;
};

void SceneRenderer::State::drawScene(Random& random) {
  lighting.gain = random.uniform(0.75, 1.2);
  lighting.offset = random.uniform(-0.04, 0.04);
  lighting.drift_amplitude = random.uniform(0.0, 0.04);
  lighting.drift_period_s = random.uniform(2.0, 5.0);
  drift_phase = random.uniform(0.0, 2.0 * kPi);
  lighting.ball_colour_bgr = hsvColour(random.uniform(), random.uniform(0.2, 1.0), random.uniform(0.55, 1.0));
  const double azimuth = random.uniform(0.0, 2.0 * kPi), elevation = random.uniform(0.5, 1.2);
  lighting.sun_direction_W = Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                             std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  background.sun_W = lighting.sun_direction_W;
  background.salt = static_cast<std::uint32_t>(random.next());
  // Two buildings, a fence and a pole: static structure for the detector's background to learn.
  background.boxes = {
      {{14.0, -12.0, 0.0}, {20.0, -2.0, 6.0}, Colour(0.55, 0.60, 0.66), true},
      {{12.0, 3.0, 0.0}, {16.0, 9.0, 4.0}, Colour(0.45, 0.52, 0.70), true},
      {{10.0, -20.0, 0.0}, {10.2, 20.0, 1.2}, Colour(0.35, 0.40, 0.45), false},
      {{8.0, 4.0, 0.0}, {8.25, 4.25, 5.0}, Colour(0.20, 0.28, 0.35), false},
  };
  if (scene == SceneKind::kClutter) drawClutter(random);
}

void SceneRenderer::State::drawClutter(Random& random) {
  background.lamp = true;
  background.boxes.push_back({{6.47, 2.17, 0.0}, {6.53, 2.23, 2.48}, Colour(0.25, 0.25, 0.25), false});
  constexpr int kLeaves = 14;
  for (int i = 0; i < kLeaves; ++i) {
    Leaf leaf;
    leaf.start_m = {random.uniform(kLeafBoxLow.x(), kLeafBoxHigh.x()), random.uniform(kLeafBoxLow.y(), kLeafBoxHigh.y()),
                    random.uniform(kLeafBoxLow.z(), kLeafBoxHigh.z())};
    leaf.drift_m_per_s = {random.uniform(-0.3, 0.3), random.uniform(-0.8, 0.8), random.uniform(-0.8, -0.2)};
    leaf.spin_axis = Eigen::Vector3d(random.normal(), random.normal(), random.normal()).normalized();
    leaf.spin_rad_per_s = random.uniform(-2.0, 2.0);
    leaf.flutter_rad = random.uniform(0.3, 1.2);
    leaf.flutter_rad_per_s = random.uniform(3.0, 9.0);
    leaf.phase = random.uniform(0.0, 2.0 * kPi);
    // Half-lengths of 2–8 cm: at 2–7 m some are as large in the image as the ball.
    leaf.half_length_m = random.uniform(0.02, 0.08);
    leaf.half_width_m = leaf.half_length_m * random.uniform(0.45, 0.95);
    leaf.lobe_amplitude = random.uniform(0.05, 0.2);
    leaf.lobe_phase = random.uniform(0.0, 2.0 * kPi);
    leaf.lobes = 4 + static_cast<int>(random.uniform(0.0, 4.0));
    leaf.colour = hsvColour(random.uniform(0.08, 0.33), random.uniform(0.5, 0.9), random.uniform(0.3, 0.8));
    leaves.push_back(leaf);
  }
  // The thrower stands 0.3 m behind the release point (seen from the robot), the throwing hand
  // on their right, facing the robot.
  Eigen::Vector3d outward(release.position_m.x(), release.position_m.y(), 0.0);
  outward = outward.norm() > 1e-6 ? outward.normalized() : Eigen::Vector3d::UnitX();
  thrower.outward = outward;
  thrower.lateral = Eigen::Vector3d::UnitZ().cross(outward);  // their right, facing −outward
  thrower.release_m = release.position_m;
  thrower.foot_m = Eigen::Vector3d(release.position_m.x(), release.position_m.y(), 0.0) + 0.3 * outward -
                   0.25 * thrower.lateral;
  thrower.shoulder_m = thrower.foot_m + 0.2 * thrower.lateral + Eigen::Vector3d(0.0, 0.0, 1.45);
  thrower.sway_rad_per_s = random.uniform(3.0, 6.0);
  thrower.shirt = hsvColour(random.uniform(), random.uniform(0.3, 0.9), random.uniform(0.3, 0.9));
  thrower.trousers = Colour(0.30, 0.22, 0.18);
  thrower.skin = Colour(0.55, 0.65, 0.80);
  rolling_colour = hsvColour(random.uniform(), random.uniform(0.5, 1.0), random.uniform(0.5, 1.0));
}

void SceneRenderer::State::addThrower(std::vector<Smear>& out, double time_s, const CameraPath& path) const {
  // Slow bodies: two instants over the exposure, 2 × 2 samples per pixel, are enough.
  const double half = 0.5 * rig.exposure_s;
  std::array<double, 2> times = {time_s - 0.5 * half, time_s + 0.5 * half};
  const Thrower& p = thrower;
  std::array<Smear, 5> parts;
  for (double t : times) {
    const Eigen::Isometry3d camera_from_world = path.cameraFromWorld(t);
    const Eigen::Vector3d sway = p.sway_m * std::sin(p.sway_rad_per_s * t) * p.lateral;
    const Eigen::Vector3d foot = p.foot_m + sway;
    const Eigen::Matrix3d upright = axesAlong(Eigen::Vector3d::UnitZ());
    parts[0].instants.push_back(ellipsoidBody(camera_from_world, foot + Eigen::Vector3d(0, 0, 1.15), upright,
                                              {0.32, 0.22, 0.12}, p.shirt));
    parts[1].instants.push_back(
        sphereBody(camera_from_world, foot + Eigen::Vector3d(0, 0, 1.72) + 0.03 * std::sin(2.0 * t) * p.outward, 0.11,
                   p.skin));
    parts[2].instants.push_back(
        ellipsoidBody(camera_from_world, foot + Eigen::Vector3d(0, 0, 0.42) + 0.1 * p.lateral, upright,
                      {0.42, 0.08, 0.08}, p.trousers));
    parts[3].instants.push_back(
        ellipsoidBody(camera_from_world, foot + Eigen::Vector3d(0, 0, 0.42) - 0.1 * p.lateral, upright,
                      {0.42, 0.08, 0.08}, p.trousers));
    // The throwing arm: from the shoulder to the release point at t = 0, swung about the
    // lateral axis before (wind-up) and after (follow-through).
    const Eigen::Vector3d shoulder = p.shoulder_m + sway;
    const Eigen::Vector3d reach = p.release_m - p.shoulder_m;
    const double swing = std::clamp(p.arm_rad_per_s * t, -2.5, 1.4);
    const Eigen::Vector3d arm = Eigen::AngleAxisd(swing, -p.lateral) * reach;
    parts[4].instants.push_back(ellipsoidBody(camera_from_world, shoulder + 0.5 * arm, axesAlong(arm.normalized()),
                                              {0.5 * arm.norm(), 0.045, 0.045}, p.skin));
  }
  for (Smear& part : parts) out.push_back(std::move(part));
}

Smear SceneRenderer::State::ballSmear(double time_s, const CameraPath& path) const {
  const int instants = settings.sub_exposures;
  Smear smear;
  smear.supersampling = settings.supersampling;
  for (int e = 0; e < instants; ++e) {
    const double t = time_s + rig.exposure_s * ((e + 0.5) / instants - 0.5);
    if (t < 0.0) continue;  // still in the hand
    smear.instants.push_back(sphereBody(path.cameraFromWorld(t), ballAt(t), ball.radius_m(), lighting.ball_colour_bgr));
  }
  return smear;
}

std::vector<Smear> SceneRenderer::State::smears(double time_s, const CameraPath& path) const {
  std::vector<Smear> out;
  Smear ball_smear = ballSmear(time_s, path);
  if (scene == SceneKind::kClutter) {
    addThrower(out, time_s, path);
    Smear rolling;
    for (double t : {time_s - 0.25 * rig.exposure_s, time_s + 0.25 * rig.exposure_s}) {
      rolling.instants.push_back(
          sphereBody(path.cameraFromWorld(t), rolling_start_m + t * rolling_velocity_m_per_s, rolling_radius_m,
                     rolling_colour));
    }
    out.push_back(std::move(rolling));
    for (const Leaf& leaf : leaves) {
      Smear smear;
      for (double t : {time_s - 0.3 * rig.exposure_s, time_s, time_s + 0.3 * rig.exposure_s}) {
        const Eigen::Isometry3d camera_from_world = path.cameraFromWorld(t);
        Eigen::Vector3d p = leaf.start_m + t * leaf.drift_m_per_s;
        for (int k = 0; k < 3; ++k) p[k] = wrapInto(p[k], kLeafBoxLow[k], kLeafBoxHigh[k]);
        const double angle =
            leaf.spin_rad_per_s * t + leaf.flutter_rad * std::sin(leaf.flutter_rad_per_s * t + leaf.phase);
        const Eigen::Matrix3d turn = Eigen::AngleAxisd(angle, leaf.spin_axis).toRotationMatrix() *
                                     axesAlong(leaf.spin_axis.unitOrthogonal());
        Body body;
        body.kind = Body::Kind::kLeaf;
        body.centre = camera_from_world * p;
        body.e1 = camera_from_world.linear() * turn.col(0);
        body.e2 = camera_from_world.linear() * turn.col(1);
        body.half_length_m = leaf.half_length_m;
        body.half_width_m = leaf.half_width_m;
        body.lobe_amplitude = leaf.lobe_amplitude;
        body.lobe_phase = leaf.lobe_phase;
        body.lobes = leaf.lobes;
        body.bound_m = leaf.half_length_m * (1.0 + leaf.lobe_amplitude);
        body.colour = leaf.colour;
        smear.instants.push_back(body);
      }
      out.push_back(std::move(smear));
    }
  }
  if (settings.draw_ball && !ball_smear.instants.empty()) out.push_back(std::move(ball_smear));
  // Painter's order: the farthest first.
  std::stable_sort(out.begin(), out.end(), [](const Smear& a, const Smear& b) {
    return a.instants.front().centre.norm() > b.instants.front().centre.norm();
  });
  return out;
}

const cv::Mat& SceneRenderer::State::backgroundFor(int camera, const PosedCamera& pose) {
  cv::Mat& cached = cached_background[static_cast<std::size_t>(camera)];
  Eigen::Isometry3d& key = cached_pose[static_cast<std::size_t>(camera)];
  if (!cached.empty() && key.isApprox(pose.world_from_camera, 1e-12)) return cached;
  const cv::Mat& map = maps[static_cast<std::size_t>(camera)];
  const int width = pose.parameters.image_size_px.x(), height = pose.parameters.image_size_px.y();
  cached.create(height, width, CV_32FC3);
  const Eigen::Matrix3d rotation = pose.world_from_camera.linear();
  const Eigen::Vector3d origin = pose.world_from_camera.translation();
  for (int row = 0; row < height; ++row) {
    auto* pixel = cached.ptr<cv::Vec3f>(row);
    for (int column = 0; column < width; ++column) {
      const cv::Vec2d x = map.at<cv::Vec2d>(row + 1, column + 1);
      const Colour c = backgroundAlong(background, origin, (rotation * Eigen::Vector3d(x[0], x[1], 1.0)).normalized());
      pixel[column] = cv::Vec3f(static_cast<float>(c[0]), static_cast<float>(c[1]), static_cast<float>(c[2]));
    }
  }
  key = pose.world_from_camera;
  return cached;
}

void SceneRenderer::State::smearedBackground(int camera, const PosedCamera& pose, const CameraPath& path,
                                             cv::Mat& image) {
  const cv::Mat& sharp = backgroundFor(camera, pose);
  if (!path.moving()) {
    sharp.copyTo(image);
    return;
  }
  // The camera turns during the exposure: average the mid-exposure background as each
  // sub-exposure's camera sees it. Directions only (the infinite homography): the camera centre
  // moves about a millimetre within the exposure, 0.06 px of parallax at the nearest
  // background (the pole at 8 m).
  const cv::Mat& map = maps[static_cast<std::size_t>(camera)];
  const cv::Mat grid = map(cv::Rect(1, 1, sharp.cols, sharp.rows));  // the pixel centres
  image.create(sharp.size(), CV_32FC3);
  image.setTo(cv::Scalar::all(0.0));
  const int instants = backgroundSubExposures(camera, pose, path);
  for (int e = 0; e < instants; ++e) {
    const double t = path.mid_time_s + rig.exposure_s * ((e + 0.5) / instants - 0.5);
    const PosedCamera instant{pose.parameters, path.worldFromCamera(t)};
    interpolatedViewWarpMaps(pose, instant, grid, buffers.map_x_px, buffers.map_y_px);
    cv::remap(sharp, buffers.warped, buffers.map_x_px, buffers.map_y_px, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    image += buffers.warped;
  }
  image.convertTo(image, -1, 1.0 / instants);
}

int SceneRenderer::State::backgroundSubExposures(int camera, const PosedCamera& pose, const CameraPath& path) const {
  const int all = settings.sub_exposures;
  if (!settings.fewer_slow_sub_exposures || all % 2 != 0) return all;
  // Bilinear interpolation bends only at pixel centres, where the sharp background was traced:
  // while every sample stays within a pixel of its pixel's centre, the samples at ±(2k − 1)/(2n)
  // of the sweep average to the same as those at ±1/4 of it, for any even n (the mean distance
  // from the centre is a quarter of the sweep either way). A margin below a pixel covers the
  // displacement between the points measured.
  constexpr double kWithinAPixel_px = 0.9;
  const double extreme_s = rig.exposure_s * (0.5 - 0.5 / all);
  const double moved_px = std::max(backgroundDisplacement_px(camera, pose, path.worldFromCamera(path.mid_time_s - extreme_s)),
                                   backgroundDisplacement_px(camera, pose, path.worldFromCamera(path.mid_time_s + extreme_s)));
  return moved_px < kWithinAPixel_px ? 2 : all;
}

double SceneRenderer::State::backgroundDisplacement_px(int camera, const PosedCamera& pose,
                                                       const Eigen::Isometry3d& world_from_instant) const {
  // At the image's corners, edge midpoints and centre: the displacement of a small turn is
  // smooth and largest at the border.
  const cv::Mat& map = maps[static_cast<std::size_t>(camera)];
  const int last_column = pose.parameters.image_size_px.x() - 1, last_row = pose.parameters.image_size_px.y() - 1;
  const Eigen::Matrix3d instant_from_mid = world_from_instant.linear().transpose() * pose.world_from_camera.linear();
  double largest_px = 0.0;
  for (int row : {0, last_row / 2, last_row}) {
    for (int column : {0, last_column / 2, last_column}) {
      const cv::Vec2d x = map.at<cv::Vec2d>(row + 1, column + 1);
      const Eigen::Vector3d ray = instant_from_mid * Eigen::Vector3d(x[0], x[1], 1.0);
      if (!(ray.z() > 0.0)) return std::numeric_limits<double>::infinity();
      const Eigen::Vector2d seen = distortToPixel(pose.parameters, ray.hnormalized());
      largest_px = std::max(largest_px, (seen - Eigen::Vector2d(column, row)).norm());
    }
  }
  return largest_px;
}

cv::Mat SceneRenderer::State::render(int camera, const PosedCamera& pose, const CameraPath& path,
                                     std::uint64_t noise_key) {
  const double time_s = path.mid_time_s;
  cv::Mat& image = buffers.image;
  smearedBackground(camera, pose, path, image);
  const Eigen::Vector3d light_C = pose.world_from_camera.linear().transpose() * lighting.sun_direction_W;
  for (const Smear& smear : smears(time_s, path)) {
    composite(image, maps[static_cast<std::size_t>(camera)], pose.parameters, smear, light_C);
  }
  const double gain =
      lighting.gain * (1.0 + lighting.drift_amplitude * std::sin(2.0 * kPi * time_s / lighting.drift_period_s + drift_phase));
  image.convertTo(image, -1, 255.0 * gain, 255.0 * lighting.offset);
  // One noise stream per (seed, frame, camera): a frame does not depend on which were drawn before.
  const std::uint64_t stream = seed * std::uint64_t{0x9e3779b97f4a7c15} + noise_key * 2u +
                               static_cast<std::uint64_t>(camera) + 1u;
  cv::RNG rng(static_cast<uint64>(stream));
  buffers.noise.create(image.size(), CV_32FC3);
  rng.fill(buffers.noise, cv::RNG::NORMAL, cv::Scalar::all(0.0), cv::Scalar::all(settings.noise_std_grey));
  image += buffers.noise;
  cv::Mat out;
  image.convertTo(out, CV_8UC3);
  return out;
}

BallImageTruth SceneRenderer::State::ballTruth(const PosedCamera& pose, const FrameTruth& frame) const {
  BallImageTruth truth;
  const std::optional<Projection> centre = project(pose, frame.ball.position_m);
  if (!centre) return truth;
  truth.in_front = true;
  truth.centre_px = centre->pixel_px;
  truth.velocity_px_per_s = centre->jacobian_px_per_m * frame.ball.velocity_m_per_s;
  truth.radius_px = sphereImageRadius_px(pose, frame.ball.position_m, ball.radius_m()).value_or(0.0);
  const Eigen::Vector2d size = pose.parameters.image_size_px.cast<double>();
  const double r = truth.radius_px;
  truth.whole_in_image = frame.released && r > 0.0 && truth.centre_px.x() - r >= -0.5 && truth.centre_px.y() - r >= -0.5 &&
                         truth.centre_px.x() + r <= size.x() - 0.5 && truth.centre_px.y() + r <= size.y() - 0.5;
  return truth;
}

SceneRenderer::SceneRenderer(const robot::RobotParameters& parameters, const ball::BallParameters& ball,
                             const ball::BallState& release, double flight_time_s, SceneKind scene, std::uint64_t seed,
                             SceneSettings settings) {
  if (!parameters.cameras) throw std::invalid_argument("SceneRenderer: the parameters have no cameras section");
  if (!(flight_time_s > 0.0 && flight_time_s < 10.0) || settings.supersampling < 1 || settings.sub_exposures < 1 ||
      settings.pre_roll_frames < 0 || !(settings.noise_std_grey >= 0.0)) {
    throw std::invalid_argument("SceneRenderer: bad flight time or settings");
  }
  state_ = std::make_unique<State>(parameters, ball);
  State& s = *state_;
  s.release = release;
  s.flight_time_s = flight_time_s;
  s.scene = scene;
  s.seed = seed;
  s.settings = settings;
  s.maps[0] = detail::normalisedMap(s.rig.left);
  s.maps[1] = detail::normalisedMap(s.rig.right);
  Random random(seed ^ 0x5ce9e5eedull);
  s.drawScene(random);
}

SceneRenderer::~SceneRenderer() = default;
SceneRenderer::SceneRenderer(SceneRenderer&&) noexcept = default;
SceneRenderer& SceneRenderer::operator=(SceneRenderer&&) noexcept = default;

int SceneRenderer::frameCount() const {
  const State& s = *state_;
  return s.settings.pre_roll_frames +
         static_cast<int>(std::floor((s.flight_time_s + s.settings.after_aim_s) * s.rig.frame_rate_Hz)) + 1;
}

double SceneRenderer::frameTime_s(int index) const {
  return (index - state_->settings.pre_roll_frames) / state_->rig.frame_rate_Hz;
}

FrameTruth SceneRenderer::truth(int index, const StereoPose& poses) const {
  FrameTruth frame = truthAt(frameTime_s(index), poses);
  frame.index = index;
  return frame;
}

FrameTruth SceneRenderer::truthAt(double time_s, const StereoPose& poses) const {
  const State& s = *state_;
  FrameTruth frame;
  frame.index = kUnscheduledFrame;
  frame.time_s = time_s;
  // Released once the whole exposure is after the release.
  frame.released = frame.time_s - 0.5 * s.rig.exposure_s >= 0.0;
  frame.ball = frame.time_s > 0.0 ? ball::fly(s.release, frame.time_s, s.ball) : s.release;
  frame.left = s.ballTruth(poses.left, frame);
  frame.right = s.ballTruth(poses.right, frame);
  return frame;
}

RenderedFrame SceneRenderer::renderFrame(int index, double yaw_rad, const Eigen::Vector2d& bearing_rad) {
  return renderFrame(index, RigMotion{yaw_rad, bearing_rad, 0.0, Eigen::Vector2d::Zero()});
}

namespace {

/// Each camera's path over the exposure from the joints' rates, by central differences of the
/// rig's kinematics over ±1 ms.
std::array<CameraPath, 2> cameraPaths(const RigKinematics& kinematics, const RigMotion& motion, double mid_time_s) {
  constexpr double kStep_s = 1e-3;
  const auto posesAt = [&](double dt) {
    return kinematics.cameraPoses(motion.yaw_rad + dt * motion.yaw_rate_rad_per_s,
                                  motion.bearing_rad + dt * motion.bearing_rate_rad_per_s);
  };
  const StereoPose mid = posesAt(0.0), before = posesAt(-kStep_s), after = posesAt(kStep_s);
  // A still rig stays still: central differences of equal poses leave round-off (1e-16 rad),
  // which would send every still frame through the moving-camera background.
  const bool still = motion.yaw_rate_rad_per_s == 0.0 && motion.bearing_rate_rad_per_s.isZero();
  std::array<CameraPath, 2> paths;
  for (int camera = 0; camera < 2; ++camera) {
    const auto pick = [camera](const StereoPose& p) -> const Eigen::Isometry3d& {
      return camera == 0 ? p.left.world_from_camera : p.right.world_from_camera;
    };
    CameraPath& path = paths[static_cast<std::size_t>(camera)];
    path.world_from_camera_mid = pick(mid);
    path.mid_time_s = mid_time_s;
    if (still) continue;
    const Eigen::AngleAxisd turn(pick(after).linear() * pick(before).linear().transpose());
    path.angular_velocity_W_rad_per_s = turn.angle() / (2.0 * kStep_s) * turn.axis();
    path.velocity_W_m_per_s = (pick(after).translation() - pick(before).translation()) / (2.0 * kStep_s);
  }
  return paths;
}

// The noise streams: a scheduled frame's is its index (as it always was, so that those frames
// are unchanged); a frame at a time draws from the streams above 2^32, one per microsecond of its
// time, so the two never share a stream.
// Frames at a time are rendered within this of the release (the timed streams' range).
constexpr double kMaxFrameTime_s = 1000.0;

std::uint64_t frameNoiseKey(int index) { return static_cast<std::uint64_t>(index); }
std::uint64_t timedNoiseKey(double time_s) {
  constexpr std::uint64_t kTimedStreams = std::uint64_t{1} << 32;
  constexpr double kMicroseconds_per_s = 1e6;
  return kTimedStreams + static_cast<std::uint64_t>(std::llround(time_s * kMicroseconds_per_s) + (std::int64_t{1} << 30));
}

}  // namespace

RenderedFrame SceneRenderer::State::renderAt(FrameTruth truth, const RigMotion& motion, std::uint64_t noise_key) {
  RenderedFrame frame;
  frame.poses = kinematics.cameraPoses(motion.yaw_rad, motion.bearing_rad);
  frame.truth = std::move(truth);
  const std::array<CameraPath, 2> paths = cameraPaths(kinematics, motion, frame.truth.time_s);
  frame.left = render(0, frame.poses.left, paths[0], noise_key);
  frame.right = render(1, frame.poses.right, paths[1], noise_key);
  return frame;
}

RenderedFrame SceneRenderer::renderFrame(int index, const RigMotion& motion) {
  const StereoPose poses = state_->kinematics.cameraPoses(motion.yaw_rad, motion.bearing_rad);
  return state_->renderAt(truth(index, poses), motion, frameNoiseKey(index));
}

RenderedFrame SceneRenderer::renderFrameAt(double time_s, const RigMotion& motion) {
  if (!std::isfinite(time_s) || std::abs(time_s) > kMaxFrameTime_s) {
    throw std::invalid_argument("SceneRenderer::renderFrameAt: the time must be finite and within 1000 s");
  }
  const StereoPose poses = state_->kinematics.cameraPoses(motion.yaw_rad, motion.bearing_rad);
  return state_->renderAt(truthAt(time_s, poses), motion, timedNoiseKey(time_s));
}

std::pair<cv::Mat, cv::Mat> SceneRenderer::ballCoverage(int index, const StereoPose& poses) const {
  const State& s = *state_;
  const double time_s = frameTime_s(index);
  std::array<cv::Mat, 2> masks;
  for (int camera = 0; camera < 2; ++camera) {
    const PosedCamera& pose = camera == 0 ? poses.left : poses.right;
    cv::Mat image(pose.parameters.image_size_px.y(), pose.parameters.image_size_px.x(), CV_32FC3, cv::Scalar::all(0.0));
    CameraPath still;
    still.world_from_camera_mid = pose.world_from_camera;
    still.mid_time_s = time_s;
    Smear smear = s.ballSmear(time_s, still);
    for (Body& body : smear.instants) {
      body.flat = true;
      body.colour = Colour::Ones();
    }
    if (!smear.instants.empty()) {
      composite(image, s.maps[static_cast<std::size_t>(camera)], pose.parameters, smear, Eigen::Vector3d::UnitZ());
    }
    cv::extractChannel(image, masks[static_cast<std::size_t>(camera)], 0);
  }
  return {masks[0], masks[1]};
}

const SceneLighting& SceneRenderer::lighting() const { return state_->lighting; }
const SceneSettings& SceneRenderer::settings() const { return state_->settings; }
SceneKind SceneRenderer::scene() const { return state_->scene; }

}  // namespace doggy::perception
