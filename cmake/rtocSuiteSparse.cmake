# Optional SuiteSparse adapter (include/rtoc/ext/suitesparse.hpp): the INTERFACE target
# rtoc::suitesparse, defined only when CHOLMOD's header and library are found (Debian
# libsuitesparse-dev ships neither a CMake package nor a pkg-config file for CHOLMOD, so
# both are searched for directly; cholmod.h lives in include/suitesparse/). Not installed
# or exported. Cross builds skip it: the search would find the host's library.
if(NOT CMAKE_CROSSCOMPILING)
  find_path(RTOC_CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
  find_library(RTOC_CHOLMOD_LIBRARY cholmod)
  find_library(RTOC_SUITESPARSECONFIG_LIBRARY suitesparseconfig)
endif()
if(RTOC_CHOLMOD_INCLUDE_DIR AND RTOC_CHOLMOD_LIBRARY AND RTOC_SUITESPARSECONFIG_LIBRARY)
  add_library(rtoc_suitesparse INTERFACE)
  add_library(rtoc::suitesparse ALIAS rtoc_suitesparse)
  target_include_directories(rtoc_suitesparse SYSTEM INTERFACE ${RTOC_CHOLMOD_INCLUDE_DIR})
  target_link_libraries(rtoc_suitesparse INTERFACE rtoc::rtoc ${RTOC_CHOLMOD_LIBRARY}
    ${RTOC_SUITESPARSECONFIG_LIBRARY})
  message(STATUS "rtoc: CHOLMOD found (${RTOC_CHOLMOD_LIBRARY}): target rtoc::suitesparse")
elseif(CMAKE_CROSSCOMPILING)
  message(STATUS "rtoc: cross build: CHOLMOD not searched, rtoc::suitesparse skipped")
else()
  message(STATUS "rtoc: CHOLMOD not found (cholmod.h, libcholmod): rtoc::suitesparse skipped")
endif()
