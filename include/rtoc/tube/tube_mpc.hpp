#pragma once
/// \file
/// \brief `rtoc::TubeMpc`: robust tube MPC for `x+ = A x + B u + w`, `w in W`, with
/// polytopic constraints `X = {F_x x <= g_x}`, `U = {F_u u <= g_u}`.
///
/// The controller of D. Q. Mayne, M. M. Seron, S. V. Raković, "Robust model predictive
/// control of constrained linear systems with bounded disturbances", Automatica 41
/// (2005) 219–224. With an ancillary gain K (A_K = A + B K Schur stable) and an RPI set Z
/// of `e+ = A_K e + w` (e.g. `compute_mrpi`), math-to-code map:
/// ```
///   nominal problem    min sum_{k<N} |xb_k|_Q^2 + |ub_k|_R^2 + |xb_N|_P^2           QP on RiccatiIpm
///                      xb_{k+1} = A xb_k + B ub_k
///                      xb_k in X (-) Z, ub_k in U (-) K Z,  xb_N in X_f              tightened rows (setup)
///   initial state      Fixed: xb_0 = xb_1 of the previous plan (x at the first call)  qp.x0_fixed
///                      Free:  x - xb_0 in Z  <=>  F_z xb_0 >= F_z x - h_z             stage-0 general rows
///   applied input      u = ub_0 + K (x - xb_0)                                       step()
///   terminal set X_f   MaximalInvariant (default): O_inf of xb+ = A_K xb in
///                      {X (-) Z} and {K xb in U (-) K Z} (maximal_invariant_set);
///                      Tightened: X (-) Z only; None
///   terminal cost P    the DARE solution for (A, B, Q, R) by default (K = -K_dare)
/// ```
/// With the MaximalInvariant terminal set and P the LQR cost the nominal problem is
/// recursively feasible and `x_k in X`, `u_k in U` for every disturbance sequence in W
/// (Mayne et al. 2005, Prop. 1, Thm 1). Axis-aligned rows become the QP's box bounds,
/// all others general rows, so a box-constrained problem needs no general row except the
/// stage-0 rows of the Free variant and the terminal set.
///
/// Free variant retry: when the Free QP fails, it is re-solved once with xb_0 fixed at the
/// prediction (the Fixed problem, whose data is a feasible point of the Free problem in exact
/// arithmetic). This happens when disturbances push x exactly onto the boundary of X: the
/// rows `x - xb_0 in Z` and the tightened rows then pin xb_0, a feasible set without interior.
///
/// Fallback: when the QP still does not return Success (numerical trouble, a disturbance
/// outside W, a state outside the region of attraction), `step()` returns that status and
/// follows the last successful nominal plan one step further, then the nominal terminal law
/// `ub = K xb` after its end, with `u = ub + K (x - xb)`: the plan satisfies the tightened
/// constraints, so the applied input stays in U as long as `x - xb in Z` still holds.
///
/// Memory: `setup()` allocates (offline); `step()` never allocates.

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <vector>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/lqr/dare.hpp"
#include "rtoc/qp/ocp_qp.hpp"
#include "rtoc/qp/riccati_ipm.hpp"
#include "rtoc/tube/mrpi.hpp"
#include "rtoc/tube/sets.hpp"
#include "rtoc/tube/tightening.hpp"

namespace rtoc {

/// \brief How the nominal initial state is chosen.
enum class TubeInitialState {
  Fixed,  ///< xb_0 = the nominal prediction (x itself at the first call): no extra rows
  Free,   ///< xb_0 a decision variable with x - xb_0 in Z (needs Z in half-space form)
};

/// \brief Terminal constraint of the nominal problem.
enum class TubeTerminal {
  MaximalInvariant,  ///< O_inf of the nominal closed loop inside the tightened sets
  Tightened,         ///< X (-) Z
  None,              ///< no terminal constraint
};

/// \brief Settings of `TubeMpc`.
template <typename Scalar>
struct TubeMpcSettings {
  TubeInitialState initial_state = TubeInitialState::Fixed;   ///< how xb_0 is chosen
  TubeTerminal terminal = TubeTerminal::MaximalInvariant;     ///< terminal constraint of the nominal QP
  OcpQpIpmSettings<Scalar> qp{};       ///< settings of the nominal QP solver
  int terminal_max_steps = 200;        ///< cap of the O_inf computation
};

/// \brief Information of the last `step()`.
template <typename Scalar>
struct TubeMpcInfo {
  Status status = Status::InvalidInput;  ///< of the QP (or InvalidInput for a bad x / no setup)
  bool fallback = false;                 ///< true when the input came from the previous plan
  bool retried = false;                  ///< Free: the QP was re-solved with xb_0 fixed (see step())
  int qp_iterations = 0;                 ///< interior-point iterations
  Scalar objective = 0;                  ///< nominal cost of the QP solution
};

/// \brief Tube MPC (see the file comment).
/// \tparam Scalar float or double, \tparam NX, NU state and input sizes, \tparam N horizon
/// (each fixed or Dynamic). The number of general QP rows is decided by `setup()`.
template <typename Scalar, int NX, int NU, int N = Dynamic>
class TubeMpc {
 public:
  using Settings = TubeMpcSettings<Scalar>;         ///< controller settings
  using Info = TubeMpcInfo<Scalar>;                 ///< result summary of a step()
  using StateVec = Vec<Scalar, NX>;                 ///< nx
  using InputVec = Vec<Scalar, NU>;                 ///< nu
  using StateMat = SqMat<Scalar, NX>;               ///< nx x nx
  using InputMat = Mat<Scalar, NX, NU>;             ///< nx x nu (B)
  using GainMat = Mat<Scalar, NU, NX>;              ///< nu x nx (K)
  using Qp = OcpQp<Scalar, NX, NU, Dynamic, N>;     ///< the nominal QP (general rows set by setup())
  using Solver = RiccatiIpm<Scalar, NX, NU, Dynamic, N>;  ///< its interior-point solver

  /// \brief Sizes the QP and the plan storage (allocates); setup() must run before step().
  /// \param[in] settings controller settings
  /// \param[in] horizon  N (must equal the template N when fixed)
  /// \param[in] nx, nu   state and input sizes (must equal NX, NU when fixed)
  explicit TubeMpc(const Settings& settings = {}, Index horizon = (N == Dynamic ? 1 : N),
                   Index nx = (NX == Dynamic ? 0 : NX), Index nu = (NU == Dynamic ? 0 : NU))
      : settings_(settings), qp_(horizon, nx, nu, 0), solver_(settings.qp, horizon, nx, nu, 0),
        xs_(nx, 0), us_(nu, 0), xt_(nx), ut_(nu), xf_(nx),
        k_(GainMat::Zero(nu, nx)), a_(StateMat::Zero(nx, nx)), b_(InputMat::Zero(nx, nu)),
        fz_(Mat<Scalar, Dynamic, NX>::Zero(0, nx)), hz_(Vec<Scalar, Dynamic>::Zero(0)), plan_x_(nx, horizon + 1),
        plan_u_(nu, horizon), u_(InputVec::Zero(nu)), xbar_(StateVec::Zero(nx)), xnext_(StateVec::Zero(nx)),
        e_(StateVec::Zero(nx)), n_(horizon), nx_(nx), nu_(nu) {}

  /// \brief Offline design: tightened sets, terminal set and the QP data.
  /// \param[in] a, b  nominal model; \param[in] q, r stage weights (q PSD, r PD);
  /// \param[in] x, u  constraint polytopes `F_x x <= g_x`, `F_u u <= g_u` (bounded rows not required)
  /// \param[in] z     RPI set of e+ = (A + B K) e + w (any set of tube/sets.hpp; for the Free
  ///                  initial state it must have `halfspaces()`, e.g. MrpiSet::to_zonotope())
  /// \param[in] k     ancillary gain (u = ub + K e), \param[in] p terminal weight
  /// \return InvalidInput for NaN/Inf or mismatched sizes; Infeasible when a tightened set or
  ///         the terminal set is empty; MaxIterations when O_inf is not finitely determined in
  ///         `terminal_max_steps`; Success otherwise. step() refuses to run until Success.
  template <int NFX, int NFU, typename ZSet>
  Status setup(const StateMat& a, const InputMat& b, const StateMat& q, const SqMat<Scalar, NU>& r,
               const HPolytope<Scalar, NX, NFX>& x, const HPolytope<Scalar, NU, NFU>& u, const ZSet& z,
               const GainMat& k, const StateMat& p) {
    ready_ = false;
    if (!all_finite(a) || !all_finite(b) || !all_finite(q) || !all_finite(r) || !all_finite(k) ||
        !all_finite(p) || x.dim() != nx_ || u.dim() != nu_ || z.dim() != nx_)
      return Status::InvalidInput;
    a_ = a;
    b_ = b;
    k_ = k;
    // Tightened sets.
    HPolytope<Scalar, NX, NFX> xt(x.dim(), x.rows());
    Status s = pontryagin_difference(x, z, xt);
    if (s != Status::Success) return s;
    HPolytope<Scalar, NU, NFU> ut(u.dim(), u.rows());
    s = pontryagin_difference(u, linear_image(k, z), ut);
    if (s != Status::Success) return s;
    xt_ = HPolytopeX<Scalar, NX>(Mat<Scalar, Dynamic, NX>(xt.F), Vec<Scalar, Dynamic>(xt.g));
    ut_ = HPolytopeX<Scalar, NU>(Mat<Scalar, Dynamic, NU>(ut.F), Vec<Scalar, Dynamic>(ut.g));
    // Terminal set.
    if (settings_.terminal == TubeTerminal::MaximalInvariant) {
      Mat<Scalar, Dynamic, NX> f(xt_.rows() + ut_.rows(), nx_);
      Vec<Scalar, Dynamic> g(f.rows());
      f.topRows(xt_.rows()) = xt_.F;
      f.bottomRows(ut_.rows()) = ut_.F * k;
      g << xt_.g, ut_.g;
      const StateMat ak = a + b * k;
      auto inv = maximal_invariant_set(ak, HPolytopeX<Scalar, NX>(f, g), settings_.terminal_max_steps);
      if (inv.status != Status::Success) return inv.status;
      xf_ = inv.set;
    } else if (settings_.terminal == TubeTerminal::Tightened) {
      xf_ = xt_;
    } else {
      xf_ = HPolytopeX<Scalar, NX>(nx_, 0);
    }
    // Tube rows for the Free initial state.
    if (settings_.initial_state == TubeInitialState::Free) {
      if constexpr (has_halfspaces_v<ZSet>) {
        HPolytopeX<Scalar, NX> hz(nx_, 0);
        if (halfspaces(z, hz) != Status::Success) return Status::InvalidInput;
        fz_ = hz.F;
        hz_ = hz.g;
        saved_lg_ = hz.g;
      } else {
        return Status::InvalidInput;  // Free needs Z in half-space form (e.g. MrpiSet::to_zonotope())
      }
    } else {
      fz_.resize(0, nx_);
      hz_.resize(0);
    }
    // Split rows into boxes and general rows.
    split_rows(xt_, xs_, xbox_lo_, xbox_hi_);
    split_rows(ut_, us_, ubox_lo_, ubox_hi_);
    const Index ng_mid = xs_.rows() + us_.rows();
    const Index ng0 = (settings_.initial_state == TubeInitialState::Free ? xs_.rows() + fz_.rows() : 0) + us_.rows();
    const Index ngn = xf_.rows();
    ng_ = std::max(std::max(ng_mid, ng0), ngn);
    qp_ = Qp(n_, nx_, nu_, ng_);
    solver_ = Solver(settings_.qp, n_, nx_, nu_, ng_);
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    for (Index kk2 = 0; kk2 <= n_; ++kk2) {
      auto& st = qp_[kk2];
      const bool term = (kk2 == n_);
      st.Q = term ? p : q;
      if (!term) {
        st.A = a;
        st.B = b;
        st.R = r;
        st.lbu = ubox_lo_;
        st.ubu = ubox_hi_;
      }
      Index row = 0;
      if (term) {
        st.C.topRows(xf_.rows()) = xf_.F;
        st.ug.head(xf_.rows()) = xf_.g;
      } else {
        const bool with_x = kk2 > 0 || settings_.initial_state == TubeInitialState::Free;
        if (with_x) {
          st.lbx = xbox_lo_;
          st.ubx = xbox_hi_;
          st.C.middleRows(row, xs_.rows()) = xs_.F;
          st.ug.segment(row, xs_.rows()) = xs_.g;
          row += xs_.rows();
        }
        st.D.middleRows(row, us_.rows()) = us_.F;
        st.ug.segment(row, us_.rows()) = us_.g;
        row += us_.rows();
        if (kk2 == 0 && settings_.initial_state == TubeInitialState::Free) {
          z_row0_ = row;
          st.C.middleRows(row, fz_.rows()) = fz_;
          st.ug.segment(row, fz_.rows()).setConstant(inf);
        }
      }
    }
    qp_.x0_fixed = settings_.initial_state == TubeInitialState::Fixed;
    initialized_ = false;
    ready_ = true;
    return Status::Success;
  }

  /// \brief One control step at the measured state x. Allocation-free.
  /// \return the status of the nominal QP (Success), or its failure status with the fallback
  ///         input of the file comment (info().fallback); InvalidInput for a non-finite x or
  ///         before a successful setup(), with u() left unchanged.
  Status step(const StateVec& x) {
    info_ = Info{};
    if (!ready_ || !all_finite(x)) return info_.status = Status::InvalidInput;
    if (settings_.initial_state == TubeInitialState::Fixed) {
      qp_.x0 = initialized_ ? xnext_ : x;
    } else {
      auto& lg = qp_[0].lg;
      for (Index i = 0; i < fz_.rows(); ++i) lg(z_row0_ + i) = fz_.row(i).dot(x) - hz_(i);
    }
    const auto* qi = &solver_.solve(qp_);
    info_.qp_iterations = qi->iterations;
    if (qi->status != Status::Success && settings_.initial_state == TubeInitialState::Free && initialized_) {
      // Retry with xb_0 fixed at the prediction (a point of the Free problem's feasible set
      // in exact arithmetic): the Free rows can pin xb_0 to a single point when x is on the
      // boundary of X, a feasible set without interior that an interior-point method may fail on.
      info_.retried = true;
      set_fixed_stage0(true);
      qi = &solver_.solve(qp_);
      info_.qp_iterations += qi->iterations;
      set_fixed_stage0(false);
    }
    info_.status = qi->status;
    if (qi->status == Status::Success) {
      for (Index k = 0; k <= n_; ++k) plan_x_.col(k) = solver_.x(k);
      for (Index k = 0; k < n_; ++k) plan_u_.col(k) = solver_.u(k);
      plan_pos_ = 0;
      have_plan_ = true;
      info_.objective = qi->objective;
    } else if (have_plan_) {
      ++plan_pos_;  // follow the previous plan one step further
      info_.fallback = true;
    } else {
      // No plan yet: the nominal state is x itself, the terminal law is the only choice.
      info_.fallback = true;
      xbar_ = initialized_ ? xnext_ : x;
      u_.noalias() = k_ * xbar_;
      e_ = x - xbar_;
      u_.noalias() += k_ * e_;
      xnext_.noalias() = a_ * xbar_;
      xnext_.noalias() += b_ * (k_ * xbar_);
      initialized_ = true;
      return info_.status;
    }
    // Nominal state and input at the current plan position.
    if (plan_pos_ < n_) {
      xbar_ = plan_x_.col(plan_pos_);
      e_ = x - xbar_;
      u_ = plan_u_.col(plan_pos_);
      u_.noalias() += k_ * e_;
      xnext_ = plan_x_.col(plan_pos_ + 1);
    } else {
      // Past the end of the plan: nominal terminal law, simulated from the plan's last state.
      if (plan_pos_ == n_) xbar_ = plan_x_.col(n_);
      else xbar_ = xnext_;
      e_ = x - xbar_;
      u_.noalias() = k_ * x;  // ub + K e = K xb + K (x - xb)
      xnext_.noalias() = a_ * xbar_;
      xnext_.noalias() += b_ * (k_ * xbar_);
    }
    initialized_ = true;
    return info_.status;
  }

  /// \brief Forget the nominal trajectory (the next step starts from xb_0 = x).
  void reset() noexcept {
    initialized_ = false;
    have_plan_ = false;
  }

  const InputVec& u() const noexcept { return u_; }                 ///< input of the last step
  const StateVec& nominal_state() const noexcept { return xbar_; }  ///< xb_0 of the last step
  const Info& info() const noexcept { return info_; }               ///< info of the last step
  const Settings& settings() const noexcept { return settings_; }   ///< settings given to the constructor
  const GainMat& gain() const noexcept { return k_; }               ///< ancillary gain K of the last setup()
  /// \brief Nominal plan of the last successful QP: states (nx x N+1) and inputs (nu x N).
  const Mat<Scalar, NX, Dynamic>& plan_states() const noexcept { return plan_x_; }
  /// \brief Nominal inputs of the last successful QP (nu x N).
  const Mat<Scalar, NU, Dynamic>& plan_inputs() const noexcept { return plan_u_; }
  /// \brief X (-) Z, U (-) K Z and the terminal set of the last setup().
  const HPolytopeX<Scalar, NX>& tightened_state_set() const noexcept { return xt_; }
  /// \brief U (-) K Z of the last setup().
  const HPolytopeX<Scalar, NU>& tightened_input_set() const noexcept { return ut_; }
  /// \brief Terminal set of the nominal problem of the last setup() (no rows for TubeTerminal::None).
  const HPolytopeX<Scalar, NX>& terminal_set() const noexcept { return xf_; }
  /// \brief General QP rows per stage chosen by setup().
  Index general_rows() const noexcept { return ng_; }
  const Qp& qp() const noexcept { return qp_; }  ///< the nominal QP of the last setup() / step()

 private:
  // Free variant only: switch stage 0 to (or back from) the Fixed problem at the prediction.
  void set_fixed_stage0(bool fixed) {
    auto& st = qp_[0];
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    qp_.x0_fixed = fixed;
    qp_.x0 = xnext_;
    const Index nxr = xs_.rows();
    if (fixed) {
      st.ug.head(nxr).setConstant(inf);
      saved_lg_ = st.lg.segment(z_row0_, fz_.rows());
      st.lg.segment(z_row0_, fz_.rows()).setConstant(-inf);
    } else {
      st.ug.head(nxr) = xs_.g;
      st.lg.segment(z_row0_, fz_.rows()) = saved_lg_;
    }
  }

  // Axis-aligned rows (one non-zero entry) -> box bounds; the others -> general rows.
  template <int D>
  void split_rows(const HPolytopeX<Scalar, D>& p, HPolytopeX<Scalar, D>& general, Vec<Scalar, D>& lo,
                  Vec<Scalar, D>& hi) {
    const Index n = p.dim();
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    lo = Vec<Scalar, D>::Constant(n, -inf);
    hi = Vec<Scalar, D>::Constant(n, inf);
    std::vector<Index> rest;
    for (Index i = 0; i < p.rows(); ++i) {
      Index nz = 0, j0 = 0;
      for (Index j = 0; j < n; ++j)
        if (p.F(i, j) != Scalar(0)) {
          ++nz;
          j0 = j;
        }
      if (nz == 1) {
        const Scalar c = p.F(i, j0), bound = p.g(i) / c;
        if (c > 0) hi(j0) = std::min(hi(j0), bound);
        else lo(j0) = std::max(lo(j0), bound);
      } else if (nz > 0) {
        rest.push_back(i);
      }
    }
    general = select_rows(p, rest);
  }

  Settings settings_;
  Qp qp_;
  Solver solver_;
  HPolytopeX<Scalar, NX> xs_;  // general state rows of X (-) Z
  HPolytopeX<Scalar, NU> us_;  // general input rows of U (-) K Z
  HPolytopeX<Scalar, NX> xt_;
  HPolytopeX<Scalar, NU> ut_;
  HPolytopeX<Scalar, NX> xf_;
  Vec<Scalar, NX> xbox_lo_, xbox_hi_;
  Vec<Scalar, NU> ubox_lo_, ubox_hi_;
  GainMat k_;
  StateMat a_;
  InputMat b_;
  Mat<Scalar, Dynamic, NX> fz_;
  Vec<Scalar, Dynamic> hz_, saved_lg_;
  Mat<Scalar, NX, Dynamic> plan_x_;
  Mat<Scalar, NU, Dynamic> plan_u_;
  InputVec u_;
  StateVec xbar_, xnext_, e_;
  Info info_;
  Index n_, nx_, nu_;
  Index ng_ = 0;
  Index z_row0_ = 0;
  Index plan_pos_ = 0;
  bool ready_ = false;
  bool initialized_ = false;
  bool have_plan_ = false;
};

/// \brief The default offline design of `TubeMpc`: the LQR gain and cost-to-go of (A, B, Q, R)
/// and the epsilon-outer mRPI set of the closed loop.
template <typename Scalar, int NX, int NU, typename WSet>
struct TubeDesign {
  Status status = Status::InvalidInput;  ///< of the DARE, then of compute_mrpi
  Mat<Scalar, NU, NX> K;                 ///< ancillary gain, u = ub + K e (K = -K_dare)
  SqMat<Scalar, NX> P;                   ///< terminal weight (DARE solution)
  MrpiResult<Scalar, NX, WSet> mrpi;     ///< Z = mrpi.set
  /// \brief InvalidInput, zero K and P, empty mRPI set over `w` (sizes nx, nu).
  TubeDesign(const WSet& w, Index nx, Index nu)
      : K(Mat<Scalar, NU, NX>::Zero(nu, nx)), P(SqMat<Scalar, NX>::Zero(nx, nx)), mrpi(w, nx) {}
};

/// \brief K and P from the DARE (lqr/dare.hpp), then `compute_mrpi(A + B K, W, epsilon)`.
/// \return design.status: the DARE's status when it fails (NotStabilizable, InvalidInput, ...),
///         else compute_mrpi's. Offline (allocates).
template <typename Scalar, int NX, int NU, typename WSet>
TubeDesign<Scalar, NX, NU, WSet> design_tube(const SqMat<Scalar, NX>& a, const Mat<Scalar, NX, NU>& b,
                                             const SqMat<Scalar, NX>& q, const SqMat<Scalar, NU>& r, const WSet& w,
                                             Scalar epsilon, const MrpiSettings& settings = {}) {
  TubeDesign<Scalar, NX, NU, WSet> d(w, a.rows(), b.cols());
  const auto dare = solve_dare<Scalar, NX, NU>(a, b, q, r);
  if (dare.status != Status::Success) {
    d.status = dare.status;
    return d;
  }
  d.K = -dare.K;
  d.P = dare.P;
  const SqMat<Scalar, NX> ak = a + b * d.K;
  d.mrpi = compute_mrpi<Scalar, NX>(ak, w, epsilon, settings);
  d.status = d.mrpi.status;
  return d;
}

}  // namespace rtoc
