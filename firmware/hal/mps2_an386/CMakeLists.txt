# The Cortex-M4 board (ARM MPS2 with the AN386 image, as QEMU's mps2-an386 models it) and the
# firmware images built for it. Only in the cross build (preset m4, cmake/arm-none-eabi.cmake).
#
#   doggy_fw_mps2_an386   the firmware for processor in the loop (app/main.cpp)
#   doggy_fw_link_echo    the link self-test: echoes frames and times the codec (app/link_echo.cpp)
#   doggy_fw_hardcoded    only with -DDOGGY_POLICY_HEADER_DIR=DIR (the files of `doggy export
#                         --format header --out DIR`): app/main.cpp with that robot model and
#                         policy compiled in, the thesis' hard-coded gains (§5.5.4)
#   doggy_fw_free_running the firmware on its own sample clock (TIMER1), as on the robot: what
#                         `doggy deploy` talks to (app/free_running.cpp)
#   doggy_fw_bench        the benchmark: instructions per part of the 250 Hz step (app/bench.cpp,
#                         run by tests/unit/test_m4_bench.cpp)
#
# Both land in <build>/firmware/<name>.elf, where the host's QemuLink looks for them
# (DOGGY_M4_BUILD_DIR in the top-level CMakeLists.txt).
enable_language(ASM)

# The reset handler and the vector table, linked as objects (not from an archive, which would
# drop them: nothing references them but the hardware). Assembly: no C++ warning flags.
add_library(doggy_fw_mps2_an386_startup OBJECT startup.S)

# The drivers: UART0, the instruction timer, the boot id.
add_library(doggy_fw_mps2_an386_board STATIC board.cpp)
target_include_directories(doggy_fw_mps2_an386_board PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(doggy_fw_mps2_an386_board PRIVATE doggy::warnings)

set(DOGGY_MPS2_AN386_LINKER_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/mps2_an386.ld)
set(DOGGY_FIRMWARE_APP_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../../app)

# doggy_add_mps2_an386_image(NAME SOURCES ...): an ELF for the board, with a link map beside it
# and its section sizes printed after every link.
function(doggy_add_mps2_an386_image name)
  add_executable(${name} ${ARGN} $<TARGET_OBJECTS:doggy_fw_mps2_an386_startup>)
  target_include_directories(${name} PRIVATE ${DOGGY_FIRMWARE_APP_DIR})
  target_link_libraries(${name} PRIVATE doggy_fw_mps2_an386_board doggy::fw_core doggy::warnings)
  target_link_options(${name} PRIVATE
    -T${DOGGY_MPS2_AN386_LINKER_SCRIPT}
    -Wl,-Map=${CMAKE_BINARY_DIR}/firmware/${name}.map
    -Wl,--print-memory-usage)
  set_target_properties(${name} PROPERTIES
    SUFFIX .elf
    RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/firmware
    LINK_DEPENDS ${DOGGY_MPS2_AN386_LINKER_SCRIPT})
  add_custom_command(TARGET ${name} POST_BUILD COMMAND ${CMAKE_SIZE} $<TARGET_FILE:${name}> VERBATIM)
endfunction()

doggy_add_mps2_an386_image(doggy_fw_link_echo ${DOGGY_FIRMWARE_APP_DIR}/link_echo.cpp)
doggy_add_mps2_an386_image(doggy_fw_mps2_an386 ${DOGGY_FIRMWARE_APP_DIR}/main.cpp)
doggy_add_mps2_an386_image(doggy_fw_bench ${DOGGY_FIRMWARE_APP_DIR}/bench.cpp)
# QEMU's CMSDK UART model moves ~15 kB/s, a seventh of what the gains need at 250 Hz: under QEMU the
# free-running image's clock runs this many times slower (app/free_running.cpp); 1 on a real board.
set(DOGGY_SAMPLE_CLOCK_SLOWDOWN 20 CACHE STRING "doggy_fw_free_running: sample period = 4 ms times this")
doggy_add_mps2_an386_image(doggy_fw_free_running ${DOGGY_FIRMWARE_APP_DIR}/free_running.cpp)
target_compile_definitions(doggy_fw_free_running PRIVATE DOGGY_SAMPLE_CLOCK_SLOWDOWN=${DOGGY_SAMPLE_CLOCK_SLOWDOWN})

set(DOGGY_POLICY_HEADER_DIR "" CACHE PATH
    "A folder of doggy_config.h and doggy_gains.h from 'doggy export --format header': builds doggy_fw_hardcoded")
if(DOGGY_POLICY_HEADER_DIR)
  foreach(header doggy_config.h doggy_gains.h)
    if(NOT EXISTS "${DOGGY_POLICY_HEADER_DIR}/${header}")
      message(FATAL_ERROR "DOGGY_POLICY_HEADER_DIR=${DOGGY_POLICY_HEADER_DIR} has no ${header}: "
                          "write it with 'doggy export --format header --out ${DOGGY_POLICY_HEADER_DIR}'")
    endif()
  endforeach()
  doggy_add_mps2_an386_image(doggy_fw_hardcoded ${DOGGY_FIRMWARE_APP_DIR}/main.cpp)
  target_include_directories(doggy_fw_hardcoded PRIVATE ${DOGGY_POLICY_HEADER_DIR})
  target_compile_definitions(doggy_fw_hardcoded PRIVATE DOGGY_COMPILED_IN_POLICY)
endif()
