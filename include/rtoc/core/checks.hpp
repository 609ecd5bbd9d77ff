#pragma once
/// \file
/// \brief Input-validation predicates used by every solver's `validate()` step.
///
/// All functions are allocation-free and work on any Eigen expression.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief True when every entry of `m` is finite (no NaN, no +-Inf).
template <typename Derived>
bool all_finite(const Eigen::DenseBase<Derived>& m) noexcept {
  // x * 0 is 0 for finite x and NaN for +-Inf and NaN, and a sum with a NaN term is NaN:
  // one vectorised reduction without a branch per entry (a loop of isfinite tests with an
  // early exit took a tenth of an unconstrained 50-stage QP solve validating its data).
  // (Eigen's allFinite() is x - x == 0, which -ffinite-math-only folds to true.)
  using S = typename Derived::Scalar;
  return (m.derived().array() * S(0)).sum() == S(0);
}

/// \brief True when `a` and `b` have the same size and the same bytes (contiguous storage:
/// plain matrices and vectors). Bitwise, so a NaN equals the same NaN and -0 differs from
/// +0: anything computed from one gives bit for bit what it gives from the other.
/// Fixed sizes up to 256 entries: a branch-free loop over all words; otherwise memcmp,
/// which stops at the first differing bytes.
template <typename D1, typename D2>
bool same_bits(const Eigen::PlainObjectBase<D1>& a, const Eigen::PlainObjectBase<D2>& b) noexcept {
  static_assert(std::is_same<typename D1::Scalar, typename D2::Scalar>::value, "same_bits: scalar types differ");
  using S = typename D1::Scalar;
  if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
  constexpr int n = D1::SizeAtCompileTime;
  if constexpr (n != Eigen::Dynamic && n <= 256 && sizeof(S) == sizeof(std::uint64_t)) {
    // Fixed size: the OR of the XORs of the words, a vectorised loop without the call and
    // the byte-granular tail handling of memcmp (no early exit: 144 doubles in ~20 cycles).
    std::uint64_t diff = 0;
    for (int i = 0; i < n; ++i) {
      std::uint64_t x, y;
      std::memcpy(&x, a.data() + i, sizeof x);
      std::memcpy(&y, b.data() + i, sizeof y);
      diff |= x ^ y;
    }
    return diff == 0;
  } else {
    return a.size() == 0 || std::memcmp(a.data(), b.data(), sizeof(S) * size_t(a.size())) == 0;
  }
}

/// \brief True when no entry of `m` is NaN (infinities allowed, e.g. for bounds).
template <typename Derived>
bool no_nan(const Eigen::DenseBase<Derived>& m) noexcept {
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = 0; i < m.rows(); ++i)
      if (std::isnan(m.coeff(i, j))) return false;
  return true;
}

/// \brief True when `m` is square, finite and `|m_ij - m_ji| <= rel_tol * max(1, max|m|)`.
/// \param[in] m        matrix to test (any size)
/// \param[in] rel_tol  relative tolerance; the default, 1e3 machine epsilons, accepts
///                     matrices symmetrised in floating point by `A'PA`-type products
template <typename Derived>
bool is_symmetric(const Eigen::MatrixBase<Derived>& m,
                  typename Derived::Scalar rel_tol =
                      typename Derived::Scalar(1e3) *
                      std::numeric_limits<typename Derived::Scalar>::epsilon()) noexcept {
  using S = typename Derived::Scalar;
  if (m.rows() != m.cols()) return false;
  if (m.size() == 0) return true;
  // Whole-matrix reductions without a branch per entry. The maxima may drop a NaN (the
  // vector max instructions do), so a non-finite matrix is rejected by all_finite().
  const S scale = std::max(S(1), S(m.cwiseAbs().maxCoeff()));
  S asym(0);
  constexpr int R = Derived::RowsAtCompileTime, C = Derived::ColsAtCompileTime;
  if constexpr (R != Eigen::Dynamic && R == C && R * C <= 1024) {
    // Fixed size: the transpose copied to the stack first, so that the difference and its
    // maximum run on contiguous vectors (m - m' read directly is a strided, serial chain).
    const Eigen::Matrix<S, C, R> t = m.transpose();
    asym = (m - t).cwiseAbs().maxCoeff();
  } else {
    // Run-time size (no temporary: validation must not allocate): the lower triangle.
    for (Index j = 0; j < m.cols(); ++j)
      for (Index i = j + 1; i < m.rows(); ++i) asym = std::max(asym, S(std::abs(m.coeff(i, j) - m.coeff(j, i))));
  }
  return asym <= rel_tol * scale && all_finite(m);
}

/// \brief True when `lb_i <= ub_i` for every entry and neither holds a NaN.
template <typename D1, typename D2>
bool bounds_ordered(const Eigen::MatrixBase<D1>& lb, const Eigen::MatrixBase<D2>& ub) noexcept {
  if (lb.size() != ub.size()) return false;
  for (Index i = 0; i < lb.size(); ++i)
    if (!(lb.coeff(i) <= ub.coeff(i))) return false;  // false for NaN too
  return true;
}

/// \brief True when the square matrix `w` is finite, symmetric and positive semi-definite up
/// to rounding: the Cholesky factorisation of `w + 1e3 eps max(1, max|w_ii|) I` succeeds.
/// \param[in]  w    matrix to test (n x n)
/// \param[out] work workspace of w's size and type; its lower triangle receives the factor
/// Allocation-free (a plain loop, no Eigen decomposition object).
template <typename M>
bool is_psd(const M& w, M& work) noexcept {
  using S = typename M::Scalar;
  if (w.rows() != w.cols() || !all_finite(w) || !is_symmetric(w)) return false;
  const Index n = w.rows();
  S scale(1);
  for (Index i = 0; i < n; ++i) scale = std::max(scale, S(std::abs(w(i, i))));
  const S shift = S(1e3) * std::numeric_limits<S>::epsilon() * scale;
  for (Index j = 0; j < n; ++j) {
    S d = w(j, j) + shift;
    for (Index p = 0; p < j; ++p) d -= work(j, p) * work(j, p);
    if (!(d > S(0))) return false;
    work(j, j) = std::sqrt(d);
    for (Index i = j + 1; i < n; ++i) {
      S v = w(i, j);
      for (Index p = 0; p < j; ++p) v -= work(i, p) * work(j, p);
      work(i, j) = v / work(j, j);
    }
  }
  return true;
}

}  // namespace rtoc
