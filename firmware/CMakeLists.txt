# The firmware is the lowest layer: it depends on nothing in the repository. Its motor/driver
# model is header-only so the robot model (double) and the firmware (float) share one source.

# On the microcontroller the firmware is C++17 (the freestanding-friendly subset of
# docs/architecture.md); the top level's C++20 is for the host.
if(CMAKE_CROSSCOMPILING)
  set(CMAKE_CXX_STANDARD 17)
endif()
add_library(doggy_fw_motor INTERFACE)
add_library(doggy::fw_motor ALIAS doggy_fw_motor)
target_include_directories(doggy_fw_motor INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/core/include)
target_compile_features(doggy_fw_motor INTERFACE cxx_std_17)

# doggy_fw_core: the firmware core shared by the host (tests, software in the loop) and the
# Cortex-M4 target — no heap, no exceptions, no RTTI (the flags keep it honest on the host too).
add_library(doggy_fw_core STATIC core/src/link_frame.cpp core/src/link_messages.cpp
  core/src/gyro_model.cpp core/src/estimator.cpp core/src/gain_schedule.cpp core/src/joint_range_guard.cpp core/src/firmware.cpp)
add_library(doggy::fw_core ALIAS doggy_fw_core)
target_include_directories(doggy_fw_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core/include)
target_compile_features(doggy_fw_core PUBLIC cxx_std_17)
target_compile_options(doggy_fw_core PRIVATE -fno-exceptions -fno-rtti)
target_link_libraries(doggy_fw_core PUBLIC doggy::fw_motor PRIVATE doggy::warnings)
# On the Cortex-M4F the Kalman filter's rank-1 covariance update is hand-written assembly (VLDM/
# VSTM a row at a time: core/src/cortex_m4/kalman_rank1_update.S says why); the host compiles the
# same computation from estimator.cpp.
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR STREQUAL "arm")
  enable_language(ASM)
  target_sources(doggy_fw_core PRIVATE core/src/cortex_m4/kalman_rank1_update.S)
  target_compile_definitions(doggy_fw_core PRIVATE DOGGY_FW_CORTEX_M4_ASM=1)
endif()

# The Cortex-M4 board (QEMU mps2-an386): startup, UART, timer and the firmware images. Only in the
# cross build (preset m4); the host build has no board.
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR STREQUAL "arm")
  add_subdirectory(hal/mps2_an386)
endif()
