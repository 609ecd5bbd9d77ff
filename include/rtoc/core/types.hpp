#pragma once
/// \file
/// \brief Size aliases and compile-time size arithmetic shared by every rtoc module.
///
/// Every algorithm is templated on a `Scalar` and on its sizes. A size is either a
/// positive compile-time constant (the fast path) or `rtoc::Dynamic`; with Dynamic
/// sizes the object takes the run-time sizes in its constructor and allocates once.

#include <Eigen/Core>

/// \brief Function attribute: every call inside the function is inlined into it (GCC,
/// Clang; empty elsewhere). Used on the small per-stage kernels and passes of the solvers:
/// Eigen's fixed-size assignments are only `inline` there (EIGEN_STRONG_INLINE forces
/// inlining on MSVC alone), and inside a large caller GCC kept `acc += column * scalar` of
/// 12- and 16-long vectors as an out-of-line call per accumulation, the accumulators
/// passed through memory.
#if defined(__GNUC__) || defined(__clang__)
#define RTOC_FLATTEN __attribute__((flatten))
#else
#define RTOC_FLATTEN
#endif

namespace rtoc {

/// Index type of all rtoc containers (same as Eigen's).
using Index = Eigen::Index;

/// Marker for a run-time size (alias of `Eigen::Dynamic`).
inline constexpr int Dynamic = Eigen::Dynamic;

/// Column vector of `N` entries (`N` may be `Dynamic`).
template <typename Scalar, int N>
using Vec = Eigen::Matrix<Scalar, N, 1>;

/// `R x C` matrix, column-major (row vectors get Eigen's row-major default).
template <typename Scalar, int R, int C>
using Mat = Eigen::Matrix<Scalar, R, C>;

/// Square `N x N` matrix.
template <typename Scalar, int N>
using SqMat = Eigen::Matrix<Scalar, N, N>;

/// \brief Sum of two sizes; Dynamic if either is Dynamic.
constexpr int size_add(int a, int b) noexcept {
  return (a == Dynamic || b == Dynamic) ? Dynamic : a + b;
}

/// \brief Product of two sizes; Dynamic if either is Dynamic.
constexpr int size_mul(int a, int b) noexcept {
  return (a == Dynamic || b == Dynamic) ? Dynamic : a * b;
}

/// \brief Run-time value of a size: the compile-time one when fixed, else `runtime`.
constexpr Index size_or(int compile_time, Index runtime) noexcept {
  return compile_time == Dynamic ? runtime : Index(compile_time);
}

/// \brief True when `n` is a valid template size parameter (positive or Dynamic).
constexpr bool is_valid_size(int n) noexcept { return n == Dynamic || n >= 0; }

}  // namespace rtoc
