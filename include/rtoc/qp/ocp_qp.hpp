#pragma once
/// \file
/// \brief `rtoc::OcpQp`: data of an optimal-control-structured quadratic program.
///
/// For stages k = 0..N-1 and the terminal stage N:
/// ```
///   min  sum_{k<N} 0.5 [x;u]' [Q S'; S R] [x;u] + q'x + r'u  +  0.5 x_N' Q_N x_N + q_N' x_N
///        + sum_k sum_{soft rows i} zl_i sl_i + 0.5 Zl_i sl_i^2 + zu_i su_i + 0.5 Zu_i su_i^2
///   s.t. x_{k+1} = A_k x_k + B_k u_k + b_k                          k = 0..N-1
///        lbx_k <= x_k <= ubx_k,  lbu_k <= u_k <= ubu_k              (+-inf allowed per entry)
///        lg_k  <= C_k x_k + D_k u_k <= ug_k                          (NG general rows)
///        a softened side i:  v_i - lb_i + sl_i >= 0,  ub_i - v_i + su_i >= 0,  s >= 0
///        x_0 = x0 (fixed)   or   x_0 free, subject to the stage-0 bounds and rows
/// ```
/// Constraint rows of a stage are numbered `[x rows (nx); u rows (nu); general rows (ng)]`,
/// `nc = nx + nu + ng`; the soft-penalty vectors `zl, zu, Zl, Zu` use that numbering.
/// A side (lower or upper) of a row is *soft* exactly when its penalty is non-zero
/// (`zl_i > 0` or `Zl_i > 0`); the L1 weight `zl` gives an exact penalty once it exceeds
/// the constraint's multiplier, the L2 weight `Zl` keeps the slack problem strongly convex.
///
/// Conventions of the terminal stage N: only `Q, q, lbx, ubx, C, lg, ug` and the x / g
/// soft penalties are read; `A, B, b, S, R, r, D, lbu, ubu` are ignored.
/// With `x0_fixed` the stage-0 state rows (`lbx_0, ubx_0`) are ignored and `x_0 = x0`
/// enters the stage-0 general rows as data (x0 is eliminated from the problem).
///
/// The data is a plain value type: the solver never modifies it and keeps no pointer to it.
/// Construction sizes everything once and sets neutral defaults (A = I, all other
/// matrices and vectors 0, bounds +-inf, no soft rows, x0 fixed at 0); filling it in
/// place allocates nothing.

#include <Eigen/Core>
#include <array>
#include <cassert>
#include <limits>
#include <type_traits>
#include <vector>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief Contiguous storage for the N+1 stages: `std::array` for a fixed horizon,
/// a `std::vector` sized once in the constructor for `N = Dynamic`.
template <typename T, int N>
using StageArray = std::conditional_t<N == Dynamic, std::vector<T>, std::array<T, size_t(N == Dynamic ? 1 : N + 1)>>;

/// \brief Number of constraint rows of one stage, `nx + nu + ng` (Dynamic if any is).
constexpr int ocp_rows(int nx, int nu, int ng) noexcept { return size_add(size_add(nx, nu), ng); }

/// \brief Data of one stage of an `OcpQp` (see the file comment for the meaning of each member).
/// \tparam Scalar float or double
/// \tparam NX state size, \tparam NU input size, \tparam NG general rows per stage (each fixed or Dynamic)
template <typename Scalar, int NX, int NU, int NG>
struct OcpQpStage {
  static constexpr int NC = ocp_rows(NX, NU, NG);  ///< constraint rows `[x; u; g]`: nx + nu + ng
  Mat<Scalar, NX, NX> A;   ///< dynamics state matrix (nx x nx)
  Mat<Scalar, NX, NU> B;   ///< dynamics input matrix (nx x nu)
  Vec<Scalar, NX> b;       ///< dynamics offset (nx)
  SqMat<Scalar, NX> Q;     ///< state weight (nx x nx), symmetric
  Mat<Scalar, NU, NX> S;   ///< cross weight (nu x nx); [Q S'; S R] must be positive semi-definite
  SqMat<Scalar, NU> R;     ///< input weight (nu x nu), symmetric
  Vec<Scalar, NX> q;       ///< state gradient (nx)
  Vec<Scalar, NU> r;       ///< input gradient (nu)
  Vec<Scalar, NX> lbx;     ///< state lower bound (nx), -inf = none
  Vec<Scalar, NX> ubx;     ///< state upper bound (nx), +inf = none
  Vec<Scalar, NU> lbu;     ///< input lower bound (nu), -inf = none
  Vec<Scalar, NU> ubu;     ///< input upper bound (nu), +inf = none
  Mat<Scalar, NG, NX> C;   ///< general rows, state part (ng x nx)
  Mat<Scalar, NG, NU> D;   ///< general rows, input part (ng x nu)
  Vec<Scalar, NG> lg;      ///< general rows lower bound (ng), -inf = none
  Vec<Scalar, NG> ug;      ///< general rows upper bound (ng), +inf = none
  Vec<Scalar, NC> zl;      ///< L1 penalty of the lower slacks (nc rows [x; u; g]), >= 0
  Vec<Scalar, NC> zu;      ///< L1 penalty of the upper slacks (nc), >= 0
  Vec<Scalar, NC> Zl;      ///< L2 (diagonal) penalty of the lower slacks (nc), >= 0
  Vec<Scalar, NC> Zu;      ///< L2 (diagonal) penalty of the upper slacks (nc), >= 0

  /// \brief Sizes every member and sets the neutral defaults of the file comment.
  OcpQpStage(Index nx = (NX == Dynamic ? 0 : NX), Index nu = (NU == Dynamic ? 0 : NU),
             Index ng = (NG == Dynamic ? 0 : NG))
      : A(nx, nx), B(nx, nu), b(nx), Q(nx, nx), S(nu, nx), R(nu, nu), q(nx), r(nu), lbx(nx),
        ubx(nx), lbu(nu), ubu(nu), C(ng, nx), D(ng, nu), lg(ng), ug(ng), zl(nx + nu + ng),
        zu(nx + nu + ng), Zl(nx + nu + ng), Zu(nx + nu + ng) {
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    A.setIdentity();
    B.setZero();
    b.setZero();
    Q.setZero();
    S.setZero();
    R.setZero();
    q.setZero();
    r.setZero();
    lbx.setConstant(-inf);
    ubx.setConstant(inf);
    lbu.setConstant(-inf);
    ubu.setConstant(inf);
    C.setZero();
    D.setZero();
    lg.setConstant(-inf);
    ug.setConstant(inf);
    zl.setZero();
    zu.setZero();
    Zl.setZero();
    Zu.setZero();
  }

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// \brief An optimal-control-structured QP (see the file comment for the problem).
///
/// \tparam Scalar float or double
/// \tparam NX     state size (fixed or Dynamic)
/// \tparam NU     input size (fixed or Dynamic)
/// \tparam NG     general constraint rows per stage (fixed, 0 for none, or Dynamic)
/// \tparam N      horizon: number of dynamics steps (fixed or Dynamic); there are N+1 stages
template <typename Scalar, int NX, int NU, int NG = 0, int N = Dynamic>
struct OcpQp {
  static_assert(is_valid_size(NX) && is_valid_size(NU) && is_valid_size(NG) && is_valid_size(N),
                "OcpQp: sizes must be non-negative or Dynamic");
  static_assert(N != 0, "OcpQp: the horizon must have at least one step");
  using Stage = OcpQpStage<Scalar, NX, NU, NG>;  ///< data of one stage
  using StateVec = Vec<Scalar, NX>;              ///< nx

  StageArray<Stage, N> stage;  ///< stages k = 0..N (N+1 entries); stage[N] is terminal
  StateVec x0;                 ///< initial state (nx), used when `x0_fixed`
  bool x0_fixed = true;        ///< true: x_0 = x0 is eliminated; false: x_0 is a decision variable

  /// \brief Sizes all stages once (Dynamic sizes are taken from the arguments; fixed
  /// sizes must match them).
  /// \param[in] horizon N (>= 1), \param[in] nx, nu, ng stage sizes
  explicit OcpQp(Index horizon = (N == Dynamic ? 1 : N), Index nx = (NX == Dynamic ? 0 : NX),
                 Index nu = (NU == Dynamic ? 0 : NU), Index ng = (NG == Dynamic ? 0 : NG))
      : stage(make_stages(horizon, nx, nu, ng)), x0(StateVec::Zero(nx)), n_(horizon), nx_(nx), nu_(nu), ng_(ng) {
    assert((N == Dynamic || horizon == N) && "OcpQp: horizon mismatch");
    assert((NX == Dynamic || nx == NX) && "OcpQp: nx mismatch");
    assert((NU == Dynamic || nu == NU) && "OcpQp: nu mismatch");
    assert((NG == Dynamic || ng == NG) && "OcpQp: ng mismatch");
    assert(horizon >= 1 && "OcpQp: horizon must be >= 1");
  }

  /// \brief Stage k (0..N).
  Stage& operator[](Index k) {
    assert(k >= 0 && k <= n_);
    return stage[size_t(k)];
  }
  /// \brief Stage k (0..N), read-only.
  const Stage& operator[](Index k) const {
    assert(k >= 0 && k <= n_);
    return stage[size_t(k)];
  }

  Index horizon() const noexcept { return n_; }        ///< N
  Index nx() const noexcept { return nx_; }            ///< state size
  Index nu() const noexcept { return nu_; }            ///< input size
  Index ng() const noexcept { return ng_; }            ///< general rows per stage
  Index nc() const noexcept { return nx_ + nu_ + ng_; }  ///< constraint rows per stage

  /// \brief Checks the data that a solver relies on.
  /// \return InvalidInput when any matrix or vector holds NaN/Inf (bounds may be +-inf but
  ///         not NaN), Q_k or R_k is not symmetric, a lower bound exceeds its upper bound,
  ///         a lower bound is +inf or an upper bound -inf, a soft penalty is negative or
  ///         not finite, or (x0 fixed) x0 is not finite; Success otherwise.
  ///         Definiteness is not checked here: the solver reports NotPositiveDefinite.
  Status validate() const {
    if (validate_x0() != Status::Success) return Status::InvalidInput;
    for (Index k = 0; k <= n_; ++k)
      if (validate_stage(k) != Status::Success) return Status::InvalidInput;
    return Status::Success;
  }

  /// \brief The x0 part of validate(): x0 finite when `x0_fixed` (a free x0 is not read).
  Status validate_x0() const { return (x0_fixed && !all_finite(x0)) ? Status::InvalidInput : Status::Success; }

  /// \brief The checks of validate() on stage k alone: validate() is validate_x0() and
  /// validate_stage(0..N). A solver's own pass over the stages can check each stage just
  /// before it reads it (the OCP-QP solvers do; see OcpQpIpm::setup()).
  /// \param[in] k stage, 0..N
  RTOC_FLATTEN Status validate_stage(Index k) const {
    assert(k >= 0 && k <= n_);
    const Stage& s = stage[size_t(k)];
    // (is_symmetric is also false for a non-finite matrix: Q and R are not tested twice.)
    // Time-invariant weights, Q_k bit for bit Q_{k-1}, pass the test Q_{k-1} passed: the
    // byte comparison reads each entry once, the symmetry test reads the matrix and its
    // transpose through a stack copy (0.7 us of a 11 us unconstrained 12 x 4, N = 20 solve).
    const Stage* prev = k > 0 ? &stage[size_t(k - 1)] : nullptr;
    const bool ok =
        all_finite(s.q) && ((prev && same_bits(s.Q, prev->Q)) || is_symmetric(s.Q)) && all_finite(s.C) &&
        bounds_ok(s.lg, s.ug) && bounds_ok(s.lbx, s.ubx) && penalties_ok(s) &&
        (k == n_ ||  // the terminal stage's A, B, b, S, R, r, D, lbu, ubu are not read
         (all_finite(s.A) && all_finite(s.B) && all_finite(s.b) && all_finite(s.S) && all_finite(s.r) &&
          ((prev && same_bits(s.R, prev->R)) || is_symmetric(s.R)) && all_finite(s.D) && bounds_ok(s.lbu, s.ubu)));
    return ok ? Status::Success : Status::InvalidInput;
  }

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

 private:
  // lb <= ub, lb != +inf, ub != -inf and no NaN hold exactly when d = ub - lb has no NaN
  // and no entry below zero: +inf - +inf and -inf - -inf are NaN, a finite ub against
  // lb = +inf or a finite lb against ub = -inf gives -inf, and the difference of two
  // distinct floating-point numbers is never zero (gradual underflow). One vectorised
  // NaN-propagating minimum (a count of three comparisons ran entry by entry).
  template <typename V>
  static bool bounds_ok(const V& lb, const V& ub) {
    return lb.size() == 0 || Scalar((ub - lb).array().template minCoeff<Eigen::PropagateNaN>()) >= Scalar(0);
  }
  // zl, zu, Zl, Zu >= 0 and finite in two vectorised reductions: the sum of x * 0 is 0 or
  // NaN (no overflow, unlike a sum of the penalties), and with every entry finite the
  // minimum is exact (a count of z >= 0 per vector ran entry by entry, 4 x 16 scalar
  // comparisons per 12 x 4 stage).
  static bool penalties_ok(const Stage& s) {
    if (s.zl.size() == 0) return true;
    const auto zero = Scalar(0);
    const Scalar f = (s.zl.array() * zero + s.zu.array() * zero + s.Zl.array() * zero + s.Zu.array() * zero).sum();
    const Scalar m = s.zl.array().min(s.zu.array()).min(s.Zl.array().min(s.Zu.array())).minCoeff();
    return f == zero && m >= zero;
  }
  static StageArray<Stage, N> make_stages(Index horizon, Index nx, Index nu, Index ng) {
    if constexpr (N == Dynamic) {
      return StageArray<Stage, N>(size_t(horizon + 1), Stage(nx, nu, ng));
    } else {
      StageArray<Stage, N> a;
      for (auto& s : a) s = Stage(nx, nu, ng);
      return a;
    }
  }

  Index n_, nx_, nu_, ng_;
};

}  // namespace rtoc
