#pragma once
/// \file
/// \brief `rtoc::IlqrSolver`: Gauss–Newton iLQR with input boxes (box-DDP) and the
/// feasibility-driven multiple-shooting mode (FDDP), in the tangent space of the
/// model's state manifold; optionally the full second-order (DDP) backward pass with the
/// dynamics' curvature, exact (second-order adjoint through the integrator's stages) or
/// from finite differences of the Jacobians.
///
/// Papers implemented:
/// - W. Li, E. Todorov, "Iterative linear quadratic regulator design for nonlinear
///   biological movement systems", ICINCO 2004 (Gauss–Newton iLQR);
/// - Y. Tassa, T. Erez, E. Todorov, "Synthesis and stabilization of complex behaviors
///   through online trajectory optimization", IROS 2012, Sec. II (regularisation schedule,
///   backward-pass update of V that stays consistent with the regularised gains);
/// - Y. Tassa, N. Mansard, E. Todorov, "Control-limited differential dynamic
///   programming", ICRA 2014 (box-QP for k, clamped rows of K zeroed);
/// - C. Mastalli et al., "Crocoddyl: An efficient and versatile framework for
///   multi-contact optimal control", ICRA 2020, Sec. IV (FDDP: gaps carried in the
///   backward pass, closed by the nonlinear rollout, acceptance of cost increases);
/// - D. Q. Mayne, "A second-order gradient method for determining optimal trajectories of
///   non-linear discrete-time systems", Int. J. Control 3(1), 1966; D. H. Jacobson,
///   D. Q. Mayne, "Differential Dynamic Programming", Elsevier 1970 (the second-order
///   terms V_x' F_zz of the backward pass, DynamicsHessian::Exact and FiniteDifference).
///
/// Math-to-code map (tangent coordinates dx; `(+)`, `(-)` the manifold's integrate/difference):
/// ```
///  linearise():   F(x_k,u_k), A_k = dF/ddx, B_k = dF/du              (Rk4::step_tangent)
///                 d_{k+1} = F(x_k,u_k) (-) x_{k+1},  d_0 = x0 (-) x_0  (gaps; 0 when feasible)
///                 l_x = T' l_x^amb, l_xx = T' l_xx^amb T, l_ux = l_ux^amb T  (T = tangent_map(x_k))
///  backward():    V_N = l_N
///                 v+   = V_x,k+1 + V_xx,k+1 d_{k+1}
///                 Q_x  = l_x + A'v+            Q_u  = l_u + B'v+
///                 Q_xx = l_xx + A'V_xx A       Q_uu = l_uu + B'V_xx B     Q_ux = l_ux + B'V_xx A
///                 second order, z = (dx, u), H = d^2 (v+'F) / dz^2 (dynamics_curvature()):
///                   Exact: the integrator's reverse sweep over the stages recorded by
///                   linearise() (Rk4::hessian, core/integrator.hpp);
///                   FiniteDifference: H = d/dz (J' v+), J = [A B], from differences of
///                   the Jacobians stored by linearise() (jacobian_differences());
///                 Q_xx += H_xx, Q_uu += H_uu, Q_ux += H_ux                       (DDP)
///                 regularised: Q_uu + lambda I           (RegularizationMode::ControlHessian)
///                          or  Q_uu + lambda B'B, Q_ux + lambda B'A  (ValueHessian: V_xx + lambda I)
///                 k = -Q_uu^-1 Q_u,  K = -Q_uu^-1 Q_ux   (unbounded, Cholesky)
///                 k = argmin_{lb-u <= k <= ub-u} 0.5 k'Q_uu k + Q_u'k (BoxQp),
///                     K_free = -Q_uu,ff^-1 Q_ux,free,  K_clamped = 0            (bounded)
///                 V_x  = Q_x + K'Q_uu k + K'Q_u + Q_ux'k      (unregularised Q's: V is the
///                 V_xx = Q_xx + K'Q_uu K + K'Q_ux + Q_ux'K     exact closed-loop model value)
///                 symmetrise V_xx;  dV1 += k'Q_u;  dV2 += 0.5 k'Q_uu k
///  expected change of the model cost for step alpha:  dJ(alpha) = alpha dV1 + alpha^2 dV2
///                 (infeasible: dV1, dV2 from one linear rollout of the affine model, which is
///                  exactly linear in alpha because k and the gaps are both scaled by alpha)
///  forward(alpha): x^_0 = x0 (feasible) or x_0 (+) alpha d_0 (infeasible)
///                 u^_k = clamp(u_k + alpha k_k + K_k (x^_k (-) x_k), lower, upper)
///                 x^_{k+1} = F(x^_k, u^_k) (+) (alpha - 1) d_{k+1}
///                 (Exact mode, alpha = 1 after an accepted full step: F's Jacobians and tape
///                  at the trial too, swapped in as the next linearisation if it is accepted)
///  accept when J - J^ >= armijo * (-dJ(alpha))  (or, infeasible with -dJ < 0,
///                 J - J^ >= infeasible_increase * (-dJ(alpha)));  alpha = 1, 1/2, ... >= alpha_min
///                 (a cost with nonnegative() stops a trial once its partial sum is past
///                  the acceptable J^; a feasible trial with -dJ < 0 is not rolled out)
///  converged when feasible and -dV1 <= tolerance (1 + |J|)
/// ```
/// Regularisation schedule (Tassa et al. 2012): increase `delta = max(delta f, f)`,
/// `lambda = max(lambda delta, lambda_min)`; decrease `delta = min(delta / f, 1/f)`,
/// `lambda = lambda delta`, set to 0 below `lambda_min`. Increased after a failed
/// factorisation (the backward pass is repeated) and after a failed line search (no
/// step is taken) and after an accepted step of length alpha <= lambda_increase_alpha
/// (1/4); decreased after an accepted step with alpha > lambda_decrease_alpha (1/2, i.e.
/// full steps), kept in between (Crocoddyl's step-length thresholds). A factorisation that fails
/// because the unregularised Q_uu at the failing stage has a negative eigenvalue -s
/// (second-order passes) raises lambda to at least 3 s at once (ControlHessian mode), the
/// shift that makes that stage's Q_uu + lambda I positive definite with margin 2 s, instead
/// of the several schedule steps it would take from a small lambda (3 measured best of
/// 1.6..8 on the cart-pole and quadrotor second-order solves: 25 and 20 accepted steps).

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/core/linalg.hpp"
#include "rtoc/core/manifold.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/ddp/box_qp.hpp"
#include "rtoc/ddp/problem.hpp"

namespace rtoc {

/// \brief Where the Levenberg–Marquardt term enters the backward pass.
enum class RegularizationMode : int {
  ControlHessian,  ///< Q_uu + lambda I
  ValueHessian,    ///< V_xx + lambda I in Q_uu and Q_ux (Tassa et al. 2012, eq. 10)
};

/// \brief Curvature of the dynamics in the backward pass.
enum class DynamicsHessian : int {
  /// Dropped: Q_xx = l_xx + A'V_xx A etc. (Gauss–Newton iLQR). Converges linearly where
  /// the value gradient V_x times the dynamics' curvature is not small at the optimum.
  GaussNewton,
  /// Added: the Hessian of v+'F(x,u) in (dx, u), from forward differences of the
  /// Jacobians (ndx + nu extra `step_tangent` calls per stage and linearisation); the
  /// Newton step of DDP (Mayne 1966, Jacobson & Mayne 1970), quadratic convergence near a
  /// minimiser where the full Q_uu is positive definite. Any model.
  FiniteDifference,
  /// Added as for FiniteDifference, but exact: the integrator's second-order adjoint
  /// (`hessian()`, core/integrator.hpp) from the model's `hessian_contraction`, evaluated in
  /// each backward pass from the stages recorded by the linearisation. Needs
  /// `Integrator::has_exact_hessian` (a Euclidean model with the hook, e.g. the cart-pole);
  /// otherwise solve() returns InvalidInput.
  Exact,
};

namespace detail {
template <typename I, typename = void>
struct integrator_has_exact_hessian : std::false_type {};
template <typename I>
struct integrator_has_exact_hessian<I, std::void_t<decltype(I::has_exact_hessian), typename I::Tape>>
    : std::bool_constant<I::has_exact_hessian> {};
struct NoTape {};
template <typename C, typename = void>
struct has_nonnegative : std::false_type {};
template <typename C>
struct has_nonnegative<C, std::void_t<decltype(std::declval<const C&>().nonnegative())>> : std::true_type {};
/// The cost's optional `bool nonnegative() const` (every l_k, l_N >= 0), else false.
template <typename C>
bool cost_is_nonnegative(const C& c) {
  if constexpr (has_nonnegative<C>::value) return c.nonnegative();
  (void)c;
  return false;
}
template <typename I, bool = integrator_has_exact_hessian<I>::value>
struct TapeOf {
  using type = NoTape;
};
template <typename I>
struct TapeOf<I, true> {
  using type = typename I::Tape;
};
}  // namespace detail

/// \brief Settings of IlqrSolver (units: cost units unless stated).
template <typename Scalar>
struct IlqrSettings {
  /// Cap on accepted steps (>= 0).
  int max_iterations = 1000;
  /// Convergence: feasible and expected first-order reduction `-dV1 <= tolerance (1 + |J|)`
  /// (> 0). Default 1e4 eps (2.2e-12 in double, 1.2e-3 in float).
  Scalar tolerance = Scalar(1e4) * std::numeric_limits<Scalar>::epsilon();
  Scalar lambda_init = Scalar(1e-6);    ///< initial regularisation (>= 0)
  Scalar lambda_min = Scalar(1e-6);     ///< below it a decrease sets lambda to 0 (> 0)
  Scalar lambda_max = Scalar(1e10);     ///< above it the solve stops (> lambda_min)
  Scalar lambda_factor = Scalar(1.6);   ///< growth factor f of the schedule (> 1), Tassa 2012
  /// An accepted step of length alpha > this decreases lambda (Crocoddyl's DDP
  /// `th_stepdec` = 0.5: with halving, only full steps); [0, 1).
  Scalar lambda_decrease_alpha = Scalar(0.5);
  /// An accepted step of length alpha <= this increases lambda, as a failed line search
  /// does (the quadratic model was trusted too far; Crocoddyl's later solvers use 0.25,
  /// its DDP 0.01); steps in between keep it. [0, lambda_decrease_alpha]; 0 never.
  Scalar lambda_increase_alpha = Scalar(0.25);
  RegularizationMode regularization = RegularizationMode::ControlHessian;  ///< see enum
  Scalar alpha_min = Scalar(1) / Scalar(1024);  ///< smallest line-search step, 2^-10 (0, 1]
  Scalar armijo = Scalar(0.1);          ///< sufficient-decrease fraction (0, 1), Crocoddyl's 0.1
  /// FDDP: while infeasible, a cost increase up to this multiple of the predicted
  /// increase is accepted (>= 1); Crocoddyl's `th_acceptnegstep` = 2.
  Scalar infeasible_increase = Scalar(2);
  BoxQpSettings<Scalar> box_qp;  ///< settings of the per-stage box QP (Tassa 2014 defaults)
  /// Gauss–Newton (default, iLQR) or the dynamics' curvature, exact or by finite
  /// differences (DDP).
  DynamicsHessian dynamics_hessian = DynamicsHessian::GaussNewton;

  /// \brief Success, or InvalidInput when a field is outside its documented range.
  Status validate() const noexcept {
    const bool good = max_iterations >= 0 && tolerance > Scalar(0) && std::isfinite(tolerance) &&
                      lambda_init >= Scalar(0) && lambda_min > Scalar(0) &&
                      lambda_max > lambda_min && std::isfinite(lambda_max) &&
                      lambda_init <= lambda_max && lambda_factor > Scalar(1) &&
                      std::isfinite(lambda_factor) && lambda_decrease_alpha >= Scalar(0) &&
                      lambda_decrease_alpha < Scalar(1) && lambda_increase_alpha >= Scalar(0) &&
                      lambda_increase_alpha <= lambda_decrease_alpha && alpha_min > Scalar(0) &&
                      alpha_min <= Scalar(1) && armijo > Scalar(0) && armijo < Scalar(1) &&
                      infeasible_increase >= Scalar(1) && std::isfinite(infeasible_increase) &&
                      (dynamics_hessian == DynamicsHessian::GaussNewton ||
                       dynamics_hessian == DynamicsHessian::FiniteDifference ||
                       dynamics_hessian == DynamicsHessian::Exact);
    return good ? box_qp.validate() : Status::InvalidInput;
  }
};

/// \brief One line of the per-iteration log (passed to the callback).
template <typename Scalar>
struct IlqrIterationLog {
  int iteration = 0;                     ///< accepted steps so far
  Scalar cost = Scalar(0);               ///< cost after the step (before, if rejected)
  Scalar expected_reduction = Scalar(0); ///< -(alpha dV1 + alpha^2 dV2) at the tried alpha
  Scalar actual_reduction = Scalar(0);   ///< J - J^ (0 when rejected)
  Scalar alpha = Scalar(0);              ///< accepted step (0 when the line search failed)
  Scalar lambda = Scalar(0);             ///< regularisation used by the backward pass
  Scalar gradient_norm = Scalar(0);      ///< max_k |projected Q_u,k|_inf of the backward pass
  Scalar gap_norm = Scalar(0);           ///< max_k |d_k|_inf before the step
  bool accepted = false;                 ///< step accepted
};

/// \brief Result of IlqrSolver::solve.
template <typename Scalar>
struct IlqrInfo {
  Status status = Status::InvalidInput;   ///< see docs/ddp.md for each value
  int iterations = 0;                     ///< accepted steps
  int backward_passes = 0;                ///< backward passes run (including retries)
  int line_search_failures = 0;           ///< rejected line searches (lambda increased)
  Scalar cost = Scalar(0);                ///< cost of the last iterate
  Scalar expected_reduction = Scalar(0);  ///< -dV1 of the last backward pass
  Scalar gradient_norm = Scalar(0);       ///< max_k |projected Q_u|_inf of the last backward pass
  Scalar gap_norm = Scalar(0);            ///< max_k |d_k|_inf of the last iterate (0: feasible)
  Scalar lambda = Scalar(0);              ///< final regularisation
};

/// \brief iLQR / box-DDP / FDDP solver (see file comment for the algorithm).
///
/// \tparam Problem an `rtoc::DdpProblem<Integrator, Cost>`
/// \tparam N       horizon (number of inputs), fixed or Dynamic (then given to the constructor)
///
/// All trajectory storage is allocated in the constructor; `solve()` allocates
/// nothing when the model sizes are fixed (the horizon may be Dynamic).
template <typename Problem, int N = Dynamic>
class IlqrSolver {
 public:
  using Integrator = typename Problem::Integrator;    ///< discrete dynamics of the problem
  using Cost = typename Problem::Cost;                ///< cost of the problem
  using Scalar = typename Integrator::Scalar;         ///< float or double
  using Manifold = typename Integrator::Manifold;     ///< state manifold (core/manifold.hpp)
  static constexpr int NX = Integrator::NX;           ///< state size (ambient), or Dynamic
  static constexpr int NU = Integrator::NU;           ///< input size, or Dynamic
  static constexpr int NDX = Integrator::NDX;         ///< tangent size, or Dynamic
  using State = Vec<Scalar, NX>;                      ///< nx
  using Input = Vec<Scalar, NU>;                      ///< nu
  using Tangent = Vec<Scalar, NDX>;                   ///< ndx
  using TangentMat = SqMat<Scalar, NDX>;              ///< ndx x ndx
  using TangentInputMat = Mat<Scalar, NDX, NU>;       ///< ndx x nu
  using GainMat = Mat<Scalar, NU, NDX>;               ///< nu x ndx (feedback gain)
  using InputMat = SqMat<Scalar, NU>;                 ///< nu x nu
  static constexpr int NZ = (NDX == Dynamic || NU == Dynamic) ? Dynamic : NDX + NU;  ///< ndx + nu
  using StateTrajectory = std::vector<State>;         ///< N+1 states
  using InputTrajectory = std::vector<Input>;         ///< N inputs
  using GainTrajectory = std::vector<GainMat>;        ///< N feedback gains
  using Settings = IlqrSettings<Scalar>;              ///< solver settings
  using Info = IlqrInfo<Scalar>;                      ///< result summary of a solve
  using Log = IlqrIterationLog<Scalar>;               ///< one line of the iteration log
  /// Per-iteration callback: called after every line search with the log line and
  /// the user pointer given to set_callback(). Must not throw.
  using Callback = void (*)(const Log&, void* user);

  /// \param[in] problem  problem (copied)
  /// \param[in] settings settings (copied; validated by solve())
  /// \param[in] horizon  N (must equal N when N is fixed; >= 1). Allocates all storage.
  explicit IlqrSolver(const Problem& problem, const Settings& settings = {},
                      Index horizon = (N == Dynamic ? 1 : N))
      : problem_(problem),
        settings_(settings),
        n_(horizon),
        nx_(problem.integrator.state_dim()),
        ndx_(problem.integrator.tangent_dim()),
        nu_(problem.integrator.input_dim()),
        box_(settings.box_qp, nu_),
        chol_(nu_) {
    assert((N == Dynamic || horizon == N) && horizon >= 1 && "IlqrSolver: bad horizon");
    const std::size_t n = std::size_t(n_), n1 = n + 1;
    const State zx = State::Zero(nx_);
    const Input zu = Input::Zero(nu_);
    const Tangent zt = Tangent::Zero(ndx_);
    const TangentMat zt2 = TangentMat::Zero(ndx_, ndx_);
    const TangentInputMat zb = TangentInputMat::Zero(ndx_, nu_);
    const GainMat zk = GainMat::Zero(nu_, ndx_);
    const InputMat zu2 = InputMat::Zero(nu_, nu_);
    xs_.assign(n1, zx); xs_try_.assign(n1, zx); sol_xs_.assign(n1, zx);
    us_.assign(n, zu); us_try_.assign(n, zu); sol_us_.assign(n, zu);
    gaps_.assign(n1, zt);
    a_.assign(n, zt2); b_.assign(n, zb);
    lx_.assign(n1, zt); lxx_.assign(n1, zt2);
    lu_.assign(n, zu); luu_.assign(n, zu2); lux_.assign(n, zk);
    k_.assign(n, zu); kk_.assign(n, zk); sol_k_.assign(n, zu); sol_kk_.assign(n, zk);
    vx_.assign(n1, zt); vxx_.assign(n1, zt2);
    x0_ = zx; xnext_ = zx;
    lx_amb_ = zx; lxx_amb_ = SqMat<Scalar, NX>::Zero(nx_, nx_); lux_amb_ = Mat<Scalar, NU, NX>::Zero(nu_, nx_);
    vplus_ = zt; qx_ = zt; dx_ = zt; dxn_ = zt;
    va_ = zt2; qxx_ = zt2; tmp_dd_ = zt2;
    vb_ = zb; kt_ = zb; at_ = zt2; bt_ = zk;
    qu_ = zu; quk_ = zu; lbk_ = zu; ubk_ = zu; du_ = zu;
    quu_ = zu2; quu_r_ = zu2;
    qux_ = zk; qux_r_ = zk;
    xfd_ = zx; ufd_ = zu; xnfd_ = zx; afd_ = zt2; bfd_ = zb; tfd_ = zt;
    hzz_ = SqMat<Scalar, NZ>::Zero(ndx_ + nu_, ndx_ + nu_);
    if (settings.dynamics_hessian == DynamicsHessian::FiniteDifference)
      djac_.assign(n, JacobianDifferences::Zero(ndx_, (ndx_ + nu_) * (ndx_ + nu_)));
    if constexpr (kExactHessian) {
      if (settings.dynamics_hessian == DynamicsHessian::Exact) {
        tapes_.assign(n, problem_.integrator.make_tape());
        tapes_try_.assign(n, problem_.integrator.make_tape());
        a_try_.assign(n, zt2);
        b_try_.assign(n, zb);
      }
    }
  }

  /// \brief Solve from a control guess (iLQR / box-DDP): the initial state trajectory
  /// is the rollout of `us_guess` (clamped into the box) from `x0`.
  /// \param[in] x0       initial state (nx), finite, on the manifold (normalised if not unit)
  /// \param[in] us_guess N inputs (nu each), finite
  /// \return info. On Success the solution (states(), inputs(), gains) is replaced;
  ///   on any other status it is kept. Statuses: Success, MaxIterations,
  ///   MinStepReached (lambda > lambda_max after failed line searches),
  ///   NotPositiveDefinite (lambda > lambda_max after failed factorisations),
  ///   NumericalFailure (non-finite rollout or derivatives), InvalidInput.
  const Info& solve(const State& x0, const InputTrajectory& us_guess) {
    if (!check_inputs(x0, nullptr, us_guess)) return info_;
    for (Index k = 0; k < n_; ++k) us_[k] = clamp(us_guess[std::size_t(k)]);
    feasible_ = true;
    xs_[0] = x0_;
    for (Index k = 0; k < n_; ++k)
      if (problem_.integrator.step(xs_[k], us_[k], xs_[k + 1]) != Status::Success)
        return fail(Status::NumericalFailure);
    return run();
  }

  /// \brief Solve from a state and control guess (FDDP): `xs_guess` need not be
  /// dynamically feasible; the gaps `F(x_k, u_k) (-) x_{k+1}` and `x0 (-) x_0` are
  /// closed by the iterations (a full step closes them all).
  /// \param[in] x0       initial state (nx)
  /// \param[in] xs_guess N+1 states (nx each), finite, on the manifold
  /// \param[in] us_guess N inputs (nu each), finite
  /// \return as the other overload.
  const Info& solve(const State& x0, const StateTrajectory& xs_guess, const InputTrajectory& us_guess) {
    if (!check_inputs(x0, &xs_guess, us_guess)) return info_;
    for (Index k = 0; k < n_; ++k) us_[k] = clamp(us_guess[std::size_t(k)]);
    for (Index k = 0; k <= n_; ++k) {
      xs_[k] = xs_guess[std::size_t(k)];
      if (Manifold::normalize(xs_[k]) != Status::Success) return fail(Status::InvalidInput);
    }
    feasible_ = false;
    return run();
  }

  /// \brief Warm start: solve from the controls of the last valid solution (zeros
  /// before the first Success), e.g. after a new x0 or reference.
  const Info& solve(const State& x0) { return solve(x0, sol_us_); }

  /// \brief Install a per-iteration callback (nullptr to remove). See print_iteration().
  void set_callback(Callback cb, void* user = nullptr) noexcept {
    callback_ = cb;
    user_ = user;
  }

  /// \brief Verbose callback printing a Crocoddyl-style iteration table to stdout.
  static void print_iteration(const Log& l, void*) {
    if (l.iteration <= 1 && l.accepted) {
      std::printf("%5s %14s %11s %11s %9s %9s %10s %10s\n", "iter", "cost", "exp.red", "act.red",
                  "alpha", "lambda", "|Qu|", "gap");
    }
    std::printf("%5d %14.8e %11.4e %11.4e %9.3e %9.3e %10.3e %10.3e%s\n", l.iteration,
                double(l.cost), double(l.expected_reduction), double(l.actual_reduction),
                double(l.alpha), double(l.lambda), double(l.gradient_norm), double(l.gap_norm),
                l.accepted ? "" : "  (rejected)");
  }

  /// \brief States x_0..x_N of the last valid solution (N+1, nx each).
  const StateTrajectory& states() const noexcept { return sol_xs_; }
  /// \brief Inputs u_0..u_{N-1} of the last valid solution.
  const InputTrajectory& inputs() const noexcept { return sol_us_; }
  /// \brief Feedforward terms k_k of the last valid solution's backward pass (~0 at convergence).
  const InputTrajectory& feedforward() const noexcept { return sol_k_; }
  /// \brief Feedback gains K_k (nu x ndx) of the last valid solution: `du = K_k (x (-) x_k)`.
  const GainTrajectory& feedback_gains() const noexcept { return sol_kk_; }
  /// \brief States of the last iterate (also after a non-Success solve; may be infeasible).
  const StateTrajectory& iterate_states() const noexcept { return xs_; }
  /// \brief Inputs of the last iterate.
  const InputTrajectory& iterate_inputs() const noexcept { return us_; }
  /// \brief Info of the last solve.
  const Info& info() const noexcept { return info_; }
  /// \brief Problem (mutable: references, weights, bounds, model parameters; re-validated).
  Problem& problem() noexcept { return problem_; }
  /// \brief Problem (read-only).
  const Problem& problem() const noexcept { return problem_; }
  /// \brief Settings (mutable between solves; re-validated).
  Settings& settings() noexcept { return settings_; }
  /// \brief Horizon N.
  Index horizon() const noexcept { return n_; }

  /// \brief Total cost of a state/input trajectory (no dynamics check).
  Scalar evaluate_cost(const StateTrajectory& xs, const InputTrajectory& us) const {
    Scalar j(0);
    for (Index k = 0; k < n_; ++k) j += problem_.cost.stage(k, xs[std::size_t(k)], us[std::size_t(k)]);
    return j + problem_.cost.terminal(xs[std::size_t(n_)]);
  }

 private:
  // ---------------------------------------------------------------- helpers
  Input clamp(const Input& u) const {
    return u.cwiseMax(problem_.lower).cwiseMin(problem_.upper);
  }

  const Info& fail(Status s) {
    info_ = Info{};
    info_.status = s;
    return info_;
  }

  bool check_inputs(const State& x0, const StateTrajectory* xs, const InputTrajectory& us) {
    assert(x0.size() == nx_ && Index(us.size()) == n_ && "IlqrSolver::solve: size mismatch");
    assert((xs == nullptr || Index(xs->size()) == n_ + 1) && "IlqrSolver::solve: size mismatch");
    // The second-order modes need the storage the constructor allocates only when its
    // settings ask for them; selected later through settings(), it is InvalidInput (and
    // Exact always for an integrator without the exact pass).
    const DynamicsHessian dh = settings_.dynamics_hessian;
    bool good = settings_.validate() == Status::Success && problem_.validate(n_) == Status::Success &&
                all_finite(x0) &&
                (dh == DynamicsHessian::GaussNewton ||
                 (dh == DynamicsHessian::FiniteDifference && !djac_.empty()) ||
                 (dh == DynamicsHessian::Exact && !tapes_.empty()));
    for (std::size_t k = 0; good && k < us.size(); ++k) good = all_finite(us[k]);
    if (xs != nullptr)
      for (std::size_t k = 0; good && k < xs->size(); ++k) good = all_finite((*xs)[k]);
    if (good) {
      x0_ = x0;
      good = Manifold::normalize(x0_) == Status::Success;
    }
    if (!good) fail(Status::InvalidInput);
    return good;
  }

  bool second_order() const noexcept { return settings_.dynamics_hessian != DynamicsHessian::GaussNewton; }
  bool exact_hessian() const noexcept {
    return kExactHessian && settings_.dynamics_hessian == DynamicsHessian::Exact;
  }

  void increase_lambda() {
    const Scalar f = settings_.lambda_factor;
    delta_ = std::max(delta_ * f, f);
    lambda_ = std::max(lambda_ * delta_, settings_.lambda_min);
  }
  void decrease_lambda() {
    const Scalar f = settings_.lambda_factor;
    delta_ = std::min(delta_ / f, Scalar(1) / f);
    lambda_ *= delta_;
    if (lambda_ < settings_.lambda_min) lambda_ = Scalar(0);
  }

  // -------------------------------------------------------------- main loop
  const Info& run() {
    info_ = Info{};
    box_.settings() = settings_.box_qp;
    for (Index k = 0; k < n_; ++k) k_[k].setZero();
    lambda_ = settings_.lambda_init;
    delta_ = Scalar(1);
    full_step_ = false;
    shift_ = Scalar(0);
    Status status = Status::MaxIterations;
    if (!linearize()) return fail(Status::NumericalFailure);
    for (;;) {
      // Backward pass, regularised until it succeeds.
      bool ok = false;
      for (;;) {
        ++info_.backward_passes;
        if (backward()) {
          ok = true;
          break;
        }
        increase_lambda();
        lambda_ = std::max(lambda_, Scalar(3) * shift_);  // failed_stage()
        shift_ = Scalar(0);
        if (lambda_ > settings_.lambda_max) break;
      }
      if (!ok) {
        status = Status::NotPositiveDefinite;
        break;
      }
      if (!feasible_) expected_from_linear_rollout();
      info_.expected_reduction = -dv1_;
      info_.gradient_norm = grad_norm_;
      if (feasible_ && -dv1_ <= settings_.tolerance * (Scalar(1) + std::abs(cost_))) {
        status = Status::Success;
        break;
      }
      if (info_.iterations >= settings_.max_iterations) {
        status = Status::MaxIterations;
        break;
      }
      // Line search on alpha = 1, 1/2, ... >= alpha_min.
      Log log;
      log.lambda = lambda_;
      log.gradient_norm = grad_norm_;
      log.gap_norm = gap_norm_;
      log.cost = cost_;
      bool accepted = false;
      bool linearized = false;
      for (Scalar alpha(1); alpha >= settings_.alpha_min; alpha *= Scalar(0.5)) {
        const Scalar expected = -(alpha * dv1_ + alpha * alpha * dv2_);
        log.expected_reduction = expected;
        Scalar j_try(0);
        // After a full step the next full step is likely accepted too: its rollout then
        // records the linearisation at the trial (exact mode, where that is the
        // costliest part of an iteration; same values as linearize() would compute).
        linearized = alpha == Scalar(1) && full_step_ && exact_hessian();
        // Acceptance: J - J^ >= c (-dJ), c = armijo for a predicted decrease, else (an
        // infeasible iterate) infeasible_increase; a feasible iterate predicting an
        // increase is not rolled out. The largest acceptable trial cost bounds the rollout.
        if (expected < Scalar(0) && feasible_) continue;
        const Scalar c = expected >= Scalar(0) ? settings_.armijo : settings_.infeasible_increase;
        if (!forward(alpha, j_try, linearized, rejection_bound(cost_ - c * expected))) continue;
        const Scalar actual = cost_ - j_try;
        if (actual >= c * expected) {
          accepted = true;
          log.alpha = alpha;
          log.actual_reduction = actual;
          cost_ = j_try;
          break;
        }
      }
      if (accepted) {
        std::swap(xs_, xs_try_);
        std::swap(us_, us_try_);
        full_step_ = log.alpha == Scalar(1);
        if (linearized) {
          std::swap(a_, a_try_);
          std::swap(b_, b_try_);
          std::swap(tapes_, tapes_try_);
        }
        if (!feasible_ && log.alpha == Scalar(1)) feasible_ = true;  // full step closes every gap
        ++info_.iterations;
        if (log.alpha > settings_.lambda_decrease_alpha) {
          decrease_lambda();
        } else if (log.alpha <= settings_.lambda_increase_alpha) {
          increase_lambda();
          lambda_ = std::min(lambda_, settings_.lambda_max);  // the step was accepted: go on
        }
        log.iteration = info_.iterations;
        log.cost = cost_;
        log.accepted = true;
        if (callback_ != nullptr) callback_(log, user_);
        if (!linearize(linearized)) {
          status = Status::NumericalFailure;
          break;
        }
      } else {
        ++info_.line_search_failures;
        log.iteration = info_.iterations;
        if (callback_ != nullptr) callback_(log, user_);
        increase_lambda();
        if (lambda_ > settings_.lambda_max) {
          status = Status::MinStepReached;
          break;
        }
      }
    }
    info_.status = status;
    info_.cost = cost_;
    info_.gap_norm = gap_norm_;
    info_.lambda = lambda_;
    if (status == Status::Success) {
      for (Index k = 0; k < n_; ++k) {
        sol_us_[k] = us_[k];
        sol_k_[k] = k_[k];
        sol_kk_[k] = kk_[k];
      }
      for (Index k = 0; k <= n_; ++k) sol_xs_[k] = xs_[k];
    }
    return info_;
  }

  // ------------------------------------------------------------ linearise
  // Dynamics Jacobians, gaps (when infeasible), cost and its tangent derivatives.
  bool linearize(bool have_dynamics = false) {
    const Cost& cost = problem_.cost;
    Scalar j(0);
    gap_norm_ = Scalar(0);
    if (!feasible_) {
      Manifold::difference(xs_[0], x0_, gaps_[0]);
      gap_norm_ = gaps_[0].template lpNorm<Eigen::Infinity>();
    }
    for (Index k = 0; k < n_; ++k) {
      if (!have_dynamics && !linearize_dynamics(k)) return false;
      if (!feasible_) {
        Manifold::difference(xs_[k + 1], xnext_, gaps_[k + 1]);
        gap_norm_ = std::max(gap_norm_, Scalar(gaps_[k + 1].template lpNorm<Eigen::Infinity>()));
      }
      j += cost.stage_derivatives(k, xs_[k], us_[k], lx_amb_, lu_[k], lxx_amb_, luu_[k], lux_amb_);
      to_tangent(xs_[k], lx_[k], lxx_[k], &lux_[k]);
    }
    j += cost.terminal_derivatives(xs_[n_], lx_amb_, lxx_amb_);
    to_tangent(xs_[n_], lx_[n_], lxx_[n_], nullptr);
    if (!feasible_ && gap_norm_ == Scalar(0)) feasible_ = true;
    cost_ = j;
    if (!std::isfinite(j)) return false;
    for (Index k = 0; k <= n_; ++k)
      if (!all_finite(lx_[k]) || !all_finite(lxx_[k])) return false;
    return true;
  }

  // F(x_k, u_k) into xnext_, A_k, B_k, and what the second-order mode needs later: the
  // integrator's tape (Exact) or the Jacobian differences (FiniteDifference).
  bool linearize_dynamics(Index k) {
    if constexpr (kExactHessian) {
      if (exact_hessian())
        return problem_.integrator.step_tangent(xs_[k], us_[k], xnext_, a_[k], b_[k], tapes_[std::size_t(k)]) ==
               Status::Success;
    }
    if (problem_.integrator.step_tangent(xs_[k], us_[k], xnext_, a_[k], b_[k]) != Status::Success) return false;
    return settings_.dynamics_hessian != DynamicsHessian::FiniteDifference || jacobian_differences(k);
  }

  void to_tangent(const State& x, Tangent& lx, TangentMat& lxx, GainMat* lux) {
    if constexpr (Manifold::is_euclidean) {
      (void)x;
      lx = lx_amb_;
      lxx = lxx_amb_;
      if (lux != nullptr) *lux = lux_amb_;
    } else {
      // Gauss–Newton: the second-order term of the retraction is not included.
      // T' l_xx T, T' l_x and l_ux T by the manifold's blockwise products (T is the
      // identity but on the quaternion rows).
      Manifold::tangent_hessian(x, lxx_amb_, lx_amb_, lxx, lx);
      if (lux != nullptr) Manifold::tangent_columns(x, lux_amb_, *lux);
    }
  }

  // --------------------------------------------------------- backward pass
  bool backward() {
    vx_[n_] = lx_[n_];
    vxx_[n_] = lxx_[n_];
    dv1_ = Scalar(0);
    dv2_ = Scalar(0);
    grad_norm_ = Scalar(0);
    const bool bounded = problem_.bounded();
    for (Index k = n_ - 1; k >= 0; --k) {
      const TangentMat& a = a_[k];
      const TangentInputMat& b = b_[k];
      const TangentMat& vxx = vxx_[k + 1];
      // A', B' explicitly: a column-major left operand keeps the products below
      // vectorised (a transposed view is a dot product per coefficient).
      at_ = a.transpose();
      bt_ = b.transpose();
      vplus_ = vx_[k + 1];
      if (!feasible_) vplus_.noalias() += vxx * gaps_[k + 1];
      qx_ = lx_[k];
      qx_.noalias() += at_ * vplus_;
      qu_ = lu_[k];
      qu_.noalias() += bt_ * vplus_;
      mul(va_, vxx, a);
      mul(vb_, vxx, b);
      qxx_ = lxx_[k];
      mul_add(qxx_, at_, va_);
      quu_ = luu_[k];
      mul_add(quu_, bt_, vb_);
      qux_ = lux_[k];
      mul_add(qux_, bt_, va_);
      if (second_order()) {
        dynamics_curvature(k);
        qxx_ += hzz_.topLeftCorner(ndx_, ndx_);
        quu_ += hzz_.bottomRightCorner(nu_, nu_);
        qux_ += hzz_.bottomLeftCorner(nu_, ndx_);
      }
      quu_r_ = quu_;
      qux_r_ = qux_;
      if (lambda_ > Scalar(0)) {
        if (settings_.regularization == RegularizationMode::ControlHessian) {
          quu_r_.diagonal().array() += lambda_;
        } else {
          quu_r_.noalias() += lambda_ * (b.transpose() * b);
          qux_r_.noalias() += lambda_ * (b.transpose() * a);
        }
      }
      Input& kf = k_[k];
      GainMat& kb = kk_[k];
      if (bounded) {
        lbk_ = problem_.lower - us_[k];
        ubk_ = problem_.upper - us_[k];
        const BoxQpInfo<Scalar>& bi = box_.solve(quu_r_, qu_, lbk_, ubk_, kf);
        if (int(bi.result) < 1) return failed_stage();  // not PD, no descent, invalid
        kf = box_.solution();
        kb.setZero();
        const Index nf = box_.free_count();
        if (nf > 0) {
          for (Index i = 0; i < nf; ++i) kb.row(i) = -qux_r_.row(box_.free_index(i));
          box_.solve_free_in_place(kb.topRows(nf));
          // scatter rows (free indices are increasing, so go from the last one down)
          for (Index i = nf - 1; i >= 0; --i) {
            const Index r = box_.free_index(i);
            if (r != i) {
              kb.row(r) = kb.row(i);
              kb.row(i).setZero();
            }
          }
        }
        // projected gradient: clamped inputs with the gradient pushing outward count 0
        for (Index i = 0; i < nu_; ++i) {
          const Scalar u = us_[k](i), g = qu_(i);
          const bool at_bound = (u == problem_.lower(i) && g > Scalar(0)) ||
                                (u == problem_.upper(i) && g < Scalar(0));
          if (!at_bound) grad_norm_ = std::max(grad_norm_, Scalar(std::abs(g)));
        }
      } else {
        if (chol_.compute(quu_r_) != Status::Success) return failed_stage();
        kf = -qu_;
        chol_.solve_in_place(kf);
        kb = -qux_r_;
        chol_.solve_in_place(kb);
        grad_norm_ = std::max(grad_norm_, Scalar(qu_.template lpNorm<Eigen::Infinity>()));
      }
      // V update consistent with (k, K), unregularised Q's:
      // V_xx = Q_xx + K'Q_ux + Q_ux'K + K'Q_uu K = Q_xx + P + P', P = K'(Q_ux + Q_uu K / 2).
      quk_.noalias() = quu_ * kf;
      du_ = quk_ + qu_;
      kt_ = kb.transpose();
      Tangent& vx = vx_[k];
      vx = qx_;
      vx.noalias() += kt_ * du_;
      vx.noalias() += qux_.transpose() * kf;
      qux_r_ = qux_;  // reuse as Q_ux + Q_uu K / 2
      quu_r_ = Scalar(0.5) * quu_;
      mul_add(qux_r_, quu_r_, kb);
      mul(tmp_dd_, kt_, qux_r_);
      symmetric_sum(qxx_, tmp_dd_, vxx_[k]);
      dv1_ += kf.dot(qu_);
      dv2_ += Scalar(0.5) * kf.dot(quk_);
    }
    return std::isfinite(dv1_) && std::isfinite(dv2_);
  }

  // v = (q + q') / 2 + p + p', written once per pair (i, j): symmetric by construction.
  static void symmetric_sum(const TangentMat& q, const TangentMat& p, TangentMat& v) {
    const Index n = q.rows();
    for (Index j = 0; j < n; ++j) {
      v(j, j) = q(j, j) + Scalar(2) * p(j, j);
      for (Index i = j + 1; i < n; ++i) v(i, j) = v(j, i) = Scalar(0.5) * (q(i, j) + q(j, i)) + (p(i, j) + p(j, i));
    }
  }

  // A stage's factorisation failed: record the shift -lambda_min(Q_uu) that the
  // regularisation needs (0 when Q_uu is PSD or the mode is ValueHessian, whose B'B need
  // not be definite). Q_uu + lambda I at any lambda below it is indefinite; its free
  // block in the box QP is as well (interlacing), so 3 s makes both definite.
  bool failed_stage() {
    shift_ = Scalar(0);
    if (settings_.regularization != RegularizationMode::ControlHessian || !all_finite(quu_)) return false;
    Scalar lmin;
    if constexpr (NU == 1) {
      lmin = quu_(0, 0);
    } else {
      Eigen::SelfAdjointEigenSolver<InputMat> es(quu_, Eigen::EigenvaluesOnly);
      if (es.info() != Eigen::Success) return false;
      lmin = es.eigenvalues()(0);
    }
    if (lmin < Scalar(0)) shift_ = -lmin;
    return false;
  }

  // Dynamics curvature for DynamicsHessian::FiniteDifference, z = (dx, u), J = [A B]:
  // linearize() stores D_j = (J(z + h e_j) - J(z)) / h for every direction j of z (x
  // perturbed along the tangent basis vector, x (+) h e_j with h = sqrt(eps) max(1,
  // |x_k|_inf); u_j by h = sqrt(eps) max(1, |u_j|)); the backward pass forms
  // hzz_ = d/dz (J' v+) column by column, hzz_(:, j) = D_j' v+, and symmetrises it.
  // Truncation error O(h |F'''|), rounding O(eps |J| / h): both ~sqrt(eps) relative, which
  // keeps the Newton step's rate far above Gauss–Newton's; the gradient Q_u, and so the
  // stationarity reached, stays exact. Stored per linearisation because the backward pass
  // is repeated when the regularisation grows.
  bool jacobian_differences(Index k) {
    const Scalar sqrt_eps = std::sqrt(std::numeric_limits<Scalar>::epsilon());
    const Index nz = ndx_ + nu_;
    JacobianDifferences& dj = djac_[std::size_t(k)];
    const Scalar hx = sqrt_eps * std::max(Scalar(1), Scalar(xs_[k].template lpNorm<Eigen::Infinity>()));
    for (Index j = 0; j < nz; ++j) {
      Scalar h = hx;
      ufd_ = us_[k];
      if (j < ndx_) {
        tfd_.setZero();
        tfd_(j) = h;
        Manifold::integrate(xs_[k], tfd_, xfd_);
      } else {
        xfd_ = xs_[k];
        ufd_(j - ndx_) += sqrt_eps * std::max(Scalar(1), Scalar(std::abs(ufd_(j - ndx_))));
        h = ufd_(j - ndx_) - us_[k](j - ndx_);  // the step actually taken
      }
      if (problem_.integrator.step_tangent(xfd_, ufd_, xnfd_, afd_, bfd_) != Status::Success) return false;
      dj.middleCols(j * nz, ndx_) = (afd_ - a_[k]) / h;
      dj.middleCols(j * nz + ndx_, nu_) = (bfd_ - b_[k]) / h;
    }
    return all_finite(dj);
  }

  // hzz_ = d^2 (v+'F) / dz^2 at stage k: exact from the recorded tape, or from the stored
  // differences; symmetrised.
  void dynamics_curvature(Index k) {
    if (exact_hessian()) {
      if constexpr (kExactHessian) problem_.integrator.hessian(tapes_[std::size_t(k)], vplus_, hzz_);
    } else {
      const Index nz = ndx_ + nu_;
      const JacobianDifferences& dj = djac_[std::size_t(k)];
      for (Index j = 0; j < nz; ++j) hzz_.col(j).noalias() = dj.middleCols(j * nz, nz).transpose() * vplus_;
    }
    symmetrize(hzz_);
  }

  // Infeasible iterate: dV1, dV2 of the affine model by one linear rollout at alpha = 1
  // (the model's trajectory is linear in alpha, so dJ(alpha) = alpha dV1 + alpha^2 dV2).
  void expected_from_linear_rollout() {
    Scalar d1(0), d2(0);
    dx_ = gaps_[0];
    for (Index k = 0; k < n_; ++k) {
      du_ = k_[k];
      du_.noalias() += kk_[k] * dx_;
      d1 += lx_[k].dot(dx_) + lu_[k].dot(du_);
      vplus_.noalias() = lxx_[k] * dx_;
      quk_.noalias() = luu_[k] * du_;
      qu_.noalias() = lux_[k] * dx_;
      d2 += dx_.dot(vplus_) + du_.dot(quk_) + Scalar(2) * du_.dot(qu_);
      dxn_ = gaps_[k + 1];
      dxn_.noalias() += a_[k] * dx_;
      dxn_.noalias() += b_[k] * du_;
      dx_ = dxn_;
    }
    vplus_.noalias() = lxx_[n_] * dx_;
    d1 += lx_[n_].dot(dx_);
    d2 += dx_.dot(vplus_);
    dv1_ = d1;
    dv2_ = Scalar(0.5) * d2;
  }

  // ---------------------------------------------------------- forward pass
  // With a cost whose terms are all >= 0, a trial whose partial sum passes this bound
  // cannot be accepted: `limit` plus a margin of 16 eps (|J| + |limit|), so that the
  // rounding of the two forms of the acceptance test never decides. +inf otherwise.
  Scalar rejection_bound(Scalar limit) const {
    if (!detail::cost_is_nonnegative(problem_.cost)) return std::numeric_limits<Scalar>::infinity();
    return limit + Scalar(16) * std::numeric_limits<Scalar>::epsilon() * (std::abs(cost_) + std::abs(limit));
  }

  // Rollout of the trial alpha; false when a step fails or, nonnegative costs only, as
  // soon as the partial cost exceeds `bound` (the trial would be rejected: the rest of the
  // rollout is skipped).
  bool forward(Scalar alpha, Scalar& j_out, bool linearize_trial = false,
               Scalar bound = std::numeric_limits<Scalar>::infinity()) {
    const Cost& cost = problem_.cost;
    if (feasible_ || alpha == Scalar(1)) {
      xs_try_[0] = x0_;
    } else {
      dx_ = alpha * gaps_[0];
      Manifold::integrate(xs_[0], dx_, xs_try_[0]);
    }
    Scalar j(0);
    for (Index k = 0; k < n_; ++k) {
      Manifold::difference(xs_[k], xs_try_[k], dx_);
      Input& u = us_try_[k];
      u = us_[k] + alpha * k_[k];
      u.noalias() += kk_[k] * dx_;
      u = u.cwiseMax(problem_.lower).cwiseMin(problem_.upper);
      j += cost.stage(k, xs_try_[k], u);
      if (j > bound) return false;
      if (!trial_step(k, u, linearize_trial)) return false;
      if (feasible_ || alpha == Scalar(1)) {
        xs_try_[k + 1] = xnext_;  // full step: the nonlinear rollout closes every gap
      } else {
        dx_ = (alpha - Scalar(1)) * gaps_[k + 1];
        Manifold::integrate(xnext_, dx_, xs_try_[k + 1]);
      }
    }
    j += cost.terminal(xs_try_[n_]);
    j_out = j;
    return std::isfinite(j);
  }

  // x^_{k+1} (before the gap correction) into xnext_; with the Jacobians and tape into
  // the trial buffers when asked (exact mode).
  bool trial_step(Index k, const Input& u, bool linearize_trial) {
    if constexpr (kExactHessian) {
      if (linearize_trial)
        return problem_.integrator.step_tangent(xs_try_[k], u, xnext_, a_try_[k], b_try_[k],
                                                tapes_try_[std::size_t(k)]) == Status::Success;
    }
    (void)linearize_trial;
    return problem_.integrator.step(xs_try_[k], u, xnext_) == Status::Success;
  }

  Problem problem_;
  Settings settings_;
  Index n_, nx_, ndx_, nu_;
  // iterate and trial
  StateTrajectory xs_, xs_try_, sol_xs_;
  InputTrajectory us_, us_try_, sol_us_;
  std::vector<Tangent> gaps_;
  std::vector<TangentMat> a_;
  std::vector<TangentInputMat> b_;
  std::vector<Tangent> lx_;
  std::vector<TangentMat> lxx_;
  InputTrajectory lu_;
  std::vector<InputMat> luu_;
  GainTrajectory lux_;
  InputTrajectory k_, sol_k_;
  GainTrajectory kk_, sol_kk_;
  std::vector<Tangent> vx_;
  std::vector<TangentMat> vxx_;
  // workspace
  State x0_, xnext_, lx_amb_;
  SqMat<Scalar, NX> lxx_amb_;
  Mat<Scalar, NU, NX> lux_amb_;
  Tangent vplus_, qx_, dx_, dxn_;
  TangentMat va_, qxx_, tmp_dd_;
  TangentInputMat vb_, kt_;
  TangentMat at_;
  GainMat bt_;
  Input qu_, quk_, lbk_, ubk_, du_;
  InputMat quu_, quu_r_;
  GainMat qux_, qux_r_;
  BoxQp<Scalar, NU> box_;
  Cholesky<Scalar, NU> chol_;
  // DynamicsHessian::FiniteDifference workspace
  State xfd_, xnfd_;
  Input ufd_;
  TangentMat afd_;
  TangentInputMat bfd_;
  Tangent tfd_;
  SqMat<Scalar, NZ> hzz_;
  using JacobianDifferences = Eigen::Matrix<Scalar, NDX, Eigen::Dynamic>;  ///< [D_0 ... D_nz-1]
  std::vector<JacobianDifferences> djac_;  ///< per stage; allocated only for FiniteDifference
  // DynamicsHessian::Exact: the integrator's record of each stage's step (Rk4::Tape)
  static constexpr bool kExactHessian = detail::integrator_has_exact_hessian<Integrator>::value;
  std::vector<typename detail::TapeOf<Integrator>::type> tapes_;  ///< allocated only for Exact
  // Exact mode: the full-step trial's linearisation, swapped in when it is accepted
  std::vector<typename detail::TapeOf<Integrator>::type> tapes_try_;
  std::vector<TangentMat> a_try_;
  std::vector<TangentInputMat> b_try_;
  bool full_step_ = false;  ///< the last accepted step was a full step
  // iteration state
  Scalar cost_ = Scalar(0), dv1_ = Scalar(0), dv2_ = Scalar(0), grad_norm_ = Scalar(0);
  Scalar gap_norm_ = Scalar(0), lambda_ = Scalar(0), delta_ = Scalar(1);
  Scalar shift_ = Scalar(0);  ///< regularisation shift needed by the last failed stage
  bool feasible_ = true;
  Info info_;
  Callback callback_ = nullptr;
  void* user_ = nullptr;
};

/// \brief One-off iLQR / box-DDP solve (constructs a solver, so it allocates).
/// \param[in]  problem  the problem
/// \param[in]  x0       initial state (nx)
/// \param[in]  us_guess N inputs; the horizon is `us_guess.size()`
/// \param[out] xs       states of the solution (N+1), written only on Success
/// \param[out] us       inputs of the solution (N), written only on Success
/// \param[in]  settings solver settings
/// \return the solver's info (status as IlqrSolver::solve)
template <typename Problem>
IlqrInfo<typename Problem::Scalar> solve_ilqr(
    const Problem& problem, const typename IlqrSolver<Problem>::State& x0,
    const typename IlqrSolver<Problem>::InputTrajectory& us_guess,
    typename IlqrSolver<Problem>::StateTrajectory& xs,
    typename IlqrSolver<Problem>::InputTrajectory& us,
    const IlqrSettings<typename Problem::Scalar>& settings = {}) {
  IlqrSolver<Problem> solver(problem, settings, Index(us_guess.size()));
  const IlqrInfo<typename Problem::Scalar> info = solver.solve(x0, us_guess);
  if (info.status == Status::Success) {
    xs = solver.states();
    us = solver.inputs();
  }
  return info;
}

}  // namespace rtoc
