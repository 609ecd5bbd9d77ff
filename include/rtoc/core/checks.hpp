#pragma once
/// \file
/// \brief Input-validation predicates used by every solver's `validate()` step.
///
/// All functions are allocation-free and work on any Eigen expression.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief True when every entry of `m` is finite (no NaN, no +-Inf).
template <typename Derived>
bool all_finite(const Eigen::DenseBase<Derived>& m) noexcept {
  // Explicit loop: Eigen's allFinite() is folded away under -ffinite-math-only.
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = 0; i < m.rows(); ++i)
      if (!std::isfinite(m.coeff(i, j))) return false;
  return true;
}

/// \brief True when no entry of `m` is NaN (infinities allowed, e.g. for bounds).
template <typename Derived>
bool no_nan(const Eigen::DenseBase<Derived>& m) noexcept {
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = 0; i < m.rows(); ++i)
      if (std::isnan(m.coeff(i, j))) return false;
  return true;
}

/// \brief True when `m` is square and `|m_ij - m_ji| <= rel_tol * max(1, max|m|)`.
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
  S scale(1);
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = 0; i < m.rows(); ++i) scale = std::max(scale, S(std::abs(m.coeff(i, j))));
  const S tol = rel_tol * scale;
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = j + 1; i < m.rows(); ++i)
      if (!(std::abs(m.coeff(i, j) - m.coeff(j, i)) <= tol)) return false;
  return true;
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
