# experiments/: the back half of the data flow, one folder (and one library) per stage:
#
#   inputs ─┐
#           ├─> closed_loop (solver → policy → firmware → plant) ──> outputs ──> campaigns
#   firmware_link ─┘                                                   │              │
#                                                                     ├─> ball_tracking, ball_game
#                                              command_line (the `doggy` program) <─┘
#
# Each library's include path holds its own folder only, and it links just the stages it uses,
# so an include that points back up the flow (closed_loop including a command's header, say)
# does not compile. docs/architecture.md describes each folder's job.

# doggy_add_stage(NAME SOURCES ... [PUBLIC libs...] [PRIVATE libs...]): one stage's library,
# doggy::NAME, with experiments/NAME as its public include folder.
function(doggy_add_stage name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(doggy_${name} ${ARG_SOURCES})
  add_library(doggy::${name} ALIAS doggy_${name})
  target_include_directories(doggy_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/${name})
  target_link_libraries(doggy_${name} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE} doggy::warnings)
endfunction()

# What drives a run besides the task: pwm profiles, excitation signals, calibration logs.
doggy_add_stage(inputs
  SOURCES inputs/pwm_profile.cpp inputs/excitation.cpp inputs/calibration_log_csv.cpp inputs/recorded_images.cpp
  PUBLIC doggy::robot doggy::calibration Eigen3::Eigen opencv_core
  PRIVATE fmt::fmt opencv_imgcodecs opencv_imgproc opencv_videoio)

# The PC's end of the firmware link: the firmware in-process (SIL), in QEMU (PIL), on a serial
# device, and the policy file it plays.
doggy_add_stage(firmware_link
  SOURCES firmware_link/firmware_session.cpp firmware_link/qemu_link.cpp firmware_link/serial_port.cpp
          firmware_link/policy_frames.cpp
  PUBLIC doggy::solvers doggy::robot doggy::fw_core
  PRIVATE fmt::fmt)
# Where QemuLink finds the Cortex-M4 images (processor in the loop); DOGGY_M4_ELF_DIR in the
# environment overrides it at run time.
set_property(SOURCE firmware_link/qemu_link.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  DOGGY_M4_ELF_DIR="${DOGGY_M4_BUILD_DIR}/firmware")

# Solver, firmware and plant at 250 Hz (thesis Pseudo Code 1), the plant variants, the one
# benchmark evaluation bench, sweep and tune share, and the pool that runs evaluations.
doggy_add_stage(closed_loop
  SOURCES closed_loop/closed_loop.cpp closed_loop/delay_prediction.cpp closed_loop/plant_variant.cpp closed_loop/bench_run.cpp
          closed_loop/evaluation_pool.cpp
  PUBLIC doggy::firmware_link doggy::solvers doggy::problems doggy::robot doggy::plant nlohmann_json::nlohmann_json
         Eigen3::Eigen
  PRIVATE fmt::fmt)
# The built-in task set of `doggy bench` (written by `doggy tasks generate --n 10 --seed 1`).
set_property(SOURCE closed_loop/bench_run.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  DOGGY_DEFAULT_TASK_SET_FILE="${CMAKE_CURRENT_SOURCE_DIR}/tasks/default.csv")

# What a run leaves: the output folder (whole sets, atomic replace), the cleanup on SIGINT/SIGTERM,
# CSV, summary.json, gnuplot plots, config.yaml text, the version stamp, a closed-loop trajectory's
# files.
doggy_add_stage(outputs
  SOURCES outputs/output_directory.cpp outputs/interrupt_cleanup.cpp outputs/csv_writer.cpp outputs/json_summary.cpp
          outputs/plot.cpp outputs/yaml_text.cpp outputs/version.cpp outputs/plant_state_columns.cpp outputs/bat_outputs.cpp
  PUBLIC doggy::closed_loop nlohmann_json::nlohmann_json Eigen3::Eigen
  PRIVATE fmt::fmt)
target_compile_definitions(doggy_outputs PRIVATE DOGGY_VERSION="${PROJECT_VERSION}")

# Many runs: the sweep config and its designs (a bench task or a game of throws per evaluation),
# the results store (SQLite stays in here), the tuning's file and objective.
doggy_add_stage(campaigns
  SOURCES campaigns/sweep_config.cpp campaigns/sweep_store.cpp campaigns/tune_config.cpp
  PUBLIC doggy::closed_loop doggy::outputs
  PRIVATE doggy::ball SQLite::SQLite3 fmt::fmt)

# Perception end to end: throws or a stereo recording through detection, tracking and the task
# issuer, scored against the truth when there is one; the per-frame tables and the overlay video.
doggy_add_stage(ball_tracking
  SOURCES ball_tracking/tracking_tables.cpp ball_tracking/throw_tracking.cpp ball_tracking/recording_tracking.cpp
          ball_tracking/overlay_video.cpp
  PUBLIC doggy::outputs doggy::inputs doggy::ball_task doggy::perception opencv_core opencv_videoio
  PRIVATE fmt::fmt opencv_imgproc)

# The ball game in closed loop: throws seen by the moving cameras (the candidate model or rendered
# images through the detector), tracked, planned into tasks every camera frame, hit by the MPC on
# the plant, contact and rebound; throws.csv and the plots; the game's video (the overlay painter
# and writer of ball_tracking).
doggy_add_stage(ball_game
  SOURCES ball_game/game_throw.cpp ball_game/game_perception.cpp ball_game/game_outputs.cpp ball_game/game_run.cpp
          ball_game/open_campus.cpp ball_game/game_video.cpp
  PUBLIC doggy::closed_loop doggy::outputs doggy::ball_task doggy::perception doggy::ball_tracking
  PRIVATE fmt::fmt opencv_imgcodecs opencv_imgproc)

# The sound reaction of thesis §6.2: listening to a stream in audio blocks, the synthetic scenes
# statistics, and the robot turning toward a clap (its yaw goal through closed_loop's MPC), front
# or back decided by turning and listening again.
doggy_add_stage(sound_reaction
  SOURCES sound_reaction/sound_listening.cpp sound_reaction/sound_reaction.cpp
  PUBLIC doggy::closed_loop doggy::outputs doggy::sound
  PRIVATE fmt::fmt)

# The `doggy` command line: options, one file per subcommand, logging. Everything but main.cpp,
# so tests can run the command line in-process.
doggy_add_stage(command_line
  SOURCES command_line/cli.cpp command_line/command_support.cpp command_line/common_options.cpp
          command_line/task_options.cpp command_line/pwm_input.cpp command_line/logging.cpp
          command_line/bat_command.cpp command_line/bench_command.cpp command_line/bench_scaling.cpp
          command_line/calibrate_command.cpp
          command_line/deploy_command.cpp command_line/export_command.cpp command_line/reproduce_command.cpp
          command_line/simulate_command.cpp command_line/sweep_command.cpp command_line/sweep_report_command.cpp
          command_line/tasks_command.cpp command_line/throw_task_command.cpp command_line/tune_command.cpp
          command_line/camera_calibration_options.cpp command_line/render_boards_command.cpp
          command_line/calibrate_cameras_command.cpp command_line/track_command.cpp command_line/throw_command.cpp
          command_line/play_command.cpp command_line/sound_options.cpp command_line/reproduce_open_campus.cpp command_line/reproduce_delay.cpp
          command_line/listen_command.cpp command_line/react_command.cpp
  PUBLIC doggy::campaigns doggy::outputs doggy::closed_loop doggy::firmware_link doggy::inputs doggy::ball_task
         doggy::ball_tracking doggy::ball_game doggy::sound_reaction
         CLI11::CLI11 spdlog::spdlog fmt::fmt
  PRIVATE NLopt::nlopt doggy::perception opencv_imgcodecs opencv_videoio)

# The whole back half, for the tests that run the command line.
add_library(doggy_experiments INTERFACE)
add_library(doggy::experiments ALIAS doggy_experiments)
target_link_libraries(doggy_experiments INTERFACE doggy::command_line)

# The program itself, built into <build>/bin/doggy.
add_executable(doggy command_line/main.cpp)
target_link_libraries(doggy PRIVATE doggy::command_line doggy::warnings)
set_target_properties(doggy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
