# doggy_experiments: the subcommands of the `doggy` program and the pieces they share (output
# folder, CSV, summary.json, gnuplot plots, pwm inputs). Everything but main.cpp, so tests can
# run the command line in-process.
add_library(doggy_experiments
  src/bat_command.cpp
  src/bat_outputs.cpp
  src/bench_command.cpp
  src/bench_run.cpp
  src/calibrate_command.cpp
  src/calibration_log_csv.cpp
  src/cli.cpp
  src/closed_loop.cpp
  src/command_support.cpp
  src/common_options.cpp
  src/csv_writer.cpp
  src/deploy_command.cpp
  src/excitation.cpp
  src/export_command.cpp
  src/firmware_session.cpp
  src/json_summary.cpp
  src/logging.cpp
  src/output_directory.cpp
  src/plant_variant.cpp
  src/plot.cpp
  src/policy_frames.cpp
  src/pwm_input.cpp
  src/pwm_profile.cpp
  src/qemu_link.cpp
  src/reproduce_command.cpp
  src/serial_port.cpp
  src/simulate_command.cpp
  src/sweep_command.cpp
  src/sweep_config.cpp
  src/sweep_report.cpp
  src/sweep_store.cpp
  src/task_options.cpp
  src/tasks_command.cpp
  src/tune_command.cpp
  src/tune_config.cpp
  src/version.cpp
  src/yaml_text.cpp)
add_library(doggy::experiments ALIAS doggy_experiments)
target_include_directories(doggy_experiments PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(doggy_experiments
  PUBLIC doggy::solvers doggy::robot doggy::plant doggy::calibration CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog
         fmt::fmt Eigen3::Eigen
  PRIVATE SQLite::SQLite3 NLopt::nlopt doggy::warnings)
target_compile_definitions(doggy_experiments PRIVATE DOGGY_VERSION="${PROJECT_VERSION}"
  # The built-in task set of `doggy bench` (written by `doggy tasks generate --n 10 --seed 1`).
  DOGGY_DEFAULT_TASK_SET_FILE="${CMAKE_CURRENT_SOURCE_DIR}/tasks/default.csv")
# Where QemuLink finds the Cortex-M4 images (processor in the loop); DOGGY_M4_ELF_DIR in the
# environment overrides it at run time.
set_property(SOURCE src/qemu_link.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  DOGGY_M4_ELF_DIR="${DOGGY_M4_BUILD_DIR}/firmware")

# The program itself, built into <build>/bin/doggy.
add_executable(doggy src/main.cpp)
target_link_libraries(doggy PRIVATE doggy::experiments doggy::warnings)
set_target_properties(doggy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
