#pragma once
/// \file
/// \brief `rtoc::RtiNmpc`: real-time iteration (RTI) and full SQP for `rtoc::NmpcOcp`, each
/// Gauss–Newton QP solved by `rtoc::RiccatiIpm` in the tangent space of the state manifold.
///
/// Multiple shooting: the guess is a state trajectory x̄_0..x̄_N and inputs ū_0..ū_{N-1};
/// the QP is posed in the deltas `x_k = x̄_k ⊕ dx_k`, `u_k = ū_k + du_k` (references:
/// Diehl, Bock, Schlöder et al. 2002/2005 for the RTI scheme; Gros, Zanon, Quirynen,
/// Bemporad & Diehl 2020, "From linear to nonlinear MPC: bridging the gap via the
/// real-time iteration", for the preparation/feedback split).
///
/// Math-to-code map of `prepare()` (T = tangent map at x̄_k, all cost/constraint
/// derivatives ambient as the models give them):
/// ```
///   A_k, B_k   = Ti(F_k) dF/dx T, Ti(F_k) dF/du  at (x̄_k, ū_k)            Rk4::step_tangent
///   b_k        = F(x̄_k, ū_k) ⊖ x̄_{k+1}                                     (the shooting gap)
///   Q_k, S_k, R_k, q_k, r_k = T' l_xx T, l_ux T, l_uu, T' l_x, l_u         (Gauss–Newton for LS costs)
///   x rows     lbx_i - x̄_i <= dx_j <= ubx_i - x̄_i   (j = tangent_index(i), k >= 1)
///   u rows     lbu - ū_k <= du <= ubu - ū_k
///   g rows     lg - (C x̄ + D ū) <= C T dx + D du <= ug - (C x̄ + D ū)
///   h rows     h_x T dx + h_u du <= -h(x̄_k, ū_k)
///   soft rows  zl = zu = soft_l1, Zl = Zu = soft_l2
/// ```
/// `feedback(x̂)`: `dx_0 = x̂ ⊖ x̄_0` is the only data that depends on the measurement;
/// it enters the QP as its fixed initial state (qp.x0). Then one `RiccatiIpm` solve, and
/// on Success the full step `x̄_k <- x̄_k ⊕ dx_k`, `ū_k <- ū_k + du_k` (x̄_0 = x̂).
/// `step(x̂)` = `prepare()` + `feedback(x̂)` (the monolithic RTI step).
///
/// Full SQP (`solve(x̂)`): prepare + QP + a backtracking line search on the l1 merit
/// `phi = J + P_soft + nu (sum_k |b_k|_1 + |x̂ ⊖ x̄_0|_1 + hard violations)`, with
/// `nu >= 1.1 max|multiplier|` (never decreased, Nocedal & Wright 2006, Sec. 18.3) and
/// Armijo acceptance `phi(alpha) <= phi(0) - eta alpha pred`, where
/// `pred = P_soft + nu V_hard - qp_objective(dz)` is the decrease predicted by the QP model
/// (positive for a large enough nu). It stops with Success when
/// `|dz|_inf <= tol_step max(1, |z|_inf)` and the gaps and hard violations are below
/// `tol_feasibility`: the QP's stationarity `H dz + g + J'lambda = 0` then gives the
/// NLP's stationarity up to `|H dz|` (Gauss–Newton converges linearly, at a rate set by
/// the residual curvature the Hessian omits).
///
/// Status rules: every call returns a Status; on anything but Success the plan
/// (x̄, ū) stays what it was before the call (`solve()` restores it), so `u(0)` is the
/// previous (shifted) plan's input and a fallback can take over. No heap allocation in
/// `prepare()`, `feedback()`, `step()`, `shift()` and `solve()` (constructor allocates).

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/linalg.hpp"
#include "rtoc/core/manifold.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/nmpc/ocp.hpp"
#include "rtoc/qp/ocp_qp.hpp"
#include "rtoc/qp/riccati_ipm.hpp"

namespace rtoc {

/// \brief Settings of `RtiNmpc` (plain aggregate, documented defaults).
template <typename Scalar>
struct RtiNmpcSettings {
  OcpQpIpmSettings<Scalar> qp{};            ///< settings of the QP solver (RiccatiIpm)
  int max_sqp_iterations = 100;             ///< full-SQP iteration cap, >= 1
  Scalar tol_step = Scalar(1e-8);           ///< SQP: |dz|_inf <= tol_step max(1, |z|_inf), > 0
  Scalar tol_feasibility = Scalar(1e-8);    ///< SQP: gaps and hard violations (inf-norm), > 0
  bool line_search = true;                  ///< SQP: backtracking on the l1 merit (else full steps)
  Scalar armijo = Scalar(1e-4);             ///< SQP: sufficient-decrease factor eta in (0, 1)
  Scalar backtrack = Scalar(0.5);           ///< SQP: step reduction factor in (0, 1)
  Scalar min_step_length = Scalar(1e-8);    ///< SQP: alpha below this -> MinStepReached, in (0, 1)
  /// SQP: cap on the QP's four relative tolerances while solve() runs (RTI uses `qp` as
  /// given). An interior-point QP leaves active rows ~mu / lambda inside their bounds;
  /// the SQP would converge to that offset point, so its QPs must be solved well below
  /// `tol_step` (measured: QP tolerance 1e-8 left the cart-pole SQP 5.9e-6 and the
  /// quadrotor 7.6e-4 from Ipopt's optimum; 1e-12 gave 3e-10 and 2e-8).
  Scalar sqp_qp_tolerance = Scalar(1e-12);
  /// Project each stage Hessian [Q S'; S R] onto {eigenvalues >= hessian_floor max(1, |H|)}
  /// (for user costs with exact, possibly indefinite Hessians; off for least squares).
  bool convexify = false;
  Scalar hessian_floor = Scalar(1e-8);      ///< relative eigenvalue floor of `convexify`, >= 0

  /// \brief Success when every field is in its documented range and `qp.validate()`
  /// succeeds, else InvalidInput.
  Status validate() const {
    const bool ok = max_sqp_iterations >= 1 && tol_step > 0 && tol_feasibility > 0 && armijo > 0 &&
                    armijo < 1 && backtrack > 0 && backtrack < 1 && min_step_length > 0 &&
                    min_step_length < 1 && hessian_floor >= 0 && std::isfinite(hessian_floor) &&
                    sqp_qp_tolerance > 0;
    return ok ? qp.validate() : Status::InvalidInput;
  }
};

/// \brief Result of a `feedback()`, `step()` or `solve()` call.
template <typename Scalar>
struct RtiNmpcInfo {
  Status status = Status::InvalidInput;   ///< outcome of the call
  Status qp_status = Status::InvalidInput;  ///< status of the last QP solve
  int qp_iterations = 0;                  ///< interior-point iterations of the last QP
  int qp_iterations_total = 0;            ///< summed over the SQP iterations (= qp_iterations for RTI)
  int sqp_iterations = 0;                 ///< QPs solved (1 for RTI)
  Scalar cost = 0;           ///< J + soft penalties at the last linearisation point
  Scalar gap = 0;            ///< max |b_k|_inf (and |x̂ ⊖ x̄_0|) at the last linearisation point
  Scalar violation = 0;      ///< max hard-constraint violation at the last linearisation point
  Scalar step_norm = 0;      ///< |dz|_inf of the last QP step
  Scalar step_length = 0;    ///< accepted alpha of the last step (1 in RTI)
  Scalar merit = 0;          ///< l1 merit after the last SQP step (SQP only)
  Scalar merit_penalty = 0;  ///< nu of the merit (SQP only)
};

/// \brief Real-time iteration / SQP nonlinear MPC (see file comment).
///
/// \code
///   auto ocp = rtoc::make_nmpc_ocp(rtoc::Rk4(model, 0.05), cost);   // + bounds
///   rtoc::RtiNmpc<decltype(ocp), 20> mpc(ocp);
///   mpc.initialize(x_hover, u_hover);
///   loop: mpc.prepare();                     // before the measurement arrives
///         const auto& info = mpc.feedback(x_measured);   // one QP
///         apply(info.status == rtoc::Status::Success ? mpc.u(0) : fallback);
///         mpc.shift();
/// \endcode
/// \tparam Ocp an `NmpcOcp`
/// \tparam N   horizon (fixed or Dynamic)
template <typename Ocp, int N = Dynamic>
class RtiNmpc {
 public:
  using Scalar = typename Ocp::Scalar;               ///< float or double
  using Integrator = typename Ocp::Integrator;       ///< discrete dynamics of the problem
  using Manifold = typename Ocp::Manifold;           ///< state manifold
  static constexpr int NX = Ocp::NX;                 ///< ambient state size (or Dynamic)
  static constexpr int NU = Ocp::NU;                 ///< input size (or Dynamic)
  static constexpr int NDX = Manifold::ndx;          ///< tangent size: the QP's state size
  static constexpr int NG = Ocp::NG;                 ///< linear rows per stage (or Dynamic)
  static constexpr int NH = Ocp::NH;                 ///< path-constraint rows (or Dynamic)
  static constexpr int NGQ = size_add(NG, NH);       ///< general rows of the QP: NG + NH
  using State = typename Ocp::State;                 ///< nx
  using Input = typename Ocp::Input;                 ///< nu
  using Tangent = Vec<Scalar, NDX>;                  ///< ndx
  using Qp = OcpQp<Scalar, NDX, NU, NGQ, N>;         ///< the QP built by prepare()
  using QpSolver = RiccatiIpm<Scalar, NDX, NU, NGQ, N>;  ///< its interior-point solver
  using Settings = RtiNmpcSettings<Scalar>;          ///< solver settings
  using Info = RtiNmpcInfo<Scalar>;                  ///< result summary of a call

  /// \param[in] ocp      problem (copied; mutable through ocp())
  /// \param[in] settings solver settings
  /// \param[in] horizon  N (must equal the template N when fixed)
  /// Allocates every buffer once; the guess starts at x̄ = 0 (q = identity on the manifold's
  /// normalisation), ū = 0: call initialize() before the first solve.
  explicit RtiNmpc(const Ocp& ocp, const Settings& settings = {}, Index horizon = (N == Dynamic ? 1 : N))
      : ocp_(ocp),
        settings_(settings),
        n_(horizon),
        nx_(ocp.integrator.state_dim()),
        ndx_(ocp.integrator.tangent_dim()),
        nu_(ocp.integrator.input_dim()),
        ng_(ocp.rows()),
        nh_(ocp.path.size()),
        qp_(horizon, ndx_, nu_, ng_ + nh_),
        qp_solver_(settings.qp, horizon, ndx_, nu_, ng_ + nh_),
        xs_(make_array(horizon, State(State::Zero(nx_)))),
        us_(make_array(horizon, Input(Input::Zero(nu_)))),
        xs_save_(xs_),
        us_save_(us_),
        xnext_(State::Zero(nx_)),
        x0_(State::Zero(nx_)),
        dx_(Tangent::Zero(ndx_)),
        lx_(State::Zero(nx_)),
        lu_(Input::Zero(nu_)),
        lxx_(SqMat<Scalar, NX>::Zero(nx_, nx_)),
        luu_(SqMat<Scalar, NU>::Zero(nu_, nu_)),
        lux_(Mat<Scalar, NU, NX>::Zero(nu_, nx_)),
        rows_(Vec<Scalar, NG>::Zero(ng_)),
        h_(Vec<Scalar, NH>::Zero(nh_)),
        hx_(Mat<Scalar, NH, NX>::Zero(nh_, nx_)),
        hu_(Mat<Scalar, NH, NU>::Zero(nh_, nu_)),
        hess_(ndx_ + nu_, ndx_ + nu_),
        eig_(ndx_ + nu_) {
    assert((N == Dynamic || horizon == N) && horizon >= 1 && "RtiNmpc: horizon mismatch");
    hess_.setZero();
    qp_.x0_fixed = true;
  }

  /// \brief The problem (mutable: references, weights, bounds; re-validated by prepare()).
  /// A change takes effect at the next prepare(): feedback() solves the QP that the last
  /// prepare() built, with the data of that moment (qp() shows it). To apply a new input
  /// limit this tick, call prepare() again (or step()) before feedback().
  Ocp& ocp() noexcept { return ocp_; }
  /// \brief The problem (read-only).
  const Ocp& ocp() const noexcept { return ocp_; }
  /// \brief Settings (mutable; validated by every call). The QP settings are copied to the
  /// QP solver by each prepare().
  Settings& settings() noexcept { return settings_; }

  /// \brief Constant guess x̄_k = x, ū_k = u (x is projected onto the manifold).
  /// \return InvalidInput (guess unchanged) when x or u is not finite or x not projectable
  Status initialize(const State& x, const Input& u) {
    State xp = x;
    if (Manifold::normalize(xp) != Status::Success || !all_finite(u)) return Status::InvalidInput;
    for (Index k = 0; k <= n_; ++k) xs_[size_t(k)] = xp;
    for (Index k = 0; k < n_; ++k) us_[size_t(k)] = u;
    prepared_ = false;
    return Status::Success;
  }
  /// \brief Guess of stage k: state (k = 0..N) and, for k < N, input.
  Status set_guess(Index k, const State& x, const Input& u) {
    assert(k >= 0 && k <= n_);
    State xp = x;
    if (Manifold::normalize(xp) != Status::Success || !all_finite(u)) return Status::InvalidInput;
    xs_[size_t(k)] = xp;
    if (k < n_) us_[size_t(k)] = u;
    prepared_ = false;
    return Status::Success;
  }

  /// \brief Preparation phase: integrate and linearise along the guess and build the
  /// whole QP except its initial state (see the file comment). Allocation-free.
  /// \return Success; InvalidInput (bad settings or problem data); NumericalFailure (the
  ///         integrator, the cost or a constraint produced a non-finite value)
  Status prepare() {
    prepared_ = false;
    if (settings_.validate() != Status::Success || ocp_.validate(n_) != Status::Success)
      return Status::InvalidInput;
    qp_solver_.settings() = settings_.qp;
    const Status s = linearize();
    if (s != Status::Success) return s;
    prepared_ = true;
    return Status::Success;
  }

  /// \brief Feedback phase: set `dx_0 = x ⊖ x̄_0`, solve the prepared QP, take the step.
  /// \param[in] x measured state (projected onto the manifold)
  /// \return info; status Success, InvalidInput (x not finite / not projectable, `x ⊖ x̄_0`
  ///         not finite, or no prepare() since the last step or shift), or the QP's non-Success status
  ///         (Infeasible, MaxIterations, ...). The plan changes only on Success.
  const Info& feedback(const State& x) {
    info_.status = Status::InvalidInput;
    info_.sqp_iterations = 0;
    if (!prepared_) return info_;
    x0_ = x;
    if (Manifold::normalize(x0_) != Status::Success) return info_;
    // A difference that overflows (a finite x far from the plan) must not reach qp_.x0:
    // prepare() validates the whole QP, x0 included, and would fail from then on.
    Manifold::difference(xs_[0], x0_, dx_);
    if (!all_finite(dx_)) return info_;
    qp_.x0 = dx_;
    const Status qs = solve_qp();
    info_.qp_iterations_total = info_.qp_iterations;
    info_.sqp_iterations = 1;
    if (qs != Status::Success) {
      info_.status = qs;
      return info_;
    }
    take_step(Scalar(1), xs_, us_);
    xs_[0] = x0_;
    prepared_ = false;
    info_.step_length = Scalar(1);
    info_.status = Status::Success;
    return info_;
  }

  /// \brief The monolithic RTI step: prepare() then feedback(x). A non-finite x is
  /// InvalidInput before prepare(): the plan, and a QP an earlier prepare() built, stay as
  /// they are (as after a feedback(x) that rejects x).
  const Info& step(const State& x) {
    if (!all_finite(x)) {
      info_ = Info{};
      info_.status = Status::InvalidInput;
      return info_;
    }
    const Status s = prepare();
    if (s != Status::Success) {
      info_ = Info{};
      info_.status = s;
      return info_;
    }
    return feedback(x);
  }

  /// \brief Shift the plan one stage forward (x̄_k <- x̄_{k+1}, ū_k <- ū_{k+1}; the last
  /// state and input are duplicated): the warm start of the next tick.
  void shift() {
    for (Index k = 0; k < n_; ++k) xs_[size_t(k)] = xs_[size_t(k + 1)];
    for (Index k = 0; k + 1 < n_; ++k) us_[size_t(k)] = us_[size_t(k + 1)];
    prepared_ = false;
  }

  /// \brief Full SQP from the current guess with x_0 = x (see the file comment).
  /// \return info; Success, MaxIterations, MinStepReached (line search failed), a QP
  ///         failure, InvalidInput or NumericalFailure; on any non-Success status the
  ///         guess is restored to what it was before the call.
  const Info& solve(const State& x) {
    Info result{};
    x0_ = x;
    if (Manifold::normalize(x0_) != Status::Success) {
      info_ = result;
      return info_;
    }
    xs_save_ = xs_;
    us_save_ = us_;
    Scalar nu_merit = 0;
    for (int it = 0;; ++it) {
      Status s = prepare();
      if (s == Status::Success) {
        auto& qs = qp_solver_.settings();
        const Scalar cap = settings_.sqp_qp_tolerance;
        qs.tol_stationarity = std::min(qs.tol_stationarity, cap);
        qs.tol_equality = std::min(qs.tol_equality, cap);
        qs.tol_inequality = std::min(qs.tol_inequality, cap);
        qs.tol_complementarity = std::min(qs.tol_complementarity, cap);
        Manifold::difference(xs_[0], x0_, dx_);
        if (!all_finite(dx_)) return restore(result, Status::InvalidInput);  // see feedback()
        qp_.x0 = dx_;
        const Scalar d0 = qp_.x0.template lpNorm<1>();
        hard_l1_ += d0;
        info_.gap = std::max(info_.gap, qp_.x0.template lpNorm<Eigen::Infinity>());
        s = solve_qp();
        result.qp_status = info_.qp_status;
        result.qp_iterations = info_.qp_iterations;
        result.qp_iterations_total += info_.qp_iterations;
        ++result.sqp_iterations;
      }
      result.cost = info_.cost;
      result.gap = info_.gap;
      result.violation = info_.violation;
      result.step_norm = info_.step_norm;
      if (s != Status::Success) return restore(result, s);
      const bool feasible = std::max(info_.gap, info_.violation) <= settings_.tol_feasibility;
      if (feasible && info_.step_norm <= settings_.tol_step * std::max(Scalar(1), trajectory_norm())) {
        take_step(Scalar(1), xs_, us_);
        xs_[0] = x0_;
        result.step_length = Scalar(1);
        result.merit_penalty = nu_merit;
        result.merit = merit(nu_merit);
        result.status = Status::Success;
        info_ = result;
        return info_;
      }
      if (it + 1 >= settings_.max_sqp_iterations) return restore(result, Status::MaxIterations);
      nu_merit = std::max(nu_merit, Scalar(1.1) * multiplier_norm());
      const Scalar phi0 = cost_ + soft_ + nu_merit * hard_l1_;
      const Scalar pred = soft_ + nu_merit * hard_l1_ - qp_solver_.info().objective;
      // Trial points are written into the saved-plan buffers' counterparts: xs_try = xs ⊕ alpha dz.
      Scalar alpha = Scalar(1);
      Scalar phi = 0;
      for (;;) {
        xs_try_from_current(alpha);
        phi = settings_.line_search ? merit_at_try(nu_merit) : Scalar(0);
        if (!settings_.line_search) break;
        // Armijo with a rounding allowance: near convergence pred falls below the merit's
        // resolution, and the exact full step must not be rejected for noise. The merit
        // sums |phi| ~ J and nu times ~(N+1) ndx gap entries, each rounded at eps |z|.
        const Scalar noise = Scalar(10) * std::numeric_limits<Scalar>::epsilon() *
                             (std::max(Scalar(1), std::abs(phi0)) +
                              nu_merit * Scalar((n_ + 1) * ndx_) * std::max(Scalar(1), trajectory_norm()));
        if (std::isfinite(phi) && phi <= phi0 - settings_.armijo * alpha * std::max(pred, Scalar(0)) + noise) break;
        alpha *= settings_.backtrack;
        if (alpha < settings_.min_step_length) {
          result.step_length = alpha;
          return restore(result, Status::MinStepReached);
        }
      }
      accept_try();
      result.step_length = alpha;
      result.merit = phi;
      result.merit_penalty = nu_merit;
    }
  }

  /// \brief Info of the last call.
  const Info& info() const noexcept { return info_; }
  /// \brief Planned state x̄_k (k = 0..N).
  const State& x(Index k) const {
    assert(k >= 0 && k <= n_);
    return xs_[size_t(k)];
  }
  /// \brief Planned input ū_k (k = 0..N-1); `u(0)` is the input to apply after a feedback.
  const Input& u(Index k) const {
    assert(k >= 0 && k < n_);
    return us_[size_t(k)];
  }
  /// \brief The QP of the last prepare() (tangent coordinates, deltas).
  const Qp& qp() const noexcept { return qp_; }
  /// \brief The QP solver (multipliers, Riccati gains of the last QP).
  const QpSolver& qp_solver() const noexcept { return qp_solver_; }
  /// \brief True between a successful prepare() and the next feedback()/shift().
  bool prepared() const noexcept { return prepared_; }

  /// \brief Horizon N.
  Index horizon() const noexcept { return n_; }

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

 private:
  template <typename T>
  using Array = StageArray<T, N>;

  template <typename T>
  static Array<T> make_array(Index horizon, const T& proto) {
    if constexpr (N == Dynamic) {
      return Array<T>(size_t(horizon + 1), proto);
    } else {
      (void)horizon;
      Array<T> a;
      for (auto& s : a) s = proto;
      return a;
    }
  }

  // Accumulate a row's violation of [lb, ub] at value v: hard rows into hard (l1 sum and
  // max), soft rows into the penalty l1 s + 0.5 l2 s^2.
  void accumulate(Scalar v, Scalar lb, Scalar ub, Scalar l1, Scalar l2) {
    const Scalar s = std::max({v - ub, lb - v, Scalar(0)});
    if (!(s > Scalar(0))) return;
    if (l1 > Scalar(0) || l2 > Scalar(0)) {
      soft_ += l1 * s + Scalar(0.5) * l2 * s * s;
    } else {
      hard_l1_ += s;
      max_violation_ = std::max(max_violation_, s);
    }
  }

  // Violations of the inequality rows of stage k at (x, u) (u ignored at k = N).
  // `evaluated`: rows_ (and h_, k < N) already hold C x + D u and h(x, u) at this point
  // (build_rows computed them), so they are not evaluated a second time.
  void stage_violations(Index k, const State& x, const Input& u, bool evaluated) {
    const bool term = (k == n_);
    if (k > 0) {
      const State& lb = term ? ocp_.lbx_terminal : ocp_.lbx;
      const State& ub = term ? ocp_.ubx_terminal : ocp_.ubx;
      for (Index i = 0; i < nx_; ++i) accumulate(x(i), lb(i), ub(i), ocp_.soft_l1_x(i), ocp_.soft_l2_x(i));
    }
    if (term) {
      if constexpr (NG != 0) {
        if (!evaluated) rows_.noalias() = ocp_.C_terminal * x;
        for (Index i = 0; i < ng_; ++i)
          accumulate(rows_(i), ocp_.lg_terminal(i), ocp_.ug_terminal(i), ocp_.soft_l1_g(i), ocp_.soft_l2_g(i));
      }
      return;
    }
    for (Index i = 0; i < nu_; ++i) accumulate(u(i), ocp_.lbu(i), ocp_.ubu(i), Scalar(0), Scalar(0));
    if constexpr (NG != 0) {
      if (!evaluated) {
        rows_.noalias() = ocp_.C * x;
        rows_.noalias() += ocp_.D * u;
      }
      for (Index i = 0; i < ng_; ++i) accumulate(rows_(i), ocp_.lg(i), ocp_.ug(i), ocp_.soft_l1_g(i), ocp_.soft_l2_g(i));
    }
    if constexpr (NH != 0) {
      if (!evaluated) ocp_.path.eval(x, u, h_, hx_, hu_);
      const Scalar inf = std::numeric_limits<Scalar>::infinity();
      for (Index i = 0; i < nh_; ++i) accumulate(h_(i), -inf, Scalar(0), ocp_.soft_l1_h(i), ocp_.soft_l2_h(i));
    }
  }

  // The QP rows of stage k around (x̄_k, ū_k); see the file comment's map.
  void build_rows(Index k, const State& x, const Input& u) {
    auto& s = qp_[k];
    const bool term = (k == n_);
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    s.lbx.setConstant(-inf);
    s.ubx.setConstant(inf);
    s.zl.setZero();
    s.zu.setZero();
    s.Zl.setZero();
    s.Zu.setZero();
    if (k > 0) {
      const State& lb = term ? ocp_.lbx_terminal : ocp_.lbx;
      const State& ub = term ? ocp_.ubx_terminal : ocp_.ubx;
      for (Index i = 0; i < nx_; ++i) {
        const Index j = Manifold::tangent_index(i);
        if (j < 0) continue;
        s.lbx(j) = lb(i) - x(i);
        s.ubx(j) = ub(i) - x(i);
        s.zl(j) = s.zu(j) = ocp_.soft_l1_x(i);
        s.Zl(j) = s.Zu(j) = ocp_.soft_l2_x(i);
      }
    }
    if (!term) {
      s.lbu = ocp_.lbu - u;
      s.ubu = ocp_.ubu - u;
    }
    if constexpr (NGQ != 0) {
      const Index g0 = ndx_ + nu_;
      if constexpr (NG != 0) {
        auto cg = s.C.topRows(ng_);
        if (term) {
          rows_.noalias() = ocp_.C_terminal * x;
          Manifold::tangent_columns(x, ocp_.C_terminal, cg);
          s.D.topRows(ng_).setZero();
          s.lg.head(ng_) = ocp_.lg_terminal - rows_;
          s.ug.head(ng_) = ocp_.ug_terminal - rows_;
        } else {
          rows_.noalias() = ocp_.C * x;
          rows_.noalias() += ocp_.D * u;
          Manifold::tangent_columns(x, ocp_.C, cg);
          s.D.topRows(ng_) = ocp_.D;
          s.lg.head(ng_) = ocp_.lg - rows_;
          s.ug.head(ng_) = ocp_.ug - rows_;
        }
        s.zl.segment(g0, ng_) = s.zu.segment(g0, ng_) = ocp_.soft_l1_g;
        s.Zl.segment(g0, ng_) = s.Zu.segment(g0, ng_) = ocp_.soft_l2_g;
      }
      if constexpr (NH != 0) {
        auto cr = s.C.bottomRows(nh_);
        if (term) {
          cr.setZero();
          s.D.bottomRows(nh_).setZero();
          s.lg.tail(nh_).setConstant(-inf);
          s.ug.tail(nh_).setConstant(inf);
        } else {
          ocp_.path.eval(x, u, h_, hx_, hu_);
          Manifold::tangent_columns(x, hx_, cr);
          s.D.bottomRows(nh_) = hu_;
          s.lg.tail(nh_).setConstant(-inf);
          s.ug.tail(nh_) = -h_;
          s.zl.tail(nh_) = s.zu.tail(nh_) = ocp_.soft_l1_h;
          s.Zl.tail(nh_) = s.Zu.tail(nh_) = ocp_.soft_l2_h;
        }
      }
    }
  }

  // Linearise along (xs_, us_): fills the QP (except x0), cost_, soft_, hard_l1_, gap, violation.
  Status linearize() {
    cost_ = soft_ = hard_l1_ = max_violation_ = 0;
    Scalar gap = 0;
    for (Index k = 0; k < n_; ++k) {
      auto& s = qp_[k];
      const State& x = xs_[size_t(k)];
      const Input& u = us_[size_t(k)];
      if (ocp_.integrator.step_tangent(x, u, xnext_, s.A, s.B) != Status::Success)
        return Status::NumericalFailure;
      Manifold::difference(xs_[size_t(k + 1)], xnext_, dx_);
      s.b = dx_;
      gap = std::max(gap, dx_.template lpNorm<Eigen::Infinity>());
      hard_l1_ += dx_.template lpNorm<1>();
      cost_ += ocp_.cost.stage_derivatives(k, x, u, lx_, lu_, lxx_, luu_, lux_);
      Manifold::tangent_hessian(x, lxx_, lx_, s.Q, s.q);  // Q = T' lxx T, q = T' lx
      Manifold::tangent_columns(x, lux_, s.S);
      s.R = luu_;
      s.r = lu_;
      build_rows(k, x, u);
      stage_violations(k, x, u, true);
      if (settings_.convexify) convexify(s, false);
    }
    {
      auto& s = qp_[n_];
      const State& x = xs_[size_t(n_)];
      cost_ += ocp_.cost.terminal_derivatives(x, lx_, lxx_);
      Manifold::tangent_hessian(x, lxx_, lx_, s.Q, s.q);  // Q = T' lxx T, q = T' lx
      build_rows(n_, x, us_[0]);
      stage_violations(n_, x, us_[0], true);
      if (settings_.convexify) convexify(s, true);
    }
    if (!std::isfinite(cost_) || !std::isfinite(hard_l1_) || !std::isfinite(soft_)) return Status::NumericalFailure;
    if (qp_.validate() != Status::Success) return Status::NumericalFailure;
    info_.cost = cost_ + soft_;
    info_.gap = gap;
    info_.violation = max_violation_;
    return Status::Success;
  }

  // Eigenvalue projection of [Q S'; S R] (terminal: of Q_N, padded with an identity input
  // block so that the workspace keeps its size) onto eigenvalues >= floor max(1, |H|).
  template <typename St>
  void convexify(St& s, bool terminal) {
    hess_.topLeftCorner(ndx_, ndx_) = s.Q;
    if (terminal) {
      hess_.bottomLeftCorner(nu_, ndx_).setZero();
      hess_.topRightCorner(ndx_, nu_).setZero();
      hess_.bottomRightCorner(nu_, nu_).setIdentity();
    } else {
      hess_.bottomLeftCorner(nu_, ndx_) = s.S;
      hess_.topRightCorner(ndx_, nu_) = s.S.transpose();
      hess_.bottomRightCorner(nu_, nu_) = s.R;
    }
    eig_.compute(hess_);
    if (eig_.info() != Eigen::Success) return;
    const auto& ev = eig_.eigenvalues();
    const Scalar floor = settings_.hessian_floor * std::max(Scalar(1), ev.cwiseAbs().maxCoeff());
    if (ev.minCoeff() >= floor) return;
    const auto& v = eig_.eigenvectors();
    hess_.setZero();
    for (Index i = 0; i < v.cols(); ++i) hess_.noalias() += std::max(ev(i), floor) * v.col(i) * v.col(i).transpose();
    s.Q = hess_.topLeftCorner(ndx_, ndx_);
    symmetrize(s.Q);
    if (!terminal) {
      s.S = hess_.bottomLeftCorner(nu_, ndx_);
      s.R = hess_.bottomRightCorner(nu_, nu_);
      symmetrize(s.R);
    }
  }

  Status solve_qp() {
    const auto& qi = qp_solver_.solve(qp_);
    info_.qp_status = qi.status;
    info_.qp_iterations = qi.iterations;
    if (qi.status != Status::Success) return qi.status;
    Scalar nrm = 0;
    for (Index k = 0; k <= n_; ++k) {
      nrm = std::max(nrm, qp_solver_.x(k).template lpNorm<Eigen::Infinity>());
      if (k < n_) nrm = std::max(nrm, qp_solver_.u(k).template lpNorm<Eigen::Infinity>());
    }
    info_.step_norm = nrm;
    return Status::Success;
  }

  // (xs, us) <- (xs ⊕ alpha dx, us + alpha du) from the last QP solution.
  template <typename XA, typename UA>
  void take_step(Scalar alpha, XA& xs, UA& us) {
    for (Index k = 0; k <= n_; ++k) {
      dx_ = alpha * qp_solver_.x(k);
      xnext_ = xs[size_t(k)];
      Manifold::integrate(xnext_, dx_, xs[size_t(k)]);
      if (k < n_) us[size_t(k)] += alpha * qp_solver_.u(k);
    }
  }

  void xs_try_from_current(Scalar alpha) {
    // Trial point (xs_try_, us_try_) = current plan ⊕ alpha times the last QP step.
    xs_try_ = xs_;
    us_try_ = us_;
    take_step(alpha, xs_try_, us_try_);
  }
  void accept_try() {
    xs_ = xs_try_;
    us_ = us_try_;
  }

  // l1 merit of (xs_try_, us_try_): cost + soft penalties + nu (gaps + x0 gap + hard violations).
  Scalar merit_at_try(Scalar nu_merit) {
    cost_ = soft_ = hard_l1_ = max_violation_ = 0;
    Manifold::difference(xs_try_[0], x0_, dx_);
    hard_l1_ += dx_.template lpNorm<1>();
    for (Index k = 0; k < n_; ++k) {
      const State& x = xs_try_[size_t(k)];
      const Input& u = us_try_[size_t(k)];
      if (ocp_.integrator.step(x, u, xnext_) != Status::Success) return std::numeric_limits<Scalar>::infinity();
      Manifold::difference(xs_try_[size_t(k + 1)], xnext_, dx_);
      hard_l1_ += dx_.template lpNorm<1>();
      cost_ += ocp_.cost.stage(k, x, u);
      stage_violations(k, x, u, false);
    }
    cost_ += ocp_.cost.terminal(xs_try_[size_t(n_)]);
    stage_violations(n_, xs_try_[size_t(n_)], us_try_[0], false);
    return cost_ + soft_ + nu_merit * hard_l1_;
  }

  // l1 merit of the current plan (after the final step).
  Scalar merit(Scalar nu_merit) {
    xs_try_ = xs_;
    us_try_ = us_;
    return merit_at_try(nu_merit);
  }

  Scalar multiplier_norm() const {
    Scalar m = 0;
    for (Index k = 0; k <= n_; ++k) {
      if (k < n_) m = std::max(m, qp_solver_.pi(k).template lpNorm<Eigen::Infinity>());
      m = std::max(m, qp_solver_.lam_lower(k).template lpNorm<Eigen::Infinity>());
      m = std::max(m, qp_solver_.lam_upper(k).template lpNorm<Eigen::Infinity>());
    }
    return m;
  }

  Scalar trajectory_norm() const {
    Scalar m = 0;
    for (Index k = 0; k <= n_; ++k) {
      m = std::max(m, xs_[size_t(k)].template lpNorm<Eigen::Infinity>());
      if (k < n_) m = std::max(m, us_[size_t(k)].template lpNorm<Eigen::Infinity>());
    }
    return m;
  }

  const Info& restore(Info& result, Status s) {
    xs_ = xs_save_;
    us_ = us_save_;
    prepared_ = false;
    result.status = s;
    info_ = result;
    return info_;
  }

  Ocp ocp_;
  Settings settings_;
  Index n_, nx_, ndx_, nu_, ng_, nh_;
  Qp qp_;
  QpSolver qp_solver_;
  Array<State> xs_;
  Array<Input> us_;
  Array<State> xs_save_;
  Array<Input> us_save_;
  Array<State> xs_try_ = xs_;
  Array<Input> us_try_ = us_;
  State xnext_, x0_;
  Tangent dx_;
  State lx_;
  Input lu_;
  SqMat<Scalar, NX> lxx_;
  SqMat<Scalar, NU> luu_;
  Mat<Scalar, NU, NX> lux_;
  Vec<Scalar, NG> rows_;
  Vec<Scalar, NH> h_;
  Mat<Scalar, NH, NX> hx_;
  Mat<Scalar, NH, NU> hu_;
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> hess_;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>> eig_;
  Scalar cost_ = 0, soft_ = 0, hard_l1_ = 0, max_violation_ = 0;
  bool prepared_ = false;
  Info info_{};
};

}  // namespace rtoc
