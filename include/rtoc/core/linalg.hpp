#pragma once
/// \file
/// \brief Small dense linear-algebra helpers shared by the solvers.
///
/// - `symmetrize(M)`: `M <- (M + M')/2` in place, without a temporary.
/// - `mul(D, L, R)`, `mul_add`, `mul_sub`: `D = / += / -= L R` without aliasing, by
///   coefficient-based products when both operands have fixed sizes of at most 16 rows
///   and columns (Eigen's blocked GEMM packs its operands first: slower at these sizes and
///   ~1 s of compile time per product shape), by Eigen's default product otherwise.
/// - `Cholesky<Scalar, N>`: LLT of a symmetric positive-definite matrix that
///   *reports* failure (`NotPositiveDefinite`, `InvalidInput`) instead of producing
///   garbage, with an optional Tikhonov shift `A + shift I` and a regularising
///   retry schedule (Levenberg–Marquardt style).
/// - `Ldlt<Scalar, N>`: Eigen's diagonally pivoted LDLT for semi-definite
///   symmetric systems (and well-conditioned indefinite ones), with an inertia query.
///
/// - `Lu<Scalar, N>`: LU with partial (row) pivoting for small general square
///   systems, plain loops (no blocked kernels: fast to compile and, at the sizes of
///   control problems, as fast as Eigen's PartialPivLU), with a pivot-ratio
///   conditioning indicator.
///
/// All factor classes allocate only in their constructor (for Dynamic sizes) and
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

namespace detail {
template <typename L, typename R>
constexpr bool small_fixed_product() noexcept {
  constexpr int a = L::RowsAtCompileTime, b = L::ColsAtCompileTime, c = R::ColsAtCompileTime;
  return a != Eigen::Dynamic && b != Eigen::Dynamic && c != Eigen::Dynamic && a <= 16 && b <= 16 && c <= 16;
}
}  // namespace detail

/// \brief `dst = l r` (no aliasing between dst and the operands).
template <typename D, typename L, typename R>
void mul(D&& dst, const L& l, const R& r) {
  if constexpr (detail::small_fixed_product<L, R>()) dst.noalias() = l.lazyProduct(r);
  else dst.noalias() = l * r;
}
/// \brief `dst += l r` (no aliasing).
template <typename D, typename L, typename R>
void mul_add(D&& dst, const L& l, const R& r) {
  if constexpr (detail::small_fixed_product<L, R>()) dst.noalias() += l.lazyProduct(r);
  else dst.noalias() += l * r;
}
/// \brief `dst -= l r` (no aliasing).
template <typename D, typename L, typename R>
void mul_sub(D&& dst, const L& l, const R& r) {
  if constexpr (detail::small_fixed_product<L, R>()) dst.noalias() -= l.lazyProduct(r);
  else dst.noalias() -= l * r;
}

/// \brief `B <- (L L')^{-1} B` from the lower triangle of a Cholesky factor `l` (n x n),
/// by forward and back substitution row by row over all columns of B at once: one
/// reciprocal per pivot instead of a division per entry, and independent multiply-adds
/// across the columns (the column-by-column form is a chain of dependent divisions). At
/// control-problem sizes this beats Eigen's blocked triangular solver, which is built for
/// large right-hand sides.
template <typename LM, typename BM>
void llt_solve_in_place(const LM& l, BM&& b) noexcept {
  using S = typename LM::Scalar;
  const Index n = l.rows(), m = b.cols();
  for (Index i = 0; i < n; ++i) {  // L y = b
    for (Index j = 0; j < i; ++j) {
      const S lij = l(i, j);
      for (Index c = 0; c < m; ++c) b(i, c) -= lij * b(j, c);
    }
    const S r = S(1) / l(i, i);
    for (Index c = 0; c < m; ++c) b(i, c) *= r;
  }
  for (Index i = n - 1; i >= 0; --i) {  // L' x = y
    for (Index j = i + 1; j < n; ++j) {
      const S lji = l(j, i);
      for (Index c = 0; c < m; ++c) b(i, c) -= lji * b(j, c);
    }
    const S r = S(1) / l(i, i);
    for (Index c = 0; c < m; ++c) b(i, c) *= r;
  }
}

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
  using Matrix = SqMat<Scalar, N>;  ///< n x n matrix type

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
  /// \brief Rvalue overload of solve_in_place() so that blocks can be passed.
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
  using Matrix = SqMat<Scalar, N>;  ///< n x n matrix type

  /// Fixed size: nothing to allocate.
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
  /// \brief Rvalue overload of solve_in_place() so that blocks can be passed.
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

/// \brief LU factorisation with partial pivoting `P A = L U` of a small square matrix.
///
/// Doolittle elimination with row interchanges (Golub & Van Loan, Matrix Computations,
/// 4th ed., Alg. 3.4.1), stored in place (unit-lower L below the diagonal, U on and
/// above). Fails with `NumericalFailure` on a zero or non-finite pivot; `pivot_ratio()`
/// = min|U_ii| / max|U_ii| is a cheap lower bound of 1/cond(A) for the caller's
/// singularity tests. Allocation-free after construction.
/// \tparam Scalar float or double
/// \tparam N      matrix size, fixed or `Dynamic`
template <typename Scalar, int N>
class Lu {
 public:
  using Matrix = SqMat<Scalar, N>;  ///< n x n matrix type (holds L and U in place)

  /// Fixed size: nothing to allocate.
  Lu() : Lu(N == Dynamic ? 0 : N) {}
  /// \param[in] n run-time size; allocates once.
  explicit Lu(Index n) : lu_(n, n), mult_(n), perm_(n), n_(n) {
    assert((N == Dynamic || n == N) && "Lu: size mismatch");
    lu_.setZero();
  }

  /// \brief Factorise `a` (n x n).
  /// \return Success, or NumericalFailure on a zero / non-finite pivot (singular or NaN)
  template <typename Derived>
  Status compute(const Eigen::MatrixBase<Derived>& a) {
    assert(a.rows() == n_ && a.cols() == n_ && "Lu::compute: size mismatch");
    lu_ = a;
    valid_ = false;
    Scalar lo = std::numeric_limits<Scalar>::infinity(), hi(0);
    for (Index k = 0; k < n_; ++k) {
      Index p = k;
      Scalar best = std::abs(lu_(k, k));
      for (Index i = k + 1; i < n_; ++i) {
        const Scalar v = std::abs(lu_(i, k));
        if (v > best) {
          best = v;
          p = i;
        }
      }
      if (!(best > Scalar(0)) || !std::isfinite(best)) return status_ = Status::NumericalFailure;
      perm_(k) = static_cast<int>(p);
      if (p != k) lu_.row(k).swap(lu_.row(p));
      lo = std::min(lo, best);
      hi = std::max(hi, best);
      const Scalar inv = Scalar(1) / lu_(k, k);
      if (k + 1 == n_) continue;
      lu_.col(k).tail(n_ - k - 1) *= inv;
      // Trailing update column by column on full-length columns with the multiplier
      // column zeroed above row k: fixed-size vector operations instead of shrinking
      // blocks (3x the flops of the triangle, but faster at these sizes).
      mult_ = lu_.col(k);
      mult_.head(k + 1).setZero();
      for (Index j = k + 1; j < n_; ++j) {
        const Scalar ukj = lu_(k, j);
        if (ukj != Scalar(0)) lu_.col(j) -= ukj * mult_;
      }
    }
    ratio_ = hi > Scalar(0) ? lo / hi : Scalar(0);
    valid_ = true;
    return status_ = Status::Success;
  }

  /// \brief Solve `A X = B` in place (B: n x k, any expression with lvalue access).
  template <typename Derived>
  void solve_in_place(Eigen::MatrixBase<Derived>& b) const {
    assert(valid_ && "Lu::solve_in_place called without a valid factorisation");
    assert(b.rows() == n_ && "Lu::solve_in_place: size mismatch");
    // Row operations only: with a row-major B every update is one contiguous vector
    // operation over the k right-hand sides (the layout the DARE doubling uses).
    for (Index k = 0; k < n_; ++k)
      if (perm_(k) != k) b.row(k).swap(b.row(perm_(k)));
    for (Index k = 0; k + 1 < n_; ++k)  // L y = P b (unit lower)
      for (Index i = k + 1; i < n_; ++i) {
        const Scalar l = lu_(i, k);
        if (l != Scalar(0)) b.row(i) -= l * b.row(k);
      }
    for (Index k = n_ - 1; k >= 0; --k) {  // U x = y
      b.row(k) *= Scalar(1) / lu_(k, k);
      for (Index i = 0; i < k; ++i) {
        const Scalar u = lu_(i, k);
        if (u != Scalar(0)) b.row(i) -= u * b.row(k);
      }
    }
  }
  /// \brief Rvalue overload of solve_in_place() so that blocks can be passed.
  template <typename Derived>
  void solve_in_place(Eigen::MatrixBase<Derived>&& b) const {
    solve_in_place(b);
  }

  /// \brief min|U_ii| / max|U_ii| of the last successful factorisation (0 if none).
  Scalar pivot_ratio() const noexcept { return valid_ ? ratio_ : Scalar(0); }
  /// \brief Status of the last compute().
  Status status() const noexcept { return status_; }
  /// \brief Size n.
  Index size() const noexcept { return n_; }

 private:
  Matrix lu_;
  Vec<Scalar, N> mult_;
  Eigen::Matrix<int, N, 1> perm_;
  Index n_;
  Scalar ratio_{0};
  Status status_{Status::InvalidInput};
  bool valid_ = false;
};

}  // namespace rtoc
