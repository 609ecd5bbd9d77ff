# Optional MuJoCo adapter (include/rtoc/ext/mujoco.hpp): the INTERFACE target rtoc::mujoco,
# defined only when MuJoCo's CMake package 'mujoco' (target mujoco::mujoco) is found.
# Not installed or exported.
# MuJoCo's headers reach consumers through an imported target, hence as SYSTEM includes
# (rtoc's strict warning flags do not apply to them).
# Cross builds skip it: the host's package would hand out the host's library.
if(NOT CMAKE_CROSSCOMPILING)
  find_package(mujoco CONFIG QUIET)
endif()
if(mujoco_FOUND AND TARGET mujoco::mujoco)
  # Debian's libmujoco-dev 2.2.2 lists /usr/include/libqhull_r/ among the target's include
  # directories, which no package installs; CMake refuses to generate a build that uses
  # an imported target with a missing include directory, so such entries are dropped.
  get_target_property(_rtoc_mujoco_includes mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
  if(_rtoc_mujoco_includes)
    set(_rtoc_mujoco_existing "")
    foreach(_rtoc_dir IN LISTS _rtoc_mujoco_includes)
      if(EXISTS "${_rtoc_dir}")
        list(APPEND _rtoc_mujoco_existing "${_rtoc_dir}")
      endif()
    endforeach()
    set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_rtoc_mujoco_existing}")
    unset(_rtoc_dir)
    unset(_rtoc_mujoco_existing)
  endif()
  unset(_rtoc_mujoco_includes)
  add_library(rtoc_mujoco INTERFACE)
  add_library(rtoc::mujoco ALIAS rtoc_mujoco)
  target_link_libraries(rtoc_mujoco INTERFACE rtoc::rtoc mujoco::mujoco)
  message(STATUS "rtoc: MuJoCo ${mujoco_VERSION} found: target rtoc::mujoco")
elseif(CMAKE_CROSSCOMPILING)
  message(STATUS "rtoc: cross build: rtoc::mujoco skipped")
else()
  message(STATUS "rtoc: MuJoCo not found (CMake package 'mujoco'): rtoc::mujoco skipped")
endif()
