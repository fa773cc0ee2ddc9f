# Google Benchmark programs: `build/release/bin/doggy_benchmarks` (figures in docs/benchmarks.md).
add_executable(doggy_benchmarks bench_model.cpp bench_tloc.cpp bench_nlopt.cpp bench_ipopt.cpp bench_perception.cpp)
target_link_libraries(doggy_benchmarks PRIVATE doggy::plant doggy::solvers doggy::perception benchmark::benchmark benchmark::benchmark_main doggy::warnings)
# The test fixtures (tests/support) are shared with the benchmarks.
target_include_directories(doggy_benchmarks PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
set_target_properties(doggy_benchmarks PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
