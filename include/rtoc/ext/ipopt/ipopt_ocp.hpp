#pragma once
/// \file
/// \brief `rtoc::ext::IpoptOcpSolver`: the `rtoc::NmpcOcp` transcribed to a sparse NLP and
/// solved to full convergence by Ipopt (Wächter & Biegler 2006, "On the implementation of an
/// interior-point filter line-search algorithm for large-scale nonlinear programming").
///
/// A validation tool for tests and examples: it is an independent reference for
/// `rtoc::RtiNmpc` (its own transcription, Ipopt's interior-point method and sparse linear
/// algebra instead of the SQP on the Riccati QP solver). It allocates, and may throw
/// (`std::runtime_error` when Ipopt cannot be initialised); it is not for a control loop.
/// Enabled by the optional CMake target `rtoc::ipopt` (Ipopt found by pkg-config).
///
/// ## The NLP
/// Multiple shooting in AMBIENT coordinates (the quadrotor's quaternion entries are plain
/// variables; the integrator normalises its output, so every x_{k>=1} is unit at a
/// feasible point). With N the horizon, nx, nu the model sizes:
/// ```
///   z = [x_0 .. x_N, u_0 .. u_{N-1}, s]                 n = (N+1) nx + N nu + ns
///   min  sum_{k<N} l_k(x_k, u_k) + l_N(x_N) + sum_j (l1_j s_j + 0.5 l2_j s_j^2)
///   s.t. x_0 = x̂                                       (equal variable bounds; Ipopt
///                                                        removes fixed variables)
///        x_{k+1} - F(x_k, u_k) = 0,  k = 0..N-1         (N nx equality rows)
///        lbu <= u_k <= ubu                              (variable bounds)
///        lbx <= x_k <= ubx (k = 1..N-1), lbx_terminal <= x_N <= ubx_terminal
///                                                       (variable bounds, hard entries)
///        lb <= r(x_k, u_k) + s_lo - s_up <= ub          (one row per general constraint)
///        s >= 0
/// ```
/// The general rows r are: soft state bounds `x_k(i)` (k >= 1), the linear rows
/// `C x_k + D u_k` in [lg, ug] (k < N) and `C_terminal x_N` in [lg_terminal, ug_terminal],
/// and the path rows `h(x_k, u_k)` in (-inf, 0] (k < N). A hard row has no slacks. A soft
/// row (L1 or L2 weight > 0) gets one slack per finite side: `s_lo` on the lower side,
/// `s_up` on the upper. At the optimum at most one of them is positive and it equals the
/// violation, so `l1 s + 0.5 l2 s^2` is exactly the penalty of ocp.hpp, made smooth.
/// Rows with both bounds infinite are dropped.
///
/// ## Derivatives and sparsity
/// Gradient: the cost's ambient `l_x, l_u` (stage_derivatives, terminal_derivatives) and
/// `l1 + l2 s` for the slacks. Constraint Jacobian (exact, from Rk4/Euler's ambient
/// sensitivities `fx = dF/dx`, `fu = dF/du`): dynamics block row k is `[-fx  I]` on
/// `(x_k, x_{k+1})` and `-fu` on `u_k` (dense nx x nx, nx diagonal, dense nx x nu entries);
/// a soft state-bound row has one entry; linear rows the dense rows of C (and D); path rows
/// those of `h_x, h_u`; each slack a +1 (lower) or -1 (upper). Hessian of the Lagrangian
/// `sigma f + lambda' g` (lower triangle, per stage the dense `(x_k, u_k)` block, the
/// terminal `x_N` block and the slack diagonal), by `IpoptHessian`:
/// - `GaussNewton`: `sigma` times the cost's Hessian blocks `[l_xx l_ux'; l_ux l_uu]` and
///   `sigma l2` on the slacks; the constraint curvature `lambda' d2g` is dropped (exact for
///   the cost of a linear least-squares output; Ipopt then converges linearly);
/// - `FiniteDifference`: the exact Hessian, by central differences of the analytic
///   Lagrangian gradient of each stage, `sigma [l_x; l_u] - [fx'; fu'] lambda_k +
///   [h_x'; h_u'] mu_k` (and `sigma l_x` at N), symmetrised (error O(fd_step^2));
/// - `LimitedMemory`: Ipopt's L-BFGS approximation (no Hessian is evaluated).
/// Only the speed of convergence depends on this choice: the KKT conditions Ipopt
/// terminates on use the exact gradient and Jacobian in every mode.
///
/// ## Usage
/// \code
///   rtoc::ext::IpoptOcpSolver<Ocp> ipopt(ocp, 20);      // problem copied, horizon 20
///   ipopt.initialize(x_guess, u_guess);                  // or set_guess(k, x, u)
///   const auto& r = ipopt.solve(x_measured);             // r.status, r.iterations, r.objective
///   ipopt.x(k); ipopt.u(k);                               // the plan (= solution on Success)
///   ipopt.shift();                                        // warm start of the next tick
/// \endcode
/// On Success the plan is replaced by the solution (and is the next solve's initial
/// guess); on any other status it is left as it was.

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>

#include <Eigen/Core>
#include <Eigen/StdVector>
#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "rtoc/core/manifold.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/nmpc/ocp.hpp"

namespace rtoc::ext {

/// \brief Hessian of the Lagrangian given to Ipopt (see file comment).
enum class IpoptHessian {
  GaussNewton,       ///< cost Hessian blocks only (constraint curvature dropped)
  FiniteDifference,  ///< exact, central differences of the analytic Lagrangian gradient
  LimitedMemory,     ///< Ipopt's `hessian_approximation limited-memory` (L-BFGS)
};

/// \brief Settings of `IpoptOcpSolver` (plain aggregate, documented defaults).
struct IpoptOcpSettings {
  double tolerance = 1e-10;  ///< Ipopt `tol`: scaled NLP error at termination, > 0
  /// Ipopt `acceptable_tol`, > 0; Ipopt also stops ("acceptable") after 15 consecutive
  /// iterates within it. Defaults to `tolerance`, which turns that early stop off.
  double acceptable_tolerance = 1e-10;
  int max_iter = 3000;       ///< Ipopt `max_iter`, >= 0
  int print_level = 0;       ///< Ipopt `print_level` in [0, 12] (0: silent, 5: Ipopt's default)
  IpoptHessian hessian = IpoptHessian::GaussNewton;  ///< see IpoptHessian
  /// Ipopt `bound_relax_factor`, >= 0. Ipopt's default 1e-8 relaxes every bound by that
  /// relative amount; 0 keeps the bounds exact, so that active bounds are met exactly.
  double bound_relax_factor = 0;
  double fd_step = 1e-5;     ///< FiniteDifference: relative step, in (0, 1e-2]; ~cbrt(eps)
  bool adaptive_mu = false;  ///< Ipopt `mu_strategy adaptive` (else Ipopt's monotone default)

  /// \brief Success, or InvalidInput for a value out of its documented range.
  Status validate() const {
    const bool ok = tolerance > 0 && acceptable_tolerance > 0 && max_iter >= 0 && print_level >= 0 &&
                    print_level <= 12 && bound_relax_factor >= 0 && fd_step > 0 && fd_step <= 1e-2 &&
                    std::isfinite(tolerance) && std::isfinite(acceptable_tolerance) &&
                    std::isfinite(bound_relax_factor);
    return ok ? Status::Success : Status::InvalidInput;
  }
};

/// \brief Result of `IpoptOcpSolver::solve`.
template <typename Scalar>
struct IpoptOcpResult {
  Status status = Status::InvalidInput;  ///< mapped from Ipopt's status (see to_status)
  int ipopt_status = 0;                  ///< Ipopt's ApplicationReturnStatus, as an int
  int iterations = 0;                    ///< Ipopt iterations
  Scalar objective = 0;                  ///< cost + soft penalties at Ipopt's final iterate
  double dual_infeasibility = 0;         ///< unscaled, at the final iterate (Ipopt statistics)
  double constraint_violation = 0;       ///< unscaled, at the final iterate
  double complementarity = 0;            ///< unscaled, at the final iterate
  double kkt_error = 0;                  ///< unscaled overall NLP error, at the final iterate
  double solve_time = 0;                 ///< wall-clock seconds of the Ipopt call
  int variables = 0;                     ///< NLP size n (including fixed x_0 and slacks)
  int constraints = 0;                   ///< NLP rows m
};

/// \brief rtoc::Status of an Ipopt ApplicationReturnStatus:
/// Solve_Succeeded, Feasible_Point_Found -> Success; Solved_To_Acceptable_Level,
/// Search_Direction_Becomes_Too_Small -> MinStepReached (progress stalled above `tol`);
/// Maximum_Iterations_Exceeded, Maximum_CpuTime_Exceeded -> MaxIterations;
/// Infeasible_Problem_Detected -> Infeasible; Not_Enough_Degrees_Of_Freedom,
/// Invalid_Problem_Definition, Invalid_Option, Invalid_Number_Detected -> InvalidInput;
/// everything else (divergence, restoration or step failure, user stop, exceptions)
/// -> NumericalFailure.
inline Status to_status(Ipopt::ApplicationReturnStatus s) noexcept {
  switch (s) {
    case Ipopt::Solve_Succeeded:
    case Ipopt::Feasible_Point_Found: return Status::Success;
    case Ipopt::Solved_To_Acceptable_Level:
    case Ipopt::Search_Direction_Becomes_Too_Small: return Status::MinStepReached;
    case Ipopt::Maximum_Iterations_Exceeded:
    case Ipopt::Maximum_CpuTime_Exceeded: return Status::MaxIterations;
    case Ipopt::Infeasible_Problem_Detected: return Status::Infeasible;
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
    case Ipopt::Invalid_Problem_Definition:
    case Ipopt::Invalid_Option:
    case Ipopt::Invalid_Number_Detected: return Status::InvalidInput;
    default: return Status::NumericalFailure;
  }
}

/// \brief Solve an `NmpcOcp` to full convergence with Ipopt (see file comment).
/// \tparam Ocp an `rtoc::NmpcOcp` (any Scalar; Ipopt computes in double)
template <typename Ocp>
class IpoptOcpSolver {
 public:
  using Scalar = typename Ocp::Scalar;                        ///< scalar of the problem
  using Integrator = typename Ocp::Integrator;                ///< discrete dynamics of the problem
  using Manifold = typename Ocp::Manifold;                    ///< state manifold
  static constexpr int NX = Ocp::NX;                          ///< ambient state size (or Dynamic)
  static constexpr int NU = Ocp::NU;                          ///< input size (or Dynamic)
  static constexpr int NG = Ocp::NG;                          ///< linear rows per stage (or Dynamic)
  static constexpr int NH = Ocp::NH;                          ///< path-constraint rows (or Dynamic)
  using State = typename Ocp::State;                          ///< nx
  using Input = typename Ocp::Input;                          ///< nu
  using StateJacobian = typename Integrator::StateJacobian;   ///< dF/dx (nx x nx, ambient)
  using InputJacobian = typename Integrator::InputJacobian;   ///< dF/du (nx x nu, ambient)
  using Settings = IpoptOcpSettings;                          ///< solver settings
  using Result = IpoptOcpResult<Scalar>;                      ///< result summary of a solve
  /// \brief `std::vector` with Eigen's aligned allocator.
  template <typename T>
  using Vector = std::vector<T, Eigen::aligned_allocator<T>>;
  using StateTrajectory = Vector<State>;                      ///< N+1 states
  using InputTrajectory = Vector<Input>;                      ///< N inputs

  /// \param[in] ocp      problem (copied; mutable through ocp())
  /// \param[in] horizon  N >= 1
  /// \param[in] settings Ipopt settings (mutable through settings())
  /// \throws std::invalid_argument for N < 1, std::runtime_error when Ipopt fails to initialise
  IpoptOcpSolver(const Ocp& ocp, Index horizon, const Settings& settings = {})
      : ocp_(ocp), settings_(settings), n_(horizon), nx_(ocp.integrator.state_dim()),
        nu_(ocp.integrator.input_dim()) {
    if (horizon < 1) throw std::invalid_argument("IpoptOcpSolver: horizon must be >= 1");
    xs_.assign(size_t(n_ + 1), State::Zero(nx_));
    us_.assign(size_t(n_), Input::Zero(nu_));
    if constexpr (!Manifold::is_euclidean) {
      for (auto& x : xs_) (void)Manifold::normalize(x);  // identity attitude
    }
    app_ = IpoptApplicationFactory();
    // The banner and every other line go through the console journal, whose level is
    // set from print_level by Initialize (redone by each solve()).
    app_->Options()->SetStringValue("sb", "yes");
    app_->Options()->SetIntegerValue("print_level", 0);
    std::istringstream no_options_file;
    if (app_->Initialize(no_options_file) != Ipopt::Solve_Succeeded)
      throw std::runtime_error("IpoptOcpSolver: Ipopt initialisation failed");
    nlp_ = new Nlp(*this);
  }

  IpoptOcpSolver(const IpoptOcpSolver&) = delete;
  IpoptOcpSolver& operator=(const IpoptOcpSolver&) = delete;

  /// \brief The problem (mutable: references, weights, bounds; validated by solve()).
  Ocp& ocp() noexcept { return ocp_; }
  /// \brief The problem (read-only).
  const Ocp& ocp() const noexcept { return ocp_; }
  /// \brief Settings (mutable; validated and applied by each solve()).
  Settings& settings() noexcept { return settings_; }
  /// \brief Horizon N.
  Index horizon() const noexcept { return n_; }

  /// \brief Constant guess x_k = x, u_k = u (x projected onto the manifold).
  /// \return InvalidInput (guess unchanged) when x or u is not finite
  Status initialize(const State& x, const Input& u) {
    State xp = x;
    if (Manifold::normalize(xp) != Status::Success || !u.allFinite()) return Status::InvalidInput;
    std::fill(xs_.begin(), xs_.end(), xp);
    std::fill(us_.begin(), us_.end(), u);
    return Status::Success;
  }
  /// \brief Guess of stage k: state (k = 0..N, projected onto the manifold) and, for k < N, input.
  /// \return InvalidInput (guess unchanged) when x or u is not finite
  Status set_guess(Index k, const State& x, const Input& u) {
    assert(k >= 0 && k <= n_);
    State xp = x;
    if (Manifold::normalize(xp) != Status::Success || !u.allFinite()) return Status::InvalidInput;
    xs_[size_t(k)] = xp;
    if (k < n_) us_[size_t(k)] = u;
    return Status::Success;
  }
  /// \brief Shift the plan one stage (x_k <- x_{k+1}, u_k <- u_{k+1}; last ones duplicated).
  void shift() {
    for (Index k = 0; k < n_; ++k) xs_[size_t(k)] = xs_[size_t(k + 1)];
    for (Index k = 0; k + 1 < n_; ++k) us_[size_t(k)] = us_[size_t(k + 1)];
  }

  /// \brief Solve the NLP from the current plan with x_0 = x (see the file comment).
  /// \param[in] x measured state (projected onto the manifold)
  /// \return result; status Success or the mapped Ipopt failure (see to_status),
  ///         InvalidInput for bad settings, problem data or x. The plan changes only on Success.
  const Result& solve(const State& x) {
    result_ = Result{};
    x0_ = x;
    if (settings_.validate() != Status::Success || ocp_.validate(n_) != Status::Success ||
        Manifold::normalize(x0_) != Status::Success)
      return result_;
    build_layout();
    apply_options();
    solution_ok_ = false;
    const auto t0 = std::chrono::steady_clock::now();
    const Ipopt::ApplicationReturnStatus s = app_->OptimizeTNLP(nlp_);
    result_.solve_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    result_.ipopt_status = int(s);
    result_.status = to_status(s);
    result_.variables = int(nvar_);
    result_.constraints = int(ncon_);
    const Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app_->Statistics();
    if (Ipopt::IsValid(stats)) {
      result_.iterations = stats->IterationCount();
      stats->Infeasibilities(result_.dual_infeasibility, result_.constraint_violation,
                             result_.complementarity, result_.kkt_error);
    }
    if (result_.status == Status::Success && !solution_ok_) result_.status = Status::NumericalFailure;
    if (result_.status == Status::Success) {
      for (Index k = 0; k <= n_; ++k) xs_[size_t(k)] = state_of(zsol_.data(), k);
      for (Index k = 0; k < n_; ++k) us_[size_t(k)] = input_of(zsol_.data(), k);
      lambda_ = lambda_sol_;
    }
    return result_;
  }

  /// \brief Result of the last solve().
  const Result& result() const noexcept { return result_; }
  /// \brief Planned state x_k (k = 0..N): the solution after a successful solve().
  const State& x(Index k) const {
    assert(k >= 0 && k <= n_);
    return xs_[size_t(k)];
  }
  /// \brief Planned input u_k (k = 0..N-1).
  const Input& u(Index k) const {
    assert(k >= 0 && k < n_);
    return us_[size_t(k)];
  }
  /// \brief Multipliers of the dynamics rows `x_{k+1} - F(x_k, u_k) = 0` (nx each, Ipopt's
  /// sign convention: the Lagrangian is `f + lambda' g`) after a successful solve, k < N.
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> dynamics_multiplier(Index k) const {
    assert(k >= 0 && k < n_ && lambda_.size() >= size_t((k + 1) * nx_));
    return Eigen::Map<const Eigen::VectorXd>(lambda_.data() + k * nx_, nx_).template cast<Scalar>();
  }

  /// \brief Objective of the NLP (cost + soft penalties with the optimal slacks, i.e. the
  /// penalty of each soft row's violation) at a given trajectory. The dynamics, hard bounds
  /// and x_0 are not checked (the integrator is not called).
  /// \param[in] xs N+1 states, \param[in] us N inputs
  Scalar objective(const StateTrajectory& xs, const InputTrajectory& us) {
    assert(Index(xs.size()) == n_ + 1 && Index(us.size()) == n_);
    build_layout();
    Scalar j = 0;
    for (Index k = 0; k < n_; ++k) j += ocp_.cost.stage(k, xs[size_t(k)], us[size_t(k)]);
    j += ocp_.cost.terminal(xs[size_t(n_)]);
    for (const Row& r : rows_) {
      const Scalar v = row_value(r, xs[size_t(r.k)], r.k < n_ ? us[size_t(r.k)] : us[0]);
      const Scalar s = std::max({v - r.ub, r.lb - v, Scalar(0)});
      j += r.l1 * s + Scalar(0.5) * r.l2 * s * s;
    }
    return j;
  }

 private:
  using Number = Ipopt::Number;
  using IpIndex = Ipopt::Index;
  using StateMat = SqMat<Scalar, NX>;
  using InputMat = SqMat<Scalar, NU>;
  using CrossMat = Mat<Scalar, NU, NX>;
  using PathVec = Vec<Scalar, NH>;
  using PathStateJac = Mat<Scalar, NH, NX>;
  using PathInputJac = Mat<Scalar, NH, NU>;
  using DynMat = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using DynVec = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  enum class RowKind { StateBound, Linear, Path };
  /// One general constraint row (see file comment); sl / su: slack indices or -1.
  struct Row {
    RowKind kind;
    Index k, i;
    Scalar lb, ub, l1, l2;
    Index sl, su;
  };

  static constexpr double kIpoptInf = 1e19;  // Ipopt's default nlp_{lower,upper}_bound_inf
  static Number bound(Scalar b) {
    if (b == std::numeric_limits<Scalar>::infinity()) return 2 * kIpoptInf;
    if (b == -std::numeric_limits<Scalar>::infinity()) return -2 * kIpoptInf;
    return Number(b);
  }

  Index xoff(Index k) const noexcept { return k * nx_; }
  Index uoff(Index k) const noexcept { return (n_ + 1) * nx_ + k * nu_; }
  Index soff() const noexcept { return (n_ + 1) * nx_ + n_ * nu_; }
  State state_of(const Number* z, Index k) const {
    return Eigen::Map<const Eigen::Matrix<double, NX, 1>>(z + xoff(k), nx_).template cast<Scalar>();
  }
  Input input_of(const Number* z, Index k) const {
    return Eigen::Map<const Eigen::Matrix<double, NU, 1>>(z + uoff(k), nu_).template cast<Scalar>();
  }

  // Rows, slacks and sizes of the NLP for the current problem data.
  void build_layout() {
    rows_.clear();
    Index ns = 0;
    auto add = [&](RowKind kind, Index k, Index i, Scalar lb, Scalar ub, Scalar l1, Scalar l2) {
      if (!std::isfinite(lb) && !std::isfinite(ub)) return;
      Row r{kind, k, i, lb, ub, l1, l2, -1, -1};
      if (l1 > 0 || l2 > 0) {
        if (std::isfinite(lb)) r.sl = ns++;
        if (std::isfinite(ub)) r.su = ns++;
      }
      rows_.push_back(r);
    };
    for (Index k = 1; k <= n_; ++k) {
      const State& lb = k == n_ ? ocp_.lbx_terminal : ocp_.lbx;
      const State& ub = k == n_ ? ocp_.ubx_terminal : ocp_.ubx;
      for (Index i = 0; i < nx_; ++i)
        if (soft_state(i)) add(RowKind::StateBound, k, i, lb(i), ub(i), ocp_.soft_l1_x(i), ocp_.soft_l2_x(i));
    }
    const Index ng = ocp_.rows();
    for (Index k = 0; k <= n_; ++k)
      for (Index i = 0; i < ng; ++i)
        add(RowKind::Linear, k, i, k < n_ ? ocp_.lg(i) : ocp_.lg_terminal(i), k < n_ ? ocp_.ug(i) : ocp_.ug_terminal(i),
            ocp_.soft_l1_g(i), ocp_.soft_l2_g(i));
    const Index nh = ocp_.path.size();
    for (Index k = 0; k < n_; ++k)
      for (Index i = 0; i < nh; ++i)
        add(RowKind::Path, k, i, -std::numeric_limits<Scalar>::infinity(), Scalar(0), ocp_.soft_l1_h(i),
            ocp_.soft_l2_h(i));
    ns_ = ns;
    nvar_ = soff() + ns_;
    ncon_ = n_ * nx_ + Index(rows_.size());
    nh_ = nh;
    // Sparsity counts (see fill_jacobian / fill_hessian for the order).
    nnz_jac_ = n_ * (nx_ + nx_ * nx_ + nx_ * nu_);
    for (const Row& r : rows_) {
      nnz_jac_ += (r.sl >= 0) + (r.su >= 0);
      if (r.kind == RowKind::StateBound) nnz_jac_ += 1;
      else nnz_jac_ += nx_ + (r.k < n_ ? nu_ : 0);
    }
    nnz_hess_ = n_ * (nx_ * (nx_ + 1) / 2 + nu_ * (nu_ + 1) / 2 + nu_ * nx_) + nx_ * (nx_ + 1) / 2 + ns_;
    // Per-stage evaluation buffers.
    xnext_.assign(size_t(n_), State::Zero(nx_));
    fx_.assign(size_t(n_), StateJacobian::Zero(nx_, nx_));
    fu_.assign(size_t(n_), InputJacobian::Zero(nx_, nu_));
    lx_.assign(size_t(n_ + 1), State::Zero(nx_));
    lu_.assign(size_t(n_), Input::Zero(nu_));
    lxx_.assign(size_t(n_ + 1), StateMat::Zero(nx_, nx_));
    luu_.assign(size_t(n_), InputMat::Zero(nu_, nu_));
    lux_.assign(size_t(n_), CrossMat::Zero(nu_, nx_));
    lval_.assign(size_t(n_ + 1), Scalar(0));
    h_.assign(size_t(n_), PathVec::Zero(nh));
    hx_.assign(size_t(n_), PathStateJac::Zero(nh, nx_));
    hu_.assign(size_t(n_), PathInputJac::Zero(nh, nu_));
    cached_z_.clear();
  }

  bool soft_state(Index i) const { return ocp_.soft_l1_x(i) > 0 || ocp_.soft_l2_x(i) > 0; }

  // Value of row r (without slacks) at (x, u), from the model functions.
  Scalar row_value(const Row& r, const State& x, const Input& u) {
    switch (r.kind) {
      case RowKind::StateBound: return x(r.i);
      case RowKind::Linear: return linear_row(r, x, u);
      case RowKind::Path: {
        PathVec h(nh_);
        PathStateJac hx(nh_, nx_);
        PathInputJac hu(nh_, nu_);
        ocp_.path.eval(x, u, h, hx, hu);
        return h(r.i);
      }
    }
    return Scalar(0);
  }
  // C x + D u (k < N) or C_terminal x (k = N), row r.i (written out: NG may be 0).
  Scalar linear_row(const Row& r, const State& x, const Input& u) const {
    Scalar v = 0;
    if (r.k == n_) {
      for (Index j = 0; j < nx_; ++j) v += ocp_.C_terminal(r.i, j) * x(j);
      return v;
    }
    for (Index j = 0; j < nx_; ++j) v += ocp_.C(r.i, j) * x(j);
    for (Index j = 0; j < nu_; ++j) v += ocp_.D(r.i, j) * u(j);
    return v;
  }
  // Row value from the cached evaluation at z (path rows use h_).
  Scalar cached_row_value(const Row& r, const Number* z) const {
    switch (r.kind) {
      case RowKind::StateBound: return Scalar(z[xoff(r.k) + r.i]);
      case RowKind::Linear: return linear_row(r, state_of(z, r.k), r.k < n_ ? input_of(z, r.k) : Input(Input::Zero(nu_)));
      case RowKind::Path: return h_[size_t(r.k)](r.i);
    }
    return Scalar(0);
  }

  // Dynamics, cost, path and their derivatives at z (cached on z's value).
  bool evaluate(const Number* z) {
    if (Index(cached_z_.size()) == nvar_ && std::equal(cached_z_.begin(), cached_z_.end(), z)) return true;
    cached_z_.clear();
    for (Index k = 0; k < n_; ++k) {
      const size_t s = size_t(k);
      const State x = state_of(z, k);
      const Input u = input_of(z, k);
      if (ocp_.integrator.step(x, u, xnext_[s], fx_[s], fu_[s]) != Status::Success) return false;
      lval_[s] = ocp_.cost.stage_derivatives(k, x, u, lx_[s], lu_[s], lxx_[s], luu_[s], lux_[s]);
      if (nh_ > 0) ocp_.path.eval(x, u, h_[s], hx_[s], hu_[s]);
    }
    lval_[size_t(n_)] = ocp_.cost.terminal_derivatives(state_of(z, n_), lx_[size_t(n_)], lxx_[size_t(n_)]);
    cached_z_.assign(z, z + nvar_);
    return true;
  }

  Number penalty(const Number* z) const {
    Number p = 0;
    for (const Row& r : rows_) {
      if (r.sl >= 0) p += r.l1 * z[soff() + r.sl] + 0.5 * r.l2 * z[soff() + r.sl] * z[soff() + r.sl];
      if (r.su >= 0) p += r.l1 * z[soff() + r.su] + 0.5 * r.l2 * z[soff() + r.su] * z[soff() + r.su];
    }
    return p;
  }

  // Jacobian structure (values == nullptr) or values, in one fixed order.
  void fill_jacobian(IpIndex* irow, IpIndex* jcol, Number* values) const {
    Index e = 0;
    auto put = [&](Index r, Index c, Scalar v) {
      if (values) values[e] = Number(v);
      else {
        irow[e] = IpIndex(r);
        jcol[e] = IpIndex(c);
      }
      ++e;
    };
    for (Index k = 0; k < n_; ++k) {
      const Index r0 = k * nx_;
      for (Index i = 0; i < nx_; ++i) put(r0 + i, xoff(k + 1) + i, Scalar(1));
      for (Index i = 0; i < nx_; ++i)
        for (Index j = 0; j < nx_; ++j) put(r0 + i, xoff(k) + j, values ? -fx_[size_t(k)](i, j) : Scalar(0));
      for (Index i = 0; i < nx_; ++i)
        for (Index j = 0; j < nu_; ++j) put(r0 + i, uoff(k) + j, values ? -fu_[size_t(k)](i, j) : Scalar(0));
    }
    Index c = n_ * nx_;
    for (const Row& r : rows_) {
      const size_t s = size_t(r.k);
      switch (r.kind) {
        case RowKind::StateBound: put(c, xoff(r.k) + r.i, Scalar(1)); break;
        case RowKind::Linear:
          if (r.k < n_) {
            for (Index j = 0; j < nx_; ++j) put(c, xoff(r.k) + j, ocp_.C(r.i, j));
            for (Index j = 0; j < nu_; ++j) put(c, uoff(r.k) + j, ocp_.D(r.i, j));
          } else {
            for (Index j = 0; j < nx_; ++j) put(c, xoff(r.k) + j, ocp_.C_terminal(r.i, j));
          }
          break;
        case RowKind::Path:
          for (Index j = 0; j < nx_; ++j) put(c, xoff(r.k) + j, values ? hx_[s](r.i, j) : Scalar(0));
          for (Index j = 0; j < nu_; ++j) put(c, uoff(r.k) + j, values ? hu_[s](r.i, j) : Scalar(0));
          break;
      }
      if (r.sl >= 0) put(c, soff() + r.sl, Scalar(1));
      if (r.su >= 0) put(c, soff() + r.su, Scalar(-1));
      ++c;
    }
    assert(e == nnz_jac_);
  }

  // Hessian structure (values == nullptr) or values (lower triangle, one fixed order).
  // Stage blocks come from hxx / huu / hux (filled by the caller per the Hessian mode).
  void fill_hessian(IpIndex* irow, IpIndex* jcol, Number* values, Number sigma) const {
    Index e = 0;
    auto put = [&](Index r, Index c, Scalar v) {
      if (values) values[e] = Number(v);
      else {
        irow[e] = IpIndex(r);
        jcol[e] = IpIndex(c);
      }
      ++e;
    };
    for (Index k = 0; k <= n_; ++k) {
      const DynMat* hk = values ? &hess_[size_t(k)] : nullptr;  // blocks exist in value mode only
      for (Index i = 0; i < nx_; ++i)
        for (Index j = 0; j <= i; ++j) put(xoff(k) + i, xoff(k) + j, hk ? (*hk)(i, j) : Scalar(0));
      if (k == n_) break;
      for (Index i = 0; i < nu_; ++i)
        for (Index j = 0; j <= i; ++j) put(uoff(k) + i, uoff(k) + j, hk ? (*hk)(nx_ + i, nx_ + j) : Scalar(0));
      for (Index i = 0; i < nu_; ++i)
        for (Index j = 0; j < nx_; ++j) put(uoff(k) + i, xoff(k) + j, hk ? (*hk)(nx_ + i, j) : Scalar(0));
    }
    for (const Row& r : rows_) {
      if (r.sl >= 0) put(soff() + r.sl, soff() + r.sl, Scalar(sigma) * r.l2);
      if (r.su >= 0) put(soff() + r.su, soff() + r.su, Scalar(sigma) * r.l2);
    }
    assert(e == nnz_hess_);
  }

  // Gauss–Newton stage blocks: sigma [lxx lux'; lux luu] (terminal: sigma lxx_N).
  void gauss_newton_blocks(Number sigma) {
    hess_.resize(size_t(n_ + 1));
    for (Index k = 0; k <= n_; ++k) {
      const size_t s = size_t(k);
      DynMat& hk = hess_[s];
      if (k == n_) {
        hk = Scalar(sigma) * lxx_[s];
        continue;
      }
      hk.resize(nx_ + nu_, nx_ + nu_);
      hk.topLeftCorner(nx_, nx_) = Scalar(sigma) * lxx_[s];
      hk.bottomRightCorner(nu_, nu_) = Scalar(sigma) * luu_[s];
      hk.bottomLeftCorner(nu_, nx_) = Scalar(sigma) * lux_[s];
      hk.topRightCorner(nx_, nu_) = Scalar(sigma) * lux_[s].transpose();
    }
  }

  // Gradient of stage k's part of the Lagrangian with respect to w = (x, u) (x only at N):
  // sigma [l_x; l_u] - [fx'; fu'] lambda_k + [h_x'; h_u'] mu_k.
  bool lagrangian_gradient(Index k, const DynVec& w, Number sigma, const Number* lambda, DynVec& grad) {
    const State x = w.head(nx_);
    if (k == n_) {
      State lx(nx_);
      StateMat lxx(nx_, nx_);
      ocp_.cost.terminal_derivatives(x, lx, lxx);
      grad = Scalar(sigma) * lx;
      return true;
    }
    const Input u = w.tail(nu_);
    State xn(nx_), lx(nx_);
    Input lu(nu_);
    StateJacobian fx(nx_, nx_);
    InputJacobian fu(nx_, nu_);
    StateMat lxx(nx_, nx_);
    InputMat luu(nu_, nu_);
    CrossMat lux(nu_, nx_);
    if (ocp_.integrator.step(x, u, xn, fx, fu) != Status::Success) return false;
    ocp_.cost.stage_derivatives(k, x, u, lx, lu, lxx, luu, lux);
    const DynVec lam = Eigen::Map<const Eigen::VectorXd>(lambda + k * nx_, nx_).template cast<Scalar>();
    grad.resize(nx_ + nu_);
    grad.head(nx_) = Scalar(sigma) * lx - fx.transpose() * lam;
    grad.tail(nu_) = Scalar(sigma) * lu - fu.transpose() * lam;
    if (nh_ > 0) {
      PathVec h(nh_);
      PathStateJac hx(nh_, nx_);
      PathInputJac hu(nh_, nu_);
      ocp_.path.eval(x, u, h, hx, hu);
      DynVec mu = DynVec::Zero(nh_);
      Index c = n_ * nx_;
      for (const Row& r : rows_) {
        if (r.kind == RowKind::Path && r.k == k) mu(r.i) = Scalar(lambda[c]);
        ++c;
      }
      grad.head(nx_) += hx.transpose() * mu;
      grad.tail(nu_) += hu.transpose() * mu;
    }
    return true;
  }

  // Exact stage blocks by central differences of lagrangian_gradient, symmetrised.
  bool finite_difference_blocks(const Number* z, Number sigma, const Number* lambda) {
    hess_.resize(size_t(n_ + 1));
    for (Index k = 0; k <= n_; ++k) {
      const Index nw = k < n_ ? nx_ + nu_ : nx_;
      DynVec w(nw), gp, gm;
      w.head(nx_) = state_of(z, k);
      if (k < n_) w.tail(nu_) = input_of(z, k);
      DynMat& hk = hess_[size_t(k)];
      hk.resize(nw, nw);
      for (Index j = 0; j < nw; ++j) {
        const Scalar d = Scalar(settings_.fd_step) * std::max(Scalar(1), std::abs(w(j)));
        DynVec wp = w, wm = w;
        wp(j) += d;
        wm(j) -= d;
        if (!lagrangian_gradient(k, wp, sigma, lambda, gp) || !lagrangian_gradient(k, wm, sigma, lambda, gm))
          return false;
        hk.col(j) = (gp - gm) / (wp(j) - wm(j));
      }
      const DynMat sym = Scalar(0.5) * (hk + hk.transpose());
      hk = sym;
    }
    return true;
  }

  void apply_options() {
    const Ipopt::SmartPtr<Ipopt::OptionsList> o = app_->Options();
    o->SetNumericValue("tol", settings_.tolerance);
    o->SetNumericValue("acceptable_tol", settings_.acceptable_tolerance);
    o->SetIntegerValue("max_iter", settings_.max_iter);
    o->SetIntegerValue("print_level", settings_.print_level);
    o->SetNumericValue("bound_relax_factor", settings_.bound_relax_factor);
    o->SetStringValue("hessian_approximation",
                      settings_.hessian == IpoptHessian::LimitedMemory ? "limited-memory" : "exact");
    o->SetStringValue("mu_strategy", settings_.adaptive_mu ? "adaptive" : "monotone");
    std::istringstream no_options_file;
    if (app_->Initialize(no_options_file) != Ipopt::Solve_Succeeded)
      throw std::runtime_error("IpoptOcpSolver: Ipopt rejected the options");
  }

  /// The TNLP view of the owning solver (its callbacks read and write the solver's buffers).
  class Nlp final : public Ipopt::TNLP {
   public:
    explicit Nlp(IpoptOcpSolver& s) : s_(s) {}

    bool get_nlp_info(IpIndex& n, IpIndex& m, IpIndex& nnz_jac_g, IpIndex& nnz_h_lag,
                      IndexStyleEnum& index_style) override {
      n = IpIndex(s_.nvar_);
      m = IpIndex(s_.ncon_);
      nnz_jac_g = IpIndex(s_.nnz_jac_);
      nnz_h_lag = IpIndex(s_.nnz_hess_);
      index_style = C_STYLE;
      return true;
    }

    bool get_bounds_info(IpIndex, Number* x_l, Number* x_u, IpIndex, Number* g_l, Number* g_u) override {
      const Ocp& p = s_.ocp_;
      const Index nx = s_.nx_, nu = s_.nu_, n = s_.n_;
      for (Index i = 0; i < nx; ++i) x_l[i] = x_u[i] = Number(s_.x0_(i));
      for (Index k = 1; k <= n; ++k) {
        const State& lb = k == n ? p.lbx_terminal : p.lbx;
        const State& ub = k == n ? p.ubx_terminal : p.ubx;
        for (Index i = 0; i < nx; ++i) {
          const bool soft = s_.soft_state(i);
          x_l[s_.xoff(k) + i] = soft ? -2 * kIpoptInf : bound(lb(i));
          x_u[s_.xoff(k) + i] = soft ? 2 * kIpoptInf : bound(ub(i));
        }
      }
      for (Index k = 0; k < n; ++k)
        for (Index i = 0; i < nu; ++i) {
          x_l[s_.uoff(k) + i] = bound(p.lbu(i));
          x_u[s_.uoff(k) + i] = bound(p.ubu(i));
        }
      for (Index j = 0; j < s_.ns_; ++j) {
        x_l[s_.soff() + j] = 0;
        x_u[s_.soff() + j] = 2 * kIpoptInf;
      }
      for (Index c = 0; c < n * nx; ++c) g_l[c] = g_u[c] = 0;
      Index c = n * nx;
      for (const Row& r : s_.rows_) {
        g_l[c] = bound(r.lb);
        g_u[c] = bound(r.ub);
        ++c;
      }
      return true;
    }

    bool get_starting_point(IpIndex, bool init_x, Number* x, bool init_z, Number*, Number*, IpIndex,
                            bool init_lambda, Number*) override {
      if (!init_x || init_z || init_lambda) return false;
      for (Index k = 0; k <= s_.n_; ++k) {
        const State& xk = k == 0 ? s_.x0_ : s_.xs_[size_t(k)];
        for (Index i = 0; i < s_.nx_; ++i) x[s_.xoff(k) + i] = Number(xk(i));
      }
      for (Index k = 0; k < s_.n_; ++k)
        for (Index i = 0; i < s_.nu_; ++i) x[s_.uoff(k) + i] = Number(s_.us_[size_t(k)](i));
      // Slacks: the guess's violations.
      for (const Row& r : s_.rows_) {
        const Input& u = r.k < s_.n_ ? s_.us_[size_t(r.k)] : s_.us_[0];
        const Scalar v = s_.row_value(r, r.k == 0 ? s_.x0_ : s_.xs_[size_t(r.k)], u);
        if (r.sl >= 0) x[s_.soff() + r.sl] = Number(std::max(r.lb - v, Scalar(0)));
        if (r.su >= 0) x[s_.soff() + r.su] = Number(std::max(v - r.ub, Scalar(0)));
      }
      return true;
    }

    bool eval_f(IpIndex, const Number* z, bool, Number& obj) override {
      if (!s_.evaluate(z)) return false;
      Number f = 0;
      for (Scalar l : s_.lval_) f += Number(l);
      obj = f + s_.penalty(z);
      return std::isfinite(obj);
    }

    bool eval_grad_f(IpIndex n, const Number* z, bool, Number* grad) override {
      if (!s_.evaluate(z)) return false;
      std::fill(grad, grad + n, 0.0);
      for (Index k = 0; k <= s_.n_; ++k) {
        for (Index i = 0; i < s_.nx_; ++i) grad[s_.xoff(k) + i] = Number(s_.lx_[size_t(k)](i));
        if (k < s_.n_)
          for (Index i = 0; i < s_.nu_; ++i) grad[s_.uoff(k) + i] = Number(s_.lu_[size_t(k)](i));
      }
      for (const Row& r : s_.rows_) {
        if (r.sl >= 0) grad[s_.soff() + r.sl] = Number(r.l1) + Number(r.l2) * z[s_.soff() + r.sl];
        if (r.su >= 0) grad[s_.soff() + r.su] = Number(r.l1) + Number(r.l2) * z[s_.soff() + r.su];
      }
      return true;
    }

    bool eval_g(IpIndex, const Number* z, bool, IpIndex, Number* g) override {
      if (!s_.evaluate(z)) return false;
      for (Index k = 0; k < s_.n_; ++k)
        for (Index i = 0; i < s_.nx_; ++i)
          g[k * s_.nx_ + i] = z[s_.xoff(k + 1) + i] - Number(s_.xnext_[size_t(k)](i));
      Index c = s_.n_ * s_.nx_;
      for (const Row& r : s_.rows_) {
        Number v = Number(s_.cached_row_value(r, z));
        if (r.sl >= 0) v += z[s_.soff() + r.sl];
        if (r.su >= 0) v -= z[s_.soff() + r.su];
        g[c++] = v;
      }
      return true;
    }

    bool eval_jac_g(IpIndex, const Number* z, bool, IpIndex, IpIndex, IpIndex* irow, IpIndex* jcol,
                    Number* values) override {
      if (values == nullptr) {
        s_.fill_jacobian(irow, jcol, nullptr);
        return true;
      }
      if (!s_.evaluate(z)) return false;
      s_.fill_jacobian(nullptr, nullptr, values);
      return true;
    }

    bool eval_h(IpIndex, const Number* z, bool, Number sigma, IpIndex, const Number* lambda, bool, IpIndex,
                IpIndex* irow, IpIndex* jcol, Number* values) override {
      if (values == nullptr) {
        s_.fill_hessian(irow, jcol, nullptr, 0);
        return true;
      }
      if (!s_.evaluate(z)) return false;
      if (s_.settings_.hessian == IpoptHessian::FiniteDifference) {
        if (!s_.finite_difference_blocks(z, sigma, lambda)) return false;
      } else {
        s_.gauss_newton_blocks(sigma);
      }
      s_.fill_hessian(nullptr, nullptr, values, sigma);
      return true;
    }

    void finalize_solution(Ipopt::SolverReturn status, IpIndex n, const Number* z, const Number*, const Number*,
                           IpIndex m, const Number*, const Number* lambda, Number obj_value, const Ipopt::IpoptData*,
                           Ipopt::IpoptCalculatedQuantities*) override {
      s_.zsol_.assign(z, z + n);
      s_.lambda_sol_.assign(lambda, lambda + m);
      s_.result_.objective = Scalar(obj_value);
      s_.solution_ok_ = (status == Ipopt::SUCCESS || status == Ipopt::FEASIBLE_POINT_FOUND);
    }

   private:
    IpoptOcpSolver& s_;
  };

  Ocp ocp_;
  Settings settings_;
  Index n_, nx_, nu_, nh_ = 0;
  StateTrajectory xs_;
  InputTrajectory us_;
  State x0_;
  Result result_{};
  // NLP layout
  std::vector<Row> rows_;
  Index ns_ = 0, nvar_ = 0, ncon_ = 0, nnz_jac_ = 0, nnz_hess_ = 0;
  // Evaluation cache at cached_z_
  std::vector<Number> cached_z_;
  StateTrajectory xnext_;
  Vector<StateJacobian> fx_;
  Vector<InputJacobian> fu_;
  StateTrajectory lx_;
  InputTrajectory lu_;
  Vector<StateMat> lxx_;
  Vector<InputMat> luu_;
  Vector<CrossMat> lux_;
  std::vector<Scalar> lval_;
  Vector<PathVec> h_;
  Vector<PathStateJac> hx_;
  Vector<PathInputJac> hu_;
  std::vector<DynMat> hess_;
  // Final iterate
  std::vector<Number> zsol_, lambda_sol_;  // final iterate of the last Ipopt call
  std::vector<Number> lambda_;             // constraint multipliers of the last Success
  bool solution_ok_ = false;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app_;
  Ipopt::SmartPtr<Ipopt::TNLP> nlp_;
};

}  // namespace rtoc::ext
