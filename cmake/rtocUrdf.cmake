# Optional URDF adapter (include/rtoc/ext/urdf.hpp): the INTERFACE target rtoc::urdf,
# defined only when urdfdom's CMake package is found. Not installed or exported.
# urdfdom's model library arrives as the imported target urdfdom::urdfdom_model (which
# brings console_bridge, urdfdom_headers and tinyxml), so its headers reach consumers as
# SYSTEM includes (rtoc's strict warning flags do not apply to them). Older urdfdom
# packages without imported targets are used through urdfdom_INCLUDE_DIRS/_LIBRARIES,
# again as SYSTEM includes.
# Cross builds skip it: the host's package would hand out the host's libraries.
if(NOT CMAKE_CROSSCOMPILING)
  find_package(urdfdom QUIET)
endif()
if(urdfdom_FOUND AND (TARGET urdfdom::urdfdom_model OR urdfdom_LIBRARIES))
  add_library(rtoc_urdf INTERFACE)
  add_library(rtoc::urdf ALIAS rtoc_urdf)
  if(TARGET urdfdom::urdfdom_model)
    target_link_libraries(rtoc_urdf INTERFACE rtoc::rtoc urdfdom::urdfdom_model)
  else()
    target_include_directories(rtoc_urdf SYSTEM INTERFACE ${urdfdom_INCLUDE_DIRS})
    target_link_libraries(rtoc_urdf INTERFACE rtoc::rtoc ${urdfdom_LIBRARIES})
  endif()
  if(urdfdom_VERSION)
    set(_rtoc_urdfdom_version " ${urdfdom_VERSION}")
  else()
    set(_rtoc_urdfdom_version "")
  endif()
  message(STATUS "rtoc: urdfdom${_rtoc_urdfdom_version} found (${urdfdom_DIR}): target rtoc::urdf")
  unset(_rtoc_urdfdom_version)
elseif(CMAKE_CROSSCOMPILING)
  message(STATUS "rtoc: cross build: urdfdom not searched, rtoc::urdf skipped")
else()
  message(STATUS "rtoc: urdfdom not found (CMake package 'urdfdom'): rtoc::urdf skipped")
endif()
