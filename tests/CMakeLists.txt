# rtoc test suite. Few, well-chosen translation units: each module gets one test
# executable, all linked with the shared gtest main and the counting operator new.
# GoogleTest: the installed package, or (cross builds, where the host's libgtest cannot
# be linked) built here from Debian's googletest sources.
set(RTOC_GTEST_SOURCE_DIR "/usr/src/googletest" CACHE PATH "GoogleTest sources used when no GTest package is found")
find_package(GTest QUIET)
if(NOT GTest_FOUND)
  if(NOT EXISTS ${RTOC_GTEST_SOURCE_DIR}/CMakeLists.txt)
    message(FATAL_ERROR "rtoc: GoogleTest not found: install libgtest-dev (host) or googletest (sources)")
  endif()
  set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
  set(BUILD_GMOCK OFF CACHE BOOL "" FORCE)
  add_subdirectory(${RTOC_GTEST_SOURCE_DIR} ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
  add_library(GTest::gtest ALIAS gtest)
  message(STATUS "rtoc: GoogleTest built from ${RTOC_GTEST_SOURCE_DIR}")
endif()
include(GoogleTest)

# RTOC_TESTS: optional list of test executables to build (default: all). The aarch64-ci
# preset builds a subset so that the emulated run fits the CI budget.
set(RTOC_TESTS "" CACHE STRING "Test executables to build (empty: all)")

# Shared main + replacement global operator new (an OBJECT library, so that the
# replacement operators are always linked in).
add_library(rtoc_test_support OBJECT support/main.cpp)
target_link_libraries(rtoc_test_support PUBLIC rtoc::rtoc GTest::gtest)
target_include_directories(rtoc_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# Every test TU sees Eigen's heap allocations (see support/eigen_config.hpp).
target_compile_options(rtoc_test_support PUBLIC
  -include ${CMAKE_CURRENT_SOURCE_DIR}/support/eigen_config.hpp)
rtoc_strict_warnings(rtoc_test_support)

# rtoc_add_test(<name> <sources>...): one gtest executable, each TEST a ctest case.
function(rtoc_add_test name)
  if(RTOC_TESTS AND NOT name IN_LIST RTOC_TESTS)
    return()
  endif()
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE rtoc_test_support)
  rtoc_strict_warnings(${name})
  if(CMAKE_CROSSCOMPILING)
    target_compile_definitions(${name} PRIVATE RTOC_TEST_EMULATED=1)  # run under qemu-user
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS unit)
endfunction()

# Module test executables. Each is added once its first source file exists, so
# that modules can land one at a time.
function(rtoc_add_test_if_present name first_source)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${first_source})
    rtoc_add_test(${name} ${first_source} ${ARGN})
  endif()
endfunction()

rtoc_add_test(test_core core/test_core.cpp)
rtoc_add_test_if_present(test_models core/test_models.cpp)
rtoc_add_test_if_present(test_lqr lqr/test_lqr.cpp)
rtoc_add_test_if_present(test_lqr_fixed lqr/test_lqr_fixed.cpp)
rtoc_add_test_if_present(test_riccati_ipm qp/test_riccati_ipm.cpp)
rtoc_add_test_if_present(test_dense_qp qp/test_dense_qp.cpp)
rtoc_add_test_if_present(test_safety safety/test_safety.cpp)
rtoc_add_test_if_present(test_ddp ddp/test_ddp.cpp)
rtoc_add_test_if_present(test_rt rt/test_rt.cpp)
rtoc_add_test_if_present(test_nmpc nmpc/test_nmpc.cpp)
rtoc_add_test_if_present(test_tube tube/test_tube.cpp)
# float NMPC alone (small, so that the aarch64 CI subset runs it under qemu)
rtoc_add_test_if_present(test_nmpc_float nmpc/test_nmpc_float.cpp)
# Adversarial inputs across the public entry points (docs/robustness.md).
rtoc_add_test_if_present(test_adversarial robustness/test_adversarial.cpp)
# Long closed-loop soaks of the examples' loops (RTOC_SOAK_TICKS=1000000 for the long mode).
rtoc_add_test_if_present(test_soak soak/test_soak.cpp)
# Tests of the optional adapters (each only when its target exists), linked to it.
function(rtoc_add_adapter_test name source adapter)
  if(TARGET ${adapter})
    rtoc_add_test_if_present(${name} ${source})
    if(TARGET ${name})
      target_link_libraries(${name} PRIVATE ${adapter})
    endif()
  endif()
endfunction()
# Cross-check against Ipopt (ext/ipopt).
rtoc_add_adapter_test(test_nmpc_ipopt nmpc/test_nmpc_ipopt.cpp rtoc::ipopt)
# MuJoCo (ext/mujoco): the rtoc models against MuJoCo's dynamics; URDF (ext/urdf): model
# parameters read from the URDF files in examples/.
rtoc_add_adapter_test(test_mujoco ext/test_mujoco.cpp rtoc::mujoco)
rtoc_add_adapter_test(test_urdf ext/test_urdf.cpp rtoc::urdf)
foreach(t test_mujoco test_urdf)
  if(TARGET ${t})
    target_compile_definitions(${t} PRIVATE RTOC_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
  endif()
endforeach()
# SuiteSparse (ext/suitesparse): the CHOLMOD KKT backend against the Riccati and dense-KKT
# backends.
rtoc_add_adapter_test(test_suitesparse ext/test_suitesparse.cpp rtoc::suitesparse)

# The umbrella header under -fno-exceptions -fno-rtti (a plain program, no gtest).
if(NOT RTOC_TESTS OR test_no_exceptions IN_LIST RTOC_TESTS)
  add_executable(test_no_exceptions core/test_no_exceptions.cpp)
  target_link_libraries(test_no_exceptions PRIVATE rtoc::rtoc)
  rtoc_strict_warnings(test_no_exceptions)
  target_compile_options(test_no_exceptions PRIVATE -fno-exceptions -fno-rtti)
  add_test(NAME core.no_exceptions_no_rtti COMMAND test_no_exceptions)
endif()

# The threading model (docs/conventions.md, examples/threading) under ThreadSanitizer: the
# example's one source built here with -fsanitize=thread -O1 -g, run with halt_on_error=1, so
# that a data race between the per-thread solvers fails the suite. Host builds only, and not
# in a build that already uses a sanitizer (ASan and TSan cannot be combined), nor where the
# compiler or its runtime lacks TSan.
string(TOUPPER "${CMAKE_BUILD_TYPE}" rtoc_build_type)
if(NOT CMAKE_CROSSCOMPILING AND (NOT RTOC_TESTS OR example_threading_tsan IN_LIST RTOC_TESTS) AND
   NOT "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${rtoc_build_type}} ${CMAKE_EXE_LINKER_FLAGS}" MATCHES "-fsanitize")
  include(CheckCXXSourceCompiles)
  set(CMAKE_REQUIRED_FLAGS "-fsanitize=thread")
  set(CMAKE_REQUIRED_LINK_OPTIONS "-fsanitize=thread")
  check_cxx_source_compiles("int main() { return 0; }" RTOC_HAVE_TSAN)
  unset(CMAKE_REQUIRED_FLAGS)
  unset(CMAKE_REQUIRED_LINK_OPTIONS)
  if(RTOC_HAVE_TSAN)
    find_package(Threads REQUIRED)
    add_executable(example_threading_tsan ${PROJECT_SOURCE_DIR}/examples/threading/main.cpp)
    target_link_libraries(example_threading_tsan PRIVATE rtoc::rtoc Threads::Threads)
    rtoc_strict_warnings(example_threading_tsan)
    target_compile_options(example_threading_tsan PRIVATE -fsanitize=thread -O1 -g)
    target_link_options(example_threading_tsan PRIVATE -fsanitize=thread)
    add_test(NAME example.threading_tsan COMMAND example_threading_tsan --ticks 100)
    set_tests_properties(example.threading_tsan PROPERTIES LABELS "example;tsan" TIMEOUT 300
                         ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1")
  endif()
endif()

# Downstream consumers of the package (installed tree and add_subdirectory).
if(NOT CMAKE_CROSSCOMPILING)
  foreach(mode find_package subdirectory pkgconfig)
    add_test(NAME package.${mode}
      COMMAND ${CMAKE_COMMAND}
        -DMODE=${mode}
        -DRTOC_SOURCE_DIR=${PROJECT_SOURCE_DIR}
        -DRTOC_BINARY_DIR=${PROJECT_BINARY_DIR}
        -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package_${mode}
        -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/package
        -DCXX=${CMAKE_CXX_COMPILER}
        -DGENERATOR=${CMAKE_GENERATOR}
        -P ${CMAKE_CURRENT_SOURCE_DIR}/package/run_consumer.cmake)
    set_tests_properties(package.${mode} PROPERTIES LABELS package TIMEOUT 300)
  endforeach()
  # The three consumers share nothing but the sources; the installed-tree ones
  # each install into their own prefix, so they may run in parallel.
endif()

# libFuzzer targets with invariant checks (tests/fuzz, docs/robustness.md): clang only, off by default.
option(RTOC_BUILD_FUZZERS "Build the libFuzzer targets of tests/fuzz and their ctests (label fuzz; clang only)" OFF)
if(RTOC_BUILD_FUZZERS AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_subdirectory(fuzz)
endif()
