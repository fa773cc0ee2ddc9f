include(GoogleTest)

# doggy_add_test(NAME SOURCES ... LIBS ... [LABELS ...] [SERIAL])
# Label `sanitize` marks suites run again under the asan preset (parsing and memory);
# label `slow` keeps a suite out of the default run (ctest --preset slow runs them).
# SERIAL: the suite's tests run alone (ctest RUN_SERIAL), for tests against a real-time clock
# that another test's load on the two cores could make late.
function(doggy_add_test name)
  cmake_parse_arguments(ARG "SERIAL" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main doggy::warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE DOGGY_SOURCE_DIR="${DOGGY_SOURCE_DIR}")
  # An empty LABELS value would vanish from the list and take the next property name as a label.
  set(properties)
  if(ARG_LABELS)
    list(APPEND properties LABELS "${ARG_LABELS}")
  endif()
  if(ARG_SERIAL)
    list(APPEND properties RUN_SERIAL TRUE)
  endif()
  gtest_discover_tests(${name} PROPERTIES ${properties} DISCOVERY_TIMEOUT 60)
  if("sanitize" IN_LIST ARG_LABELS)
    add_dependencies(doggy_sanitize_tests ${name})
  endif()
endfunction()

# Builds just the suites the asan preset runs (scripts/test.sh).
add_custom_target(doggy_sanitize_tests)

doggy_add_test(test_motor_driver SOURCES unit/test_motor_driver.cpp LIBS doggy::robot)
doggy_add_test(test_link_frame SOURCES unit/test_link_frame.cpp LIBS doggy::fw_core LABELS sanitize)
doggy_add_test(test_link_messages SOURCES unit/test_link_messages.cpp LIBS doggy::fw_core LABELS sanitize)
doggy_add_test(test_link_corruption SOURCES unit/test_link_corruption.cpp LIBS doggy::fw_core LABELS sanitize)
doggy_add_test(test_firmware_core SOURCES unit/test_firmware_core.cpp LIBS doggy::fw_core LABELS sanitize)
doggy_add_test(test_parameters SOURCES unit/test_parameters.cpp LIBS doggy::robot LABELS sanitize)
doggy_add_test(test_kinematics SOURCES unit/test_kinematics.cpp LIBS doggy::robot)
doggy_add_test(test_dynamics SOURCES unit/test_dynamics.cpp LIBS doggy::robot)
doggy_add_test(test_discrete_model SOURCES unit/test_discrete_model.cpp LIBS doggy::plant)
doggy_add_test(test_sensors SOURCES unit/test_sensors.cpp LIBS doggy::robot)
doggy_add_test(test_plant SOURCES unit/test_plant.cpp LIBS doggy::plant)
# The calibration (robot/calibration, thesis ch. 4); the 60 s / 15 000-sample timing run is the
# same source built with DOGGY_CALIBRATION_SLOW_TESTS (label slow).
doggy_add_test(test_calibration SOURCES unit/test_calibration.cpp LIBS doggy::calibration doggy::plant)
doggy_add_test(test_calibration_slow SOURCES unit/test_calibration.cpp LIBS doggy::calibration doggy::plant LABELS slow)
target_compile_definitions(test_calibration_slow PRIVATE DOGGY_CALIBRATION_SLOW_TESTS=1)
doggy_add_test(test_task SOURCES unit/test_task.cpp LIBS doggy::problems)
doggy_add_test(test_task_set SOURCES unit/test_task_set.cpp LIBS doggy::problems LABELS sanitize)
doggy_add_test(test_cost_terms SOURCES unit/test_cost_terms.cpp LIBS doggy::problems)
doggy_add_test(test_batting_problem SOURCES unit/test_batting_problem.cpp LIBS doggy::problems LABELS sanitize)
doggy_add_test(test_tloc SOURCES unit/test_tloc.cpp LIBS doggy::solvers)
doggy_add_test(test_policy_guard SOURCES unit/test_policy_guard.cpp LIBS doggy::solvers)
doggy_add_test(test_firmware_model SOURCES unit/test_firmware_model.cpp LIBS doggy::solvers doggy::plant)
# The joint-range guard in the loop: the firmware core with the plant, diverging policies.
doggy_add_test(test_firmware_joint_range SOURCES unit/test_firmware_joint_range.cpp LIBS doggy::firmware_link doggy::plant)
doggy_add_test(test_firmware_estimator SOURCES unit/test_firmware_estimator.cpp LIBS doggy::solvers)
doggy_add_test(test_tvlqr SOURCES unit/test_tvlqr.cpp LIBS doggy::solvers)
doggy_add_test(test_nlopt SOURCES unit/test_nlopt.cpp LIBS doggy::solvers)
doggy_add_test(test_ipopt SOURCES unit/test_ipopt.cpp LIBS doggy::solvers)
doggy_add_test(test_pwm_profile SOURCES unit/test_pwm_profile.cpp LIBS doggy::experiments LABELS sanitize)
doggy_add_test(test_cli SOURCES unit/test_cli.cpp LIBS doggy::experiments yaml-cpp LABELS sanitize)
doggy_add_test(test_closed_loop SOURCES unit/test_closed_loop.cpp LIBS doggy::closed_loop)
doggy_add_test(test_delay_compensation SOURCES unit/test_delay_compensation.cpp LIBS doggy::closed_loop)
doggy_add_test(test_evaluation_pool SOURCES unit/test_evaluation_pool.cpp LIBS doggy::closed_loop LABELS sanitize)
doggy_add_test(test_bat_command SOURCES unit/test_bat_command.cpp LIBS doggy::experiments yaml-cpp)
doggy_add_test(test_bench_command SOURCES unit/test_bench_command.cpp LIBS doggy::experiments yaml-cpp)
doggy_add_test(test_bench_scaling SOURCES unit/test_bench_scaling.cpp LIBS doggy::experiments)
doggy_add_test(test_reproduce SOURCES unit/test_reproduce.cpp LIBS doggy::experiments)
# Deploy plays a policy against a firmware on its own 4 ms clock (a thread, a pseudo-terminal).
doggy_add_test(test_export_deploy SOURCES unit/test_export_deploy.cpp LIBS doggy::experiments util SERIAL)
doggy_add_test(test_calibrate_command SOURCES unit/test_calibrate_command.cpp LIBS doggy::experiments)
# The 60 s hidden-truth runs of issue 15 through the command line (about a minute): label slow.
doggy_add_test(test_calibrate_command_slow SOURCES unit/test_calibrate_command.cpp LIBS doggy::experiments LABELS slow)
target_compile_definitions(test_calibrate_command_slow PRIVATE DOGGY_CALIBRATION_SLOW_TESTS=1)
doggy_add_test(test_calibration_log SOURCES unit/test_calibration_log.cpp LIBS doggy::experiments LABELS sanitize)
doggy_add_test(test_sweep_store SOURCES unit/test_sweep_store.cpp LIBS doggy::experiments LABELS sanitize)
doggy_add_test(test_sweep_config SOURCES unit/test_sweep_config.cpp LIBS doggy::experiments LABELS sanitize)
doggy_add_test(test_sweep_command SOURCES unit/test_sweep_command.cpp LIBS doggy::experiments)
# A command's outputs as one set: failed, refused and interrupted runs (SIGTERM/SIGINT to a forked
# child), the manifest, an unwritable --out.
doggy_add_test(test_output_sets SOURCES unit/test_output_sets.cpp LIBS doggy::experiments)

# Processor in the loop: the m4 preset's firmware images in QEMU (label m4). The QEMU tests skip
# when qemu-system-arm or the images are missing, and fail instead with DOGGY_REQUIRE_M4=1
# (scripts/test.sh, which builds the m4 preset first).
doggy_add_test(test_qemu_link SOURCES unit/test_qemu_link.cpp LIBS doggy::experiments LABELS m4)
target_include_directories(test_qemu_link PRIVATE ${DOGGY_SOURCE_DIR}/firmware/app)
doggy_add_test(test_pil SOURCES unit/test_pil.cpp LIBS doggy::experiments LABELS m4)
target_compile_definitions(test_qemu_link PRIVATE DOGGY_M4_ELF_DIR="${DOGGY_M4_BUILD_DIR}/firmware")
# The Cortex-M4 benchmark image in QEMU: instructions per part of the 250 Hz step (label m4).
doggy_add_test(test_m4_bench SOURCES unit/test_m4_bench.cpp LIBS doggy::experiments LABELS m4)
target_include_directories(test_m4_bench PRIVATE ${DOGGY_SOURCE_DIR}/firmware/app)
# The images' static checks: no heap, bounded stack frames and depth (scripts/check-firmware-elf.sh; it
# exits 77, a skip, when the m4 build is missing, unless DOGGY_REQUIRE_M4=1).
add_test(NAME firmware_elf_checks COMMAND bash ${DOGGY_SOURCE_DIR}/scripts/check-firmware-elf.sh ${DOGGY_M4_BUILD_DIR})
set_tests_properties(firmware_elf_checks PROPERTIES LABELS m4 SKIP_RETURN_CODE 77)

# The documentation against the tree: README's layout table and docs/architecture.md name every
# folder, every relative link resolves, no file cites notes outside the repository, and
# docs/command-line.md holds what `doggy --help` prints.
add_test(NAME docs_match_tree
  COMMAND /usr/bin/python3 ${DOGGY_SOURCE_DIR}/scripts/check-docs.py --doggy $<TARGET_FILE:doggy> ${DOGGY_SOURCE_DIR})

# The figures README.md and docs/ quote against the commands that produce them (docs/figures.md,
# docs/figures.toml): the commands that take seconds in the default run, the rest (minutes: the
# default bench, the calibration, 100 random-goal seeds, 100 random bench tasks, the conformance
# suite) under label slow. Some figures come from test programs' printed figures ({build}/tests).
add_test(NAME figures_fast
  COMMAND /usr/bin/python3 ${DOGGY_SOURCE_DIR}/scripts/check-figures.py --doggy $<TARGET_FILE:doggy>
          --build ${CMAKE_BINARY_DIR} --speed fast ${DOGGY_SOURCE_DIR})
set_tests_properties(figures_fast PROPERTIES TIMEOUT 600)
add_test(NAME figures_slow
  COMMAND /usr/bin/python3 ${DOGGY_SOURCE_DIR}/scripts/check-figures.py --doggy $<TARGET_FILE:doggy>
          --build ${CMAKE_BINARY_DIR} --speed slow ${DOGGY_SOURCE_DIR})
set_tests_properties(figures_slow PROPERTIES LABELS slow TIMEOUT 5400)

# Every registered solver through the solver interface (issue 4's conformance suite).
doggy_add_test(test_solver_conformance SOURCES conformance/test_solver_conformance.cpp LIBS doggy::solvers)
# The table of registered solvers: names, factories, help text, the docs' table, one more row.
doggy_add_test(test_solver_registry SOURCES conformance/test_solver_registry.cpp LIBS doggy::solvers)

if(DOGGY_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
# doggy tune: the tune file and the objective (parsing: label sanitize), the tiny tuning end to
# end (not under the sanitizers: its closed-loop runs take minutes there and parse nothing new).
doggy_add_test(test_tune_config SOURCES unit/test_tune_config.cpp LIBS doggy::campaigns LABELS sanitize)
doggy_add_test(test_tune_command SOURCES unit/test_tune_command.cpp LIBS doggy::experiments)
# The ball (robot/ball): its file, the flight with drag and its Jacobian, the contact sphere and
# the throws.
doggy_add_test(test_ball_parameters SOURCES unit/test_ball_parameters.cpp LIBS doggy::ball LABELS sanitize)
doggy_add_test(test_ball_flight SOURCES unit/test_ball_flight.cpp LIBS doggy::ball)
doggy_add_test(test_throws SOURCES unit/test_throws.cpp LIBS doggy::ball)
doggy_add_test(test_sphere_contact SOURCES unit/test_sphere_contact.cpp LIBS doggy::ball)
# From throws to batting tasks (problems/ball_task): the impact model and the hitting planner.
doggy_add_test(test_impact SOURCES unit/test_impact.cpp LIBS doggy::ball_task)
doggy_add_test(test_ball_task SOURCES unit/test_ball_task.cpp LIBS doggy::ball_task)
doggy_add_test(test_throw_task_command SOURCES unit/test_throw_task_command.cpp LIBS doggy::experiments LABELS sanitize)
# The camera rig (robot/perception): poses through the bearing chain, projection, triangulation,
# epipolar distance (against finite differences, OpenCV and Monte Carlo); the chessboard renderer
# and the stereo calibration recovering a known rig.
doggy_add_test(test_camera_geometry SOURCES unit/test_camera_geometry.cpp LIBS doggy::perception opencv_calib3d)
# The synthetic throw scenes and the ball detector: the ball's image against the camera model, motion
# blur, determinism, detection on plain and clutter scenes, the triangulation at 3 m.
doggy_add_test(test_ball_detection SOURCES unit/test_ball_detection.cpp LIBS doggy::perception)
# The detector while the yaw pans the rig: the background warp against projected points and K R K⁻¹,
# the parallax, the renderer's camera-motion blur, newly exposed pixels, the detection rate in a pan.
# The detector on a panning camera: the warp, the renderer's blur and the newly exposed pixels in
# the default suite; the two pans over rendered throws (about 3.5 min) built with
# DOGGY_MOVING_CAMERA_SLOW_TESTS (label slow).
doggy_add_test(test_moving_camera SOURCES unit/test_moving_camera.cpp LIBS doggy::perception opencv_imgproc)
doggy_add_test(test_moving_camera_slow SOURCES unit/test_moving_camera.cpp LIBS doggy::perception opencv_imgproc
               LABELS slow)
target_compile_definitions(test_moving_camera_slow PRIVATE DOGGY_MOVING_CAMERA_SLOW_TESTS=1)
# doggy throw through the command line: its files, its scores against them, the video pair, bad input.
doggy_add_test(test_throw_command SOURCES unit/test_throw_command.cpp LIBS doggy::experiments opencv_imgcodecs opencv_videoio)
doggy_add_test(test_stereo_calibration SOURCES unit/test_stereo_calibration.cpp LIBS doggy::perception)
# The ball tracker: the EKF's consistency, c_d, confirmation and deletion, clutter rejection.
doggy_add_test(test_tracker SOURCES unit/test_tracker.cpp LIBS doggy::perception)
# The task from the tracker: none from an unconfirmed track, the prediction error on clean throws.
doggy_add_test(test_tracked_task SOURCES unit/test_tracked_task.cpp LIBS doggy::ball_task)
# The ball game: known outcomes of whole throws, one of them in rendered images (about 20 s); the
# hit rates of the images and of the candidate model on the same 30 throws (about 10 min on two
# cores) built with DOGGY_BALL_GAME_SLOW_TESTS (label slow).
doggy_add_test(test_ball_game SOURCES unit/test_ball_game.cpp LIBS doggy::ball_game)
doggy_add_test(test_ball_game_slow SOURCES unit/test_ball_game.cpp LIBS doggy::ball_game LABELS slow)
target_compile_definitions(test_ball_game_slow PRIVATE DOGGY_BALL_GAME_SLOW_TESTS=1)
doggy_add_test(test_play_command SOURCES unit/test_play_command.cpp LIBS doggy::experiments)
# doggy listen and doggy react (experiments/sound_reaction).
doggy_add_test(test_sound_commands SOURCES unit/test_sound_commands.cpp LIBS doggy::experiments)
# doggy play --video: one frame per camera period of every throw, in throw order; bad names refused.
doggy_add_test(test_game_video SOURCES unit/test_game_video.cpp LIBS doggy::experiments opencv_videoio)
doggy_add_test(test_track_command SOURCES unit/test_track_command.cpp LIBS doggy::experiments opencv_imgcodecs opencv_videoio)
# doggy render-boards and doggy calibrate-cameras through the command line: recovery of a rendered
# rig, and every bad input refused with one line. Not under the sanitizers: each test process
# renders 20 images first (4 s here, minutes there); the parsing it adds is the parameter file's
# (test_parameters) and file names.
doggy_add_test(test_camera_commands SOURCES unit/test_camera_commands.cpp LIBS doggy::experiments opencv_imgcodecs)
# Sound localisation (robot/sound): eq. (6.1), GCC-PHAT, the frequency-learning filter, onsets,
# front/back by turning; the room, the scenes, WAV files and the statistics over synthetic claps
# (the 300-scene run built with DOGGY_SOUND_SLOW_TESTS, label slow).
doggy_add_test(test_sound_localisation SOURCES unit/test_sound_localisation.cpp LIBS doggy::sound LABELS sanitize)
doggy_add_test(test_sound_scene SOURCES unit/test_sound_scene.cpp LIBS doggy::sound LABELS sanitize)
doggy_add_test(test_sound_scene_slow SOURCES unit/test_sound_scene.cpp LIBS doggy::sound LABELS slow)
target_compile_definitions(test_sound_scene_slow PRIVATE DOGGY_SOUND_SLOW_TESTS=1)
