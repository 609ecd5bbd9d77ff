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

# The plotting scripts run as tests on the examples' CSV output when Debian's python3 has
# matplotlib (python3-matplotlib); host builds only.
set(RTOC_PLOT_PYTHON "")
if(RTOC_BUILD_TESTS AND NOT CMAKE_CROSSCOMPILING)
  find_program(RTOC_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(RTOC_PYTHON3)
    execute_process(COMMAND ${RTOC_PYTHON3} -c "import matplotlib" RESULT_VARIABLE rtoc_no_mpl
                    OUTPUT_QUIET ERROR_QUIET)
    if(rtoc_no_mpl EQUAL 0)
      set(RTOC_PLOT_PYTHON ${RTOC_PYTHON3})
    endif()
  endif()
endif()

# rtoc_add_demo(<name> <mjcf macro> <mjcf file>): a full-stack example (examples/<name>):
# linked with MuJoCo when the optional adapter exists (the macro names the shipped MJCF),
# run by ctest in its short mode, then its plotting script on the CSV files it wrote.
# --budget-ms 0: the tests assert outcomes, never wall-clock time (a preempted solve on a
# loaded machine must not turn into an LQR fallback and fail the run).
function(rtoc_add_demo name mjcf_macro mjcf_file)
  rtoc_add_example(example_${name} ${name}/main.cpp)
  if(TARGET rtoc::mujoco AND NOT RTOC_EXAMPLES_STATIC)
    target_link_libraries(example_${name} PRIVATE rtoc::mujoco)
    target_compile_definitions(example_${name} PRIVATE RTOC_HAVE_MUJOCO=1
      ${mjcf_macro}="${CMAKE_CURRENT_SOURCE_DIR}/${mjcf_file}")
  endif()
  if(RTOC_BUILD_TESTS)
    set(out ${CMAKE_CURRENT_BINARY_DIR}/${name}_out)
    add_test(NAME example.${name} COMMAND example_${name} --short --budget-ms 0 --out ${out})
    set_tests_properties(example.${name} PROPERTIES LABELS example FIXTURES_SETUP ${name}_csv)
    if(RTOC_PLOT_PYTHON)
      add_test(NAME example.${name}_plots
        COMMAND ${RTOC_PLOT_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/plot_${name}.py ${out} --no-gif)
      set_tests_properties(example.${name}_plots PROPERTIES LABELS example FIXTURES_REQUIRED ${name}_csv)
    endif()
  endif()
endfunction()

# The main demo (scripts/demo): every layer on the cart-pole.
rtoc_add_demo(cartpole RTOC_CARTPOLE_MJCF cartpole/cartpole.xml)
# The quadrotor full stack: NMPC setpoint and figure-eight, CBF obstacles, tube MPC under
# wind.
rtoc_add_demo(quadrotor RTOC_QUADROTOR_MJCF quadrotor/quadrotor.xml)

# The README's code examples, verbatim, so that they keep compiling and working.
rtoc_add_example(example_readme readme/main.cpp)
if(RTOC_BUILD_TESTS)
  add_test(NAME example.readme COMMAND example_readme)
  set_tests_properties(example.readme PROPERTIES LABELS example)
endif()

# docs/tutorial.md's code: a model of one's own up to a running NMPC with fallback and CBF.
rtoc_add_example(example_tutorial tutorial/main.cpp)
if(RTOC_BUILD_TESTS)
  add_test(NAME example.tutorial COMMAND example_tutorial)
  set_tests_properties(example.tutorial PROPERTIES LABELS example)
endif()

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

# docs/conventions.md's threading model: one solver per thread, shared read-only problem data;
# the threaded loops must match a single-threaded run bit for bit (a ThreadSanitizer build of
# the same source is the ctest example.threading_tsan, tests/CMakeLists.txt).
find_package(Threads REQUIRED)
rtoc_add_example(example_threading threading/main.cpp)
target_link_libraries(example_threading PRIVATE Threads::Threads)
if(RTOC_BUILD_TESTS)
  add_test(NAME example.threading COMMAND example_threading)
  set_tests_properties(example.threading PROPERTIES LABELS example)
endif()
