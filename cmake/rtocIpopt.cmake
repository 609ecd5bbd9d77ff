# Optional Ipopt adapter (include/rtoc/ext/ipopt): the INTERFACE target rtoc::ipopt,
# defined only when pkg-config finds the module 'ipopt'. Not installed or exported.
# Ipopt's headers reach consumers through an imported target, hence as SYSTEM includes
# (rtoc's strict warning flags do not apply to them).
# Cross builds skip it: the host's pkg-config would hand out the host's libraries.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND AND NOT CMAKE_CROSSCOMPILING)
  pkg_check_modules(RTOC_IPOPT QUIET IMPORTED_TARGET ipopt)
endif()
if(RTOC_IPOPT_FOUND)
  add_library(rtoc_ipopt INTERFACE)
  add_library(rtoc::ipopt ALIAS rtoc_ipopt)
  target_link_libraries(rtoc_ipopt INTERFACE rtoc::rtoc PkgConfig::RTOC_IPOPT)
  message(STATUS "rtoc: Ipopt ${RTOC_IPOPT_VERSION} found: target rtoc::ipopt")
else()
  message(STATUS "rtoc: Ipopt not found (pkg-config module 'ipopt'): rtoc::ipopt skipped")
endif()
