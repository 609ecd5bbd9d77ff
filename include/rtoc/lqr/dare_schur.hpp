#pragma once
/// \file
/// \brief Run-time-sized part of the DARE solver: the ordered-Schur method on the
/// Cayley-transformed extended pencil, the PBH stabilisability test and the closed-loop
/// spectral radius.
///
/// These are the rarely-run (fallback, diagnostics) or size-(2n+m) parts of
/// `rtoc::DareSolver`. They work on `Eigen::Dynamic` matrices allocated once in the
/// constructor, so the eigenvalue machinery (Hessenberg reduction, Francis QR, LU of
/// the (2n+m) pencil) is compiled once per scalar type instead of once per (NX, NU)
/// pair — with fixed sizes each instantiation of Eigen's RealSchur + LU costs ~15 s of
/// -O3 compile time and ~0.5 GB, for no run-time gain at these sizes. The hot path of
/// the solver (Doubling, gain, residual) stays on fixed-size types in dare.hpp.
///
/// Nothing here allocates after construction (tested with the counting allocator):
/// Eigen's RealSchur evaluates its Householder sequence into its own workspace,
/// PartialPivLU factorises in place, and the conditioning checks use the pivots of the
/// LU (`lu_pivot_ratio`) instead of `PartialPivLU::rcond()`, which allocates two
/// work vectors for Dynamic sizes.
///
/// Math (see dare.hpp for the sources):
/// ```
///       [ A   0   B ]        [ I   0   0 ]
///   L = [-Q   I  -S ],   M = [ 0   A'  0 ],     T = (L + M)^-1 (L - M)  or  (L - M)^-1 (L + M)
///       [ S'  0   R ]        [ 0  -B'  0 ]
///   T = U Ts U' (real Schur, stable block first),  [X1; X2; X3] = first n columns of U,
///   P = X2 X1^-1,  computed as the solve X1' P = X2'.
/// ```

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/lqr/schur_reorder.hpp"

namespace rtoc {
namespace detail {

/// \brief Lower bound of the condition number of a PartialPivLU factor, from its pivots:
/// `min |U_ii| / max |U_ii|` (0 when singular or non-finite). Cheap, allocation-free; a
/// value near eps means the matrix is numerically singular.
template <typename Lu>
typename Lu::Scalar lu_pivot_ratio(const Lu& lu) {
  using S = typename Lu::Scalar;
  const auto d = lu.matrixLU().diagonal();
  S lo = std::numeric_limits<S>::infinity(), hi(0);
  for (Index i = 0; i < d.size(); ++i) {
    const S v = std::abs(d(i));
    if (!std::isfinite(v)) return S(0);
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  return hi > S(0) ? lo / hi : S(0);
}

/// \brief Dynamic-size workspace of the DARE Schur method, PBH test and spectral radius.
/// \tparam Scalar float or double
template <typename Scalar>
class DareDenseWork {
 public:
  using MatX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Complex = std::complex<Scalar>;
  using CMatX = Eigen::Matrix<Complex, Eigen::Dynamic, Eigen::Dynamic>;

  /// \param[in] n state size, \param[in] m input size (both > 0)
  DareDenseWork(Index n, Index m)
      : n_(n), m_(m),
        a_(n, n), b_(n, m), q_(n, n), r_(m, m), s_(n, m), p_(n, n), acl_(n, n),
        l_(2 * n + m, 2 * n + m), mm_(2 * n + m, 2 * n + m), t_(2 * n + m, 2 * n + m),
        u_(2 * n + m, 2 * n + m), lu_big_(2 * n + m), hess_(2 * n + m), schur_(2 * n + m), lu_x1_(n),
        x2t_(n, n), hess_n_(n), schur_n_(n), work_(2 * n + m), eig_(n), joint_(n + m, n + m), done_(n + m),
        pbh_(n, n + m) {
    a_.setZero();
    b_.setZero();
    q_.setZero();
    r_.setZero();
    s_.setZero();
    p_.setZero();
    acl_.setZero();
  }

  // Inputs (assign before the call that uses them; sizes must not change).
  MatX& a() noexcept { return a_; }    ///< A (n x n)
  MatX& b() noexcept { return b_; }    ///< B (n x m)
  MatX& q() noexcept { return q_; }    ///< Q (n x n), scaled
  MatX& r() noexcept { return r_; }    ///< R (m x m), scaled
  MatX& s() noexcept { return s_; }    ///< S (n x m), scaled
  MatX& acl() noexcept { return acl_; }  ///< A - B K for `spectral_radius()`
  /// \brief Solution of the last successful `schur_solve()` (n x n, symmetrised).
  const MatX& p() const noexcept { return p_; }

  /// \brief Stabilising solution from the ordered Schur form of the Cayley-transformed
  /// extended pencil built from a(), b(), q(), r(), s(). Writes p() only on Success.
  /// \param[out] swaps number of adjacent block swaps performed
  /// \return Success; NumericalFailure when both Cayley matrices L +- M are singular, a
  ///         swap fails its stability test, the stable subspace does not have dimension
  ///         n (eigenvalues on the unit circle) or X1 is singular.
  Status schur_solve(int& swaps) {
    swaps = 0;
    const Index n = n_, m = m_;
    l_.setZero();
    mm_.setZero();
    l_.block(0, 0, n, n) = a_;
    l_.block(0, 2 * n, n, m) = b_;
    l_.block(n, 0, n, n) = -q_;
    l_.block(n, n, n, n).diagonal().setOnes();
    l_.block(n, 2 * n, n, m) = -s_;
    l_.block(2 * n, 0, m, n) = s_.transpose();
    l_.block(2 * n, 2 * n, m, m) = r_;
    mm_.block(0, 0, n, n).diagonal().setOnes();
    mm_.block(n, n, n, n) = a_.transpose();
    mm_.block(2 * n, n, m, n) = -b_.transpose();
    // Cayley transform with the better-conditioned of L + M and L - M (pivot ratio).
    t_ = l_ + mm_;
    lu_big_.compute(t_);
    const Scalar rc_plus = lu_pivot_ratio(lu_big_);
    t_ = l_ - mm_;
    lu_big_.compute(t_);
    const Scalar rc_minus = lu_pivot_ratio(lu_big_);
    if (!(std::max(rc_plus, rc_minus) > Scalar(10) * eps())) return Status::NumericalFailure;
    if (rc_plus >= rc_minus) {
      t_ = l_ + mm_;
      lu_big_.compute(t_);
      u_ = l_ - mm_;
    } else {
      u_ = l_ + mm_;  // lu_big_ already holds L - M
    }
    t_ = lu_big_.solve(u_);
    if (!all_finite_(t_)) return Status::NumericalFailure;
    if (!(real_schur(t_, hess_, schur_, u_, /*want_u=*/true) > Scalar(0))) return Status::NumericalFailure;
    Index selected = 0;
    int tested = 0;
    const auto stable = [&tested](const SchurEigenvalue<Scalar>& ev) {
      ++tested;
      return ev.real < Scalar(0);
    };
    const Status so = schur_reorder(t_, u_, stable, selected);
    swaps = tested;
    if (so != Status::Success) return so;
    if (selected != n) return Status::NumericalFailure;  // eigenvalues on / near the unit circle
    // P X1 = X2  <=>  X1' P = X2'  (P symmetric).
    lu_x1_.compute(u_.block(0, 0, n, n).transpose());
    if (!(lu_pivot_ratio(lu_x1_) > Scalar(10) * eps())) return Status::NumericalFailure;
    x2t_ = u_.block(n, 0, n, n).transpose();
    acl_ = lu_x1_.solve(x2t_);  // acl_ used as scratch: P'
    if (!all_finite_(acl_)) return Status::NumericalFailure;
    p_ = Scalar(0.5) * (acl_ + acl_.transpose());
    return Status::Success;
  }

  /// \brief PSD test of the joint weight `J = [Q S; S' R]` (from q(), s(), r()).
  ///
  /// Symmetric Gaussian elimination with complete (diagonal) pivoting, i.e. the
  /// pivoted Cholesky factorisation used to decide semidefiniteness (Higham, Accuracy
  /// and Stability of Numerical Algorithms, 2nd ed., Sec. 10.3): at each step the
  /// largest remaining diagonal entry of the Schur complement is the pivot. A PSD
  /// matrix never shows a pivot below -tolerance, and once the largest remaining
  /// diagonal entry is <= tolerance every remaining entry is bounded by it
  /// (|a_ij| <= sqrt(a_ii a_jj)); an indefinite matrix violates one of the two.
  /// Eigen's LDLT is not used: it reports a zero pivot followed by a non-zero one as a
  /// numerical issue (e.g. for the singular Q = [1 2; 2 4] of the DAREX examples).
  /// \param[in] tolerance absolute threshold on the (scaled, max entry 1) data
  bool weights_psd(Scalar tolerance) {
    const Index nj = n_ + m_;
    joint_.topLeftCorner(n_, n_) = q_;
    joint_.topRightCorner(n_, m_) = s_;
    joint_.bottomLeftCorner(m_, n_) = s_.transpose();
    joint_.bottomRightCorner(m_, m_) = r_;
    for (Index i = 0; i < nj; ++i) done_(i) = 0;
    for (Index k = 0; k < nj; ++k) {
      Index p = -1;
      Scalar dmax = -std::numeric_limits<Scalar>::infinity();
      for (Index i = 0; i < nj; ++i)
        if (!done_(i) && joint_(i, i) > dmax) {
          dmax = joint_(i, i);
          p = i;
        }
      if (!(dmax > tolerance)) {  // remaining Schur complement must be ~0
        for (Index j = 0; j < nj; ++j) {
          if (done_(j)) continue;
          if (!(joint_(j, j) >= -tolerance)) return false;
          for (Index i = 0; i < nj; ++i)
            if (!done_(i) && !(std::abs(joint_(i, j)) <= Scalar(10) * tolerance)) return false;
        }
        return true;
      }
      done_(p) = 1;
      const Scalar inv = Scalar(1) / dmax;
      for (Index j = 0; j < nj; ++j) {
        if (done_(j)) continue;
        const Scalar f = joint_(j, p) * inv;
        for (Index i = 0; i < nj; ++i)
          if (!done_(i)) joint_(i, j) -= f * joint_(i, p);
      }
    }
    return true;
  }

  /// \brief Spectral radius of acl() (its real Schur form, no vectors).
  /// \param[out] rho spectral radius, written on Success
  /// \return Success or NumericalFailure (QR iteration did not converge)
  Status spectral_radius(Scalar& rho) {
    const Index count = eigenvalues(acl_);
    if (count < 0) return Status::NumericalFailure;
    Scalar r(0);
    for (Index i = 0; i < count; ++i) r = std::max(r, Scalar(std::abs(eig_(i))));
    rho = r;
    return Status::Success;
  }

  /// \brief PBH test of (a(), b()) at every eigenvalue of A with `|lambda| >= 1 - sqrt(eps)`:
  /// the rows of `[A - lambda I, B]` must be linearly independent.
  ///
  /// Rank test by modified Gram-Schmidt with row pivoting and one re-orthogonalisation:
  /// the k-th pivot norm is the distance of the chosen row from the span of the previous
  /// ones, an upper bound of the smallest singular value within a modest factor.
  /// \param[in] rank_tolerance relative pivot threshold (times max(1, ||[A B]||_F))
  /// \return false when some unstable mode is uncontrollable; true otherwise (also when
  ///         the eigenvalues of A cannot be computed: the caller keeps its own status)
  bool stabilizable(Scalar rank_tolerance) {
    const Index count = eigenvalues(a_);
    if (count < 0) return true;
    const Scalar ab_norm = std::sqrt(a_.squaredNorm() + b_.squaredNorm());
    const Scalar tol = rank_tolerance * std::max(Scalar(1), ab_norm);
    const Scalar edge = Scalar(1) - std::sqrt(eps());
    for (Index i = 0; i < count; ++i)
      if (std::abs(eig_(i)) >= edge && !pbh_full_rank(eig_(i), tol)) return false;
    return true;
  }

 private:
  static Scalar eps() noexcept { return std::numeric_limits<Scalar>::epsilon(); }
  static bool all_finite_(const MatX& x) { return std::isfinite(x.squaredNorm()) || x.size() == 0; }

  /// Eigenvalues of the n x n matrix `m` into `eig_`, one per real eigenvalue and one
  /// (imaginary part > 0) per complex-conjugate pair, from its real Schur form (the
  /// second root of a 2x2 block with real eigenvalues comes from the trace).
  /// \return the number stored, or -1 when the QR iteration failed or m is not finite
  Index eigenvalues(const MatX& m) {
    x2t_ = m;
    // want_u = false: the Schur-vector argument (acl_) is not touched
    const Scalar scale = real_schur(x2t_, hess_n_, schur_n_, acl_, /*want_u=*/false);
    if (!(scale > Scalar(0))) return -1;
    const MatX& t = x2t_;
    Index count = 0;
    for (Index i = 0; i < n_;) {
      const Index sz = schur_block_size(t, i);
      const SchurEigenvalue<Scalar> ev = schur_block_eigenvalue(t, i, sz);
      eig_(count++) = scale * Complex(ev.real, ev.imag);
      if (sz == 2 && !(ev.imag > Scalar(0)))  // real pair in a non-standardised block
        eig_(count++) = scale * Complex(t(i, i) + t(i + 1, i + 1) - ev.real, Scalar(0));
      i += sz;
    }
    return count;
  }

  /// Real Schur form of `x / scale` (scale = max |x_ij|) in place: on return `x` holds
  /// the quasi-triangular factor of the *scaled* matrix and, if `want_u`, `u` the Schur
  /// vectors. Same steps as `Eigen::RealSchur::compute` (Hessenberg reduction, then
  /// Francis QR via `computeFromHessenberg`), but the Householder sequence is
  /// accumulated reflector by reflector into `u`: Eigen's blocked accumulation (used
  /// from 48 rows on) allocates a triangular factor on every call.
  /// \return the scale (> 0), or 0 when the QR iteration failed or x is not finite
  template <typename Hess, typename Schur>
  Scalar real_schur(MatX& x, Hess& hess, Schur& schur, MatX& u, bool want_u) {
    const Index n = x.rows();
    Scalar scale = x.cwiseAbs().maxCoeff();
    if (!std::isfinite(scale)) return Scalar(0);
    if (scale == Scalar(0)) scale = Scalar(1);
    x /= scale;
    hess.compute(x);
    x = hess.matrixH();
    if (want_u) {
      u.setIdentity();
      const auto& packed = hess.packedMatrix();
      for (Index k = n - 2; k >= 0; --k) {
        const Index corner = n - k - 1;
        u.bottomRightCorner(corner, corner)
            .applyHouseholderOnTheLeft(packed.col(k).tail(corner - 1), hess.householderCoefficients().coeff(k),
                                       work_.data());
      }
    }
    schur.computeFromHessenberg(x, u, want_u);
    if (schur.info() != Eigen::Success) return Scalar(0);
    x = schur.matrixT();
    if (want_u) u = schur.matrixU();
    return scale;
  }

  bool pbh_full_rank(Complex lambda, Scalar tol) {
    pbh_.leftCols(n_) = a_.template cast<Complex>();
    for (Index i = 0; i < n_; ++i) pbh_(i, i) -= lambda;
    pbh_.rightCols(m_) = b_.template cast<Complex>();
    for (Index k = 0; k < n_; ++k) {
      Index best = k;
      Scalar best_norm(-1);
      for (Index j = k; j < n_; ++j) {
        const Scalar nj = pbh_.row(j).norm();
        if (nj > best_norm) {
          best_norm = nj;
          best = j;
        }
      }
      if (best != k) pbh_.row(k).swap(pbh_.row(best));
      if (!(best_norm > tol)) return false;
      pbh_.row(k) /= best_norm;
      for (int pass = 0; pass < 2; ++pass)
        for (Index j = k + 1; j < n_; ++j) {
          const Complex coef = pbh_.row(k).dot(pbh_.row(j));  // q_k^H r_j (Eigen conjugates the left)
          pbh_.row(j) -= coef * pbh_.row(k);
        }
    }
    return true;
  }

  Index n_, m_;
  MatX a_, b_, q_, r_, s_, p_, acl_;
  MatX l_, mm_, t_, u_;
  Eigen::PartialPivLU<MatX> lu_big_;
  Eigen::HessenbergDecomposition<MatX> hess_;
  Eigen::RealSchur<MatX> schur_;
  Eigen::PartialPivLU<MatX> lu_x1_;
  MatX x2t_;
  Eigen::HessenbergDecomposition<MatX> hess_n_;
  Eigen::RealSchur<MatX> schur_n_;
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> work_;
  Eigen::Matrix<Complex, Eigen::Dynamic, 1> eig_;
  MatX joint_;
  Eigen::Matrix<unsigned char, Eigen::Dynamic, 1> done_;
  CMatX pbh_;
};

}  // namespace detail
}  // namespace rtoc
