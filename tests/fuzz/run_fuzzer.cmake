# ctest driver of one fuzz target (tests/fuzz/CMakeLists.txt):
#   cmake -DFUZZER=<exe> -DSEEDS=<seed dir> -DWORK=<work dir> -DSECONDS=<s> -DMAX_LEN=<n> -P run_fuzzer.cmake
# Copies the seed corpus to WORK/corpus (the source tree is never written), fuzzes for
# SECONDS seconds with one worker, writes any finding to WORK/ and fails on it. The seed is
# fixed (-seed=1), but libFuzzer's exploration still differs between runs and machines (two
# runs with seed 1 on one machine diverged after 300 and after 2,700 executions), so a
# finding is printed in hex (and again by scripts/test at the end of a failed preset):
# recreate it with xxd -r -p. scripts/fuzz explores with random seeds.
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
  # libFuzzer's progress lines (NEW, REDUCE, pulse, ...) are dropped so that the report
  # of the finding (the violated invariant, the sanitizer trace, the Base64 of the input)
  # survives a truncated CI log; each finding is also printed in hex, so it can be
  # recreated from the log alone (xxd -r -p).
  string(REGEX REPLACE "#[0-9]+\t[^\n]*\n" "" kept "${out}")
  message("${kept}")
  foreach(f IN LISTS findings)
    file(READ ${f} hex HEX)
    message("finding ${f} (hex): ${hex}")
  endforeach()
  message(FATAL_ERROR "fuzzer ${FUZZER} failed (exit ${rc}); findings: ${findings}")
endif()
message(STATUS "${execs}")
