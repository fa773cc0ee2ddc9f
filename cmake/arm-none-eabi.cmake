# Cross toolchain for the firmware on a Cortex-M4 with FPU (the QEMU board mps2-an386 and the
# robot's microcontroller): Debian's gcc-arm-none-eabi with newlib (libnewlib-arm-none-eabi,
# libstdc++-arm-none-eabi-newlib). Used by the `m4` preset (CMakePresets.json).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

find_program(DOGGY_ARM_GXX arm-none-eabi-g++)
if(NOT DOGGY_ARM_GXX)
  message(FATAL_ERROR
    "doggy: arm-none-eabi-g++ was not found. Install the Debian packages 'gcc-arm-none-eabi', "
    "'libnewlib-arm-none-eabi' and 'libstdc++-arm-none-eabi-newlib' (scripts/install-deps.sh).")
endif()
get_filename_component(DOGGY_ARM_BIN "${DOGGY_ARM_GXX}" DIRECTORY)
set(CMAKE_C_COMPILER "${DOGGY_ARM_BIN}/arm-none-eabi-gcc")
set(CMAKE_CXX_COMPILER "${DOGGY_ARM_GXX}")
set(CMAKE_ASM_COMPILER "${DOGGY_ARM_BIN}/arm-none-eabi-gcc")
set(CMAKE_OBJCOPY "${DOGGY_ARM_BIN}/arm-none-eabi-objcopy" CACHE FILEPATH "objcopy of the cross toolchain")
set(CMAKE_SIZE "${DOGGY_ARM_BIN}/arm-none-eabi-size" CACHE FILEPATH "size of the cross toolchain")
set(CMAKE_NM "${DOGGY_ARM_BIN}/arm-none-eabi-nm" CACHE FILEPATH "nm of the cross toolchain")

# There is no operating system to run a test executable on: CMake's compiler checks build a
# static library instead of linking a program (which would need our startup code).
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# Cortex-M4F: Thumb-2, single-precision FPU (FPv4-SP, 16 double registers) with the hard-float
# calling convention — the firmware is float32 throughout; a double would be done in software,
# which -Wdouble-promotion in doggy::warnings catches.
set(DOGGY_M4_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16")
# Every function and object in its own section so --gc-sections drops what is not referenced;
# -fstack-usage writes each function's frame size (.su) and -fcallgraph-info=su the call graph
# with them (.ci) beside each object: scripts/check-firmware-elf.sh bounds the frames and the
# deepest call chain.
# No exceptions or RTTI (nothing could catch them; they would pull in the unwinder and its
# heap use); function-local statics need no thread-safe guards on a single-threaded board.
set(DOGGY_M4_CODE_FLAGS "-ffunction-sections -fdata-sections -fstack-usage -fcallgraph-info=su")
set(CMAKE_C_FLAGS_INIT "${DOGGY_M4_CPU_FLAGS} ${DOGGY_M4_CODE_FLAGS}")
set(CMAKE_CXX_FLAGS_INIT
    "${DOGGY_M4_CPU_FLAGS} ${DOGGY_M4_CODE_FLAGS} -fno-exceptions -fno-rtti -fno-threadsafe-statics")
set(CMAKE_ASM_FLAGS_INIT "${DOGGY_M4_CPU_FLAGS}")
# newlib-nano (the small libc: memcpy, memset, libm), our own startup code instead of crt0, and
# no syscall stubs (nosys): nothing in the firmware may need an operating system, so a stray
# printf or malloc fails to link (undefined _sbrk/_write) instead of linking a silent stub.
set(CMAKE_EXE_LINKER_FLAGS_INIT "--specs=nano.specs -nostartfiles -Wl,--gc-sections")

# Look for libraries and headers only in the cross environment, programs on the host.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
