# Build options for rtoc's own tests, benchmarks and examples. Nothing here is
# attached to the exported rtoc::rtoc target.

# Strict warnings for everything rtoc builds itself.
function(rtoc_strict_warnings target)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror)
  elseif(MSVC)
    target_compile_options(${target} PRIVATE /W4 /WX)
  endif()
endfunction()

# Benchmarks and examples: CMake's Release flags (-O3 -DNDEBUG by default; a
# portable comparison build sets CMAKE_CXX_FLAGS_RELEASE="-O2 -DNDEBUG"), plus
# -march=native when RTOC_NATIVE_ARCH is ON and not cross-compiling. Tests never
# get -march=native, so that they exercise the code a portable downstream build gets.
function(rtoc_fast_target target)
  rtoc_strict_warnings(${target})
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    if(RTOC_NATIVE_ARCH AND NOT CMAKE_CROSSCOMPILING)
      target_compile_options(${target} PRIVATE -march=native)
      # GCC 12's AVX-512 headers trip -W(maybe-)uninitialized on their own
      # _mm512_undefined_*() idiom (GCC bug 105593), depending on the optimisation
      # level; both warnings stay on for the test builds, which never use -march.
      if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
        # -Warray-bounds: the same headers, inlined into Eigen's bounded-size (MaxRows 4)
        # work matrices, are reported as out of bounds for the unused upper lanes.
        target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized -Wno-uninitialized
                                                 -Wno-array-bounds)
      endif()
    endif()
  endif()
endfunction()
