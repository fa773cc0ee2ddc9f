# doggy_robot: parameters, kinematics, inertia, dynamics, discrete model, sensors, and the YAML
# schema reader shared with the batting config (yaml_schema.hpp keeps yaml-cpp out of its
# interface, so yaml-cpp stays PRIVATE).
add_library(doggy_robot
  src/parameters.cpp
  src/yaml_schema.cpp
  src/kinematics.cpp
  src/trigonometric_inertia.cpp
  src/dynamics.cpp
  src/discrete_model.cpp
  src/sensors.cpp)
add_library(doggy::robot ALIAS doggy_robot)
target_include_directories(doggy_robot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(doggy_robot
  PUBLIC Eigen3::Eigen doggy::fw_motor
  PRIVATE yaml-cpp fmt::fmt doggy::warnings)
target_compile_definitions(doggy_robot PRIVATE
  DOGGY_DEFAULT_PARAMETER_FILE="${CMAKE_CURRENT_SOURCE_DIR}/doggy.yaml")

# doggy_ball: the ball (robot/ball/ball.yaml and its loader), its flight with quadratic drag and
# the flight's Jacobian, the contact sphere of the head, and the throw generator (docs/ball.md).
add_library(doggy_ball
  ball/src/ball_parameters.cpp
  ball/src/flight.cpp
  ball/src/hitting_region.cpp
  ball/src/sphere_contact.cpp
  ball/src/throws.cpp)
add_library(doggy::ball ALIAS doggy_ball)
target_include_directories(doggy_ball PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/ball/include)
target_link_libraries(doggy_ball
  PUBLIC doggy::robot
  PRIVATE fmt::fmt doggy::warnings)
target_compile_definitions(doggy_ball PRIVATE
  DOGGY_DEFAULT_BALL_FILE="${CMAKE_CURRENT_SOURCE_DIR}/ball/ball.yaml")

# doggy_plant: the continuous-time plant on SUNDIALS CVODE (thesis §5.5).
add_library(doggy_plant plant/src/plant.cpp)
add_library(doggy::plant ALIAS doggy_plant)
target_include_directories(doggy_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/plant/include)
target_link_libraries(doggy_plant
  PUBLIC doggy::robot
  PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense
          fmt::fmt doggy::warnings)

# doggy_calibration: the parameter identification of thesis chapter 4 on Ceres Solver
# (calibration/include/doggy/calibration/calibration.hpp). Ceres is PUBLIC: the residuals and the
# SO(3) manifold in its headers are Ceres types (the tests evaluate them directly).
add_library(doggy_calibration
  calibration/src/calibration_log.cpp
  calibration/src/calibration_excitation.cpp
  calibration/src/calibration_model.cpp
  calibration/src/calibration_residuals.cpp
  calibration/src/calibration_model_check.cpp
  calibration/src/calibration.cpp)
add_library(doggy::calibration ALIAS doggy_calibration)
target_include_directories(doggy_calibration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/calibration/include)
target_link_libraries(doggy_calibration
  PUBLIC doggy::robot Ceres::ceres
  PRIVATE fmt::fmt doggy::warnings)

# doggy_perception: the stereo camera on the yaw body (thesis §2.5): the cameras' poses through
# the bearing chain, projection with distortion, triangulation, the epipolar distance, the image
# radius of a ball; chessboard rendering and the stereo calibration on OpenCV; the synthetic throw
# scenes (the ball flown by doggy::ball) and the ball detector with its stereo matcher. OpenCV is
# PUBLIC: images (cv::Mat) and corners are OpenCV types in the chessboard, calibration, scene and
# detector headers.
add_library(doggy_perception
  perception/src/camera_geometry.cpp
  perception/src/projection.cpp
  perception/src/triangulation.cpp
  perception/src/chessboard.cpp
  perception/src/pixel_rays.cpp
  perception/src/background_warp.cpp
  perception/src/scene_renderer.cpp
  perception/src/detection.cpp
  perception/src/stereo_matching.cpp
  perception/src/stereo_calibration.cpp
  perception/src/ball_ekf.cpp
  perception/src/assignment.cpp
  perception/src/tracker.cpp
  perception/src/hit_prediction.cpp
  perception/src/synthetic_candidates.cpp)
add_library(doggy::perception ALIAS doggy_perception)
target_include_directories(doggy_perception PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/perception/include)
target_link_libraries(doggy_perception
  PUBLIC doggy::robot doggy::ball opencv_core
  PRIVATE opencv_imgproc opencv_calib3d fmt::fmt doggy::warnings)

# doggy_sound: sound localisation with the microphones on the yaw body (thesis §6.2,
# docs/sound.md): GCC-PHAT on FFTW3 and eq. (6.1), the frequency-learning filter and the onset
# detector, the localiser; synthetic scenes (shoebox room by image sources, diffuse noise) and
# WAV files on libsndfile. Both libraries stay PRIVATE: no FFTW or libsndfile type is in a header.
add_library(doggy_sound
  sound/src/real_fft.cpp
  sound/src/microphone_geometry.cpp
  sound/src/gcc_phat.cpp
  sound/src/frequency_learning.cpp
  sound/src/localiser.cpp
  sound/src/room.cpp
  sound/src/scene.cpp
  sound/src/wav_file.cpp)
add_library(doggy::sound ALIAS doggy_sound)
target_include_directories(doggy_sound PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/sound/include)
target_link_libraries(doggy_sound
  PUBLIC doggy::robot
  PRIVATE PkgConfig::FFTW3 PkgConfig::SNDFILE fmt::fmt doggy::warnings)
