// Tests of the camera geometry (robot/perception): the cameras' poses through the bearing chain,
// the projection and its Jacobian (finite differences, cv::projectPoints), the undistortion, the
// triangulation with its covariance (hand-checked points, Monte Carlo), the epipolar distance
// (points along a ray, cv::computeCorrespondEpilines) and the image radius of a sphere.

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/projection.hpp"
#include "doggy/perception/triangulation.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::perception {
namespace {

const robot::RobotParameters& shipped() {
  static const robot::RobotParameters parameters = robot::loadParameters(robot::defaultParameterFile());
  return parameters;
}

StereoPose shippedRig(double yaw_rad = 0.0, const Eigen::Vector2d& bearing_rad = Eigen::Vector2d::Zero()) {
  return RigKinematics(shipped()).cameraPoses(yaw_rad, bearing_rad);
}

// A ball in flight 3 m in front of the robot, 1.8 m up: in view of both cameras.
const Eigen::Vector3d kBallInFlight_W(3.0, 0.2, 1.8);

TEST(MountRotation, LooksForwardAndUpAndInvertsToItsAngles) {
  const Eigen::Matrix3d level = mountRotation(Eigen::Vector3d::Zero());
  EXPECT_TRUE(level.col(2).isApprox(Eigen::Vector3d::UnitX()));   // optical axis forward
  EXPECT_TRUE(level.col(0).isApprox(-Eigen::Vector3d::UnitY()));  // image x to the right
  EXPECT_TRUE(level.col(1).isApprox(-Eigen::Vector3d::UnitZ()));  // image y down
  const double tilt = 0.4;
  const Eigen::Vector3d axis = mountRotation({0.0, tilt, 0.0}).col(2);
  EXPECT_NEAR(axis.z(), std::sin(tilt), 1e-15);  // tilt > 0 looks up
  EXPECT_NEAR(axis.x(), std::cos(tilt), 1e-15);
  for (const Eigen::Vector3d& angles : {Eigen::Vector3d(0.3, -0.2, 0.1), Eigen::Vector3d(-2.9, 1.4, 3.0)}) {
    EXPECT_TRUE(panTiltRollOf(mountRotation(angles)).isApprox(angles, 1e-12)) << angles.transpose();
  }
}

TEST(RigKinematics, ShippedRigSitsOnTheYawBodyAndSeesTheThrowers) {
  const StereoPose rig = shippedRig();
  const double base_to_yaw = shipped().geometry.base_to_yaw_m;
  const robot::CameraRigParameters& cameras = *shipped().cameras;
  EXPECT_TRUE(rig.left.world_from_camera.translation().isApprox(cameras.left.position_m + Eigen::Vector3d(0, 0, base_to_yaw)));
  EXPECT_NEAR((rig.left.world_from_camera.translation() - rig.right.world_from_camera.translation()).norm(), 0.25, 1e-12);
  // A thrower's hand 3–6 m in front, 1.5 m up, and the ball in flight are in both images.
  for (const Eigen::Vector3d& point : {Eigen::Vector3d(3.0, 0.0, 1.5), Eigen::Vector3d(6.0, 1.0, 1.5), kBallInFlight_W}) {
    for (const PosedCamera* camera : {&rig.left, &rig.right}) {
      const auto p = project(*camera, point);
      ASSERT_TRUE(p.has_value());
      EXPECT_TRUE(isInImage(camera->parameters, p->pixel_px)) << point.transpose() << " at " << p->pixel_px.transpose();
    }
  }
}

// The yaw turns the cameras about the world's z axis; a bearing angle turns them about the
// bearing joint's axis through its origin. Seen from the turned camera, a point looks like the
// point turned back is seen by the unturned camera.
TEST(RigKinematics, YawAndBearingMoveTheImageAsTurningTheWorldBack) {
  const RigKinematics kinematics(shipped());
  const robot::BearingChain chain = robot::makeBearingChain(shipped());
  const auto rest_poses = chain.poses(robot::BearingChain::JointVector::Zero());
  const StereoPose rest = kinematics.cameraPoses(0.0, Eigen::Vector2d::Zero());
  struct Case {
    double yaw;
    Eigen::Vector2d bearing;
    Eigen::Vector3d axis, origin;
    double angle;
  };
  const std::vector<Case> cases = {
      {0.3, Eigen::Vector2d::Zero(), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero(), 0.3},
      {0.0, Eigen::Vector2d(0.01, 0.0), rest_poses.axis[0], rest_poses.origin_m[0], 0.01},
      {0.0, Eigen::Vector2d(0.0, -0.008), rest_poses.axis[1], rest_poses.origin_m[1], -0.008},
  };
  for (const Case& c : cases) {
    const StereoPose moved = kinematics.cameraPoses(c.yaw, c.bearing);
    const Eigen::AngleAxisd back(-c.angle, c.axis);
    const Eigen::Vector3d turned_back = c.origin + back * (kBallInFlight_W - c.origin);
    const auto seen = project(moved.left, kBallInFlight_W);
    const auto expected = project(rest.left, turned_back);
    ASSERT_TRUE(seen && expected);
    EXPECT_LT((seen->pixel_px - expected->pixel_px).norm(), 1e-9);
  }
  // A 0.01 rad bearing deflection moves the image by several pixels (~f · 0.01).
  const auto deflected = project(kinematics.cameraPoses(0.0, {0.01, 0.0}).left, kBallInFlight_W);
  const auto still = project(rest.left, kBallInFlight_W);
  EXPECT_GT((deflected->pixel_px - still->pixel_px).norm(), 2.0);
}

TEST(Projection, JacobianMatchesFiniteDifferences) {
  const StereoPose rig = shippedRig(0.2, {0.004, -0.003});
  for (const Eigen::Vector3d& point : {kBallInFlight_W, Eigen::Vector3d(1.0, -0.6, 1.2), Eigen::Vector3d(4.5, 1.5, 3.0)}) {
    const auto p = project(rig.right, point);
    ASSERT_TRUE(p.has_value());
    const double h = 1e-6;
    for (int axis = 0; axis < 3; ++axis) {
      const Eigen::Vector3d step = h * Eigen::Vector3d::Unit(axis);
      const Eigen::Vector2d central = (project(rig.right, point + step)->pixel_px - project(rig.right, point - step)->pixel_px) / (2 * h);
      EXPECT_LT((central - p->jacobian_px_per_m.col(axis)).norm(), 1e-6 * (1.0 + central.norm())) << "axis " << axis;
    }
  }
}

TEST(Projection, AgreesWithOpenCvProjectPoints) {
  const StereoPose rig = shippedRig(-0.4, {0.002, 0.001});
  const robot::CameraParameters& c = rig.left.parameters;
  const Eigen::Isometry3d camera_from_world = rig.left.world_from_camera.inverse();
  cv::Mat rotation(3, 3, CV_64F), rvec, tvec(3, 1, CV_64F);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) rotation.at<double>(i, j) = camera_from_world.linear()(i, j);
    tvec.at<double>(i) = camera_from_world.translation()[i];
  }
  cv::Rodrigues(rotation, rvec);
  const cv::Matx33d k(c.focal_length_px.x(), 0, c.principal_point_px.x(), 0, c.focal_length_px.y(), c.principal_point_px.y(), 0, 0, 1);
  std::vector<double> d(c.distortion_k1_k2_p1_p2_k3.data(), c.distortion_k1_k2_p1_p2_k3.data() + 5);
  std::mt19937_64 engine(7);
  std::uniform_real_distribution<double> spread(-1.0, 1.0);
  std::vector<cv::Point3d> points;
  std::vector<Eigen::Vector2d> ours;
  const Eigen::Isometry3d& world_from_camera = rig.left.world_from_camera;
  while (points.size() < 200) {
    // Points across the whole field of view, 0.5–8 m deep.
    const double depth = 0.5 + 7.5 * (0.5 + 0.5 * spread(engine));
    const Eigen::Vector3d in_camera(0.6 * depth * spread(engine), 0.45 * depth * spread(engine), depth);
    const Eigen::Vector3d world = world_from_camera * in_camera;
    points.emplace_back(world.x(), world.y(), world.z());
    ours.push_back(project(rig.left, world)->pixel_px);
  }
  std::vector<cv::Point2d> theirs;
  cv::projectPoints(points, rvec, tvec, k, d, theirs);
  for (std::size_t i = 0; i < points.size(); ++i) {
    EXPECT_LT((ours[i] - Eigen::Vector2d(theirs[i].x, theirs[i].y)).norm(), 1e-8) << i;
  }
}

TEST(Projection, PointsBehindTheCameraHaveNoImage) {
  const StereoPose rig = shippedRig();
  EXPECT_FALSE(project(rig.left, Eigen::Vector3d(-3.0, 0.0, 0.5)).has_value());
  EXPECT_FALSE(project(rig.left, rig.left.world_from_camera.translation()).has_value());
}

TEST(Undistortion, InvertsTheDistortionOverTheImage) {
  const robot::CameraParameters& camera = shipped().cameras->right;
  double worst_px = 0.0;
  for (int x = 0; x <= 640; x += 32) {
    for (int y = 0; y <= 480; y += 32) {
      const Eigen::Vector2d pixel(x - 0.5, y - 0.5);
      const auto normalised = pixelToNormalised(camera, pixel);
      ASSERT_TRUE(normalised.has_value()) << pixel.transpose();
      worst_px = std::max(worst_px, (distortToPixel(camera, *normalised) - pixel).norm());
    }
  }
  EXPECT_LT(worst_px, 1e-9);
}

TEST(Triangulation, RecoversHandCheckedPoints) {
  // A rectified pair without distortion: f = 500 px, baseline 0.2 m along x. A point at depth Z
  // has disparity f b / Z: at (0.1, 0, 2) m the left pixel is (345, 240), the right (295, 240).
  robot::CameraParameters ideal;
  ideal.image_size_px = {640, 480};
  ideal.focal_length_px = {500.0, 500.0};
  ideal.principal_point_px = {320.0, 240.0};
  StereoPose rig{{ideal, Eigen::Isometry3d::Identity()}, {ideal, Eigen::Isometry3d::Identity()}};
  rig.right.world_from_camera.translation() = Eigen::Vector3d(0.2, 0.0, 0.0);
  const auto point = triangulate(rig, {345.0, 240.0}, {295.0, 240.0}, 1.0);
  ASSERT_TRUE(point.has_value());
  EXPECT_TRUE(point->point_W_m.isApprox(Eigen::Vector3d(0.1, 0.0, 2.0), 1e-12)) << point->point_W_m.transpose();
  EXPECT_LT(point->reprojection_rms_px, 1e-9);
  // Depth from disparity d = u_L − u_R: Z = f b / d, so σ_Z = Z² / (f b) · σ_d with σ_d = √2 σ
  // for the difference of two pixels of σ = 1 px each: 4 / 100 · √2 m.
  EXPECT_NEAR(std::sqrt(point->covariance_m2(2, 2)), 4.0 / 100.0 * std::sqrt(2.0), 1e-6);
  // Vertical pixel disagreement puts the point between the two rays.
  const auto between = triangulate(rig, {345.0, 241.0}, {295.0, 239.0}, 1.0);
  ASSERT_TRUE(between.has_value());
  EXPECT_NEAR(between->point_W_m.y(), 0.0, 1e-9);
  EXPECT_NEAR(between->reprojection_rms_px, std::sqrt(0.5), 1e-6);  // residuals (0, ±1, 0, ∓1)
  // Parallel rays (zero disparity) and rays that meet behind the cameras have no point.
  EXPECT_FALSE(triangulate(rig, {320.0, 240.0}, {320.0, 240.0}, 1.0).has_value());
  EXPECT_FALSE(triangulate(rig, {300.0, 240.0}, {340.0, 240.0}, 1.0).has_value());
}

TEST(Triangulation, RecoversProjectedPointsOfTheShippedRig) {
  const StereoPose rig = shippedRig(0.5, {0.003, -0.002});
  for (const Eigen::Vector3d& point : {Eigen::Vector3d(3.0, 1.8, 1.8), Eigen::Vector3d(1.5, 0.7, 1.4), Eigen::Vector3d(5.0, 2.5, 2.5)}) {
    const auto left = project(rig.left, point), right = project(rig.right, point);
    ASSERT_TRUE(left && right);
    const auto found = triangulate(rig, left->pixel_px, right->pixel_px, 0.5);
    ASSERT_TRUE(found.has_value());
    EXPECT_LT((found->point_W_m - point).norm(), 1e-9) << point.transpose();
  }
}

// The covariance is first order; at 3 m with 0.5 px noise the problem is nearly linear, so the
// scatter of 4000 noisy triangulations must match it: each standard deviation within 5 % (the
// sampling error of a variance from 4000 samples is 2.2 %), the correlations within 0.05.
TEST(Triangulation, CovarianceMatchesMonteCarloScatter) {
  const StereoPose rig = shippedRig();
  const auto left = project(rig.left, kBallInFlight_W), right = project(rig.right, kBallInFlight_W);
  const double sigma = 0.5;
  const Eigen::Matrix3d predicted = triangulate(rig, left->pixel_px, right->pixel_px, sigma)->covariance_m2;
  std::mt19937_64 engine(11);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<Eigen::Vector3d> samples;
  for (int i = 0; i < 4000; ++i) {
    const Eigen::Vector2d dl(noise(engine), noise(engine)), dr(noise(engine), noise(engine));
    const auto found = triangulate(rig, left->pixel_px + dl, right->pixel_px + dr, sigma);
    ASSERT_TRUE(found.has_value());
    samples.push_back(found->point_W_m);
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& s : samples) mean += s / static_cast<double>(samples.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& s : samples) scatter += (s - mean) * (s - mean).transpose() / static_cast<double>(samples.size() - 1);
  std::printf("ball at (3.0, 0.2, 1.8) m, 0.5 px noise: predicted sigma (%.2f, %.2f, %.2f) mm, scatter of 4000 "
              "(%.2f, %.2f, %.2f) mm\n",
              1e3 * std::sqrt(predicted(0, 0)), 1e3 * std::sqrt(predicted(1, 1)), 1e3 * std::sqrt(predicted(2, 2)),
              1e3 * std::sqrt(scatter(0, 0)), 1e3 * std::sqrt(scatter(1, 1)), 1e3 * std::sqrt(scatter(2, 2)));
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(std::sqrt(scatter(i, i)) / std::sqrt(predicted(i, i)), 1.0, 0.05) << "axis " << i;
    for (int j = 0; j < i; ++j) {
      const double rho_scatter = scatter(i, j) / std::sqrt(scatter(i, i) * scatter(j, j));
      const double rho_predicted = predicted(i, j) / std::sqrt(predicted(i, i) * predicted(j, j));
      EXPECT_NEAR(rho_scatter, rho_predicted, 0.05) << i << "," << j;
    }
  }
  // The depth along the viewing direction is the uncertain one: centimetres, not millimetres.
  EXPECT_GT(std::sqrt(predicted.trace()), 0.005);
}

TEST(EpipolarDistance, IsZeroAlongTheLeftRayAndMatchesOpenCv) {
  const StereoPose rig = shippedRig(0.1, {0.002, 0.0});
  const auto left = project(rig.left, kBallInFlight_W);
  const Eigen::Vector3d centre = rig.left.world_from_camera.translation();
  for (const double scale : {0.4, 1.0, 2.5}) {  // other points on the left pixel's ray
    const Eigen::Vector3d on_ray = centre + scale * (kBallInFlight_W - centre);
    const auto right = project(rig.right, on_ray);
    ASSERT_TRUE(right.has_value());
    EXPECT_LT(*epipolarDistance_px(rig, left->pixel_px, right->pixel_px), 1e-8) << scale;
  }
  // Off the line: against OpenCV's epipolar line from F = K_R⁻ᵀ E K_L⁻¹ on undistorted pixels.
  const auto k = [](const robot::CameraParameters& c) {
    return cv::Matx33d(c.focal_length_px.x(), 0, c.principal_point_px.x(), 0, c.focal_length_px.y(),
                       c.principal_point_px.y(), 0, 0, 1);
  };
  const auto d = [](const robot::CameraParameters& c) {
    return std::vector<double>(c.distortion_k1_k2_p1_p2_k3.data(), c.distortion_k1_k2_p1_p2_k3.data() + 5);
  };
  const Eigen::Matrix3d e = essentialMatrix(rig);
  cv::Matx33d e_cv;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) e_cv(i, j) = e(i, j);
  }
  const cv::Matx33d k_left = k(rig.left.parameters), k_right = k(rig.right.parameters);
  const cv::Matx33d f = k_right.inv().t() * e_cv * k_left.inv();
  const Eigen::Vector2d right_px = project(rig.right, kBallInFlight_W)->pixel_px + Eigen::Vector2d(3.0, -4.0);
  std::vector<cv::Point2d> left_ideal, right_ideal;
  cv::undistortPoints(std::vector<cv::Point2d>{{left->pixel_px.x(), left->pixel_px.y()}}, left_ideal, k_left,
                      d(rig.left.parameters), cv::noArray(), k_left);
  cv::undistortPoints(std::vector<cv::Point2d>{{right_px.x(), right_px.y()}}, right_ideal, k_right,
                      d(rig.right.parameters), cv::noArray(), k_right);
  std::vector<cv::Vec3d> lines;
  cv::computeCorrespondEpilines(left_ideal, 1, f, lines);
  const cv::Vec3d& l = lines[0];  // normalised: a² + b² = 1
  const double expected = std::abs(l[0] * right_ideal[0].x + l[1] * right_ideal[0].y + l[2]);
  EXPECT_NEAR(*epipolarDistance_px(rig, left->pixel_px, right_px), expected, 1e-3);  // undistortPoints' iterations
  EXPECT_GT(expected, 1.0);
}

TEST(SphereImageRadius, IsFocalLengthTimesTangentOnTheAxisAndGrowsTowardTheCamera) {
  robot::CameraParameters ideal;
  ideal.image_size_px = {640, 480};
  ideal.focal_length_px = {500.0, 500.0};
  ideal.principal_point_px = {320.0, 240.0};
  const PosedCamera camera{ideal, Eigen::Isometry3d::Identity()};
  const double r = 0.035, d = 3.0;  // a 7 cm ball 3 m away
  EXPECT_NEAR(*sphereImageRadius_px(camera, {0.0, 0.0, d}, r), 500.0 * std::tan(std::asin(r / d)), 1e-9);
  EXPECT_FALSE(sphereImageRadius_px(camera, {0.0, 0.0, 0.02}, r).has_value());  // camera inside
  // The shipped camera with its distortion: near the projected centre's scale, and larger when
  // nearer.
  const StereoPose rig = shippedRig();
  const double far = *sphereImageRadius_px(rig.left, kBallInFlight_W, r);
  const double distance = (kBallInFlight_W - rig.left.world_from_camera.translation()).norm();
  EXPECT_NEAR(far, 491.6 * r / distance, 0.05 * far);
  const Eigen::Vector3d nearer = rig.left.world_from_camera.translation() + 0.5 * (kBallInFlight_W - rig.left.world_from_camera.translation());
  EXPECT_NEAR(*sphereImageRadius_px(rig.left, nearer, r) / far, 2.0, 0.05);
}

}  // namespace
}  // namespace doggy::perception
