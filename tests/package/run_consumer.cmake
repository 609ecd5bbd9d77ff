# Driver for the package tests (cmake -P). Builds and runs tests/package as a
# downstream project against rtoc in the given MODE:
#   find_package : install the rtoc build tree into a prefix, then find_package()
#   subdirectory : add_subdirectory() of the rtoc source tree
#   pkgconfig    : install, then compile main.cpp with `pkg-config --cflags rtoc`
foreach(v MODE RTOC_SOURCE_DIR RTOC_BINARY_DIR WORK_DIR CONSUMER_DIR CXX GENERATOR)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "run_consumer.cmake: ${v} not set")
  endif()
endforeach()

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " cmd "${ARGN}")
    message(FATAL_ERROR "command failed (${rc}): ${cmd}")
  endif()
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)

if(MODE STREQUAL "find_package" OR MODE STREQUAL "pkgconfig")
  run(${CMAKE_COMMAND} --install ${RTOC_BINARY_DIR} --prefix ${prefix})
  foreach(f include/rtoc/rtoc.hpp share/cmake/rtoc/rtocConfig.cmake
            share/cmake/rtoc/rtocConfigVersion.cmake share/cmake/rtoc/rtocTargets.cmake
            share/pkgconfig/rtoc.pc)
    if(NOT EXISTS ${prefix}/${f})
      message(FATAL_ERROR "installed tree lacks ${f}")
    endif()
  endforeach()
endif()

if(MODE STREQUAL "pkgconfig")
  find_program(PKG_CONFIG pkg-config)
  if(NOT PKG_CONFIG)
    message(FATAL_ERROR "pkg-config not found")
  endif()
  set(ENV{PKG_CONFIG_PATH} "${prefix}/share/pkgconfig")
  execute_process(COMMAND ${PKG_CONFIG} --cflags rtoc OUTPUT_VARIABLE cflags
                  RESULT_VARIABLE rc OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "pkg-config --cflags rtoc failed")
  endif()
  separate_arguments(cflags UNIX_COMMAND "${cflags}")
  file(MAKE_DIRECTORY ${WORK_DIR})
  run(${CXX} ${cflags} ${CONSUMER_DIR}/main.cpp -o ${WORK_DIR}/consumer)
  run(${WORK_DIR}/consumer)
  return()
endif()

if(MODE STREQUAL "find_package")
  set(args -DRTOC_CONSUMER_MODE=find_package -DCMAKE_PREFIX_PATH=${prefix})
else()
  set(args -DRTOC_CONSUMER_MODE=subdirectory -DRTOC_SOURCE_DIR=${RTOC_SOURCE_DIR})
endif()
run(${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${WORK_DIR}/build -G ${GENERATOR}
    -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_BUILD_TYPE=Release ${args})
run(${CMAKE_COMMAND} --build ${WORK_DIR}/build)
run(${WORK_DIR}/build/consumer)
