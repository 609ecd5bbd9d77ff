# ctest driver of one fuzz target (tests/fuzz/CMakeLists.txt):
#   cmake -DFUZZER=<exe> -DSEEDS=<seed dir> -DWORK=<work dir> -DSECONDS=<s> -DMAX_LEN=<n> -P run_fuzzer.cmake
# Copies the seed corpus to WORK/corpus (the source tree is never written), fuzzes for
# SECONDS seconds with one worker, writes any finding to WORK/ and fails on it. The seed is
# fixed (-seed=1) so that a CI run explores the same mutation sequence every time and a
# failure reproduces; scripts/fuzz explores with random seeds.
foreach(v FUZZER SEEDS WORK SECONDS MAX_LEN)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "run_fuzzer.cmake: ${v} not set")
  endif()
endforeach()
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK}/corpus)
file(GLOB seeds ${SEEDS}/*)
if(seeds)
  file(COPY ${seeds} DESTINATION ${WORK}/corpus)
endif()
execute_process(
  COMMAND ${FUZZER} -seed=1 -max_total_time=${SECONDS} -max_len=${MAX_LEN} -timeout=30
          -print_final_stats=1 -artifact_prefix=${WORK}/ ${WORK}/corpus
  RESULT_VARIABLE rc
  OUTPUT_VARIABLE out
  ERROR_VARIABLE out)
string(REGEX MATCH "stat::number_of_executed_units: *[0-9]+" execs "${out}")
file(GLOB findings ${WORK}/crash-* ${WORK}/leak-* ${WORK}/timeout-* ${WORK}/oom-*)
if(NOT rc EQUAL 0 OR findings)
  message("${out}")
  message(FATAL_ERROR "fuzzer ${FUZZER} failed (exit ${rc}); findings: ${findings}")
endif()
message(STATUS "${execs}")
