#pragma once
/// \file
/// \brief Reordering of a real Schur form by orthogonal swaps of adjacent diagonal blocks.
///
/// Eigen computes the real Schur form `A = U T U'` (`Eigen::RealSchur`) but cannot
/// reorder it. The DARE Schur method needs the stable eigenvalues in the leading
/// block, so this header provides the two LAPACK building blocks, written from the
/// published algorithm:
///
/// - `schur_swap_blocks` (the idea of LAPACK `dlaexc`): swap two adjacent diagonal
///   blocks `T11` (p x p) and `T22` (q x q), p, q in {1, 2}, by the *direct swapping*
///   method of Bai & Demmel, "On swapping diagonal blocks in real Schur form",
///   Linear Algebra Appl. 186 (1993) 73-95, Section 2:
///   ```
///     T11 X - X T22 = T12                (Sylvester equation, p*q <= 4 unknowns,
///                                         solved by LU with complete pivoting)
///     [-X; I_q] = Qs [Rx; 0]             (QR by Givens rotations, Qs orthogonal)
///     D <- Qs' D Qs = [T22~ *; E T11~]    (D = [T11 T12; 0 T22])
///   ```
///   The swap is accepted only when the new sub-diagonal block `E` satisfies
///   `||E||_max <= 10 eps ||D||_max` (the stability test of the paper / dlaexc);
///   `E` is then set to zero. Otherwise `NumericalFailure` is returned and `T`, `U`
///   are unchanged (the blocks have too close eigenvalues to be swapped stably).
///   A 2x2 block that comes out with real eigenvalues is split by one Givens
///   rotation, so every remaining 2x2 block holds a complex-conjugate pair.
/// - `schur_reorder` (the idea of LAPACK `dtrsen`): move every block whose
///   eigenvalues satisfy a predicate to the leading part of `T`, keeping the order
///   among the selected blocks, by repeated adjacent swaps (bubble up).
///
/// Both functions update `T` and the accumulated orthogonal factor `U` so that
/// `A = U T U'` stays true to rounding; they allocate nothing (all small work
/// arrays are fixed-size with a maximum of 4 x 4) for every size of `T`.

#include <Eigen/Core>
#include <Eigen/Jacobi>
#include <Eigen/LU>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief Real and imaginary part of one eigenvalue of a diagonal block of a real Schur form.
template <typename Scalar>
struct SchurEigenvalue {
  Scalar real;  ///< real part
  Scalar imag;  ///< imaginary part (>= 0; the conjugate belongs to the same 2x2 block)
};

/// \brief Size (1 or 2) of the diagonal block of quasi-triangular `t` starting at row `i`.
/// \param[in] t quasi-upper-triangular matrix (n x n), exact zeros between blocks
/// \param[in] i first row of the block (0 <= i < n)
template <typename Derived>
Index schur_block_size(const Eigen::MatrixBase<Derived>& t, Index i) noexcept {
  return (i + 1 < t.rows() && t.coeff(i + 1, i) != typename Derived::Scalar(0)) ? 2 : 1;
}

/// \brief Eigenvalue (with non-negative imaginary part) of the block of size `p` at `i`.
template <typename Derived>
SchurEigenvalue<typename Derived::Scalar> schur_block_eigenvalue(const Eigen::MatrixBase<Derived>& t,
                                                                 Index i, Index p) noexcept {
  using S = typename Derived::Scalar;
  if (p == 1) return {t.coeff(i, i), S(0)};
  const S a = t.coeff(i, i), b = t.coeff(i, i + 1), c = t.coeff(i + 1, i), d = t.coeff(i + 1, i + 1);
  const S half_tr = S(0.5) * (a + d);
  const S disc = S(0.25) * (a - d) * (a - d) + b * c;
  if (disc >= S(0)) return {half_tr + std::sqrt(disc), S(0)};  // real pair (not standardised)
  return {half_tr, std::sqrt(-disc)};
}

namespace detail {

/// If the 2x2 block at `i` has real eigenvalues, triangularise it by one Givens
/// rotation applied to `t` (rows and columns) and to `u` (columns), and zero its
/// sub-diagonal entry. Complex blocks are left as they are.
template <typename DT, typename DU>
void split_real_2x2(Eigen::MatrixBase<DT>& t, Eigen::MatrixBase<DU>& u, Index i) {
  using S = typename DT::Scalar;
  const S a = t(i, i), b = t(i, i + 1), c = t(i + 1, i), d = t(i + 1, i + 1);
  const S disc = S(0.25) * (a - d) * (a - d) + b * c;
  if (disc < S(0)) return;
  // Eigenvalue lambda and an eigenvector v of [a b; c d]; the rotation whose first
  // column is v / |v| makes the block upper triangular (as in Eigen's splitOffTwoRows).
  const S half = S(0.5) * (a - d);
  const S root = std::sqrt(disc);
  const S lambda = d + (half >= S(0) ? half + root : half - root);  // larger |lambda - d|
  S v0 = b, v1 = lambda - a;
  if (std::abs(lambda - d) + std::abs(c) > std::abs(v0) + std::abs(v1)) {
    v0 = lambda - d;
    v1 = c;
  }
  if (v0 == S(0) && v1 == S(0)) {  // block is already a multiple of I
    t(i + 1, i) = S(0);
    return;
  }
  Eigen::JacobiRotation<S> rot;
  rot.makeGivens(v0, v1);
  t.applyOnTheLeft(i, i + 1, rot.adjoint());
  t.applyOnTheRight(i, i + 1, rot);
  u.applyOnTheRight(i, i + 1, rot);
  t(i + 1, i) = S(0);
}

}  // namespace detail

/// \brief Swap the adjacent diagonal blocks at rows `j` (size `p`) and `j + p` (size `q`)
/// of the real Schur form `T`, updating the Schur vectors `U` (see file comment).
///
/// \tparam DT, DU  Eigen matrix types (any size, fixed or Dynamic)
/// \param[in,out] t quasi-upper-triangular `T` (n x n); on Success the block of size `q`
///                  occupies rows `j..j+q-1`
/// \param[in,out] u orthogonal factor (k x n, usually n x n): `u <- u Qs`
/// \param[in]     j first row of the upper block
/// \param[in]     p size of the upper block (1 or 2)
/// \param[in]     q size of the lower block (1 or 2)
/// \return Success; NumericalFailure when the swap would be unstable (T, U unchanged)
template <typename DT, typename DU>
#if defined(__GNUC__) || defined(__clang__)
__attribute__((noinline))
#endif
Status schur_swap_blocks(Eigen::MatrixBase<DT>& t, Eigen::MatrixBase<DU>& u, Index j, Index p, Index q) {
  using S = typename DT::Scalar;
  using Small = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, 0, 4, 4>;
  const Index n = t.rows();
  const Index k = p + q;
  assert(p >= 1 && p <= 2 && q >= 1 && q <= 2 && j >= 0 && j + k <= n && "schur_swap_blocks: bad blocks");

  // Sylvester equation T11 X - X T22 = T12 as (I_q (x) T11 - T22' (x) I_p) vec(X) = vec(T12).
  Small kron = Small::Zero(p * q, p * q);
  Eigen::Matrix<S, Eigen::Dynamic, 1, 0, 4, 1> rhs(p * q), x(p * q);
  for (Index c = 0; c < q; ++c)
    for (Index r = 0; r < p; ++r) {
      const Index row = c * p + r;
      rhs(row) = t(j + r, j + p + c);
      for (Index cc = 0; cc < p; ++cc) kron(row, c * p + cc) += t(j + r, j + cc);   // T11 X
      for (Index rr = 0; rr < q; ++rr) kron(row, rr * p + r) -= t(j + p + rr, j + p + c);  // -X T22
    }
  Eigen::FullPivLU<Small> lu(kron);
  if (!lu.isInvertible()) return Status::NumericalFailure;  // equal eigenvalues: nothing to swap
  x = lu.solve(rhs);
  if (!std::isfinite(x.squaredNorm())) return Status::NumericalFailure;

  // QR of [-X; I_q] (k x q) by Givens rotations; qs accumulates the orthogonal factor.
  Small m = Small::Zero(k, q);
  for (Index c = 0; c < q; ++c) {
    for (Index r = 0; r < p; ++r) m(r, c) = -x(c * p + r);
    m(p + c, c) = S(1);
  }
  Small qs = Small::Identity(k, k);
  for (Index c = 0; c < q; ++c)
    for (Index r = k - 1; r > c; --r) {
      if (m(r, c) == S(0)) continue;
      Eigen::JacobiRotation<S> rot;
      rot.makeGivens(m(r - 1, c), m(r, c));
      m.applyOnTheLeft(r - 1, r, rot.adjoint());
      qs.applyOnTheRight(r - 1, r, rot);
      m(r, c) = S(0);
    }

  // Trial swap on the k x k diagonal block and the stability test of Bai & Demmel.
  Small d = t.block(j, j, k, k);
  Small tmp(k, k), dn(k, k);
  tmp.noalias() = qs.transpose() * d;
  dn.noalias() = tmp * qs;
  const S dnorm = d.cwiseAbs().maxCoeff();
  const S thresh = std::max(S(10) * std::numeric_limits<S>::epsilon() * dnorm,
                            std::numeric_limits<S>::min());
  if (!(dn.block(q, 0, p, q).cwiseAbs().maxCoeff() <= thresh)) return Status::NumericalFailure;

  // Accepted: apply to the full rows / columns of T and to U.
  for (Index c = j; c < n; c += 4) {  // rows j..j+k-1, columns j..n-1, in chunks of 4
    const Index w = std::min<Index>(4, n - c);
    Small blk = t.block(j, c, k, w);
    t.block(j, c, k, w).noalias() = qs.transpose() * blk;
  }
  for (Index r = 0; r < j + k; r += 4) {  // rows 0..j+k-1, columns j..j+k-1
    const Index h = std::min<Index>(4, j + k - r);
    Small blk = t.block(r, j, h, k);
    t.block(r, j, h, k).noalias() = blk * qs;
  }
  for (Index r = 0; r < u.rows(); r += 4) {
    const Index h = std::min<Index>(4, u.rows() - r);
    Small blk = u.block(r, j, h, k);
    u.block(r, j, h, k).noalias() = blk * qs;
  }
  t.block(j + q, j, p, q).setZero();
  if (q == 2) detail::split_real_2x2(t, u, j);
  else if (p == 2) t(j + 1, j) = S(0);  // q == 1: below the new 1x1 block
  if (p == 2) detail::split_real_2x2(t, u, j + q);
  return Status::Success;
}

/// \brief Move every diagonal block of `T` whose eigenvalue satisfies `select` to the
/// leading rows, by adjacent swaps (the reordering of LAPACK `dtrsen`).
///
/// \tparam DT, DU   Eigen matrix types (any size)
/// \tparam Select   callable `bool(SchurEigenvalue<Scalar>)`
/// \param[in,out] t       real Schur form (n x n) with exact zeros between blocks
/// \param[in,out] u       Schur vectors (n x n), updated so that `A = U T U'` holds
/// \param[in]     select  predicate on a block's eigenvalue (the pair is kept together)
/// \param[out]    selected number of eigenvalues in the leading block after reordering
/// \return Success, or NumericalFailure when a swap failed its stability test
///         (T and U then hold a valid but partially reordered Schur form)
template <typename DT, typename DU, typename Select>
Status schur_reorder(Eigen::MatrixBase<DT>& t, Eigen::MatrixBase<DU>& u, Select select, Index& selected) {
  const Index n = t.rows();
  // Eigen's RealSchur leaves exact zeros between blocks; make sure below the
  // sub-diagonal is zero and that every 2x2 block holds a complex pair.
  for (Index c = 0; c + 2 < n; ++c) t.col(c).tail(n - c - 2).setZero();
  for (Index i = 0; i + 1 < n;) {
    if (t(i + 1, i) != typename DT::Scalar(0)) {
      detail::split_real_2x2(t, u, i);
      i += schur_block_size(t, i);
    } else {
      ++i;
    }
  }
  Index ks = 0;  // first row after the selected leading part
  Index i = 0;
  while (i < n) {
    const Index size = schur_block_size(t, i);
    if (select(schur_block_eigenvalue(t, i, size))) {
      Index here = i, cur = size;
      while (here > ks) {
        const Index prev = (here >= 2 && t(here - 1, here - 2) != typename DT::Scalar(0)) ? 2 : 1;
        const Status s = schur_swap_blocks(t, u, here - prev, prev, cur);
        if (s != Status::Success) {
          selected = ks;
          return s;
        }
        here -= prev;
        cur = schur_block_size(t, here);
        if (cur == 1 && size == 2) cur = 2;  // a split pair stays together (both 1x1 now)
      }
      ks += size;
    }
    i += size;
  }
  selected = ks;
  return Status::Success;
}

}  // namespace rtoc
