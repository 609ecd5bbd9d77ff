#pragma once
/// \file
/// \brief `rtoc::RiccatiIpm`: the OCP-QP interior-point method of qp/ocp_qp_ipm.hpp with
/// each Newton system solved by a backward Riccati recursion and a forward substitution,
/// O(N (nx + nu)^3) per iteration and never a dense KKT matrix.
///
/// Newton system per iteration (barrier-augmented stage data, W from the inequalities):
/// ```
///   min  sum_k 0.5 [dx;du]' [Qt St'; St Rt] [dx;du] + hx'dx + hu'du  + 0.5 dx_N'Qt_N dx_N + hx_N'dx_N
///   s.t. dx_{k+1} = A dx_k + B du_k + rb_k,     dx_0 = 0 when x0 is fixed
///   Qt = Q + diag(wx) + C' diag(wg) C,  Rt = R + diag(wu) + D' diag(wg) D + reg I,  St = S + D' diag(wg) C
/// ```
/// Classical Riccati recursion (Rao, Wright, Rawlings 1998, Sec. 3; the form HPIPM found
/// fastest at small sizes, Frison & Diehl 2020), math-to-code map:
/// ```
///   factorize:  P_N = Qt_N
///     k = N-1..0:  PA = P_{k+1} A,  PB = P_{k+1} B                  (pa, pb)
///                  Re = Rt + B'PB = L D L'                           (re: L, d in place, rd = 1/d; else NotPositiveDefinite)
///                  Ge = St + B'PA,  K_k' = -Ge' Re^{-1}              (ge, kt; K = kt')
///                  P_k = Qt + A'PA + K_k'Ge, lower triangle, mirrored (skipped at k = 0 when x0 fixed)
///     stage N-1 without an inequality row at stage N: P_N = Qt_N = Q_N at every iteration,
///                  so PA, PB, B'PB, B'PA, A'PA of k = N-1 come from the first
///                  factorisation of the solve (last_apa, last_bpa, last_bpb; new_problem())
///     free x0:     P_0 = L0 D0 L0'                                   (l0, rd0)
///   solve:      p_N = hx_N
///     k = N-1..0:  w = P_{k+1} rb_k + p_{k+1},  g = hu_k + B'w
///                  k_k = -Re^{-1} g,  p_k = hx_k + A'w + K_k'g
///     forward:     dx_0 = 0 (fixed) or -P_0^{-1} p_0
///                  du_k = K_k dx_k + k_k,  dx_{k+1} = A dx_k + B du_k + rb_k,
///                  dpi_k = P_{k+1} dx_{k+1} + p_{k+1}
/// ```
/// Flops of one factorisation (leading terms, general rows excluded): per stage
/// `2nx^3 (PA) + 2nx^2 nu (PB) + 2nx nu^2 (B'PB) + 2nx^2 nu (B'PA) + nu^3/3 (L D L') +
/// 2nx nu^2 (K) + 2nx^3 (A'PA) + 2nx^2 nu (Ge'K)`, of which the two symmetric products
/// A'PA and K'Ge compute only their lower triangle by panels of four columns (a fraction
/// `(nx + 4)/(2 nx)` of the entries for nx a multiple of 4: 2/3 at nx = 12; panels of eight
/// on AVX-512 when 8 divides nx; all of them at nx <= 4, nx > 16 or Dynamic sizes); one
/// solve: `~(8nx^2 + 8nx nu + 2nu^2)` per stage. The products run on the register-blocked
/// kernels of core/small_kernels.hpp at fixed sizes up to 16.

#include <Eigen/Core>
#include <cassert>
#include <cmath>
#include <limits>
#include <utility>

#include "rtoc/core/linalg.hpp"
#include "rtoc/core/small_kernels.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/qp/ocp_qp.hpp"
#include "rtoc/qp/ocp_qp_ipm.hpp"

namespace rtoc {

/// \brief Riccati-recursion backend of `OcpQpIpm` (see the file comment); also the owner
/// of the feedback gains `K_k` and value-function Hessians `P_k` of the last factorisation.
/// \tparam Scalar, NX, NU, NG, N as in `OcpQp`
template <typename Scalar, int NX, int NU, int NG, int N>
class RiccatiBackend {
 public:
  using Qp = OcpQp<Scalar, NX, NU, NG, N>;                 ///< the QP type
  using Work = detail::OcpIpmWork<Scalar, NX, NU, NG>;     ///< per-stage IPM workspace
  using GainMat = Mat<Scalar, NU, NX>;                     ///< nu x nx
  using StateMat = SqMat<Scalar, NX>;                      ///< nx x nx

  /// Per-stage factor data (names of the file comment's math-to-code map).
  /// `kt` is K' stored column-major, like A' and B' (`detail::transposed_a`, `transposed_b`,
  /// set once per solve by the IPM): the recursion multiplies by them from the left, and a
  /// transposed view there makes a small fixed-size product a dot product per coefficient
  /// (4 x 4: 2.5x slower than with the explicit transpose).
  struct StageFactor {
    StateMat P, pa;
    Mat<Scalar, NX, NU> pb, kt;
    SqMat<Scalar, NU> re;  // Re, then its L D L' factor (ldlt_in_place)
    Vec<Scalar, NU> rd;    // reciprocal pivots 1/d_j of that factor
    GainMat ge, K;
    Vec<Scalar, NU> kff, g;
    Vec<Scalar, NX> p, w;
    explicit StageFactor(Index nx = (NX == Dynamic ? 0 : NX), Index nu = (NU == Dynamic ? 0 : NU))
        : P(StateMat::Zero(nx, nx)), pa(StateMat::Zero(nx, nx)), pb(Mat<Scalar, NX, NU>::Zero(nx, nu)),
          kt(Mat<Scalar, NX, NU>::Zero(nx, nu)), re(SqMat<Scalar, NU>::Zero(nu, nu)), rd(Vec<Scalar, NU>::Zero(nu)),
          ge(GainMat::Zero(nu, nx)), K(GainMat::Zero(nu, nx)),
          kff(Vec<Scalar, NU>::Zero(nu)), g(Vec<Scalar, NU>::Zero(nu)), p(Vec<Scalar, NX>::Zero(nx)),
          w(Vec<Scalar, NX>::Zero(nx)) {}
    EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  };

  /// \param[in] horizon N, \param[in] nx, nu, ng sizes; allocates once.
  RiccatiBackend(Index horizon, Index nx, Index nu, Index ng)
      : f_(make(horizon, StageFactor(nx, nu))), l0_(StateMat::Zero(nx, nx)), rd0_(Vec<Scalar, NX>::Zero(nx)), gc_(ng, nx), gd_(ng, nu),
        last_apa_(StateMat::Zero(nx, nx)), last_bpa_(GainMat::Zero(nu, nx)), last_bpb_(SqMat<Scalar, NU>::Zero(nu, nu)), n_(horizon) {
    gc_.setZero();
    gd_.setZero();
  }

  /// \brief Called by the IPM before the first factorisation of each solve: the data may
  /// have changed, so the products of the last stage kept by factorize() are recomputed.
  void new_problem() noexcept { last_kept_ = false; }

  /// \brief Backward matrix recursion (reads at, bt, wx, wu, wg of `work`).
  /// \return Success, or NotPositiveDefinite when some Re_k (or P_0 with x0 free) is not
  ///         numerically positive definite, or NumericalFailure for a non-finite factor
  RTOC_FLATTEN Status factorize(const Qp& qp, const StageArray<Work, N>& work, bool x0_fixed, Scalar reg) {
    valid_ = false;
    {
      const auto& s = qp[n_];
      const Work& w = work[size_t(n_)];
      StageFactor& f = f_[size_t(n_)];
      f.P = s.Q;
      f.P.diagonal() += w.wx;
      add_general(s.C, w.wg, f.P);
    }
    // Without an inequality row at stage N, P_N = Q_N is the same at every iteration of a
    // solve, and so are PA, PB, B'PB, B'PA and A'PA of stage N-1 (88 % of its flops at
    // 12 x 4): formed at the first factorisation of the solve (new_problem()), then reused.
    const bool keep_last = (work[size_t(n_)].nrows == 0);
    for (Index k = n_ - 1; k >= 0; --k) {
      const auto& s = qp[k];
      const Work& w = work[size_t(k)];
      StageFactor& f = f_[size_t(k)];
      const StateMat& P1 = f_[size_t(k + 1)].P;
      const auto& at = detail::transposed_a(work, k);
      const auto& bt = detail::transposed_b(work, k);
      const bool last = keep_last && k == n_ - 1;
      // Re = Rt + B'PB first. At fixed nx >= 8 its L D L' factorisation (a chain of
      // divisions) is issued before PA: PA does not depend on it, so the processor overlaps
      // the two (the factorisation on the recursion's critical path, PA off it). Measured:
      // the Riccati pass at 12 x 4 6.67 -> 6.40 us, nx 8 and 12 boxed 2-3 % faster; at
      // 4 x 1 (PA too small to hide anything) the pass went 2.58 -> 2.78 us, so smaller
      // and run-time sizes factorise after Ge as before.
      constexpr bool early_factor = (NX != Dynamic && NX >= 8);
      const bool fresh = !last || !last_kept_;
      if (fresh) kernels::product<false>(f.pb, P1, s.B);
      f.re = s.R;
      f.re.diagonal() += w.wu;
      f.re.diagonal().array() += reg;
      if (last) {
        if (!last_kept_) {
          last_bpb_.setZero();
          kernels::product<true>(last_bpb_, bt, f.pb);
        }
        f.re += last_bpb_;
      } else {
        kernels::product<true>(f.re, bt, f.pb);
      }
      if constexpr (NG != 0) {
        if (qp.ng() > 0) {
          gd_ = w.wg.asDiagonal() * s.D;
          mul_add(f.re, s.D.transpose(), gd_);
        }
      }
      if constexpr (early_factor) {
        if (!ldlt_in_place(f.re, f.rd)) return Status::NotPositiveDefinite;
      }
      if (fresh) kernels::product<false>(f.pa, P1, s.A);
      f.ge = s.S;
      if (last) {
        if (!last_kept_) {
          last_bpa_.setZero();
          kernels::product<true>(last_bpa_, bt, f.pa);
          last_apa_.setZero();
          if (!(k == 0 && x0_fixed)) kernels::product_lower(last_apa_, at, f.pa);
          last_kept_ = true;
        }
        f.ge += last_bpa_;
      } else {
        kernels::product<true>(f.ge, bt, f.pa);
      }
      if constexpr (NG != 0) {
        if (qp.ng() > 0) mul_add(f.ge, gd_.transpose(), s.C);
      }
      if constexpr (!early_factor) {
        if (!ldlt_in_place(f.re, f.rd)) return Status::NotPositiveDefinite;
      }
      // K' = -Ge' Re^-1 by column operations on the nx-long columns of K' (the row
      // operations of K = -Re^-1 Ge would run along its short columns).
      f.kt = -f.ge.transpose();
      solve_right_in_place(f.re, f.rd, f.kt);
      f.K = f.kt.transpose();
      if (k == 0 && x0_fixed) break;
      f.P = s.Q;
      f.P.diagonal() += w.wx;
      add_general(s.C, w.wg, f.P);
      // A'PA and K'Ge = Ge'K = -Ge' Re^-1 Ge are symmetric: lower triangle only, mirrored.
      if (last) f.P += last_apa_; else kernels::product_lower(f.P, at, f.pa);
      kernels::product_lower(f.P, f.kt, f.ge);
      kernels::mirror_lower(f.P);
    }
    if (!x0_fixed) {
      l0_ = f_[0].P;
      if (!ldlt_in_place(l0_, rd0_)) return Status::NotPositiveDefinite;
    }
    if (!all_finite(f_[0].K)) return Status::NumericalFailure;
    valid_ = true;
    return Status::Success;
  }

  /// \brief Backward vector recursion and forward substitution (reads at, bt, hx, hu, rb; writes
  /// dx, du, dpi of `work`). Requires a successful factorize().
  void solve(const Qp& qp, StageArray<Work, N>& work, bool x0_fixed) {
    solve(qp, work, x0_fixed, [](Index) {}, [](Index) {});
  }

  /// \brief solve() with hooks: `before(k)` (k = N..0) runs just before the backward
  /// sweep reads hx_k, hu_k (it may write them), `after(k)` (k = 0..N) as soon as dx_k and
  /// du_k are final. Work done in the hooks is independent of the recursion's chain of
  /// dependent products, so the processor overlaps the two.
  template <class Before, class After>
  void solve(const Qp& qp, StageArray<Work, N>& work, bool x0_fixed, Before&& before, After&& after) {
    assert(valid_ && "RiccatiBackend::solve without a valid factorisation");
    before(n_);
    f_[size_t(n_)].p = work[size_t(n_)].hx;
    for (Index k = n_ - 1; k >= 0; --k) {
      before(k);
      const Work& w = work[size_t(k)];
      StageFactor& f = f_[size_t(k)];
      const StageFactor& f1 = f_[size_t(k + 1)];
      f.w = f1.p;
      kernels::matvec<true>(f.w, f1.P, w.rb);
      f.g = w.hu;
      kernels::matvec<true>(f.g, detail::transposed_b(work, k), f.w);
      f.kff = -f.g;
      ldlt_solve_in_place(f.re, f.rd, f.kff);
      if (k == 0 && x0_fixed) break;
      f.p = w.hx;
      kernels::matvec<true>(f.p, detail::transposed_a(work, k), f.w);
      kernels::matvec<true>(f.p, f.kt, f.g);
    }
    Work& w0 = work[0];
    if (x0_fixed) {
      w0.dx.setZero();
    } else {
      w0.dx = -f_[0].p;
      ldlt_solve_in_place(l0_, rd0_, w0.dx);
    }
    for (Index k = 0; k < n_; ++k) {
      const auto& s = qp[k];
      Work& w = work[size_t(k)];
      Work& w1 = work[size_t(k + 1)];
      const StageFactor& f = f_[size_t(k)];
      const StageFactor& f1 = f_[size_t(k + 1)];
      w.du = f.kff;
      kernels::matvec<true>(w.du, f.K, w.dx);
      w1.dx = w.rb;
      kernels::matvec<true>(w1.dx, s.A, w.dx);
      kernels::matvec<true>(w1.dx, s.B, w.du);
      w.dpi = f1.p;
      kernels::matvec<true>(w.dpi, f1.P, w1.dx);
      after(k);
    }
    after(n_);
  }

  /// \brief Feedback gain K_k (nu x nx, k = 0..N-1) of the last factorisation: the Newton
  /// step satisfies du_k = K_k dx_k + k_k, a local affine policy around the solution.
  const GainMat& gain(Index k) const {
    assert(k >= 0 && k < n_);
    return f_[size_t(k)].K;
  }
  /// \brief Feed-forward k_k (nu) of the last Newton solve.
  const Vec<Scalar, NU>& feedforward(Index k) const {
    assert(k >= 0 && k < n_);
    return f_[size_t(k)].kff;
  }
  /// \brief Value-function Hessian P_k (nx x nx, k = 1..N; k = 0 only with x0 free).
  const StateMat& value_hessian(Index k) const {
    assert(k >= 0 && k <= n_);
    return f_[size_t(k)].P;
  }
  /// \brief True after a successful factorize().
  bool valid() const noexcept { return valid_; }

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

 private:
  template <typename CM, typename WV>
  void add_general(const CM& c, const WV& wg, StateMat& P) {
    if constexpr (NG != 0) {
      if (c.rows() == 0) return;
      gc_ = wg.asDiagonal() * c;
      mul_add(P, c.transpose(), gc_);
    } else {
      (void)c;
      (void)wg;
      (void)P;
    }
  }
  // Re_k (and P_0 with x0 free) are factorised as L D L' (unit lower L) rather than
  // L L': on the backward recursion's dependent chain each pivot then costs one division
  // (the reciprocal 1/d_j, which the next columns need) instead of a square root followed
  // by a division, and the triangular solves multiply by stored reciprocals.
  //
  // Pivot test relative to each pivot's own diagonal entry: d_j = A_jj - sum_p L_jp^2 d_p
  // (the L L' pivot squared), so d_j <= 8 eps A_jj means the pivot was lost to
  // cancellation (numerically singular). A test relative to max_i A_ii would reject the
  // well-posed, badly row-scaled matrices that barrier terms W = lam/t ~ 1e12 produce near
  // convergence.
  //
  // ldlt_in_place: A = L D L' from A's lower triangle, left-looking by columns; on return
  // the strict lower triangle holds L, the diagonal d, `rd` the reciprocals 1/d_j, and the
  // strict upper triangle the scratch v_ij = L_ij d_j (stored at (j, i), read by the later
  // columns: v_ij = A_ij - sum_{p<j} L_ip v_jp, d_j = A_jj - sum_{p<j} L_jp v_jp). Plain
  // loops that the compiler unrolls at fixed sizes (Eigen's LDLT pivots and runs generic
  // blocked code even for a 1 x 1 or 4 x 4 matrix).
  // At fixed sizes up to 8 the outer loops are expanded at compile time (all_indices,
  // each_index): the compiler then unrolls the inner loops, whose bounds become constants, and
  // the 4 x 4 factorisation of the quadrotor runs without a loop branch or index
  // arithmetic (the plain loops left the outer loop rolled and its inner loops behind
  // run-time exits). The factorisation stops at the first rejected pivot either way.
  template <typename M, typename V>
  static bool ldlt_in_place(M& a, V& rd) {
    return all_indices<M::RowsAtCompileTime>(a.rows(), [&](Index j) { return ldlt_column(a, rd, j); });
  }
  template <typename M, typename V>
  static bool ldlt_column(M& a, V& rd, Index j) {
    const Index n = a.rows();
    const Scalar ajj = a(j, j);
    Scalar d = ajj;
    for (Index p = 0; p < j; ++p) d -= a(j, p) * a(p, j);
    if (!(d > Scalar(8) * std::numeric_limits<Scalar>::epsilon() * std::abs(ajj)) || !std::isfinite(d))
      return false;
    a(j, j) = d;
    const Scalar r = Scalar(1) / d;
    rd(j) = r;
    for (Index i = j + 1; i < n; ++i) {
      Scalar v = a(i, j);
      for (Index p = 0; p < j; ++p) v -= a(i, p) * a(p, j);
      a(j, i) = v;
      a(i, j) = v * r;
    }
    return true;
  }
  // b <- (L D L')^-1 b for the factor of ldlt_in_place (unit L, reciprocal pivots rd).
  template <typename LM, typename V, typename B>
  static void ldlt_solve_in_place(const LM& l, const V& rd, B& b) {
    const Index n = l.rows();
    const auto forward = [&](Index i) {
      for (Index j = 0; j < i; ++j) b(i) -= l(i, j) * b(j);
    };
    const auto backward = [&](Index t) {  // row i = n - 1 - t
      const Index i = n - 1 - t;
      for (Index j = i + 1; j < n; ++j) b(i) -= l(j, i) * b(j);
    };
    constexpr int nf = LM::RowsAtCompileTime;
    each_index<nf>(n, forward);
    for (Index i = 0; i < n; ++i) b(i) *= rd(i);
    each_index<nf>(n, backward);
  }
  // X <- X (L D L')^-1: Y L' = X forward over the columns (column j of Y L' is
  // Y_j + sum_{i < j} L_ji Y_i), Z = Y D^-1, then X L = Z backward (column j of X L is
  // X_j + sum_{i > j} L_ij X_i); every operation is on a whole column of X.
  template <typename LM, typename V, typename XM>
  static void solve_right_in_place(const LM& l, const V& rd, XM& x) {
    const Index n = l.rows();
    const auto forward = [&](Index j) {
      for (Index i = 0; i < j; ++i) x.col(j) -= l(j, i) * x.col(i);
    };
    const auto backward = [&](Index t) {  // column j = n - 1 - t
      const Index j = n - 1 - t;
      for (Index i = j + 1; i < n; ++i) x.col(j) -= l(i, j) * x.col(i);
    };
    constexpr int nf = LM::RowsAtCompileTime;
    each_index<nf>(n, forward);
    for (Index j = 0; j < n; ++j) x.col(j) *= rd(j);
    each_index<nf>(n, backward);
  }
  // f(0), f(1), ..., f(n - 1): expanded at compile time when the fixed size nf is at most
  // 8, a loop otherwise (nf Dynamic or larger). all_indices stops at the first false.
  static constexpr bool expand(int nf) { return nf != Dynamic && nf <= 8; }
  template <int nf, class F>
  static void each_index(Index n, const F& f) {
    if constexpr (expand(nf)) {
      each_seq(f, std::make_integer_sequence<int, nf>{});
    } else {
      for (Index i = 0; i < n; ++i) f(i);
    }
  }
  template <int nf, class F>
  static bool all_indices(Index n, const F& f) {
    if constexpr (expand(nf)) {
      return all_seq(f, std::make_integer_sequence<int, nf>{});
    } else {
      for (Index i = 0; i < n; ++i)
        if (!f(i)) return false;
      return true;
    }
  }
  template <class F, int... I>
  static void each_seq(const F& f, std::integer_sequence<int, I...>) {
    (f(Index(I)), ...);
  }
  template <class F, int... I>
  static bool all_seq(const F& f, std::integer_sequence<int, I...>) {
    return (true && ... && f(Index(I)));
  }
  static StageArray<StageFactor, N> make(Index horizon, const StageFactor& proto) {
    if constexpr (N == Dynamic) {
      return StageArray<StageFactor, N>(size_t(horizon + 1), proto);
    } else {
      (void)horizon;
      StageArray<StageFactor, N> a;
      for (auto& s : a) s = proto;
      return a;
    }
  }

  StageArray<StageFactor, N> f_;
  StateMat l0_;                // L D L' factor of P_0 (x0 free), see ldlt_in_place
  Vec<Scalar, NX> rd0_;        // its reciprocal pivots
  Mat<Scalar, NG, NX> gc_;
  Mat<Scalar, NG, NU> gd_;
  StateMat last_apa_;                // A'PA, B'PA, B'PB of stage N-1 (factorize, keep_last)
  GainMat last_bpa_;
  SqMat<Scalar, NU> last_bpb_;
  bool last_kept_ = false;           // they are those of the current solve's data
  Index n_;
  bool valid_ = false;
};

/// \brief Riccati-structured primal–dual interior-point solver for `OcpQp`
/// (Mehrotra predictor–corrector, one Riccati factorisation per iteration).
///
/// \code
///   rtoc::OcpQp<double, 4, 1, 0, 50> qp;            // fill qp[k].A, B, Q, R, bounds, qp.x0
///   rtoc::RiccatiIpm<double, 4, 1, 0, 50> solver;   // allocates (nothing for fixed sizes)
///   const auto& info = solver.solve(qp);            // no heap, no throw
///   if (info.status == rtoc::Status::Success) apply(solver.u(0));
/// \endcode
/// \tparam Scalar float or double
/// \tparam NX, NU, NG, N state, input, general-row and horizon sizes (each fixed or Dynamic)
template <typename Scalar, int NX, int NU, int NG = 0, int N = Dynamic>
class RiccatiIpm : public OcpQpIpm<Scalar, NX, NU, NG, N, RiccatiBackend<Scalar, NX, NU, NG, N>> {
  using Base = OcpQpIpm<Scalar, NX, NU, NG, N, RiccatiBackend<Scalar, NX, NU, NG, N>>;

 public:
  using Base::Base;
  using GainMat = Mat<Scalar, NU, NX>;  ///< nu x nx

  /// \brief Riccati feedback gain K_k (nu x nx) of the last factorisation (see RiccatiBackend::gain).
  const GainMat& gain(Index k) const { return this->backend_.gain(k); }
  /// \brief Value-function Hessian P_k (nx x nx) of the last factorisation.
  const SqMat<Scalar, NX>& value_hessian(Index k) const { return this->backend_.value_hessian(k); }
};

/// \brief One-off solve: builds a `RiccatiIpm` (allocating), solves `qp`, returns the solver,
/// whose `info()` and accessors hold the result.
template <typename Scalar, int NX, int NU, int NG, int N>
RiccatiIpm<Scalar, NX, NU, NG, N> solve_ocp_qp(const OcpQp<Scalar, NX, NU, NG, N>& qp,
                                               const OcpQpIpmSettings<Scalar>& settings = {}) {
  RiccatiIpm<Scalar, NX, NU, NG, N> solver(settings, qp.horizon(), qp.nx(), qp.nu(), qp.ng());
  solver.solve(qp);
  return solver;
}

}  // namespace rtoc
