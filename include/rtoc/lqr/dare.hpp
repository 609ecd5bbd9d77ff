#pragma once
/// \file
/// \brief Discrete algebraic Riccati equation (DARE): fixed-point iteration, structured
/// doubling and the ordered-Schur method on the extended pencil.
///
/// Problem: for `x+ = A x + B u` and the cost `sum x'Qx + 2 x'Su + u'Ru`, find the
/// stabilising symmetric `P` of
/// ```
///   P = A'PA - (A'PB + S)(R + B'PB)^-1 (B'PA + S') + Q,     K = (R + B'PB)^-1 (B'PA + S'),
/// ```
/// so that `u = -K x` is the infinite-horizon LQR law and `rho(A - BK) < 1`.
///
/// Math-to-code map (n = nx, m = nu; sigma = cost scale, see below):
/// | math                                   | code                                      |
/// |----------------------------------------|-------------------------------------------|
/// | sigma = max(max|Q|, max|S|, max|R|)    | `scale_` (Q, S, R divided by it; P * it)   |
/// | [Q S; S' R] >= 0                       | `DareDenseWork::weights_psd()`: LDLT pivots >= -tol |
/// | Iterative: P0 = Q, P+ = Riccati map(P) | `solve_iterative()`                       |
/// | SDA: A0 = A - B R^-1 S', G0 = B R^-1 B', H0 = Q - S R^-1 S' | `solve_doubling()`   |
/// | W = I + G H, A+ = A W^-1 A             | `lu_w_`, `v_ = W^-1 [A G]`, `ak_`         |
/// | G+ = G + A W^-1 G A', H+ = H + A'H W^-1 A | `v2_ = W^-1 G`, `g_`, `h_`              |
/// | extended pencil L - lambda M (2n+m)    | `DareDenseWork::schur_solve()` (dare_schur.hpp) |
/// | Cayley T = (L +- M)^-1 (L -+ M)         | `lu_big_`, `t_` there                      |
/// | ordered real Schur T = U Ts U'          | `Eigen::RealSchur` + `schur_reorder`      |
/// | P = X2 X1^-1 (first n Schur vectors)    | `lu_x1_` on X1', then transpose            |
/// | K, residual, cond(R + B'PB)            | `finish()` with `chol_h_`                  |
/// | rounding of the residual <= max(1, |P|) | `residual_certifies()`                    |
/// | rho(A - BK)                            | `DareDenseWork::spectral_radius()`        |
/// | PBH: rank[A - lambda I, B] < n, |lambda| >= 1 | `DareDenseWork::stabilizable()`    |
///
/// Algorithms implemented:
/// - **Iterative**: value iteration `P_{k+1} = Ric(P_k)` from `P_0 = Q`; converges
///   linearly with rate `rho(A - BK)^2` (Bertsekas, Dynamic Programming and Optimal
///   Control, Vol. I, Sec. 4.1). Reference only: slow when `rho(A - BK)` is near 1.
/// - **Doubling**: the structured doubling algorithm, SDA-1 of Chu, Fan, Lin & Wang,
///   "Structure-preserving algorithms for periodic discrete-time algebraic Riccati
///   equations", Int. J. Control 77 (2004) 767-788, Sec. 2 (also Lin & Xu, SIAM J.
///   Matrix Anal. Appl. 28 (2006) 26-39): `H_k -> P` quadratically,
///   `||H_k - P|| = O(rho(A - BK)^(2^(k+1)))`. It needs `R^-1` (the cross term is removed
///   by `A <- A - B R^-1 S'`, `Q <- Q - S R^-1 S'`), no inverse of `A`.
/// - **Schur**: the stable deflating subspace of the extended (2n+m) pencil of
///   Van Dooren, "A generalized eigenvalue approach for solving Riccati equations",
///   SIAM J. Sci. Stat. Comput. 2 (1981) 121-135, and Arnold & Laub, Proc. IEEE 72
///   (1984) 1746-1754 (the pencil SLICOT SB02OD uses):
///   ```
///         [ A   0   B ]          [ I   0   0 ]
///     L = [-Q   I  -S ],     M = [ 0   A'  0 ],   L z = lambda M z,  z = (x, lambda, u)
///         [ S'  0   R ]          [ 0  -B'  0 ]
///   ```
///   Its stable subspace is spanned by `[I; P; -K]`. It needs neither `A^-1` nor `R^-1`.
///   Instead of the QZ algorithm (Eigen's RealQZ has no reordering), the pencil is
///   mapped by a Cayley transform to one matrix with the same invariant subspaces:
///   `T = (L + M)^-1 (L - M)` (eigenvalues `mu = (lambda - 1)/(lambda + 1)`) or
///   `T = (L - M)^-1 (L + M)` (`mu = (lambda + 1)/(lambda - 1)`), whichever of `L +- M`
///   has the larger reciprocal condition estimate; both map `|lambda| < 1` to
///   `Re mu < 0` and the m + (number of infinite) eigenvalues at infinity to `mu = 1`.
///   The real Schur form of `T` (Eigen) is reordered by `schur_reorder` (stable block
///   first), and `P = X2 X1^-1` from the first n Schur vectors. Limitation: the
///   transform needs `L + M` or `L - M` well conditioned, i.e. no pencil eigenvalue close
///   to both +1 and -1; those lie on the unit circle, where no stabilising solution
///   exists anyway. `Automatic` uses it as the fallback of Doubling.
///
/// Scaling: P is linear in (Q, S, R) jointly, so the data are divided by
/// `sigma = max(max|Q|, max|S|, max|R|)` before solving and P is multiplied back; K
/// is invariant. This makes all tolerances relative and handles cost weights of any
/// magnitude (e.g. Q ~ 1e10). State/input balancing is not done; a result whose
/// residual cannot be evaluated to better than |P| (a state scaled so badly that A'PA
/// and G'K cancel from ~|P| / eps) is NumericalFailure, see `residual_certifies()`.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/linalg.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/lqr/dare_schur.hpp"
#include "rtoc/lqr/schur_reorder.hpp"

// Keeps each algorithm a separate function: one fully inlined solve() per size
// instantiation is slow to compile and no faster to run.
#if defined(__GNUC__) || defined(__clang__)
#define RTOC_LQR_NOINLINE __attribute__((noinline))
#else
#define RTOC_LQR_NOINLINE
#endif

namespace rtoc {

/// \brief Which DARE algorithm `DareSolver::solve` runs (see dare.hpp file comment).
enum class DareMethod : std::uint8_t {
  Automatic,  ///< Doubling; on any failure (singular R, no convergence, residual above
              ///< `accept_residual`, not stabilising) the Schur method; best result wins
  Doubling,   ///< structured doubling (SDA); needs R positive definite
  Schur,      ///< ordered Schur form of the Cayley-transformed extended pencil; R may be singular
  Iterative,  ///< fixed-point (value) iteration from P0 = Q; needs R + B'P_kB positive definite
};

/// \brief Name of a DareMethod (never null).
constexpr const char* to_string(DareMethod m) noexcept {
  switch (m) {
    case DareMethod::Automatic: return "Automatic";
    case DareMethod::Doubling: return "Doubling";
    case DareMethod::Schur: return "Schur";
    case DareMethod::Iterative: return "Iterative";
  }
  return "Unknown";
}

/// \brief Settings of the DARE solvers. Plain aggregate; `validate()` checks ranges.
/// \tparam Scalar float or double
template <typename Scalar>
struct DareSettings {
  static constexpr Scalar kEps = std::numeric_limits<Scalar>::epsilon();  ///< machine epsilon of Scalar

  /// Algorithm (default: Doubling with Schur fallback).
  DareMethod method = DareMethod::Automatic;
  /// Relative stopping tolerance of Doubling and Iterative, > 0:
  /// stop when `||P_{k+1} - P_k||_inf <= tolerance * (1 + ||P_{k+1}||_inf)` (scaled data).
  /// Default 100 eps (2.2e-14 in double, 1.2e-5 in float).
  Scalar tolerance = Scalar(100) * kEps;
  /// Iteration cap of the doubling algorithm, >= 1 (each iteration doubles the horizon:
  /// 60 iterations cover 2^60 steps, enough unless rho(A - BK) is within ~1e-17 of 1).
  int max_doubling_iterations = 60;
  /// Iteration cap of the fixed-point iteration, >= 1.
  int max_iterations = 100000;
  /// Relative tolerance of the symmetry test of Q and R (see `rtoc::is_symmetric`), >= 0.
  Scalar symmetry_tolerance = Scalar(1e3) * kEps;
  /// PSD test of [Q S; S' R] (after scaling to max entry 1): no pivot of its diagonally
  /// pivoted Cholesky below -psd_tolerance, remainder ~0 (see DareDenseWork::weights_psd),
  /// >= 0. Default 100 eps.
  Scalar psd_tolerance = Scalar(100) * kEps;
  /// Automatic: a Doubling result with relative residual above this triggers the
  /// Schur fallback (> 0). Default sqrt(eps) (1.5e-8 double).
  Scalar accept_residual = std::sqrt(kEps);
  /// Every method: a result is a Success only if its residual, relative to
  /// `max(||P||_F, largest weight entry)`, is at most
  /// `max(max_residual, 10 x` the rounding bound of the residual's evaluation`)` (see
  /// `DareSolver::residual_certifies`), > 0. Default eps^(1/4) (1.2e-4 double, 1.9e-2
  /// float): a floor that only rejects results that are no solution (fuzz_dare: a
  /// Doubling P 27 % off, residual 0.96, for A ~ 2e6 with B ~ 0.18).
  Scalar max_residual = std::sqrt(std::sqrt(kEps));
  /// PBH test: a pivot of the row-pivoted Gram-Schmidt of `[A - lambda I, B]` below
  /// `rank_tolerance * max(1, ||[A B]||_F)` counts as uncontrollable, > 0. Default
  /// sqrt(eps). Only consulted after a failure.
  Scalar rank_tolerance = Scalar(std::sqrt(kEps));
  /// Compute rho(A - BK) and reject non-stabilising results (NumericalFailure /
  /// NotStabilizable). Off saves one n x n real Schur form; the result's
  /// `spectral_radius` is then NaN.
  bool verify_stability = true;

  /// \brief Success, or InvalidInput when a field is out of range or NaN.
  Status validate() const noexcept {
    const bool good = tolerance > Scalar(0) && max_doubling_iterations >= 1 && max_iterations >= 1 &&
                      symmetry_tolerance >= Scalar(0) && psd_tolerance >= Scalar(0) &&
                      accept_residual > Scalar(0) && max_residual > Scalar(0) && rank_tolerance > Scalar(0) &&
                      std::isfinite(tolerance) && std::isfinite(symmetry_tolerance) &&
                      std::isfinite(psd_tolerance) && std::isfinite(accept_residual) &&
                      std::isfinite(max_residual) &&
                      std::isfinite(rank_tolerance);
    return good ? Status::Success : Status::InvalidInput;
  }
};

/// \brief Result of a DARE solve.
///
/// `P`, `K`, `residual`, `spectral_radius`, `condition` describe the last *successful*
/// solve (they are untouched by a failing one); `status`, `iterations` and `method`
/// describe the last call.
/// \tparam Scalar float or double
/// \tparam NX, NU state and input sizes (fixed or Dynamic)
template <typename Scalar, int NX, int NU>
struct DareResult {
  SqMat<Scalar, NX> P;    ///< stabilising solution (nx x nx), symmetric PSD
  Mat<Scalar, NU, NX> K;  ///< gain (nu x nx), `u = -K x`
  Status status = Status::InvalidInput;  ///< outcome of the last call
  int iterations = 0;     ///< iterations of the last call (Schur: number of block swaps)
  /// relative residual `||A'PA - P - (A'PB+S)(R+B'PB)^-1(B'PA+S') + Q||_F / max(1, ||P||_F)`
  Scalar residual = std::numeric_limits<Scalar>::quiet_NaN();
  /// closed-loop spectral radius rho(A - BK) (< 1 - 64 eps: closer to the unit circle is
  /// rejected; at or above 1 - sqrt(eps) only when the PBH test finds (A, B) stabilisable);
  /// NaN when `verify_stability` is off
  Scalar spectral_radius = std::numeric_limits<Scalar>::quiet_NaN();
  /// estimate of the 1-norm condition number of R + B'PB (1 / LAPACK-style rcond)
  Scalar condition = std::numeric_limits<Scalar>::quiet_NaN();
  /// the algorithm that produced the last call's outcome (Automatic resolves to one)
  DareMethod method = DareMethod::Automatic;
};

/// \brief DARE solver for repeated, allocation-free use (see file comment for the math).
///
/// All workspace is allocated in the constructor; `solve()` allocates nothing for
/// fixed sizes (tested). The Schur method, PSD/PBH tests and rho(A - BK) run on the
/// run-time-sized `detail::DareDenseWork` (dare_schur.hpp) in every case, so that each
/// (NX, NU) instantiation compiles only the small fixed-size hot path. With Dynamic NU
/// the condition estimate (`LLT::rcond`) allocates.
/// Not thread-safe; use one solver per thread.
///
/// \tparam Scalar float or double
/// \tparam NX     state size n (fixed or `Dynamic`)
/// \tparam NU     input size m (fixed or `Dynamic`)
template <typename Scalar, int NX, int NU>
class DareSolver {
 public:
  static constexpr int NXU = size_add(NX, NU);  ///< nx + nu (or Dynamic)
  using StateMat = SqMat<Scalar, NX>;           ///< nx x nx (A, Q, P)
  using InputMat = Mat<Scalar, NX, NU>;         ///< nx x nu (B, S)
  using InputWeight = SqMat<Scalar, NU>;        ///< nu x nu (R)
  using Gain = Mat<Scalar, NU, NX>;             ///< nu x nx (K)
  using Result = DareResult<Scalar, NX, NU>;    ///< result type of solve()

  /// \param[in] settings solver settings (checked in every solve())
  /// \param[in] nx       state size (must equal NX when fixed), > 0
  /// \param[in] nu       input size (must equal NU when fixed), > 0
  explicit DareSolver(const DareSettings<Scalar>& settings = {}, Index nx = size_or(NX, 0),
                      Index nu = size_or(NU, 0))
      : settings_(settings),
        n_(nx),
        m_(nu),
        q_(nx, nx), r_(nu, nu), s_(nx, nu), zero_s_(InputMat::Zero(nx, nu)),
        p_(nx, nx), pn_(nx, nx), p_alt_(nx, nx), k_(nu, nx), tmp_nn_(nx, nx), tmp_mn_(nu, nx), tmp_nm_(nx, nu),
        hm_(nu, nu), gm_(nu, nx), chol_h_(nu), chol_r_(nu),
        ak_(nx, nx), g_(nx, nx), h_(nx, nx), w_(nx, nx), v_(nx, 2 * nx), lu_w_(nx),
        acl_(nx, nx), dense_(nx, nu) {
    assert(nx > 0 && nu > 0 && "DareSolver: sizes must be positive");
    assert((NX == Dynamic || nx == NX) && (NU == Dynamic || nu == NU) && "DareSolver: size mismatch");
    result_.P = StateMat::Zero(nx, nx);
    result_.K = Gain::Zero(nu, nx);
    p_.setZero();
    pn_.setZero();
    p_alt_.setZero();
    k_.setZero();
  }

  /// \brief Solve the DARE without cross term (S = 0).
  /// \param[in] a state matrix A (nx x nx)
  /// \param[in] b input matrix B (nx x nu)
  /// \param[in] q state weight Q (nx x nx), symmetric PSD
  /// \param[in] r input weight R (nu x nu), symmetric PSD (PD for Doubling)
  /// \return the result; `status` is Success, InvalidInput (non-finite data, asymmetric
  ///         or indefinite weights, bad settings), NotPositiveDefinite (R or R + B'PB
  ///         not PD for a method that needs it), NotStabilizable (PBH test failed),
  ///         MaxIterations or NumericalFailure. P and K change only on Success.
  const Result& solve(const StateMat& a, const InputMat& b, const StateMat& q, const InputWeight& r) {
    return solve(a, b, q, r, zero_s_);
  }

  /// \brief Solve the DARE with cross term S (cost `x'Qx + 2x'Su + u'Ru`).
  /// \param[in] a, b, q, r as in the overload without S
  /// \param[in] s cross weight S (nx x nu); `[Q S; S' R]` must be symmetric PSD
  /// \return as in the overload without S
  const Result& solve(const StateMat& a, const InputMat& b, const StateMat& q, const InputWeight& r,
                      const InputMat& s) {
    assert(a.rows() == n_ && a.cols() == n_ && b.rows() == n_ && b.cols() == m_ && q.rows() == n_ &&
           q.cols() == n_ && r.rows() == m_ && r.cols() == m_ && s.rows() == n_ && s.cols() == m_ &&
           "DareSolver::solve: size mismatch");
    result_.iterations = 0;
    result_.method = settings_.method;
    Status st = check_inputs(a, b, q, r, s);
    if (st != Status::Success) return fail(st);

    DareMethod used = settings_.method;
    int iters = 0;
    switch (settings_.method) {
      case DareMethod::Iterative: st = solve_iterative(a, b, iters); break;
      case DareMethod::Doubling: st = solve_doubling(a, b, iters); break;
      case DareMethod::Schur: st = solve_schur(iters); break;
      case DareMethod::Automatic: {
        used = DareMethod::Doubling;
        st = solve_doubling(a, b, iters);
        if (st == Status::Success) st = finish(a, b);
        if (st == Status::Success && residual_ <= settings_.accept_residual) {
          result_.method = used;
          result_.iterations = iters;
          return commit();
        }
        // Fallback: keep the Doubling answer (if any) to compare residuals.
        const bool have_doubling = st == Status::Success;
        if (have_doubling) p_alt_ = p_;
        const Scalar res_doubling = residual_, rho_doubling = rho_, cond_doubling = cond_;
        int iters_schur = 0;
        Status st_schur = solve_schur(iters_schur);
        if (st_schur == Status::Success) st_schur = finish(a, b);
        if (st_schur == Status::Success && (!have_doubling || residual_ <= res_doubling)) {
          result_.method = DareMethod::Schur;
          result_.iterations = iters_schur;
          return commit();
        }
        if (have_doubling) {
          p_ = p_alt_;
          residual_ = res_doubling;
          rho_ = rho_doubling;
          cond_ = cond_doubling;
          compute_gain(a, b);  // restores k_ for the Doubling P
          result_.method = DareMethod::Doubling;
          result_.iterations = iters;
          return commit();
        }
        result_.method = DareMethod::Schur;
        result_.iterations = iters_schur;
        return fail(failure_status(st_schur));
      }
    }
    result_.method = used;
    result_.iterations = iters;
    if (st == Status::Success) st = finish(a, b);
    if (st != Status::Success) return fail(failure_status(st));
    return commit();
  }

  /// \brief Result of the last solve (P, K of the last successful one).
  const Result& result() const noexcept { return result_; }
  /// \brief Stabilising solution of the last successful solve (nx x nx).
  const StateMat& P() const noexcept { return result_.P; }
  /// \brief Gain of the last successful solve (nu x nx).
  const Gain& K() const noexcept { return result_.K; }
  /// \brief Settings in use.
  const DareSettings<Scalar>& settings() const noexcept { return settings_; }
  /// \brief Replace the settings (validated at the next solve()).
  void set_settings(const DareSettings<Scalar>& s) noexcept { settings_ = s; }
  /// \brief State size n.
  Index state_dim() const noexcept { return n_; }
  /// \brief Input size m.
  Index input_dim() const noexcept { return m_; }

 private:
  static Scalar eps() noexcept { return std::numeric_limits<Scalar>::epsilon(); }

  // Products: rtoc::mul / mul_add / mul_sub (core/linalg.hpp), coefficient-based at
  // these small fixed sizes.

  template <typename D>
  static Scalar norm_inf(const Eigen::MatrixBase<D>& x) noexcept {  // max row sum
    Scalar best(0);
    for (Index i = 0; i < x.rows(); ++i) {
      Scalar row(0);
      for (Index j = 0; j < x.cols(); ++j) row += std::abs(x.coeff(i, j));
      best = std::max(best, row);
    }
    return best;
  }

  // Frobenius norm of x / max|x| times max|x|: the scaled P and residual are
  // ~ max|Q| / sigma, far below 1e-154 when Q is negligible next to R, where
  // norm() = sqrt(squaredNorm()) underflows to 0. NaN for a NaN entry.
  template <typename D>
  static Scalar frobenius(const Eigen::MatrixBase<D>& x) noexcept {
    Scalar big(0);
    for (Index j = 0; j < x.cols(); ++j)
      for (Index i = 0; i < x.rows(); ++i) {
        const Scalar a = std::abs(x.coeff(i, j));
        if (std::isnan(a)) return a;
        big = std::max(big, a);
      }
    if (!(big > Scalar(0)) || !std::isfinite(big)) return big;
    Scalar ss(0);
    for (Index j = 0; j < x.cols(); ++j)
      for (Index i = 0; i < x.rows(); ++i) {
        const Scalar v = x.coeff(i, j) / big;
        ss += v * v;
      }
    return big * std::sqrt(ss);
  }

  const Result& fail(Status st) {
    result_.status = st;
    return result_;
  }

  const Result& commit() {
    result_.P.noalias() = scale_ * p_;
    result_.K = k_;
    result_.residual = residual_;
    result_.spectral_radius = rho_;
    result_.condition = cond_;
    result_.status = Status::Success;
    return result_;
  }

  // ---- input checks and scaling -------------------------------------------------
  RTOC_LQR_NOINLINE Status check_inputs(const StateMat& a, const InputMat& b, const StateMat& q, const InputWeight& r,
                      const InputMat& s) {
    if (settings_.validate() != Status::Success) return Status::InvalidInput;
    if (!all_finite(a) || !all_finite(b) || !all_finite(q) || !all_finite(r) || !all_finite(s))
      return Status::InvalidInput;
    if (!is_symmetric(q, settings_.symmetry_tolerance) || !is_symmetric(r, settings_.symmetry_tolerance))
      return Status::InvalidInput;
    Scalar sc(0);
    sc = std::max(sc, q.cwiseAbs().maxCoeff());
    sc = std::max(sc, r.cwiseAbs().maxCoeff());
    sc = std::max(sc, s.cwiseAbs().maxCoeff());
    if (!(sc > Scalar(0))) sc = Scalar(1);  // Q = S = R = 0: caught below (R + B'PB = 0)
    scale_ = sc;
    const Scalar inv = Scalar(1) / sc;
    q_.noalias() = inv * q;
    r_.noalias() = inv * r;
    s_.noalias() = inv * s;
    symmetrize(q_);
    symmetrize(r_);
    dense_.a() = a;
    dense_.b() = b;
    dense_.q() = q_;
    dense_.r() = r_;
    dense_.s() = s_;
    if (!dense_.weights_psd(settings_.psd_tolerance)) return Status::InvalidInput;
    return Status::Success;
  }

  // ---- gain, residual, stability --------------------------------------------------
  /// k_ = (R + B'PB)^-1 (B'PA + S') for p_ (scaled data); also forms hm_, gm_.
  RTOC_LQR_NOINLINE Status compute_gain(const StateMat& a, const InputMat& b) {
    mul(tmp_nm_, p_, b);
    hm_ = r_;
    mul_add(hm_, b.transpose(), tmp_nm_);
    symmetrize(hm_);
    mul(tmp_nn_, p_, a);
    gm_ = s_.transpose();
    mul_add(gm_, b.transpose(), tmp_nn_);
    const Status st = chol_h_.compute(hm_);
    if (st != Status::Success) return st == Status::InvalidInput ? Status::NumericalFailure : st;
    k_ = gm_;
    chol_h_.solve_in_place(k_);
    return all_finite(k_) ? Status::Success : Status::NumericalFailure;
  }

  RTOC_LQR_NOINLINE Status finish(const StateMat& a, const InputMat& b) {
    // The returned P = sigma p_ must be finite too (weights near DBL_MAX overflow it).
    if (!all_finite(p_) || !all_finite(scale_ * p_)) return Status::NumericalFailure;
    symmetrize(p_);
    const Status st = compute_gain(a, b);
    if (st != Status::Success) return st;
    cond_ = Scalar(1) / std::max(chol_h_.rcond(), std::numeric_limits<Scalar>::min());
    // Residual A'PA - P - G'K + Q (scaled) with tmp_nn_ = P A from compute_gain.
    pn_ = q_ - p_;
    mul_add(pn_, a.transpose(), tmp_nn_);
    mul_sub(pn_, gm_.transpose(), k_);
    const Scalar pnorm = scale_ * frobenius(p_);
    residual_ = scale_ * frobenius(pn_) / std::max(Scalar(1), pnorm);
    if (!std::isfinite(residual_)) return Status::NumericalFailure;
    if (!residual_certifies(a)) return Status::NumericalFailure;  // overwrites pn_, tmp_nn_, w_, acl_
    rho_ = std::numeric_limits<Scalar>::quiet_NaN();
    if (settings_.verify_stability) {
      acl_ = a;
      mul_sub(acl_, b, k_);
      dense_.acl() = acl_;
      Scalar rho(0);
      if (dense_.spectral_radius(rho) != Status::Success) return Status::NumericalFailure;
      rho_ = rho;
      // A closed-loop mode within 64 eps of the unit circle is marginal to the data's own
      // rounding (1.1 - 0.1 is 1 - 1.1e-16); a "stabilising" P for it is not reliable
      // (Doubling returned an indefinite P with rho = 1 - 1.1e-16 for an uncontrollable
      // mode there). failure_status() then runs the PBH test: NotStabilizable.
      if (!(rho < Scalar(1) - Scalar(64) * std::numeric_limits<Scalar>::epsilon())) return Status::NumericalFailure;
      // Within sqrt(eps) of the unit circle a computed closed-loop mode does not tell a
      // stable mode from an uncontrollable one on the circle moved by rounding (Schur gave
      // rho = 1 - 1.45e-14 for an A with the uncontrollable eigenvalue 1 and weights
      // spanning 1e-9..1e290, with lambda_min(P) = -2.9e290): the PBH test decides, with
      // the edge of failure_status(), so that every method agrees (Iterative and Doubling
      // fail there and consult it).
      if (!(rho < Scalar(1) - std::sqrt(std::numeric_limits<Scalar>::epsilon())) &&
          !dense_.stabilizable(settings_.rank_tolerance))
        return Status::NotStabilizable;
    }
    return Status::Success;
  }

  /// Whether the residual E = pn_ just computed vouches for p_. Evaluating
  /// `E = Q - P + A'(PA) - G'K` (scaled data) errs by up to about
  /// `delta = (2n + m) eps |E|abs`, `|E|abs = |Q| + |P| + |A|'|P||A| + |G|'|K|` (each
  /// product a sum of n or m terms, Higham, Accuracy and Stability of Numerical
  /// Algorithms, 2nd ed., Sec. 3.5); relative to `max(1, ||P||_F)` (1 = the largest
  /// weight after scaling):
  /// - `delta > 1`: no digit of P is checked. A badly scaled state (A with entries 1e150
  ///   and 1e-300) lets A'PA and G'K cancel from ~1e300 to P ~ 1; Doubling returned an
  ///   indefinite P with residual 0 there (fuzz_dare).
  /// - `||E|| > max(max_residual, 10 delta)`: the residual is real, not rounding; P is no
  ///   solution (Doubling's P 27 % off with residual 0.96, rounding 4e-3, fuzz_dare).
  /// Either is not a Success. A P rounded from the exact one has `||E|| <~ 2 delta`.
  /// Uses pn_, tmp_nn_ (and w_, acl_ for run-time sizes) as workspace.
  bool residual_certifies(const StateMat& a) {
    const Scalar pscale = std::max(Scalar(1), frobenius(p_));
    const Scalar res = frobenius(pn_) / pscale;
    if constexpr (NX != Dynamic && NU != Dynamic) {  // vectorised, no temporaries
      tmp_nn_.noalias() = p_.cwiseAbs().lazyProduct(a.cwiseAbs());
      pn_ = q_.cwiseAbs() + p_.cwiseAbs();
      pn_.noalias() += a.cwiseAbs().transpose().lazyProduct(tmp_nn_);
      pn_.noalias() += gm_.cwiseAbs().transpose().lazyProduct(k_.cwiseAbs());
    } else {
      abs_products(a);
    }
    const Scalar rounding = Scalar(2 * n_ + m_) * eps() * frobenius(pn_) / pscale;
    // false for NaN / Inf
    return rounding <= Scalar(1) && res <= std::max(settings_.max_residual, Scalar(10) * rounding);
  }
  // Run-time sizes: the same |E|abs with |P| and |A| copied into the free doubling and
  // closed-loop buffers (w_, acl_; an Eigen product of cwiseAbs expressions may evaluate
  // them into heap temporaries), |G|'|K| by loops.
  void abs_products(const StateMat& a) {
    w_ = p_.cwiseAbs();
    acl_ = a.cwiseAbs();
    mul(tmp_nn_, w_, acl_);
    pn_ = q_.cwiseAbs() + w_;
    mul_add(pn_, acl_.transpose(), tmp_nn_);
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i < n_; ++i) {
        Scalar acc(0);
        for (Index l = 0; l < m_; ++l) acc += std::abs(gm_.coeff(l, i)) * std::abs(k_.coeff(l, j));
        pn_(i, j) += acc;
      }
  }

  /// Status after a failed method: NotStabilizable when the PBH test
  /// (detail::DareDenseWork::stabilizable, on the A, B loaded by check_inputs) fails.
  Status failure_status(Status st) {
    // NotPositiveDefinite from R (Doubling) is a property of the data, not of (A, B).
    if (st == Status::InvalidInput || (st == Status::NotPositiveDefinite && chol_r_failed_)) return st;
    return dense_.stabilizable(settings_.rank_tolerance) ? st : Status::NotStabilizable;
  }

  // ---- Iterative ---------------------------------------------------------------
  RTOC_LQR_NOINLINE Status solve_iterative(const StateMat& a, const InputMat& b, int& iters) {
    chol_r_failed_ = false;
    p_ = q_;
    for (iters = 1; iters <= settings_.max_iterations; ++iters) {
      const Status st = compute_gain(a, b);  // k_ for p_, tmp_nn_ = P A
      if (st != Status::Success) return st;
      pn_ = q_;
      mul_add(pn_, a.transpose(), tmp_nn_);
      mul_sub(pn_, gm_.transpose(), k_);
      symmetrize(pn_);
      if (!all_finite(pn_)) return Status::NumericalFailure;
      tmp_nn_ = pn_ - p_;
      const Scalar change = norm_inf(tmp_nn_);
      p_ = pn_;
      if (change <= settings_.tolerance * (Scalar(1) + norm_inf(p_))) return Status::Success;
    }
    iters = settings_.max_iterations;
    return Status::MaxIterations;
  }

  // ---- Doubling (SDA) ----------------------------------------------------------
  RTOC_LQR_NOINLINE Status solve_doubling(const StateMat& a, const InputMat& b, int& iters) {
    iters = 0;
    chol_r_failed_ = false;
    const Status sr = chol_r_.compute(r_);
    if (sr != Status::Success) {
      chol_r_failed_ = true;
      return Status::NotPositiveDefinite;
    }
    // tmp_mn_ = R^-1 S', then A0 = A - B R^-1 S', H0 = Q - S R^-1 S'.
    tmp_mn_ = s_.transpose();
    chol_r_.solve_in_place(tmp_mn_);
    ak_ = a;
    mul_sub(ak_, b, tmp_mn_);
    h_ = q_;
    mul_sub(h_, s_, tmp_mn_);
    symmetrize(h_);
    // G0 = B R^-1 B'.
    tmp_mn_ = b.transpose();
    chol_r_.solve_in_place(tmp_mn_);
    mul(g_, b, tmp_mn_);
    symmetrize(g_);
    for (iters = 1; iters <= settings_.max_doubling_iterations; ++iters) {
      mul(w_, g_, h_);
      w_.diagonal().array() += Scalar(1);
      if (lu_w_.compute(w_) != Status::Success) return Status::NumericalFailure;
      v_.leftCols(n_) = ak_;
      v_.rightCols(n_) = g_;
      lu_w_.solve_in_place(v_);  // [W^-1 A, W^-1 G]
      // H+ = H + A' H W^-1 A
      mul(tmp_nn_, h_, v_.leftCols(n_));
      pn_ = h_;
      mul_add(pn_, ak_.transpose(), tmp_nn_);
      symmetrize(pn_);
      // G+ = G + A W^-1 G A'
      mul(tmp_nn_, ak_, v_.rightCols(n_));
      mul_add(g_, tmp_nn_, ak_.transpose());
      symmetrize(g_);
      // A+ = A W^-1 A
      mul(tmp_nn_, ak_, v_.leftCols(n_));
      ak_ = tmp_nn_;
      if (!all_finite(pn_) || !all_finite(g_) || !all_finite(ak_)) return Status::NumericalFailure;
      h_ -= pn_;
      const Scalar change = norm_inf(h_);
      h_ = pn_;
      if (change <= settings_.tolerance * (Scalar(1) + norm_inf(h_))) {
        p_ = h_;
        return Status::Success;
      }
    }
    iters = settings_.max_doubling_iterations;
    return Status::MaxIterations;
  }

  // ---- Schur (Cayley-transformed extended pencil, run-time-sized) -----------------
  RTOC_LQR_NOINLINE Status solve_schur(int& iters) {
    iters = 0;
    chol_r_failed_ = false;
    const Status st = dense_.schur_solve(iters);  // data loaded by check_inputs
    if (st != Status::Success) return st;
    p_ = dense_.p();
    return Status::Success;
  }

  DareSettings<Scalar> settings_;
  Index n_, m_;
  Result result_;
  // scaled data
  Scalar scale_{1};
  StateMat q_;
  InputWeight r_;
  InputMat s_, zero_s_;
  // working solution and shared temporaries
  StateMat p_, pn_, p_alt_;
  Gain k_;
  StateMat tmp_nn_;
  Mat<Scalar, NU, NX> tmp_mn_;
  InputMat tmp_nm_;
  InputWeight hm_;
  Gain gm_;
  Cholesky<Scalar, NU> chol_h_, chol_r_;
  bool chol_r_failed_ = false;
  Scalar residual_{0}, rho_{0}, cond_{0};
  // doubling
  StateMat ak_, g_, h_, w_;
  // [W^-1 A, W^-1 G], row-major so that the LU's row operations are contiguous
  Eigen::Matrix<Scalar, NX, size_mul(2, NX), Eigen::RowMajor> v_;
  Lu<Scalar, NX> lu_w_;
  // closed loop; Schur method, PBH test and spectral radius (run-time sized)
  StateMat acl_;
  detail::DareDenseWork<Scalar> dense_;
};

/// \brief One-off DARE solve (allocates a `DareSolver`); see `DareSolver::solve`.
/// \param[in] a A (nx x nx), \param[in] b B (nx x nu), \param[in] q Q (nx x nx),
/// \param[in] r R (nu x nu), \param[in] settings solver settings
/// \return result by value; `status` as in `DareSolver::solve`
template <typename Scalar, int NX, int NU>
DareResult<Scalar, NX, NU> solve_dare(const SqMat<Scalar, NX>& a, const Mat<Scalar, NX, NU>& b,
                                      const SqMat<Scalar, NX>& q, const SqMat<Scalar, NU>& r,
                                      const DareSettings<Scalar>& settings = DareSettings<Scalar>()) {
  DareSolver<Scalar, NX, NU> solver(settings, a.rows(), b.cols());
  return solver.solve(a, b, q, r);
}

/// \brief One-off DARE solve with cross term S (nx x nu); see `DareSolver::solve`.
template <typename Scalar, int NX, int NU>
DareResult<Scalar, NX, NU> solve_dare(const SqMat<Scalar, NX>& a, const Mat<Scalar, NX, NU>& b,
                                      const SqMat<Scalar, NX>& q, const SqMat<Scalar, NU>& r,
                                      const Mat<Scalar, NX, NU>& s,
                                      const DareSettings<Scalar>& settings = DareSettings<Scalar>()) {
  DareSolver<Scalar, NX, NU> solver(settings, a.rows(), b.cols());
  return solver.solve(a, b, q, r, s);
}

}  // namespace rtoc
