# libFuzzer harnesses (preset fuzz: clang, DOGGY_FIRMWARE_ONLY=ON, DOGGY_FUZZ=ON; run them with
# scripts/fuzz.sh). Only the firmware core is built: no host libraries, no GoogleTest.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DOGGY_FUZZ needs clang's libFuzzer: configure with `cmake --preset fuzz`")
endif()

# The code under test is instrumented as well as the harness: libFuzzer's coverage feedback and
# the sanitizers reach into the decoder itself.
set(doggy_fuzz_sanitizers -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
target_compile_options(doggy_fw_core PRIVATE -fsanitize=fuzzer-no-link ${doggy_fuzz_sanitizers})

add_executable(fuzz_link fuzz_link.cpp)
target_compile_options(fuzz_link PRIVATE -fsanitize=fuzzer ${doggy_fuzz_sanitizers})
target_link_options(fuzz_link PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_link PRIVATE doggy::fw_core doggy::warnings)

# Writes the seed corpus (valid frames and payloads of every type) for scripts/fuzz.sh.
add_executable(fuzz_link_seeds link_seeds.cpp)
target_include_directories(fuzz_link_seeds PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_options(fuzz_link_seeds PRIVATE ${doggy_fuzz_sanitizers})
target_link_options(fuzz_link_seeds PRIVATE -fsanitize=address,undefined)
target_link_libraries(fuzz_link_seeds PRIVATE doggy::fw_core doggy::warnings)
