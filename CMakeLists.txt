cmake_minimum_required(VERSION 3.16)
project(rtoc VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only C++17 library for real-time optimal control")

# Top-level project? Then tests, benchmarks and examples default ON; when rtoc is
# consumed through add_subdirectory / FetchContent they default OFF.
if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(RTOC_IS_TOP_LEVEL ON)
else()
  set(RTOC_IS_TOP_LEVEL OFF)
endif()

option(RTOC_BUILD_TESTS "Build the rtoc test suite" ${RTOC_IS_TOP_LEVEL})
option(RTOC_BUILD_BENCHMARKS "Build the Google Benchmark binaries" ${RTOC_IS_TOP_LEVEL})
option(RTOC_BUILD_EXAMPLES "Build the examples" ${RTOC_IS_TOP_LEVEL})
option(RTOC_INSTALL "Generate the install target" ${RTOC_IS_TOP_LEVEL})
option(RTOC_NATIVE_ARCH "Use -march=native for benchmarks and examples (never for tests or the exported target)" ON)

# ccache, when present, for rtoc's own builds (never forced on a consumer).
if(RTOC_IS_TOP_LEVEL AND NOT DEFINED CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(RTOC_CCACHE ccache)
  if(RTOC_CCACHE)
    set(CMAKE_CXX_COMPILER_LAUNCHER ${RTOC_CCACHE})
  endif()
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
include(GNUInstallDirs)

# ---------------------------------------------------------------- the library
add_library(rtoc INTERFACE)
add_library(rtoc::rtoc ALIAS rtoc)
target_compile_features(rtoc INTERFACE cxx_std_17)
target_link_libraries(rtoc INTERFACE Eigen3::Eigen)
target_include_directories(rtoc INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

include(cmake/rtocTargetOptions.cmake)

# Optional adapters (each its own target, defined only when its dependency is found).
include(cmake/rtocIpopt.cmake)
include(cmake/rtocMujoco.cmake)
include(cmake/rtocUrdf.cmake)
include(cmake/rtocSuiteSparse.cmake)

# ---------------------------------------------------------------- install
if(RTOC_INSTALL)
  include(CMakePackageConfigHelpers)
  set(RTOC_CMAKE_DIR ${CMAKE_INSTALL_DATADIR}/cmake/rtoc)
  install(DIRECTORY include/rtoc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          FILES_MATCHING PATTERN "*.hpp")
  install(TARGETS rtoc EXPORT rtocTargets)
  install(EXPORT rtocTargets NAMESPACE rtoc:: DESTINATION ${RTOC_CMAKE_DIR})
  configure_package_config_file(cmake/rtocConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/rtocConfig.cmake
    INSTALL_DESTINATION ${RTOC_CMAKE_DIR})
  # Header-only and architecture independent: no pointer-size check.
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/rtocConfigVersion.cmake
    COMPATIBILITY SameMajorVersion ARCH_INDEPENDENT)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/rtocConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/rtocConfigVersion.cmake
          DESTINATION ${RTOC_CMAKE_DIR})
  configure_file(cmake/rtoc.pc.in ${CMAKE_CURRENT_BINARY_DIR}/rtoc.pc @ONLY)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/rtoc.pc
          DESTINATION ${CMAKE_INSTALL_DATADIR}/pkgconfig)
endif()

# ---------------------------------------------------------------- subprojects
if(RTOC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RTOC_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(RTOC_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
include(cmake/rtocDocs.cmake)
