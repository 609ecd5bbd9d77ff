#pragma once
/// \file
/// \brief Finite-horizon, time-varying LQR: the backward Riccati recursion with affine terms.
///
/// Problem (stages k = 0..N-1, terminal stage N):
/// ```
///   min  sum_k  1/2 [x;u]' [Q_k S_k; S_k' R_k] [x;u] + q_k'x + r_k'u   +  1/2 x_N'Qf x_N + qf'x_N
///   s.t. x_{k+1} = A_k x_k + B_k u_k + c_k
/// ```
/// Dynamic programming (Bellman; e.g. Bertsekas, Dynamic Programming and Optimal
/// Control, Vol. I, Sec. 4.1) gives the value `V_k(x) = 1/2 x'P_k x + p_k'x + const`
/// and the affine policy `u_k = -(K_k x_k + d_k)`:
/// ```
///   P_N = Qf,  p_N = qf
///   e_k = P_{k+1} c_k + p_{k+1}
///   H_k = R_k + B_k'P_{k+1}B_k        G_k = S_k' + B_k'P_{k+1}A_k     h_k = r_k + B_k'e_k
///   K_k = H_k^-1 G_k                  d_k = H_k^-1 h_k                 (Cholesky of H_k)
///   P_k = Q_k + A_k'P_{k+1}A_k - G_k'K_k      (symmetrised)
///   p_k = q_k + A_k'e_k - G_k'd_k
/// ```
/// With `c = q = r = 0`, `qf = 0` this is the classical recursion `P_k = Ric(P_{k+1})`,
/// and for time-invariant data `P_0 -> P_dare` as N grows (tested). The stage weights
/// need not be PSD (iLQR may pass indefinite Q_k); only `H_k` must be positive definite.
/// This is the kernel that the QP, iLQR and tube modules reuse or mirror.

#include <Eigen/Core>
#include <cassert>
#include <initializer_list>
#include <utility>
#include <vector>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/linalg.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief Data of one stage of the finite-horizon LQR problem (see file comment).
/// Default-constructed (or constructed with sizes) everything is zero.
/// \tparam Scalar float or double
/// \tparam NX, NU state and input sizes (fixed or Dynamic)
template <typename Scalar, int NX, int NU>
struct LqrStage {
  SqMat<Scalar, NX> A;     ///< dynamics matrix (nx x nx)
  Mat<Scalar, NX, NU> B;   ///< input matrix (nx x nu)
  SqMat<Scalar, NX> Q;     ///< state weight (nx x nx), symmetric
  SqMat<Scalar, NU> R;     ///< input weight (nu x nu), symmetric
  Mat<Scalar, NX, NU> S;   ///< cross weight (nx x nu)
  Vec<Scalar, NX> q;       ///< linear state cost (nx)
  Vec<Scalar, NU> r;       ///< linear input cost (nu)
  Vec<Scalar, NX> c;       ///< dynamics offset (nx)

  /// \param[in] nx state size (= NX when fixed), \param[in] nu input size (= NU when fixed)
  explicit LqrStage(Index nx = size_or(NX, 0), Index nu = size_or(NU, 0))
      : A(SqMat<Scalar, NX>::Zero(nx, nx)), B(Mat<Scalar, NX, NU>::Zero(nx, nu)),
        Q(SqMat<Scalar, NX>::Zero(nx, nx)), R(SqMat<Scalar, NU>::Zero(nu, nu)),
        S(Mat<Scalar, NX, NU>::Zero(nx, nu)), q(Vec<Scalar, NX>::Zero(nx)), r(Vec<Scalar, NU>::Zero(nu)),
        c(Vec<Scalar, NX>::Zero(nx)) {}
};

/// \brief Backward Riccati recursion over a horizon of N stages (see file comment).
///
/// Memory: all gains and value matrices (two sets, so that a failing solve leaves
/// the previous solution intact) are allocated in the constructor; `solve()`
/// allocates nothing for fixed NX, NU (tested).
/// \tparam Scalar float or double
/// \tparam NX, NU state and input sizes (fixed or Dynamic)
/// \tparam N      horizon (fixed or Dynamic); only its value is used
template <typename Scalar, int NX, int NU, int N = Dynamic>
class FiniteHorizonLqr {
 public:
  using StateMat = SqMat<Scalar, NX>;       ///< nx x nx
  using StateVec = Vec<Scalar, NX>;         ///< nx
  using InputVec = Vec<Scalar, NU>;         ///< nu
  using Gain = Mat<Scalar, NU, NX>;         ///< nu x nx
  using Stage = LqrStage<Scalar, NX, NU>;   ///< data of one stage

  /// \param[in] horizon number of stages N (= N when fixed), >= 1
  /// \param[in] nx, nu  state and input sizes (= NX, NU when fixed), > 0
  explicit FiniteHorizonLqr(Index horizon = size_or(N, 0), Index nx = size_or(NX, 0),
                            Index nu = size_or(NU, 0))
      : horizon_(horizon), nx_(nx), nu_(nu), chol_(nu), h_(nu, nu), g_(nu, nx), hv_(nu), e_(nx),
        pb_(nx, nu), pa_(nx, nx), zero_qf_(StateVec::Zero(nx)),
        zero_u_(InputVec::Zero(nu)) {
    assert(horizon >= 1 && nx > 0 && nu > 0 && "FiniteHorizonLqr: bad sizes");
    assert((N == Dynamic || horizon == N) && (NX == Dynamic || nx == NX) && (NU == Dynamic || nu == NU));
    for (auto* set : {&sol_, &work_}) {
      set->K.assign(std::size_t(horizon), Gain::Zero(nu, nx));
      set->d.assign(std::size_t(horizon), InputVec::Zero(nu));
      set->P.assign(std::size_t(horizon + 1), StateMat::Zero(nx, nx));
      set->p.assign(std::size_t(horizon + 1), StateVec::Zero(nx));
    }
  }

  /// \brief Run the recursion over time-varying stages.
  /// \tparam Stages indexable container of `LqrStage` (`stages[k]`, k < N), e.g.
  ///                `std::vector<Stage>` or `std::array<Stage, N>`
  /// \param[in] stages stage data, at least N entries
  /// \param[in] qf     terminal weight Qf (nx x nx), symmetric
  /// \param[in] qvf    terminal linear cost qf (nx)
  /// \return Success; InvalidInput (non-finite data, asymmetric Qf); NotPositiveDefinite
  ///         when some H_k is not positive definite (`failed_stage()` tells which).
  ///         On failure the previous solution is kept.
  template <typename Stages>
  Status solve(const Stages& stages, const StateMat& qf, const StateVec& qvf) {
    failed_stage_ = -1;
    if (!all_finite(qf) || !all_finite(qvf) || !is_symmetric(qf)) return Status::InvalidInput;
    work_.P[std::size_t(horizon_)] = qf;
    symmetrize(work_.P[std::size_t(horizon_)]);
    work_.p[std::size_t(horizon_)] = qvf;
    for (Index k = horizon_ - 1; k >= 0; --k) {
      const Stage& s = stages[std::size_t(k)];
      const Status st = step(s.A, s.B, s.Q, s.R, s.S, s.q, s.r, s.c, k);
      if (st != Status::Success) {
        failed_stage_ = k;
        return st;
      }
    }
    std::swap(sol_, work_);
    return Status::Success;
  }

  /// \brief Recursion without terminal linear cost (qf = 0).
  template <typename Stages>
  Status solve(const Stages& stages, const StateMat& qf) {
    return solve(stages, qf, zero_qf_);
  }

  /// \brief Time-invariant data, no affine terms: `P_N = Qf`, `P_k = Ric(P_{k+1})`.
  /// \param[in] a A (nx x nx), \param[in] b B (nx x nu), \param[in] q Q (nx x nx),
  /// \param[in] r R (nu x nu), \param[in] s S (nx x nu), \param[in] qf Qf (nx x nx)
  /// \return as the time-varying overload
  Status solve_time_invariant(const StateMat& a, const Mat<Scalar, NX, NU>& b, const StateMat& q,
                              const SqMat<Scalar, NU>& r, const Mat<Scalar, NX, NU>& s, const StateMat& qf) {
    failed_stage_ = -1;
    if (!all_finite(qf) || !is_symmetric(qf)) return Status::InvalidInput;
    work_.P[std::size_t(horizon_)] = qf;
    symmetrize(work_.P[std::size_t(horizon_)]);
    work_.p[std::size_t(horizon_)].setZero();
    hv_.setZero();
    for (Index k = horizon_ - 1; k >= 0; --k) {
      // zero affine terms: reuse zero_qf_ (nx) and a zero input vector
      const Status st = step(a, b, q, r, s, zero_qf_, zero_u(), zero_qf_, k);
      if (st != Status::Success) {
        failed_stage_ = k;
        return st;
      }
    }
    std::swap(sol_, work_);
    return Status::Success;
  }

  /// \brief Feedback gain K_k (nu x nx), `u_k = -(K_k x_k + d_k)`, 0 <= k < N.
  const Gain& K(Index k) const { return sol_.K[std::size_t(k)]; }
  /// \brief Feed-forward d_k (nu), 0 <= k < N.
  const InputVec& d(Index k) const { return sol_.d[std::size_t(k)]; }
  /// \brief Value Hessian P_k (nx x nx), 0 <= k <= N.
  const StateMat& P(Index k) const { return sol_.P[std::size_t(k)]; }
  /// \brief Value gradient p_k (nx), 0 <= k <= N.
  const StateVec& p(Index k) const { return sol_.p[std::size_t(k)]; }
  /// \brief Horizon N.
  Index horizon() const noexcept { return horizon_; }
  /// \brief Stage at which the last solve failed, -1 if it did not.
  Index failed_stage() const noexcept { return failed_stage_; }

 private:
  struct Solution {
    std::vector<Gain> K;
    std::vector<InputVec> d;
    std::vector<StateMat> P;
    std::vector<StateVec> p;
  };

  const InputVec& zero_u() const noexcept { return zero_u_; }

  template <typename DA, typename DB, typename DQ, typename DR, typename DS, typename Dq, typename Dr, typename Dc>
  Status step(const DA& a, const DB& b, const DQ& q, const DR& r, const DS& s, const Dq& qv, const Dr& rv,
              const Dc& c, Index k) {
    if (!all_finite(a) || !all_finite(b) || !all_finite(q) || !all_finite(r) || !all_finite(s) ||
        !all_finite(qv) || !all_finite(rv) || !all_finite(c))
      return Status::InvalidInput;
    const StateMat& pn = work_.P[std::size_t(k + 1)];
    const StateVec& pvn = work_.p[std::size_t(k + 1)];
    e_ = pvn;
    e_.noalias() += pn * c;
    pb_.noalias() = pn * b;
    pa_.noalias() = pn * a;
    h_ = r;
    h_.noalias() += b.transpose() * pb_;
    symmetrize(h_);
    g_ = s.transpose();
    g_.noalias() += b.transpose() * pa_;
    hv_ = rv;
    hv_.noalias() += b.transpose() * e_;
    const Status st = chol_.compute(h_);
    if (st != Status::Success) return st == Status::InvalidInput ? Status::InvalidInput : st;
    Gain& kk = work_.K[std::size_t(k)];
    InputVec& dk = work_.d[std::size_t(k)];
    kk = g_;
    chol_.solve_in_place(kk);
    dk = hv_;
    chol_.solve_in_place(dk);
    StateMat& pk = work_.P[std::size_t(k)];
    pk = q;
    pk.noalias() += a.transpose() * pa_;
    pk.noalias() -= g_.transpose() * kk;
    symmetrize(pk);
    StateVec& pvk = work_.p[std::size_t(k)];
    pvk = qv;
    pvk.noalias() += a.transpose() * e_;
    pvk.noalias() -= g_.transpose() * dk;
    return all_finite(pk) && all_finite(pvk) ? Status::Success : Status::NumericalFailure;
  }

  Index horizon_, nx_, nu_;
  Index failed_stage_ = -1;
  Solution sol_, work_;
  Cholesky<Scalar, NU> chol_;
  SqMat<Scalar, NU> h_;
  Gain g_;
  InputVec hv_;
  StateVec e_;
  Mat<Scalar, NX, NU> pb_;
  StateMat pa_;
  StateVec zero_qf_;
  InputVec zero_u_;
};

}  // namespace rtoc
