# libFuzzer targets with invariant checks (docs/robustness.md). Added by tests/CMakeLists.txt
# when RTOC_BUILD_FUZZERS is ON and the compiler is clang; the asan preset turns it on.
#
# For each target <name>:
#   - the executable <name>, built with -fsanitize=fuzzer,address,undefined (added to
#     whatever CMAKE_CXX_FLAGS hold, e.g. the asan preset's -O1 -fsanitize=address,undefined);
#   - ctest fuzz.<name> (label fuzz): RTOC_FUZZ_SECONDS seconds of fuzzing on a copy of
#     corpus/<name> in the build tree; fails on any finding (crash, sanitizer report,
#     violated invariant, leak, timeout);
#   - ctest fuzz.<name>.regressions (label fuzz), when regressions/<name>/ holds files:
#     every file run once.
set(RTOC_FUZZ_SECONDS 30 CACHE STRING "Seconds each ctest fuzz.<name> test fuzzes its target")

# name, -max_len
set(RTOC_FUZZ_TARGETS
  fuzz_dare 512
  fuzz_riccati_ipm 4096
  fuzz_dense_qp 2048
  fuzz_cbf_filter 1024
  fuzz_ilqr 1024
  fuzz_rti 1024)

set(rtoc_fuzz_flags -fsanitize=fuzzer,address,undefined)
# No coverage instrumentation inside Eigen (coverage_ignorelist.txt says why). The compiler
# reads the list from a copy whose name carries its hash: a compiler cache hashes the
# option's text, not the file, and would otherwise hand back objects built with an older list.
set(rtoc_fuzz_ignorelist ${CMAKE_CURRENT_SOURCE_DIR}/coverage_ignorelist.txt)
file(MD5 ${rtoc_fuzz_ignorelist} rtoc_fuzz_ignorelist_md5)
set(rtoc_fuzz_ignorelist_copy ${CMAKE_CURRENT_BINARY_DIR}/coverage_ignorelist-${rtoc_fuzz_ignorelist_md5}.txt)
configure_file(${rtoc_fuzz_ignorelist} ${rtoc_fuzz_ignorelist_copy} COPYONLY)
set(rtoc_fuzz_compile_flags ${rtoc_fuzz_flags} -fsanitize-coverage-ignorelist=${rtoc_fuzz_ignorelist_copy})
list(LENGTH RTOC_FUZZ_TARGETS rtoc_fuzz_len)
math(EXPR rtoc_fuzz_last "${rtoc_fuzz_len} - 1")
foreach(i RANGE 0 ${rtoc_fuzz_last} 2)
  math(EXPR j "${i} + 1")
  list(GET RTOC_FUZZ_TARGETS ${i} name)
  list(GET RTOC_FUZZ_TARGETS ${j} max_len)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE rtoc::rtoc)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE ${rtoc_fuzz_compile_flags})
  target_link_options(${name} PRIVATE ${rtoc_fuzz_flags})
  rtoc_strict_warnings(${name})

  set(work ${CMAKE_CURRENT_BINARY_DIR}/run/${name})
  add_test(NAME fuzz.${name}
    COMMAND ${CMAKE_COMMAND}
      -DFUZZER=$<TARGET_FILE:${name}>
      -DSEEDS=${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
      -DWORK=${work}
      -DSECONDS=${RTOC_FUZZ_SECONDS}
      -DMAX_LEN=${max_len}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.cmake)
  math(EXPR timeout "${RTOC_FUZZ_SECONDS} + 120")
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT ${timeout})

  file(GLOB regressions CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}/*)
  if(regressions)
    add_test(NAME fuzz.${name}.regressions
      COMMAND ${name} -artifact_prefix=${work}-regressions- ${regressions})
    set_tests_properties(fuzz.${name}.regressions PROPERTIES LABELS fuzz TIMEOUT 120)
  endif()
endforeach()
