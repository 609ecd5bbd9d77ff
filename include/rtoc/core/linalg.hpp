#pragma once
/// \file
/// \brief Small dense linear-algebra helpers shared by the solvers.
///
/// - `symmetrize(M)`: `M <- (M + M')/2` in place, without a temporary.
/// - `Cholesky<Scalar, N>`: LLT of a symmetric positive-definite matrix that
///   *reports* failure (`NotPositiveDefinite`, `InvalidInput`) instead of producing
///   garbage, with an optional Tikhonov shift `A + shift I` and a regularising
///   retry schedule (Levenberg–Marquardt style).
/// - `Ldlt<Scalar, N>`: Eigen's diagonally pivoted LDLT for semi-definite
///   symmetric systems (and well-conditioned indefinite ones), with an inertia query.
///
/// Both factor classes allocate only in their constructor (for Dynamic sizes) and
/// never in `compute()`/`solve_in_place()` when the size matches.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief In-place symmetrisation `M <- (M + M') / 2` (square `M`, any size).
template <typename Derived>
void symmetrize(Eigen::MatrixBase<Derived>& m) noexcept {
  assert(m.rows() == m.cols() && "symmetrize: matrix must be square");
  using S = typename Derived::Scalar;
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = j + 1; i < m.rows(); ++i) {
      const S avg = S(0.5) * (m.coeff(i, j) + m.coeff(j, i));
      m.coeffRef(i, j) = avg;
      m.coeffRef(j, i) = avg;
    }
}

/// \brief Rvalue overload so that blocks (`P.topLeftCorner(n, n)`) can be passed.
template <typename Derived>
void symmetrize(Eigen::MatrixBase<Derived>&& m) noexcept {
  symmetrize(m);
}

/// \brief Settings of the regularising factorisation `Cholesky::compute_regularized`.
template <typename Scalar>
struct RegularizationSchedule {
  Scalar initial = Scalar(1e-8);  ///< first shift tried after a plain failure (> 0)
  Scalar factor = Scalar(10);     ///< growth of the shift per retry (> 1)
  Scalar maximum = Scalar(1e8);   ///< largest shift tried; beyond it: NotPositiveDefinite
};

/// \brief Cholesky factorisation `A + shift I = L L'` that reports failure.
///
/// Failure modes, each a Status and never a silently wrong factor:
/// - any NaN/Inf in `A` or `shift` -> `InvalidInput`;
/// - a non-positive pivot, or a pivot `L_ii^2 <= pivot_tol * max_i |A_ii|`
///   (numerically singular) -> `NotPositiveDefinite`.
///
/// \tparam Scalar float or double
/// \tparam N      matrix size, fixed or `Dynamic`
template <typename Scalar, int N>
class Cholesky {
 public:
  using Matrix = SqMat<Scalar, N>;

  /// Fixed size: nothing to allocate.
  Cholesky() : Cholesky(N == Dynamic ? 0 : N) {}
  /// \param[in] n run-time size (must equal N when N is fixed); allocates once.
  explicit Cholesky(Index n) : llt_(n), work_(n, n), n_(n) {
    assert((N == Dynamic || n == N) && "Cholesky: size mismatch");
    work_.setZero();
  }

  /// \brief Factorise `A + shift I`.
  /// \param[in] a      symmetric matrix (n x n); only the lower triangle is read
  /// \param[in] shift  Tikhonov shift added to the diagonal (>= 0)
  /// \return Success, InvalidInput or NotPositiveDefinite
  template <typename Derived>
  Status compute(const Eigen::MatrixBase<Derived>& a, Scalar shift = Scalar(0)) {
    assert(a.rows() == n_ && a.cols() == n_ && "Cholesky::compute: size mismatch");
    valid_ = false;
    if (!all_finite(a) || !std::isfinite(shift)) return status_ = Status::InvalidInput;
    work_ = a;
    Scalar diag_scale(0);
    for (Index i = 0; i < n_; ++i) {
      diag_scale = std::max(diag_scale, Scalar(std::abs(work_(i, i))));
      work_(i, i) += shift;
    }
    shift_ = shift;
    return status_ = factor(diag_scale);
  }

  /// \brief Factorise `A`, and on failure `A + s I` for the growing shifts of
  /// `schedule`; `shift()` then tells which shift succeeded.
  template <typename Derived>
  Status compute_regularized(const Eigen::MatrixBase<Derived>& a,
                             const RegularizationSchedule<Scalar>& schedule = {}) {
    Status s = compute(a);
    if (s != Status::NotPositiveDefinite) return s;
    for (Scalar mu = schedule.initial; mu <= schedule.maximum; mu *= schedule.factor) {
      s = compute(a, mu);
      if (s != Status::NotPositiveDefinite) return s;
    }
    return s;
  }

  /// \brief Solve `(A + shift I) x = b` in place (b: n x k). Requires a successful compute().
  template <typename Derived>
  void solve_in_place(Eigen::MatrixBase<Derived>& b) const {
    assert(valid_ && "Cholesky::solve_in_place called without a valid factorisation");
    llt_.solveInPlace(b);
  }
  template <typename Derived>
  void solve_in_place(Eigen::MatrixBase<Derived>&& b) const {
    solve_in_place(b);
  }

  /// \brief Reciprocal 1-norm condition estimate of the factorised matrix (LAPACK-style).
  Scalar rcond() const { return valid_ ? llt_.rcond() : Scalar(0); }
  /// \brief Lower-triangular factor L (valid after a successful compute()).
  auto matrix_l() const { return llt_.matrixL(); }
  /// \brief Shift used by the last compute().
  Scalar shift() const noexcept { return shift_; }
  /// \brief Status of the last compute().
  Status status() const noexcept { return status_; }
  /// \brief Size n.
  Index size() const noexcept { return n_; }

  /// Relative pivot threshold: `L_ii^2 <= pivot_tol * max|A_ii|` counts as singular.
  Scalar pivot_tol = Scalar(8) * std::numeric_limits<Scalar>::epsilon();

 private:
  Status factor(Scalar diag_scale) {
    llt_.compute(work_);
    if (llt_.info() != Eigen::Success) return Status::NotPositiveDefinite;
    const Scalar floor = pivot_tol * std::max(diag_scale, std::numeric_limits<Scalar>::min());
    for (Index i = 0; i < n_; ++i) {
      const Scalar lii = llt_.matrixLLT()(i, i);
      if (!(lii * lii > floor)) return Status::NotPositiveDefinite;
    }
    valid_ = true;
    return Status::Success;
  }

  Eigen::LLT<Matrix, Eigen::Lower> llt_;
  Matrix work_;
  Index n_;
  Scalar shift_{0};
  Status status_{Status::InvalidInput};
  bool valid_ = false;
};

/// \brief Pivoted LDLT `P' (A) P = L D L'` for symmetric, possibly indefinite or
/// semi-definite matrices, reporting NaN/Inf input and exact singularity.
///
/// \tparam Scalar float or double
/// \tparam N      matrix size, fixed or `Dynamic`
template <typename Scalar, int N>
class Ldlt {
 public:
  using Matrix = SqMat<Scalar, N>;

  Ldlt() : Ldlt(N == Dynamic ? 0 : N) {}
  /// \param[in] n run-time size; allocates once.
  explicit Ldlt(Index n) : ldlt_(n), n_(n) {
    assert((N == Dynamic || n == N) && "Ldlt: size mismatch");
  }

  /// \brief Factorise symmetric `A` (lower triangle read).
  /// \return Success; InvalidInput for NaN/Inf; NumericalFailure when a pivot of D
  ///         is zero relative to `pivot_tol * max|A_ii|` (singular matrix)
  template <typename Derived>
  Status compute(const Eigen::MatrixBase<Derived>& a) {
    assert(a.rows() == n_ && a.cols() == n_ && "Ldlt::compute: size mismatch");
    valid_ = false;
    if (!all_finite(a)) return status_ = Status::InvalidInput;
    ldlt_.compute(a);
    if (ldlt_.info() != Eigen::Success) return status_ = Status::NumericalFailure;
    Scalar scale = std::numeric_limits<Scalar>::min();
    for (Index i = 0; i < n_; ++i) scale = std::max(scale, Scalar(std::abs(a.coeff(i, i))));
    const auto d = ldlt_.vectorD();
    for (Index i = 0; i < n_; ++i)
      if (!(std::abs(d(i)) > pivot_tol * scale)) return status_ = Status::NumericalFailure;
    valid_ = true;
    return status_ = Status::Success;
  }

  /// \brief Solve `A x = b` in place (b: n x k).
  template <typename Derived>
  void solve_in_place(Eigen::MatrixBase<Derived>& b) const {
    assert(valid_ && "Ldlt::solve_in_place called without a valid factorisation");
    ldlt_.solveInPlace(b);
  }
  template <typename Derived>
  void solve_in_place(Eigen::MatrixBase<Derived>&& b) const {
    solve_in_place(b);
  }

  /// \brief Number of positive pivots of D (the inertia's positive count).
  Index positive_pivots() const {
    Index c = 0;
    const auto d = ldlt_.vectorD();
    for (Index i = 0; i < n_; ++i) c += d(i) > Scalar(0);
    return c;
  }
  /// \brief Status of the last compute().
  Status status() const noexcept { return status_; }
  /// \brief Size n.
  Index size() const noexcept { return n_; }

  /// Relative pivot threshold for singularity.
  Scalar pivot_tol = Scalar(8) * std::numeric_limits<Scalar>::epsilon();

 private:
  Eigen::LDLT<Matrix, Eigen::Lower> ldlt_;
  Index n_;
  Status status_{Status::InvalidInput};
  bool valid_ = false;
};

}  // namespace rtoc
