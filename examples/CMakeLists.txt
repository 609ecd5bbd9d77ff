# RTOC_EXAMPLES_STATIC: deployment-style binaries, -fno-exceptions -fno-rtti and fully
# static (the aarch64 preset turns it on; docs/deploy.md gives the resulting sizes).
option(RTOC_EXAMPLES_STATIC "Build the examples with -fno-exceptions -fno-rtti, statically linked" OFF)

function(rtoc_add_example name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE rtoc::rtoc)
  rtoc_fast_target(${name})
  if(RTOC_EXAMPLES_STATIC)
    target_compile_options(${name} PRIVATE -fno-exceptions -fno-rtti)
    target_link_options(${name} PRIVATE -static)
  endif()
endfunction()

rtoc_add_example(example_models models/main.cpp)
if(RTOC_BUILD_TESTS)
  add_test(NAME example.models COMMAND example_models)
  set_tests_properties(example.models PROPERTIES LABELS example)
endif()

rtoc_add_example(example_ddp ddp/main.cpp)
if(RTOC_BUILD_TESTS)
  add_test(NAME example.ddp COMMAND example_ddp)
  set_tests_properties(example.ddp PROPERTIES LABELS example)
endif()

rtoc_add_example(example_safety safety/main.cpp)
if(RTOC_BUILD_TESTS)
  add_test(NAME example.safety COMMAND example_safety --states 20)
  set_tests_properties(example.safety PROPERTIES LABELS example)
endif()

rtoc_add_example(example_nmpc nmpc/main.cpp)
if(RTOC_BUILD_TESTS)
  # Under emulation (cross builds) wall-clock budgets are meaningless: disable them.
  if(CMAKE_CROSSCOMPILING)
    add_test(NAME example.nmpc COMMAND example_nmpc --budget-ms 0)
  else()
    add_test(NAME example.nmpc COMMAND example_nmpc)
  endif()
  set_tests_properties(example.nmpc PROPERTIES LABELS example)
endif()

rtoc_add_example(example_tube tube/main.cpp)
if(RTOC_BUILD_TESTS)
  add_test(NAME example.tube COMMAND example_tube --steps 3000)
  set_tests_properties(example.tube PROPERTIES LABELS example)
endif()

rtoc_add_example(example_realtime_loop realtime_loop/main.cpp)
if(RTOC_BUILD_TESTS)
  add_test(NAME example.realtime_loop COMMAND example_realtime_loop --rate 200 --seconds 1 --no-rt)
  set_tests_properties(example.realtime_loop PROPERTIES LABELS example)
endif()
