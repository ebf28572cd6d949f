find_package(benchmark REQUIRED)
add_executable(numfrac_bench_micro micro/bench_kernels.cpp)
target_link_libraries(numfrac_bench_micro PRIVATE numfrac_run benchmark::benchmark)
if(NUMFRAC_TESTS)
  # Smoke test only: the benchmarks run once, briefly; timing is never asserted.
  add_test(NAME bench_micro_smoke COMMAND numfrac_bench_micro --benchmark_min_time=0.01)
endif()
