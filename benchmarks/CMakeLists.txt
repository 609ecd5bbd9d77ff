# Google Benchmark binaries (Release, -O3, -march=native unless cross-compiling).
# Cross builds: the host's libbenchmark cannot be linked; install the target's
# (Debian multiarch libbenchmark-dev:arm64, see docs/deploy.md) or build without benchmarks.
if(CMAKE_CROSSCOMPILING)
  find_package(benchmark QUIET)
  if(NOT benchmark_FOUND)
    message(STATUS "rtoc: Google Benchmark for the target not found: benchmarks skipped")
    return()
  endif()
else()
  find_package(benchmark REQUIRED)
endif()

function(rtoc_add_benchmark name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE rtoc::rtoc benchmark::benchmark)
  rtoc_fast_target(${name})
  # Smoke run in the test suite: proves the binary works, measures nothing.
  if(RTOC_BUILD_TESTS)
    add_test(NAME bench_smoke.${name}
             COMMAND ${name} --benchmark_min_time=0.001 --benchmark_filter=.)
    set_tests_properties(bench_smoke.${name} PROPERTIES LABELS bench_smoke TIMEOUT 300)
  endif()
endfunction()

rtoc_add_benchmark(bench_models bench_models.cpp)
foreach(b bench_lqr bench_qp bench_dense_qp bench_ddp bench_nmpc bench_tube)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${b}.cpp)
    rtoc_add_benchmark(${b} ${b}.cpp)
  endif()
endforeach()

# The CHOLMOD backend next to the Riccati one in bench_qp, when rtoc::suitesparse exists.
if(TARGET bench_qp AND TARGET rtoc::suitesparse)
  target_link_libraries(bench_qp PRIVATE rtoc::suitesparse)
  target_compile_definitions(bench_qp PRIVATE RTOC_HAVE_SUITESPARSE)
endif()
