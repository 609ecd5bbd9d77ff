# A minimal downstream project, the way a user consumes rtoc:
#   RTOC_CONSUMER_MODE=find_package  -> find_package(rtoc 0.1 CONFIG REQUIRED)
#   RTOC_CONSUMER_MODE=subdirectory  -> add_subdirectory(<rtoc source tree>)
cmake_minimum_required(VERSION 3.16)
project(rtoc_consumer LANGUAGES CXX)

set(RTOC_CONSUMER_MODE "find_package" CACHE STRING "find_package or subdirectory")

if(RTOC_CONSUMER_MODE STREQUAL "find_package")
  find_package(rtoc 0.1 CONFIG REQUIRED)
  if(NOT rtoc_VERSION VERSION_GREATER_EQUAL 0.1)
    message(FATAL_ERROR "unexpected rtoc version ${rtoc_VERSION}")
  endif()
elseif(RTOC_CONSUMER_MODE STREQUAL "subdirectory")
  add_subdirectory(${RTOC_SOURCE_DIR} rtoc)
  # Consumed as a subproject, rtoc must not build its own tests or benchmarks.
  foreach(opt RTOC_BUILD_TESTS RTOC_BUILD_BENCHMARKS RTOC_BUILD_EXAMPLES)
    if(${opt})
      message(FATAL_ERROR "${opt} is ON in a subproject build")
    endif()
  endforeach()
else()
  message(FATAL_ERROR "unknown RTOC_CONSUMER_MODE ${RTOC_CONSUMER_MODE}")
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE rtoc::rtoc)
