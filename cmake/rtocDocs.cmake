# API reference with Doxygen (docs/Doxyfile.in).
#
#   cmake --build <build-dir> --target docs     ->  <build-dir>/docs/api/html/index.html
#
# The Doxyfile turns every warning into a failure (WARN_AS_ERROR = FAIL_ON_WARNINGS),
# an undocumented public symbol included, so the target fails until the headers are
# fully documented. The target is not part of ALL. With the tests on (and not
# cross-compiling) the same run is the ctest `docs.doxygen` (label `docs`).
# Only the top-level project defines it: a consumer's own `docs` target is left alone.
if(NOT RTOC_IS_TOP_LEVEL)
  return()
endif()

# 1.9.4: the oldest version the configuration is checked with (FAIL_ON_WARNINGS needs
# 1.9.0, WARN_IF_INCOMPLETE_DOC a later 1.9 release; an older Doxygen would fail on them).
find_package(Doxygen 1.9.4 QUIET)
if(NOT DOXYGEN_FOUND)
  message(STATUS "rtoc: Doxygen >= 1.9.4 not found: target docs (API reference) skipped")
  return()
endif()

set(RTOC_DOCS_OUTPUT_DIR ${PROJECT_BINARY_DIR}/docs/api)
set(RTOC_DOXYFILE ${PROJECT_BINARY_DIR}/docs/Doxyfile)
configure_file(${PROJECT_SOURCE_DIR}/docs/Doxyfile.in ${RTOC_DOXYFILE} @ONLY)

add_custom_target(docs
  COMMAND ${CMAKE_COMMAND} -E make_directory ${RTOC_DOCS_OUTPUT_DIR}
  COMMAND ${DOXYGEN_EXECUTABLE} ${RTOC_DOXYFILE}
  WORKING_DIRECTORY ${PROJECT_BINARY_DIR}/docs
  COMMENT "rtoc: API reference (Doxygen ${DOXYGEN_VERSION}) -> ${RTOC_DOCS_OUTPUT_DIR}/html"
  VERBATIM)
message(STATUS "rtoc: Doxygen ${DOXYGEN_VERSION} found: target docs")

if(RTOC_BUILD_TESTS AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME docs.doxygen
           COMMAND ${DOXYGEN_EXECUTABLE} ${RTOC_DOXYFILE}
           WORKING_DIRECTORY ${PROJECT_BINARY_DIR}/docs)
  set_tests_properties(docs.doxygen PROPERTIES LABELS docs TIMEOUT 300)
endif()
