find_package(benchmark REQUIRED)
add_executable(numfrac_bench_micro micro/bench_kernels.cpp)
target_link_libraries(numfrac_bench_micro PRIVATE numfrac_run benchmark::benchmark)
target_sources(numfrac_bench_micro PRIVATE micro/bench_freezing.cpp)
if(NUMFRAC_TESTS)
  # Smoke test only: the benchmarks run once, briefly; timing is never asserted.
  add_test(NAME bench_micro_smoke COMMAND numfrac_bench_micro --benchmark_min_time=0.01)
endif()

# Speed against error over a ladder of resolutions and time steps (docs/validation.md).
add_executable(numfrac_accuracy accuracy/accuracy.cpp)
target_link_libraries(numfrac_accuracy PRIVATE numfrac_run)
if(NUMFRAC_TESTS)
  add_test(NAME bench_accuracy_smoke COMMAND numfrac_accuracy --quick --out ${CMAKE_CURRENT_BINARY_DIR}/accuracy-smoke)
  set_tests_properties(bench_accuracy_smoke PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1" TIMEOUT 300)
endif()
