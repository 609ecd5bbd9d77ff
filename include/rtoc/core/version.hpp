#pragma once
/// \file
/// \brief rtoc version (kept equal to `project(rtoc VERSION ...)` by a test).

#define RTOC_VERSION_MAJOR 0  ///< major version
#define RTOC_VERSION_MINOR 1  ///< minor version
#define RTOC_VERSION_PATCH 0  ///< patch version

namespace rtoc {
/// \brief Version string "MAJOR.MINOR.PATCH".
inline constexpr const char* version_string = "0.1.0";
}  // namespace rtoc
