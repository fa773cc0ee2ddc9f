# The firmware is the lowest layer: it depends on nothing in the repository. Its motor/driver
# model is header-only so the robot model (double) and the firmware (float) share one source.
add_library(doggy_fw_motor INTERFACE)
add_library(doggy::fw_motor ALIAS doggy_fw_motor)
target_include_directories(doggy_fw_motor INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/core/include)
target_compile_features(doggy_fw_motor INTERFACE cxx_std_17)
