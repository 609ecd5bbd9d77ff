#pragma once
// Invariant checks shared by the libFuzzer targets: FUZZ_CHECK reports a violated
// invariant on stderr and traps, so that libFuzzer records the input as a crash.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "rtoc/core/status.hpp"

/// Abort the run with a message (printf-style arguments after the condition) when
/// `cond` is false.
#define FUZZ_CHECK(cond, ...)                                                        \
  do {                                                                               \
    if (!(cond)) {                                                                   \
      std::fprintf(stderr, "\nFUZZ INVARIANT VIOLATED at %s:%d: %s\n  ", __FILE__,   \
                   __LINE__, #cond);                                                 \
      std::fprintf(stderr, __VA_ARGS__);                                             \
      std::fprintf(stderr, "\n");                                                    \
      __builtin_trap();                                                              \
    }                                                                                \
  } while (0)

namespace rtoc_fuzz {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kInf = std::numeric_limits<double>::infinity();

/// True when a and b have the same size and the same bits in every entry (NaN == NaN).
template <typename A, typename B>
bool same_bits(const Eigen::DenseBase<A>& a, const Eigen::DenseBase<B>& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
  for (Eigen::Index j = 0; j < a.cols(); ++j)
    for (Eigen::Index i = 0; i < a.rows(); ++i) {
      const double x = a.coeff(i, j), y = b.coeff(i, j);
      if (std::memcmp(&x, &y, sizeof x) != 0) return false;
    }
  return true;
}
/// Scalar overload of same_bits.
inline bool same_bits(double x, double y) { return std::memcmp(&x, &y, sizeof x) == 0; }

/// True when every entry is finite.
template <typename A>
bool finite(const Eigen::DenseBase<A>& a) {
  for (Eigen::Index j = 0; j < a.cols(); ++j)
    for (Eigen::Index i = 0; i < a.rows(); ++i)
      if (!std::isfinite(a.coeff(i, j))) return false;
  return true;
}
/// True when some entry is NaN.
template <typename A>
bool has_nan(const Eigen::DenseBase<A>& a) {
  for (Eigen::Index j = 0; j < a.cols(); ++j)
    for (Eigen::Index i = 0; i < a.rows(); ++i)
      if (std::isnan(a.coeff(i, j))) return true;
  return false;
}
/// Largest |entry| (0 for an empty matrix; NaN entries are skipped).
template <typename A>
double max_abs(const Eigen::DenseBase<A>& a) {
  double m = 0;
  for (Eigen::Index j = 0; j < a.cols(); ++j)
    for (Eigen::Index i = 0; i < a.rows(); ++i) m = std::fmax(m, std::fabs(a.coeff(i, j)));
  return m;
}

/// True when s is one of the listed statuses.
inline bool status_in(rtoc::Status s, std::initializer_list<rtoc::Status> allowed) {
  for (rtoc::Status a : allowed)
    if (a == s) return true;
  return false;
}

/// True when the environment variable RTOC_FUZZ_DUMP is set: the targets then print
/// the decoded problem and each status to stderr (triage of a finding).
inline bool dump_enabled() {
  static const bool on = std::getenv("RTOC_FUZZ_DUMP") != nullptr;
  return on;
}

/// Name of a status, for messages.
inline const char* name(rtoc::Status s) { return rtoc::to_string(s); }

}  // namespace rtoc_fuzz
