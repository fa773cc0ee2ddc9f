# Google Benchmark programs: `build/release/bin/doggy_benchmarks` (figures in the README).
add_executable(doggy_benchmarks bench_model.cpp bench_tloc.cpp bench_nlopt.cpp bench_ipopt.cpp)
target_link_libraries(doggy_benchmarks PRIVATE doggy::plant doggy::solvers benchmark::benchmark benchmark::benchmark_main doggy::warnings)
set_target_properties(doggy_benchmarks PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
