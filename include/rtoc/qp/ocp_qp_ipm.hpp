#pragma once
/// \file
/// \brief Primal–dual interior-point method for `rtoc::OcpQp`, generic over the
/// Newton-system backend (`RiccatiIpm` uses the Riccati recursion, `OcpQpDenseIpm`
/// a dense KKT LDLT; both run exactly the iterations written here).
///
/// Method: Mehrotra's predictor–corrector (S. Mehrotra, "On the implementation of a
/// primal-dual interior point method", SIAM J. Optim. 2(4), 1992), in the slack form of
/// HPIPM (G. Frison, M. Diehl, "HPIPM: a high-performance quadratic programming
/// framework for model predictive control", IFAC 2020, Sec. 3), with the Newton step of
/// the OCP structure solved by a Riccati recursion (C. V. Rao, S. J. Wright,
/// J. B. Rawlings, "Application of interior-point methods to model predictive control",
/// JOTA 99(3), 1998, Sec. 3).
///
/// Every finite side of every constraint row i (value v_i = x_i, u_i or (Cx + Du)_i) has
/// a slack t > 0 and a multiplier lam > 0; a soft side also has an L1/L2 slack s > 0 with
/// multiplier ls > 0:
/// ```
///   lower:  rq = v - lb + s - t = 0,   t lam = mu,   s ls = mu,   rs = Z s + z - lam - ls = 0
///   upper:  rq = ub - v + s - t = 0    (same with v -> -v)
///   stationarity  rx_k = Q x + S'u + q + A'pi_k - pi_{k-1} - G_x'(lam_l - lam_u)
///                 ru_k = R u + S x + r + B'pi_k            - G_u'(lam_l - lam_u)
///   dynamics      rb_k = A x + B u + b - x_{k+1}
/// ```
/// Math-to-code map of one Newton step (names as in the code, per side, masked rows = 0):
/// ```
///   W   = lam / t                                      (barrier Hessian, `w_l`, `w_u`)
///   g   = (rc + lam rq) / t                            (rc: complementarity target residual)
///   soft: Ws = Z + W + ls/s,  rho = rs + g + rcs/s,  Weff = W - W^2/Ws,  geff = g - W rho/Ws
///   hard: Weff = W,  geff = g
///   stage Hessian += G' diag(Weff_l + Weff_u) G      (x, u rows: diagonal; general rows: C, D)
///   stage gradient  = r + G'(geff_l - geff_u)        -> backend: [H E'; E 0] d = -[r; rb]
///   recovery:  ds = -(W dv + rho)/Ws,  dlam = -W (dv + ds) - g,  dt = dv + ds + rq,
///              dls = -(rcs + ls ds)/s                (upper: dv -> -dv)
/// ```
/// The factorisation (everything that depends on W) is computed once per iteration; the
/// predictor (rc = t lam) and corrector (rc = t lam + dt_aff dlam_aff - sigma mu,
/// sigma = (mu_aff/mu)^3) differ only in right-hand sides and reuse it.
/// Passes per iteration: factorize; two backend solves, each with the right-hand side of
/// a stage built just before the backward sweep reads it (newton_rhs) and the recovery with
/// the step-to-boundary ratio run as soon as the forward sweep has the stage's step
/// (recover; the corrector reads the affine direction in place, the predictor sums the
/// affine mu as a quadratic in the step); one pass of update and residuals (the residuals
/// also give W and the backend's wx, wu, wg of the next factorisation), in which only the
/// row residuals are evaluated (below). Every elementwise loop runs over the rows with a finite side only
/// (`Work::rows`, listed by setup()); the other rows keep placeholders no pass reads.
/// Without inequalities an iteration is the factorisation (at most once per solve) and one
/// solve whose forward sweep also updates the iterate (full step) and evaluates the
/// residuals (plain_step).
///
/// Residuals along the step: with one step length a for primal and dual variables and
/// linear constraints, the Newton equations make the new stationarity and dynamics
/// residuals (1 - a) r, up to the error of the backend's solve (and, with reg_primal, the
/// shift it solved with: ru <- (1 - a) ru - a reg du). The update pass therefore carries
/// rx, ru, rb along the step (without the shift as a factor pending on the vectors, which
/// the next predictor's newton_rhs applies, and on their norms) and evaluates only what is
/// elementwise (rq, rs, mu, W); the
/// pass with the matrix products (stage_products: Q x, S'u, A'pi, B'pi, R u, S x, A x,
/// B u; most of a residual pass) runs before the first step and whenever a decision rests
/// on the residuals: before Success (the carried values met the tolerances), at the
/// iteration limit, on a non-finite value, for the infeasibility test after a step
/// shorter than 1/2 with a positive certificate (an infeasible problem cannot take long
/// steps for long: each one shrinks its primal residuals, which stay above the distance to
/// feasibility, by 1 - a), and once the rounding of the carried values may matter: a
/// backward-stable solve leaves a residual of about n eps |K| |dz|, with the barrier
/// entries W of K (up to 1e12 near convergence) dominating, so each carried step adds
/// 10 (nx + nu + ng) eps a max(W |dv|) to a bound that may reach a tenth of the
/// stationarity or equality tolerance before the residuals are evaluated again. Measured
/// (bench_qp): the cart-pole and quadrotor QPs evaluate twice in 6 iterations instead of 7
/// times, every boxed QP of the scaling series twice; at the tolerances 1e-11 / 1e-13 of the
/// random-problem tests 3 to 12 of 10 to 14 iterations are evaluated, and the iteration
/// counts equal those of evaluating every time but in one case of twelve (one more). Without
/// the bound, the carried values of one of those problems had drifted to ~4e-10 by the time
/// they met the tolerance, and its dense-KKT solve ended in NotPositiveDefinite.
/// `Info::residual_passes` counts the evaluations.
///
/// Termination on scaled residuals (all infinity norms):
/// `|rx, ru, rs| <= max(tol_stationarity * max(1, |q, r, z|), 8 eps T)`, where the
/// rounding floor `T` is the largest term of the stationarity rows at the iterate,
/// `|Q x + S'u|, |R u + S x|, |E'pi - G'lam|` (the parts of rx, ru), `|pi_{k-1}|` (a term
/// of rx whose sum with A'pi_k cancels near a smooth optimum) and
/// `max(1, |C|, |D|) max(|lam_l|, |lam_u|)` per stage (lam_l - lam_u rounds at the size of
/// either side): below 8 eps T a residual is rounding (x0 = (1e8, 1e8) gives |Q x| ~ 1e8
/// and a residual floor 2.4e-7, above 1e-8 max(1, |q, r|) = 1e-8, and ended in
/// MaxIterations without it; duplicated equality rows let both sides' multipliers grow
/// without bound, and diverged at tolerance 1e-12),
/// `|rb| <= tol_equality * max(1, |b|, |x0|)`, `|rq| <= tol_inequality * max(1, |finite bounds|)`,
/// `mu <= tol_complementarity * max(1, |q, r, z|)`.
///
/// Primal infeasibility (Farkas): with the dual iterate (pi, lam) and the constraint part
/// of stationarity `h = E'pi - G'lam` (and `lam + ls` on soft sides), the problem is declared
/// `Infeasible` when `cert = sum lam_l lb - lam_u ub + sum pi_k' b_k (+ x0 terms) > 0` and
/// `|h|_inf D <= tol_infeasibility * cert`, with the data scale
/// `D = max(1, |b|, |x0|, |finite bounds|)` (the scales of the equality and inequality
/// tests): every feasible z satisfies `h'z >= cert`, so `|z|_inf >= D / (n_z tol_infeasibility)`,
/// i.e. no feasible point exists at any practical multiple of the data's own scale. (An
/// absolute threshold would declare a feasible problem with x0 = 1e8 infeasible: its feasible
/// points are themselves ~1e8.)

#include <Eigen/Core>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/linalg.hpp"
#include "rtoc/core/small_kernels.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/qp/ocp_qp.hpp"

namespace rtoc {

/// \brief Initialisation levels of the interior-point iterate (of problems with
/// inequalities: without them one Newton step from zero is the solution, see start_plain).
enum class OcpQpWarmStart : unsigned char {
  Cold,        ///< x = u = pi = 0 (x_0 = x0 when fixed), slacks from the bounds, lam = mu0 / t
  Primal,      ///< x, u from the stored solution (after `shift()` if called); slacks/duals cold
  PrimalDual,  ///< x, u, pi, lam, t, s from the stored solution, slacks and multipliers
               ///< pushed to at least `warm_start_floor` (a complementary point stalls an IPM)
};

/// \brief Settings of the OCP-QP interior-point solvers (plain aggregate, in-class defaults).
template <typename Scalar>
struct OcpQpIpmSettings {
  int max_iterations = 50;                     ///< iteration cap, >= 1
  Scalar tol_stationarity = Scalar(1e-8);      ///< relative tolerance on |rx, ru, rs|, > 0
  Scalar tol_equality = Scalar(1e-8);          ///< relative tolerance on |rb|, > 0
  Scalar tol_inequality = Scalar(1e-8);        ///< relative tolerance on |rq|, > 0
  Scalar tol_complementarity = Scalar(1e-8);   ///< relative tolerance on mu, > 0
  Scalar tol_infeasibility = Scalar(1e-8);     ///< Farkas ratio |h| D / cert, > 0 (see file comment)
  Scalar mu0 = Scalar(1);                      ///< initial complementarity t lam (cold start), > 0
  Scalar initial_slack = Scalar(1);            ///< lower floor of the cold-start slacks t, s, > 0
  Scalar fraction_to_boundary = Scalar(0.995); ///< step factor tau_min in (0, 1), used while mu is large
  Scalar fraction_to_boundary_max = Scalar(0.9999);  ///< tau_max in [tau_min, 1): factor near the solution
  Scalar min_step = Scalar(1e-10);             ///< steps below this count as stalled, in [0, 1)
  int max_small_steps = 3;                     ///< consecutive stalled steps -> MinStepReached, >= 1
  Scalar reg_primal = Scalar(0);               ///< shift added to the input Hessian blocks, >= 0
  OcpQpWarmStart warm_start = OcpQpWarmStart::Cold;  ///< initialisation level
  Scalar warm_start_floor = Scalar(1e-2);      ///< floor of t, lam, s, ls under PrimalDual, > 0

  /// \brief Success when every field is in its documented range, else InvalidInput.
  Status validate() const {
    const bool ok = max_iterations >= 1 && tol_stationarity > 0 && tol_equality > 0 &&
                    tol_inequality > 0 && tol_complementarity > 0 && tol_infeasibility > 0 &&
                    mu0 > 0 && std::isfinite(mu0) && initial_slack > 0 && std::isfinite(initial_slack) &&
                    fraction_to_boundary > 0 && fraction_to_boundary < 1 &&
                    fraction_to_boundary_max >= fraction_to_boundary && fraction_to_boundary_max < 1 &&
                    min_step >= 0 &&
                    min_step < 1 && max_small_steps >= 1 && reg_primal >= 0 &&
                    std::isfinite(reg_primal) && warm_start_floor > 0 && std::isfinite(warm_start_floor);
    return ok ? Status::Success : Status::InvalidInput;
  }
};

/// \brief Result summary of an OCP-QP interior-point solve.
template <typename Scalar>
struct OcpQpIpmInfo {
  Status status = Status::InvalidInput;  ///< outcome (see docs/qp.md for what to do about each)
  int iterations = 0;                    ///< Newton iterations performed
  int factorizations = 0;                ///< backend factorisations (= iterations unless reused, see resolve())
  int residual_passes = 0;               ///< residual evaluations with the matrix products (the other
                                         ///< iterations carry rx, ru, rb along the step, see qp/ocp_qp_ipm.hpp)
  Scalar res_stationarity = 0;           ///< |rx, ru, rs|_inf at the last iterate
  Scalar res_equality = 0;               ///< |rb|_inf
  Scalar res_inequality = 0;             ///< |rq|_inf
  Scalar res_complementarity = 0;        ///< mu = (t'lam + s'ls) / m
  Scalar objective = 0;                  ///< cost incl. soft penalties at the last iterate
  Scalar step_primal = 0;                ///< step length of the last iteration (primal)
  Scalar step_dual = 0;                  ///< step length of the last iteration (dual; = primal)
  Scalar sigma = 0;                      ///< centring parameter of the last iteration
  Index inequality_count = 0;            ///< m: finite constraint sides (+ soft slacks)
};

namespace detail {

/// Per-stage iterate (primal, dual, slacks) of the OCP-QP IPM.
template <typename Scalar, int NX, int NU, int NG>
struct OcpIpmIterate {
  static constexpr int NC = ocp_rows(NX, NU, NG);
  Vec<Scalar, NX> x, pi;
  Vec<Scalar, NU> u;
  Vec<Scalar, NC> lam_l, lam_u, t_l, t_u, s_l, s_u, ls_l, ls_u;
  OcpIpmIterate(Index nx = (NX == Dynamic ? 0 : NX), Index nu = (NU == Dynamic ? 0 : NU),
                Index ng = (NG == Dynamic ? 0 : NG))
      : x(Vec<Scalar, NX>::Zero(nx)), pi(Vec<Scalar, NX>::Zero(nx)), u(Vec<Scalar, NU>::Zero(nu)),
        lam_l(Vec<Scalar, NC>::Zero(nx + nu + ng)), lam_u(lam_l), t_l(lam_l), t_u(lam_l),
        s_l(lam_l), s_u(lam_l), ls_l(lam_l), ls_u(lam_l) {}
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// Per-stage workspace shared between the IPM and its Newton backend.
/// Backend inputs: `wx, wu, wg` (diagonal barrier additions on x, u and general rows),
/// `hx, hu` (right-hand side: modified stationarity residuals), `rb` (dynamics residual),
/// `at, bt` (A', B' of the stage, set once per solve by setup(): products with a transposed
/// left operand run as one dot product per coefficient; stage N: unused).
/// Backend outputs: `dx, du, dpi`.
template <typename Scalar, int NX, int NU, int NG>
struct OcpIpmWork {
  static constexpr int NC = ocp_rows(NX, NU, NG);
  SqMat<Scalar, NX> at;                             // A' (filled at stage a_src only, see transposed_a)
  Mat<Scalar, NU, NX> bt;                           // B' (filled at stage b_src only)
  Vec<Scalar, NX> wx, hx, rx, rb, dx, dpi, cx;
  Vec<Scalar, NU> wu, hu, ru, du, cu;
  Vec<Scalar, NG> wg, hg, vg;                       // hg, vg: general-row scratch
  Vec<Scalar, NC> ml, mu, msl, msu, lb, ub;           // masks (0/1) and sanitised bounds
  Vec<Scalar, NC> v, rql, rqu, rsl, rsu;              // row values and residuals
  Vec<Scalar, NC> rcsl, rcsu;                         // soft complementarity right-hand sides
  Vec<Scalar, NC> wl, wuu, wsl, wsu, gl, gu, rhol, rhou;  // elimination quantities
  Vec<Scalar, NC> dlam_l, dlam_u, dt_l, dt_u, ds_l, ds_u, dls_l, dls_u;
  Eigen::Matrix<Index, NC, 1> rows;  // the first nrows entries: rows with a finite side
  Index nrows = 0;
  Index a_src = 0, b_src = 0;        // stages whose at, bt hold A_k', B_k' (setup())
  Scalar gmax = 1;                   // max(1, |C|, |D|) (rounding floor of stationarity)
  OcpIpmWork(Index nx = (NX == Dynamic ? 0 : NX), Index nu = (NU == Dynamic ? 0 : NU),
             Index ng = (NG == Dynamic ? 0 : NG))
      : at(SqMat<Scalar, NX>::Zero(nx, nx)), bt(Mat<Scalar, NU, NX>::Zero(nu, nx)),
        wx(Vec<Scalar, NX>::Zero(nx)), hx(wx), rx(wx), rb(wx), dx(wx), dpi(wx), cx(wx),
        wu(Vec<Scalar, NU>::Zero(nu)), hu(wu), ru(wu), du(wu), cu(wu),
        wg(Vec<Scalar, NG>::Zero(ng)), hg(wg), vg(wg),
        ml(Vec<Scalar, NC>::Zero(nx + nu + ng)), mu(ml), msl(ml), msu(ml), lb(ml), ub(ml), v(ml),
        rql(ml), rqu(ml), rsl(ml), rsu(ml), rcsl(ml), rcsu(ml), wl(ml), wuu(ml),
        wsl(ml), wsu(ml), gl(ml), gu(ml), rhol(ml), rhou(ml), dlam_l(ml), dlam_u(ml),
        dt_l(ml), dt_u(ml), ds_l(ml), ds_u(ml), dls_l(ml), dls_u(ml),
        rows(Eigen::Matrix<Index, NC, 1>::Zero(nx + nu + ng)) {}
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// A_k' and B_k' of stage k (k < N). setup() transposes A_k (B_k) only where it differs
/// bit for bit from A_{k-1} (B_{k-1}); a stage in a run of repeated A reads the transpose
/// of the run's first stage, which stays in the first-level cache along the run instead of
/// a copy per stage being written and read back.
template <class WorkArray>
const auto& transposed_a(const WorkArray& work, Index k) {
  return work[size_t(work[size_t(k)].a_src)].at;
}
template <class WorkArray>
const auto& transposed_b(const WorkArray& work, Index k) {
  return work[size_t(work[size_t(k)].b_src)].bt;
}

/// Backends with `solve(qp, work, x0_fixed, before, after)` call `before(k)` (k = N..0)
/// just before reading stage k's right-hand side and `after(k)` (k = 0..N) once dx_k, du_k
/// are final; for a backend with the plain `solve(qp, work, x0_fixed)` the calls are made
/// around it. Either way dx_0 = 0 exactly when x0 is fixed.
template <class B, class Qp, class W, class Before, class After, class = void>
struct has_staged_solve : std::false_type {};
template <class B, class Qp, class W, class Before, class After>
struct has_staged_solve<B, Qp, W, Before, After,
                        std::void_t<decltype(std::declval<B&>().solve(std::declval<const Qp&>(), std::declval<W&>(),
                                                                      true, std::declval<Before&>(),
                                                                      std::declval<After&>()))>> : std::true_type {};

/// Backends with `new_problem()` are told before the first factorisation of each solve
/// (they may keep data-only products between the factorisations of one solve).
template <class B, class = void>
struct has_new_problem : std::false_type {};
template <class B>
struct has_new_problem<B, std::void_t<decltype(std::declval<B&>().new_problem())>> : std::true_type {};
template <class B>
void new_problem(B& backend) {
  if constexpr (has_new_problem<B>::value) backend.new_problem();
}

template <class B, class Qp, class W, class Before, class After>
void staged_solve(B& backend, const Qp& qp, W& work, bool x0_fixed, Before&& before, After&& after) {
  if constexpr (has_staged_solve<B, Qp, W, Before, After>::value) {
    backend.solve(qp, work, x0_fixed, before, after);
  } else {
    const Index n = qp.horizon();
    for (Index k = n; k >= 0; --k) before(k);
    backend.solve(qp, work, x0_fixed);
    if (x0_fixed) work[0].dx.setZero();
    for (Index k = 0; k <= n; ++k) after(k);
  }
}

}  // namespace detail

/// \brief Primal–dual Mehrotra interior-point solver for `OcpQp`, generic over the
/// Newton backend (see the file comment for the method and the math-to-code map).
///
/// A Backend provides `Backend(horizon, nx, nu, ng)`, `Status factorize(qp, work, x0_fixed,
/// reg)` (reads `wx, wu, wg`) and `void solve(qp, work, x0_fixed)` (reads `hx, hu, rb`,
/// writes `dx, du, dpi`) for the regularised Newton system
/// `[H + G'WG, E'; E, 0] [dz; dpi] = -[h; rb]`; `work` also holds A', B' (`at, bt`) for both.
///
/// \tparam Scalar float or double; \tparam NX, NU, NG, N sizes as in `OcpQp` (fixed or Dynamic)
/// \tparam Backend the Newton-system solver
template <typename Scalar, int NX, int NU, int NG, int N, class Backend>
class OcpQpIpm {
 public:
  using Qp = OcpQp<Scalar, NX, NU, NG, N>;                      ///< the QP type
  using Settings = OcpQpIpmSettings<Scalar>;                    ///< solver settings
  using Info = OcpQpIpmInfo<Scalar>;                            ///< result summary of a solve
  using Iterate = detail::OcpIpmIterate<Scalar, NX, NU, NG>;    ///< per-stage primal-dual iterate
  using Work = detail::OcpIpmWork<Scalar, NX, NU, NG>;          ///< per-stage workspace shared with the backend
  static constexpr int NC = ocp_rows(NX, NU, NG);               ///< rows `[x; u; g]` per stage: nx + nu + ng
  using StateVec = Vec<Scalar, NX>;                             ///< nx
  using InputVec = Vec<Scalar, NU>;                             ///< nu
  using RowVec = Vec<Scalar, NC>;                               ///< one value per row (nc)

  /// \brief Allocates every buffer once (the only allocating call).
  /// \param[in] settings solver settings (validated by each solve())
  /// \param[in] horizon N, \param[in] nx, nu, ng sizes (must equal the fixed template sizes)
  explicit OcpQpIpm(const Settings& settings = {}, Index horizon = (N == Dynamic ? 1 : N),
                    Index nx = (NX == Dynamic ? 0 : NX), Index nu = (NU == Dynamic ? 0 : NU),
                    Index ng = (NG == Dynamic ? 0 : NG))
      : settings_(settings),
        backend_(horizon, nx, nu, ng),
        iterates_{make_array<Iterate>(horizon, Iterate(nx, nu, ng)), make_array<Iterate>(horizon, Iterate(nx, nu, ng))},
        work_(make_array<Work>(horizon, Work(nx, nu, ng))),
        rvec_(nx, nu),
        n_(horizon), nx_(nx), nu_(nu), ng_(ng) {
    assert((N == Dynamic || horizon == N) && "OcpQpIpm: horizon mismatch");
    assert((NX == Dynamic || nx == NX) && (NU == Dynamic || nu == NU) && (NG == Dynamic || ng == NG) &&
           "OcpQpIpm: size mismatch");
  }

  /// \brief Current settings (mutable; validated at the next solve()).
  Settings& settings() noexcept { return settings_; }
  /// \brief Current settings (read-only).
  const Settings& settings() const noexcept { return settings_; }

  /// \brief Solve the QP. Allocation-free.
  /// \param[in] qp problem data, sizes as given to the constructor (asserted)
  /// \return info: Success, MaxIterations, MinStepReached, NotPositiveDefinite (a stage
  ///         Hessian of the Newton system is not positive definite: the QP is not convex
  ///         on the dynamics' null space), Infeasible, InvalidInput (bad settings or
  ///         `qp.validate()` fails), NumericalFailure (non-finite iterate). The solution
  ///         accessors change only on Success.
  const Info& solve(const Qp& qp) { return run(qp, false); }

  /// \brief solve() that keeps the factorisation of the Newton matrix when it does not
  /// depend on the iterate: for a problem without inequalities the matrix is
  /// [H E'; E 0] of the data alone, so a receding-horizon re-solve with new x0, q, r, b (and
  /// the same A, B, Q, R, S) is one backend solve. Used when the problem has no inequality
  /// and the last factorisation was of a problem without inequalities with the same x0 mode
  /// (`x0_fixed`) and `reg_primal`; otherwise it is solve(). Allocation-free.
  /// \pre A, B, Q, R, S (and the sizes) are those of the problem of the last factorisation;
  ///      this is not checked (it would cost a pass over every matrix). `info().factorizations`
  ///      is 0 when the factorisation was reused.
  const Info& resolve(const Qp& qp) { return run(qp, true); }

  /// \brief Info of the last solve() or resolve().
  const Info& info() const noexcept { return info_; }
  /// \brief True once a solve() has succeeded (the accessors below are then meaningful).
  bool has_solution() const noexcept { return has_solution_; }

  /// \brief State x_k of the last successful solve (k = 0..N, size nx).
  const StateVec& x(Index k) const { return solution(k).x; }
  /// \brief Input u_k of the last successful solve (k = 0..N-1, size nu).
  const InputVec& u(Index k) const {
    assert(k < n_);
    return solution(k).u;
  }
  /// \brief Dynamics multiplier pi_k of x_{k+1} = A x_k + B u_k + b_k (k = 0..N-1, size nx),
  /// sign convention of the Lagrangian `f + sum pi_k'(A x_k + B u_k + b_k - x_{k+1})`.
  const StateVec& pi(Index k) const {
    assert(k < n_);
    return solution(k).pi;
  }
  /// \brief Multipliers of the lower sides of stage k's rows `[x; u; g]` (size nc, >= 0;
  /// 0 for absent sides).
  const RowVec& lam_lower(Index k) const { return solution(k).lam_l; }
  /// \brief Multipliers of the upper sides of stage k's rows (size nc, >= 0).
  const RowVec& lam_upper(Index k) const { return solution(k).lam_u; }
  /// \brief Soft slacks s_l of stage k (size nc; 0 on hard sides).
  const RowVec& slack_lower(Index k) const { return solution(k).s_l; }
  /// \brief Soft slacks s_u of stage k (size nc; 0 on hard sides).
  const RowVec& slack_upper(Index k) const { return solution(k).s_u; }
  /// \brief Constraint slacks t_l = v - lb + s_l of stage k (size nc; 1, a placeholder, on
  /// absent sides).
  const RowVec& margin_lower(Index k) const { return solution(k).t_l; }
  /// \brief Constraint slacks t_u = ub - v + s_u of stage k (size nc).
  const RowVec& margin_upper(Index k) const { return solution(k).t_u; }

  /// \brief Shift the stored solution one stage forward (x_k <- x_{k+1}, ..., last stage
  /// repeated), as the warm start of a receding-horizon re-solve.
  void shift() {
    placeholder_rows_[cur_ ^ 1] = false;
    for (Index k = 0; k < n_; ++k) {
      Iterate& a = solution(k);
      const Iterate& b = solution(k + 1);
      a.x = b.x;
      a.lam_l.head(nx_) = b.lam_l.head(nx_);
      a.lam_u.head(nx_) = b.lam_u.head(nx_);
      a.t_l.head(nx_) = b.t_l.head(nx_);
      a.t_u.head(nx_) = b.t_u.head(nx_);
      if (k + 1 < n_) {
        a.u = b.u;
        a.pi = b.pi;
        a.lam_l = b.lam_l;
        a.lam_u = b.lam_u;
        a.t_l = b.t_l;
        a.t_u = b.t_u;
        a.s_l = b.s_l;
        a.s_u = b.s_u;
        a.ls_l = b.ls_l;
        a.ls_u = b.ls_u;
      }
    }
  }

  /// \brief The Newton backend (for the Riccati backend: gains of the last factorisation).
  const Backend& backend() const noexcept { return backend_; }

  Index horizon() const noexcept { return n_; }  ///< N
  Index nx() const noexcept { return nx_; }      ///< state size
  Index nu() const noexcept { return nu_; }      ///< input size
  Index ng() const noexcept { return ng_; }      ///< general rows per stage

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

  /// \cond RTOC_INTERNAL
 protected:
  const Info& run(const Qp& qp, bool reuse) {
    assert(qp.horizon() == n_ && qp.nx() == nx_ && qp.nu() == nu_ && qp.ng() == ng_ &&
           "OcpQpIpm::solve: problem sizes differ from the solver's");
    info_ = Info{};
    // setup() checks each stage as qp.validate() would, just before it reads it.
    if (settings_.validate() != Status::Success || qp.validate_x0() != Status::Success ||
        setup(qp) != Status::Success) {
      info_.status = Status::InvalidInput;
      return info_;
    }
    detail::new_problem(backend_);
    // Without inequalities the Newton matrix is the same at every iterate: factorised at
    // most once per solve, and not at all by resolve() when the kept one matches.
    bool factored = reuse && m_ == 0 && plain_factor_ && plain_x0_fixed_ == qp.x0_fixed &&
                    plain_reg_ == settings_.reg_primal;
    int small_steps = 0;
    // Without inequalities one Newton step from any point is the solution (up to
    // rounding), so the iteration starts at zero, whose residuals are the data (start_plain),
    // and the first residual pass is the one after the step.
    const bool plain = (m_ == 0);
    Scalar mu = 0;
    if (plain) {
      start_plain(qp);
    } else {
      initialise(qp);
      mu = evaluate(qp);
    }
    for (int iter = 0;; ++iter) {
      if (!(plain && iter == 0)) {
        // Residuals carried along the step (update_and_estimate) are replaced by evaluated
        // ones before any decision rests on them: when they meet the tolerances, at the
        // iteration limit, when they are not finite, and for the infeasibility test after a
        // short step (file comment, "Residuals along the step").
        if (estimated_ && (converged() || iter >= settings_.max_iterations || !std::isfinite(mu) ||
                           step_error_ > Scalar(0.1) * std::min(settings_.tol_stationarity * scale_stat_,
                                                                settings_.tol_equality * scale_eq_) ||
                           !std::isfinite(info_.res_stationarity) || !std::isfinite(info_.res_equality) ||
                           (info_.step_primal < kFarkasStep && certificate(qp) > 0)))
          mu = evaluate(qp);
        if (!std::isfinite(mu) || !std::isfinite(info_.res_stationarity) ||
            !std::isfinite(info_.res_equality) || !std::isfinite(info_.res_inequality)) {
          info_.status = Status::NumericalFailure;
          return info_;
        }
        if (converged()) {
          info_.objective = objective(qp);
          cur_ ^= 1;  // the iterate becomes the solution; the old solution, the next scratch
          has_solution_ = true;
          info_.status = Status::Success;
          return info_;
        }
        if (m_ > 0 && !estimated_ && infeasible(qp)) {
          info_.status = Status::Infeasible;
          return info_;
        }
        if (iter >= settings_.max_iterations) {
          info_.status = Status::MaxIterations;
          return info_;
        }
      }
      // One factorisation per iteration (of the barrier Hessian residuals() left in
      // wx, wu, wg), shared by predictor and corrector.
      ++info_.iterations;
      if (!(m_ == 0 && factored)) {
        plain_factor_ = false;
        const Status fs = backend_.factorize(qp, work_, qp.x0_fixed, settings_.reg_primal);
        ++info_.factorizations;
        if (fs != Status::Success) {
          if (estimated_) evaluate(qp);
          info_.status = fs;
          return info_;
        }
        factored = true;
        if (m_ == 0) {
          plain_factor_ = true;
          plain_x0_fixed_ = qp.x0_fixed;
          plain_reg_ = settings_.reg_primal;
        }
      }
      Scalar alpha = Scalar(1);
      if (plain) {
        // Without inequalities the step is the full Newton step: the update and the
        // residuals run inside the solve's forward sweep (plain_step).
        mu = plain_step(qp);
      } else {
        // Predictor (affine scaling): rc = t lam.
        const Scalar alpha_aff = newton_direction(qp, false, Scalar(0));
        // mu at the affine trial point: (t + a dt)'(lam + a dlam) / m = (comp + a c1 + a^2 c2) / m
        // with c1 = t'dlam + lam'dt, c2 = dt'dlam summed by the predictor's recovery.
        const Scalar mu_aff = (mu * Scalar(m_) + alpha_aff * (aff_c1_ + alpha_aff * aff_c2_)) / Scalar(m_);
        const Scalar ratio = std::max(Scalar(0), mu_aff / mu);
        const Scalar sigma = ratio * ratio * ratio;
        info_.sigma = sigma;
        // Corrector: rc = t lam + dt_aff dlam_aff - sigma mu (same factorisation). The
        // centring target is floored at a tenth of the complementarity tolerance: driving
        // mu far below what termination needs only inflates W = lam/t and the round-off.
        const Scalar smu = std::max(sigma * mu, Scalar(0.1) * settings_.tol_complementarity * scale_stat_);
        // Fraction to the boundary tau = max(tau_min, min(tau_max, 1 - mu / scale)), which
        // tends to 1 as mu -> 0 (Waechter & Biegler 2006, Sec. 2.2, with a cap): with a fixed
        // 0.995 a full-length step can cut mu at most ~200-fold, and the last iteration is
        // often spent on that factor alone. tau_max = 1 - 1e-4 bounds how far one step moves
        // a slack toward zero (uncapped, the dense-KKT baseline met W ~ 1e16 at tolerance 1e-13).
        const Scalar tau = std::max(settings_.fraction_to_boundary,
                                    std::min(settings_.fraction_to_boundary_max, Scalar(1) - mu / scale_stat_));
        alpha = std::min(Scalar(1), tau * newton_direction(qp, true, smu));
        mu = update_and_estimate(qp, alpha);
      }
      info_.step_primal = info_.step_dual = alpha;
      if (alpha < settings_.min_step) {
        if (++small_steps >= settings_.max_small_steps) {
          if (estimated_) evaluate(qp);
          info_.status = Status::MinStepReached;
          return info_;
        }
      } else {
        small_steps = 0;
      }
    }
  }

  template <typename T>
  static StageArray<T, N> make_array(Index horizon, const T& proto) {
    if constexpr (N == Dynamic) {
      return StageArray<T, N>(size_t(horizon + 1), proto);
    } else {
      (void)horizon;
      StageArray<T, N> a;
      for (auto& s : a) s = proto;
      return a;
    }
  }
  static size_t idx(Index k) { return size_t(k); }
  Iterate& iterate(Index k) { return iterates_[cur_][idx(k)]; }
  const Iterate& iterate(Index k) const { return iterates_[cur_][idx(k)]; }
  Iterate& solution(Index k) { return iterates_[cur_ ^ 1][idx(k)]; }
  const Iterate& solution(Index k) const { return iterates_[cur_ ^ 1][idx(k)]; }

  /// Masks, sanitised bounds, problem scales and the inequality count m, stage by stage,
  /// each stage validated (qp.validate_stage) just before: the data is then read from L1
  /// once more rather than streamed twice from L2 (a 12 x 4, N = 20 problem is 88 kB;
  /// validate() then setup() took 1.27 us, this pass 1.00 us). InvalidInput stops the pass
  /// with the work arrays of the stages before it rewritten, which is harmless: every solve
  /// rewrites them (and m_, the scales) here before anything reads them, and the solution,
  /// its multipliers and the kept factorisation (resolve()) live elsewhere.
  RTOC_FLATTEN Status setup(const Qp& qp) {
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    m_ = 0;
    Scalar stat = 1, eq = 1, ineq = 1;
    if (qp.x0_fixed) eq = std::max(eq, Scalar(qp.x0.template lpNorm<Eigen::Infinity>()));
    for (Index k = 0; k <= n_; ++k) {
      if (qp.validate_stage(k) != Status::Success) return Status::InvalidInput;
      const auto& s = qp[k];
      Work& w = work_[idx(k)];
      const bool term = (k == n_);
      // Rows are scanned one by one only in the blocks (x, u, general) that have a finite
      // side on an active row: the others keep all-zero masks and sanitised bounds (a
      // stage with input bounds only, the common MPC case, scans nu rows, not nx + nu).
      bool any_x = false, any_u = false, any_g = false;
      // (A finite side exists exactly when max lb > -inf or min ub < inf: validate() has
      // excluded NaN, and the two reductions are vectorised, unlike an any() of comparisons.)
      const auto finite_side = [inf](const auto& lo, const auto& hi) {
        return lo.size() > 0 && (Scalar(lo.maxCoeff()) > -inf || Scalar(hi.minCoeff()) < inf);
      };
      if (!(k == 0 && qp.x0_fixed)) any_x = finite_side(s.lbx, s.ubx);
      if (!term) any_u = finite_side(s.lbu, s.ubu);
      if constexpr (NG != 0) any_g = finite_side(s.lg, s.ug);
      // Only a finite side writes a non-zero mask or bound, and each adds a row: a stage
      // left with nrows = 0 (or never set up) holds zeros already and is not cleared
      // (12 of the 20 cache lines a 12 x 4 stage's setup writes, unconstrained).
      if (w.nrows > 0) {
        w.ml.setZero();
        w.mu.setZero();
        w.msl.setZero();
        w.msu.setZero();
        w.lb.setZero();
        w.ub.setZero();
      }
      w.nrows = 0;
      const auto scan = [&](Index first, Index count, const auto& lo, const auto& hi) {
        for (Index j = 0; j < count; ++j) {
          const Index i = first + j;
          const bool has_l = lo(j) > -inf;
          const bool has_u = hi(j) < inf;
          const bool soft_l = has_l && (s.zl(i) > 0 || s.Zl(i) > 0);
          const bool soft_u = has_u && (s.zu(i) > 0 || s.Zu(i) > 0);
          w.ml(i) = has_l ? Scalar(1) : Scalar(0);
          w.mu(i) = has_u ? Scalar(1) : Scalar(0);
          w.msl(i) = soft_l ? Scalar(1) : Scalar(0);
          w.msu(i) = soft_u ? Scalar(1) : Scalar(0);
          if (has_l || has_u) w.rows(w.nrows++) = i;
          if (has_l) {
            w.lb(i) = lo(j);
            ineq = std::max(ineq, Scalar(std::abs(lo(j))));
          }
          if (has_u) {
            w.ub(i) = hi(j);
            ineq = std::max(ineq, Scalar(std::abs(hi(j))));
          }
          m_ += Index(has_l) + Index(has_u) + Index(soft_l) + Index(soft_u);
          if (soft_l) stat = std::max(stat, Scalar(s.zl(i)));
          if (soft_u) stat = std::max(stat, Scalar(s.zu(i)));
        }
      };
      if (any_x) scan(0, nx_, s.lbx, s.ubx);
      if (any_u) scan(nx_, nu_, s.lbu, s.ubu);
      if (any_g) scan(nx_ + nu_, ng_, s.lg, s.ug);
      w.gmax = Scalar(1);
      if constexpr (NG != 0) {
        if (ng_ > 0) {
          w.gmax = std::max(w.gmax, Scalar(s.C.cwiseAbs().maxCoeff()));
          if (!term && nu_ > 0) w.gmax = std::max(w.gmax, Scalar(s.D.cwiseAbs().maxCoeff()));
        }
      }
      stat = std::max(stat, Scalar(s.q.template lpNorm<Eigen::Infinity>()));
      if (!term) {
        stat = std::max(stat, Scalar(s.r.template lpNorm<Eigen::Infinity>()));
        eq = std::max(eq, Scalar(s.b.template lpNorm<Eigen::Infinity>()));
        // Time-invariant dynamics (A_k, B_k bit for bit those of stage k - 1): stage k reads
        // the transposes of stage k - 1's source (detail::transposed_a), none is copied.
        if (k > 0 && same_bits(s.A, qp[k - 1].A)) {
          w.a_src = work_[idx(k - 1)].a_src;
        } else {
          w.a_src = k;
          w.at = s.A.transpose();
        }
        if (k > 0 && same_bits(s.B, qp[k - 1].B)) {
          w.b_src = work_[idx(k - 1)].b_src;
        } else {
          w.b_src = k;
          w.bt = s.B.transpose();
        }
      }
    }
    scale_stat_ = stat;
    scale_eq_ = eq;
    scale_ineq_ = ineq;
    info_.inequality_count = m_;
    return Status::Success;
  }

  RTOC_FLATTEN void initialise(const Qp& qp) {
    placeholder_rows_[cur_] = false;
    const OcpQpWarmStart ws = has_solution_ ? settings_.warm_start : OcpQpWarmStart::Cold;
    const Scalar floor = settings_.warm_start_floor;
    for (Index k = 0; k <= n_; ++k) {
      Iterate& z = iterate(k);
      Work& w = work_[idx(k)];
      const Iterate& p = solution(k);
      if (ws == OcpQpWarmStart::Cold) {
        z.x.setZero();
        z.u.setZero();
        z.pi.setZero();
      } else {
        z.x = p.x;
        z.u = p.u;
        if (ws == OcpQpWarmStart::PrimalDual) z.pi = p.pi; else z.pi.setZero();
      }
      if (k == 0 && qp.x0_fixed) z.x = qp.x0;
      row_values(qp, k, z, w.v);
      if (ws == OcpQpWarmStart::PrimalDual) {
        z.s_l = w.msl.cwiseProduct(p.s_l.cwiseMax(floor));
        z.s_u = w.msu.cwiseProduct(p.s_u.cwiseMax(floor));
        z.ls_l = w.msl.cwiseProduct(p.ls_l.cwiseMax(floor));
        z.ls_u = w.msu.cwiseProduct(p.ls_u.cwiseMax(floor));
        z.t_l = w.ml.cwiseProduct(p.t_l.cwiseMax(floor)) + (RowVec::Ones(w.ml.size()) - w.ml);
        z.t_u = w.mu.cwiseProduct(p.t_u.cwiseMax(floor)) + (RowVec::Ones(w.mu.size()) - w.mu);
        z.lam_l = w.ml.cwiseProduct(p.lam_l.cwiseMax(floor));
        z.lam_u = w.mu.cwiseProduct(p.lam_u.cwiseMax(floor));
        continue;
      }
      // Cold: s = s0 and ls = mu0 / s0 on soft sides, t = max(margin, s0) and lam = mu0 / t
      // on finite sides, 0 (t: 1) elsewhere; whole-vector operations (the masks are 0/1).
      const Scalar s0 = settings_.initial_slack, mu0 = settings_.mu0;
      z.s_l = s0 * w.msl;
      z.s_u = s0 * w.msu;
      z.ls_l = (mu0 / s0) * w.msl;
      z.ls_u = (mu0 / s0) * w.msu;
      z.t_l = (w.ml.array() > 0).select((w.v - w.lb + z.s_l).cwiseMax(s0), Scalar(1));
      z.t_u = (w.mu.array() > 0).select((w.ub - w.v + z.s_u).cwiseMax(s0), Scalar(1));
      z.lam_l = (mu0 * w.ml).cwiseQuotient(z.t_l);
      z.lam_u = (mu0 * w.mu).cwiseQuotient(z.t_u);
    }
  }

  /// Start of a problem without inequalities: x = u = pi = 0 (x_0 = x0 when fixed), the
  /// row multipliers and slacks at their placeholders, and the residuals of that point,
  /// which are data: rx = Q x_0 + q at stage 0 (q elsewhere), ru = S x_0 + r (r), rb = A x_0
  /// + b (b), no barrier terms. (The warm start has nothing to offer here.)
  RTOC_FLATTEN void start_plain(const Qp& qp) {
    for (Index k = 0; k <= n_; ++k) {
      const auto& s = qp[k];
      Iterate& z = iterate(k);
      Work& w = work_[idx(k)];
      z.x.setZero();
      z.u.setZero();
      z.pi.setZero();
      if (!placeholder_rows_[cur_]) {
        z.lam_l.setZero();
        z.lam_u.setZero();
        z.s_l.setZero();
        z.s_u.setZero();
        z.ls_l.setZero();
        z.ls_u.setZero();
        z.t_l.setOnes();
        z.t_u.setOnes();
      }
      w.wx.setZero();
      w.wu.setZero();
      w.wg.setZero();
      w.rx = s.q;
      if (k < n_) {
        w.ru = s.r;
        w.rb = s.b;
      } else {
        w.ru.setZero();
      }
    }
    placeholder_rows_[cur_] = true;  // (the plain iteration writes no row entry)
    if (qp.x0_fixed) {
      const auto& s = qp[0];
      Work& w = work_[0];
      iterate(0).x = qp.x0;
      kernels::matvec<true>(w.rx, s.Q, qp.x0);
      if (n_ > 0) {
        kernels::matvec<true>(w.ru, s.S, qp.x0);
        kernels::matvec<true>(w.rb, s.A, qp.x0);
      }
    }
  }

  /// v = [x; u; C x + D u] of stage k (u part zero at stage N).
  void row_values(const Qp& qp, Index k, const Iterate& z, RowVec& v) const {
    const auto& s = qp[k];
    v.head(nx_) = z.x;
    if (k < n_) {
      v.segment(nx_, nu_) = z.u;
      if constexpr (NG != 0) v.tail(ng_).noalias() = s.C * z.x;
      if constexpr (NG != 0) v.tail(ng_).noalias() += s.D * z.u;
    } else {
      v.segment(nx_, nu_).setZero();
      if constexpr (NG != 0) v.tail(ng_).noalias() = s.C * z.x;
    }
  }

  /// Running maxima and sums of one residual pass over the listed rows (soft-side
  /// stationarity, inequality residuals, complementarity, the multipliers' floor term).
  struct ResidualSums {
    Scalar rs = 0, ri = 0, comp = 0, terms = 0;
  };
  /// Elementwise maxima of |rx|, |rb|, |ru| and of the floor terms over the stages of one
  /// pass, reduced once at its end (a reduction per stage vector, NaN-aware, ran as a
  /// serial scalar chain). The vector max instructions may drop a NaN, so the pass also
  /// sums rx * 0, rb * 0, ru * 0: 0 when every residual is finite, NaN otherwise.
  struct ResidualVectors {
    StateVec rx, rb, tx, fx;  // max |rx|, max |rb|, max of the rx terms, sum of (rx, rb) * 0
    InputVec ru, tu, fu;      // max |ru|, max of the ru terms, sum of ru * 0
    ResidualVectors(Index nx, Index nu)
        : rx(StateVec::Zero(nx)), rb(rx), tx(rx), fx(rx), ru(InputVec::Zero(nu)), tu(ru), fu(ru) {}
    void reset() {
      rx.setZero();
      rb.setZero();
      tx.setZero();
      fx.setZero();
      ru.setZero();
      tu.setZero();
      fu.setZero();
    }
  };

  /// All residuals, their norms in info_, the barrier Hessian handed to the backend
  /// (W, Ws, wx, wu, wg: they depend on the iterate only) and mu (returned).
  Scalar evaluate(const Qp& qp) {
    ResidualSums r;
    rvec_.reset();
    for (Index k = 0; k <= n_; ++k) {
      stage_rows(qp, k, r);
      stage_products(qp, k);
    }
    estimated_ = false;
    step_error_ = 0;
    carry_ = 1;
    ++info_.residual_passes;
    return finish_residuals(r, true, true);
  }

  /// z <- z + a dz, then the residuals at the new iterate (file comment, "Residuals along
  /// the step"): the row residuals, complementarity and W evaluated (stage_rows, elementwise),
  /// the stationarity and dynamics residuals carried along the step, rx <- (1 - a) rx,
  /// ru <- (1 - a) ru - a reg du, rb <- (1 - a) rb, which is what the Newton equations
  /// make of them: no matrix product.
  RTOC_FLATTEN Scalar update_and_estimate(const Qp& qp, Scalar a) {
    ResidualSums r;
    const Scalar c = Scalar(1) - a, ar = a * settings_.reg_primal;
    if (ar == Scalar(0)) {
      // Without the shift the carried residuals are the last ones times a scalar: the
      // factor is applied to their norms here and to the vectors by the next predictor's
      // newton_rhs (pending in carry_), so this pass touches the rows only.
      carry_ *= c;
      carried_st_ *= c;
      carried_eq_ *= c;
      for (Index k = 0; k <= n_; ++k) stage_rows<true>(qp, k, r, a);
      return finish_carried(r, a, false);
    }
    ResidualVectors& rv = rvec_;
    rv.reset();
    const Scalar cc = carry_ * c;
    carry_ = 1;
    for (Index k = 0; k <= n_; ++k) {
      stage_rows<true>(qp, k, r, a);
      Work& w = work_[idx(k)];
      if (k < n_) {
        w.ru = cc * w.ru - ar * w.du;
        w.rb *= cc;
        rv.ru = rv.ru.cwiseMax(w.ru.cwiseAbs());
        rv.rb = rv.rb.cwiseMax(w.rb.cwiseAbs());
        rv.fu += Scalar(0) * w.ru;
        rv.fx += Scalar(0) * w.rb;
      }
      w.rx *= cc;
      if (k > 0 || !qp.x0_fixed) {
        rv.rx = rv.rx.cwiseMax(w.rx.cwiseAbs());
        rv.fx += Scalar(0) * w.rx;
      }
    }
    return finish_carried(r, a, true);
  }

  /// Norms of a pass that carried rx, ru, rb (from rvec_ when `vectors`, else the carried
  /// norms), and the rounding bound of the carried values (file comment).
  Scalar finish_carried(const ResidualSums& r, Scalar a, bool vectors) {
    estimated_ = true;
    step_error_ += a * Scalar(10 * (nx_ + nu_ + ng_)) * std::numeric_limits<Scalar>::epsilon() * wdv_;
    return finish_residuals(r, vectors, false);
  }

  /// Newton step of a problem without inequalities, taken in full, with the update and the
  /// residuals inside the backend's forward sweep: once dx_k, du_k, dpi_k are final
  /// (after(k)), stage k is updated and stage k - 1, whose residuals read x_k and
  /// pi_{k-2}, is evaluated. The residual products (independent work) then overlap with
  /// the sweep's dependent chain instead of running in a pass of their own. Returns mu (0).
  Scalar plain_step(const Qp& qp) {
    ResidualSums r;
    rvec_.reset();
    detail::staged_solve(
        backend_, qp, work_, qp.x0_fixed, [&](Index k) { newton_rhs(qp, k, false, Scalar(0)); },
        [&](Index k) {
          update_stage(k, Scalar(1));
          if (k > 0) stage_residuals(qp, k - 1, r);
          if (k == n_) stage_residuals(qp, n_, r);
        });
    estimated_ = false;
    carry_ = 1;
    ++info_.residual_passes;
    return finish_residuals(r, true, true);
  }

  /// Norms of a pass into info_ and mu (returned). `vectors`: rx, ru, rb of the pass are in
  /// rvec_ (else the carried norms stand); `evaluated`: the pass evaluated the stationarity
  /// terms, which set the rounding floor (carried values keep the last floor).
  RTOC_FLATTEN Scalar finish_residuals(const ResidualSums& r, bool vectors, bool evaluated) {
    const ResidualVectors& v = rvec_;
    const auto vmax = [](const auto& x) { return x.size() > 0 ? Scalar(x.maxCoeff()) : Scalar(0); };
    const auto vsum = [](const auto& x) { return x.size() > 0 ? Scalar(x.sum()) : Scalar(0); };
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    if (vectors) {
      const bool finite = vsum(v.fx) + vsum(v.fu) == Scalar(0);
      carried_st_ = finite ? std::max(vmax(v.rx), vmax(v.ru)) : inf;
      carried_eq_ = finite ? vmax(v.rb) : inf;
      if (evaluated) {
        // A non-finite term leaves no floor (the residual test then decides alone).
        const Scalar terms = finite ? std::max({r.terms, vmax(v.tx), vmax(v.tu)}) : inf;
        stat_floor_ = std::isfinite(terms) ? Scalar(8) * std::numeric_limits<Scalar>::epsilon() * terms : Scalar(0);
      }
    }
    info_.res_stationarity = std::isnan(r.rs) ? inf : std::max(r.rs, carried_st_);
    info_.res_equality = carried_eq_;
    info_.res_inequality = r.ri;
    const Scalar mu = m_ > 0 ? r.comp / Scalar(m_) : Scalar(0);
    info_.res_complementarity = mu;
    return mu;
  }

  /// Residuals of stage k (reads x_{k+1} and pi_{k-1}), accumulated into `acc`.
  void stage_residuals(const Qp& qp, Index k, ResidualSums& acc) {
    stage_rows(qp, k, acc);
    stage_products(qp, k);
  }

  /// Row part of stage k's residuals: rq, rs, complementarity, W and the backend's wx,
  /// wu, wg, and the multipliers' floor term (elementwise over the listed rows). With
  /// `Update`, update_stage(k, a) first, in the same loop over the rows.
  template <bool Update = false>
  RTOC_FLATTEN void stage_rows(const Qp& qp, Index k, ResidualSums& acc, Scalar a = 0) {
    Scalar& rs = acc.rs;
    Scalar& ri = acc.ri;
    Scalar& comp = acc.comp;
    Scalar& terms = acc.terms;
    const auto& s = qp[k];
    Iterate& z = iterate(k);
    Work& w = work_[idx(k)];
    if constexpr (Update) {
      z.x += a * w.dx;
      if (k < n_) {
        z.u += a * w.du;
        z.pi += a * w.dpi;
      }
    }
    // Row values v = [x; u; C x + D u] read entry by entry from x, u and (general rows) the
    // scratch vg: a copy of x, u into a row vector would be read back entry by entry.
    if constexpr (NG != 0) {
      if (w.nrows > 0) {
        w.vg.noalias() = s.C * z.x;
        if (k < n_) w.vg.noalias() += s.D * z.u;
      }
    }
    // Inequality residuals, complementarity and barrier Hessian of the listed rows only
    // (rows without a finite side hold placeholders that no pass reads).
    Scalar lam_max = 0;
    // Weff_l + Weff_u goes straight into wx, wu, wg (row_entry): a copy from a row-sized
    // scratch would read whole vectors just written entry by entry, a store-forwarding
    // stall per stage on the processor.
    w.wx.setZero();
    w.wu.setZero();
    w.wg.setZero();
    for (Index j = 0; j < w.nrows; ++j) {
      const Index i = w.rows(j);
      if constexpr (Update) update_row(z, w, i, a);
      Scalar el = 0, eu = 0;
      if (w.ml(i) > 0) {
        w.rql(i) = row_value(i, z, w) - w.lb(i) + z.s_l(i) - z.t_l(i);
        acc_abs(ri, w.rql(i));
        acc_abs(lam_max, z.lam_l(i));
        comp += z.t_l(i) * z.lam_l(i);
        w.wl(i) = el = z.lam_l(i) / z.t_l(i);
        if (w.msl(i) > 0) {
          w.rsl(i) = s.Zl(i) * z.s_l(i) + s.zl(i) - z.lam_l(i) - z.ls_l(i);
          acc_abs(rs, w.rsl(i));
          comp += z.s_l(i) * z.ls_l(i);
          w.wsl(i) = s.Zl(i) + el + z.ls_l(i) / z.s_l(i);
          el -= el * el / w.wsl(i);
        }
      }
      if (w.mu(i) > 0) {
        w.rqu(i) = w.ub(i) - row_value(i, z, w) + z.s_u(i) - z.t_u(i);
        acc_abs(ri, w.rqu(i));
        acc_abs(lam_max, z.lam_u(i));
        comp += z.t_u(i) * z.lam_u(i);
        w.wuu(i) = eu = z.lam_u(i) / z.t_u(i);
        if (w.msu(i) > 0) {
          w.rsu(i) = s.Zu(i) * z.s_u(i) + s.zu(i) - z.lam_u(i) - z.ls_u(i);
          acc_abs(rs, w.rsu(i));
          comp += z.s_u(i) * z.ls_u(i);
          w.wsu(i) = s.Zu(i) + eu + z.ls_u(i) / z.s_u(i);
          eu -= eu * eu / w.wsu(i);
        }
      }
      row_entry(i, w.wx, w.wu, w.wg) = el + eu;
    }
    // Rounding floor (file comment): the net multiplier errs by eps max(|lam_l|,
    // |lam_u|), times the row entries (gmax = max(1, |C|, |D|), from setup()); on an
    // equality row (lb = ub) both sides grow like mu / t while their difference stays bounded.
    acc_abs(terms, w.gmax * lam_max);
  }

  /// cx = E'pi - G_x'(lam_l - lam_u) of stage k (x part of stationarity's constraint
  /// terms; leaves lam_u - lam_l of the general rows in the scratch vg).
  void constraint_x(const Qp& qp, Index k) {
    const auto& s = qp[k];
    const Iterate& z = iterate(k);
    Work& w = work_[idx(k)];
    // Net row multiplier lam_u - lam_l (0 on unlisted rows), read from the iterate.
    w.cx = z.lam_u.head(nx_) - z.lam_l.head(nx_);
    if constexpr (NG != 0) {
      w.vg = z.lam_u.tail(ng_) - z.lam_l.tail(ng_);
      w.cx.noalias() += s.C.transpose() * w.vg;
    }
    if (k > 0) w.cx -= iterate(k - 1).pi;
    if (k < n_) kernels::matvec<true>(w.cx, detail::transposed_a(work_, k), z.pi);
  }

  /// Product part of stage k's residuals: rx, ru, rb and their terms for the rounding
  /// floor. Constraint part of stationarity c = E'pi - G'(lam_l - lam_u) in cx, cu (read
  /// by infeasible()); hx, hu get Q x + S'u and R u + S x (read by objective() on
  /// convergence), then the Newton right-hand side in newton_direction().
  RTOC_FLATTEN void stage_products(const Qp& qp, Index k) {
    ResidualVectors& rv = rvec_;
    const auto& s = qp[k];
    const Iterate& z = iterate(k);
    Work& w = work_[idx(k)];
    const bool term = (k == n_);
    constraint_x(qp, k);
    kernels::matvec<false>(w.hx, s.Q, z.x);
    if (!term) {
      mul_add(w.hx, s.S.transpose(), z.u);
      w.cu = z.lam_u.segment(nx_, nu_) - z.lam_l.segment(nx_, nu_);
      if constexpr (NG != 0) w.cu.noalias() += s.D.transpose() * w.vg;
      kernels::matvec<true>(w.cu, detail::transposed_b(work_, k), z.pi);
      mul(w.hu, s.R, z.u);
      mul_add(w.hu, s.S, z.x);
      w.ru = w.cu + w.hu + s.r;
      // Terms of ru for the rounding floor (file comment): E'pi - G'lam and R u + S x.
      rv.tu = rv.tu.cwiseMax(w.cu.cwiseAbs()).cwiseMax(w.hu.cwiseAbs());
      w.rb = s.b - iterate(k + 1).x;
      kernels::matvec<true>(w.rb, s.A, z.x);
      kernels::matvec<true>(w.rb, s.B, z.u);
      rv.ru = rv.ru.cwiseMax(w.ru.cwiseAbs());
      rv.rb = rv.rb.cwiseMax(w.rb.cwiseAbs());
      rv.fu += Scalar(0) * w.ru;
      rv.fx += Scalar(0) * w.rb;
    } else {
      w.cu.setZero();
      w.ru.setZero();
    }
    w.rx = w.cx + w.hx + s.q;
    if (k > 0 || !qp.x0_fixed) {
      rv.rx = rv.rx.cwiseMax(w.rx.cwiseAbs());
      rv.tx = rv.tx.cwiseMax(w.cx.cwiseAbs()).cwiseMax(w.hx.cwiseAbs());
      // pi_{k-1} is a term of rx by itself: E'pi = A'pi_k - pi_{k-1} cancels to a small
      // difference near a smooth optimum, while its rounding is eps |pi_{k-1}|.
      if (k > 0) rv.tx = rv.tx.cwiseMax(iterate(k - 1).pi.cwiseAbs());
      rv.fx += Scalar(0) * w.rx;
    }
  }

  bool converged() const {
    return info_.res_stationarity <= std::max(settings_.tol_stationarity * scale_stat_, stat_floor_) &&
           info_.res_equality <= settings_.tol_equality * scale_eq_ &&
           info_.res_inequality <= settings_.tol_inequality * scale_ineq_ &&
           info_.res_complementarity <= settings_.tol_complementarity * scale_stat_;
  }

  /// Farkas certificate of the file comment on the current dual iterate,
  /// cert = sum lam_l lb - lam_u ub + sum pi_k' b_k (+ x0' c_0 with x0 fixed; c_0, the cx
  /// of stage 0, is evaluated here, so the certificate does not depend on whether the last
  /// residuals were evaluated or carried along the step).
  RTOC_FLATTEN Scalar certificate(const Qp& qp) {
    Scalar cert = 0;
    for (Index k = 0; k <= n_; ++k) {
      const Iterate& z = iterate(k);
      const Work& w = work_[idx(k)];
      for (Index j = 0; j < w.nrows; ++j) {
        const Index i = w.rows(j);
        if (w.ml(i) > 0) cert += w.lb(i) * z.lam_l(i);
        if (w.mu(i) > 0) cert -= w.ub(i) * z.lam_u(i);
      }
      if (k < n_) cert += qp[k].b.dot(z.pi);
    }
    if (qp.x0_fixed) {
      // x_0 = x0 is data: its column contributes x0' c_0 to the certificate.
      constraint_x(qp, 0);
      cert += qp.x0.dot(work_[0].cx);
    }
    return cert;
  }

  /// Farkas test of the file comment on the current dual iterate (reads the cx, cu of
  /// evaluated residuals).
  RTOC_FLATTEN bool infeasible(const Qp& qp) {
    const Scalar cert = certificate(qp);
    if (!(cert > 0)) return false;
    Scalar h = 0;
    for (Index k = 0; k <= n_; ++k) {
      const Iterate& z = iterate(k);
      const Work& w = work_[idx(k)];
      for (Index j = 0; j < w.nrows; ++j) {
        const Index i = w.rows(j);
        if (w.ml(i) > 0 && w.msl(i) > 0) acc_abs(h, z.lam_l(i) + z.ls_l(i));
        if (w.mu(i) > 0 && w.msu(i) > 0) acc_abs(h, z.lam_u(i) + z.ls_u(i));
      }
      if (k < n_) h = std::max(h, inf_norm(w.cu));
      if (k > 0 || !qp.x0_fixed) h = std::max(h, inf_norm(w.cx));
    }
    return h * std::max(scale_eq_, scale_ineq_) <= settings_.tol_infeasibility * cert;
  }

  /// Newton direction for the complementarity targets rc (predictor: rc = t lam;
  /// corrector: rc = t lam + dt_aff dlam_aff - smu, with the affine direction still in the
  /// d* vectors): right-hand side, backend solve, recovery of the inequality directions.
  /// The backend calls newton_rhs(k) just before its backward sweep reads stage k and
  /// recover(k) as soon as its forward sweep has dx_k, du_k: the elementwise work of a
  /// stage overlaps with the dependent chain of the recursion instead of running in
  /// passes of its own. The predictor also sums c1, c2 of the affine mu (solve()).
  /// \return the largest alpha in (0, 1] keeping t, lam, s, ls >= 0 along the direction
  Scalar newton_direction(const Qp& qp, bool corrector, Scalar smu) {
    Scalar a = 1;
    aff_c1_ = aff_c2_ = 0;
    wdv_ = 0;
    detail::staged_solve(
        backend_, qp, work_, qp.x0_fixed, [&](Index k) { newton_rhs(qp, k, corrector, smu); },
        [&](Index k) { recover(qp, k, !corrector, a); });
    if (!corrector) carry_ = 1;
    return a;
  }

  /// g = (rc + lam rq)/t; soft: rho = rs + g + rcs/s, geff = g - W rho / Ws; hx, hu of stage k.
  RTOC_FLATTEN void newton_rhs(const Qp& qp, Index k, bool corrector, Scalar smu) {
    const auto& s = qp[k];
    const Iterate& z = iterate(k);
    Work& w = work_[idx(k)];
    // geff_l - geff_u added entry by entry to hx = rx, hu = ru and the general-row
    // scratch hg (row_entry), then hg mapped through C', D'.
    if (!corrector && carry_ != Scalar(1)) {
      // The factor pending on the carried residuals (update_and_estimate), applied once:
      // by the predictor, before the backend reads stage k's rb.
      w.rx *= carry_;
      if (k < n_) {
        w.ru *= carry_;
        w.rb *= carry_;
      }
    }
    w.hx = w.rx;
    if (k < n_) w.hu = w.ru; else w.hu.setZero();
    w.hg.setZero();
    for (Index j = 0; j < w.nrows; ++j) {
      const Index i = w.rows(j);
      Scalar d = 0;
      if (w.ml(i) > 0) {
        Scalar rc = z.t_l(i) * z.lam_l(i);
        if (corrector) rc += w.dt_l(i) * w.dlam_l(i) - smu;
        w.gl(i) = (rc + z.lam_l(i) * w.rql(i)) / z.t_l(i);
        d = w.gl(i);
        if (w.msl(i) > 0) {
          Scalar rcs = z.s_l(i) * z.ls_l(i);
          if (corrector) rcs += w.ds_l(i) * w.dls_l(i) - smu;
          w.rcsl(i) = rcs;
          w.rhol(i) = w.rsl(i) + w.gl(i) + rcs / z.s_l(i);
          d -= w.wl(i) * w.rhol(i) / w.wsl(i);
        }
      }
      if (w.mu(i) > 0) {
        Scalar rc = z.t_u(i) * z.lam_u(i);
        if (corrector) rc += w.dt_u(i) * w.dlam_u(i) - smu;
        w.gu(i) = (rc + z.lam_u(i) * w.rqu(i)) / z.t_u(i);
        d -= w.gu(i);
        if (w.msu(i) > 0) {
          Scalar rcs = z.s_u(i) * z.ls_u(i);
          if (corrector) rcs += w.ds_u(i) * w.dls_u(i) - smu;
          w.rcsu(i) = rcs;
          w.rhou(i) = w.rsu(i) + w.gu(i) + rcs / z.s_u(i);
          d += w.wuu(i) * w.rhou(i) / w.wsu(i);
        }
      }
      row_entry(i, w.hx, w.hu, w.hg) += d;
    }
    if constexpr (NG != 0) {
      w.hx.noalias() += s.C.transpose() * w.hg;
      if (k < n_) w.hu.noalias() += s.D.transpose() * w.hg;
    }
  }

  /// Value of row i at stage iterate z: x_i, u_i or (C x + D u)_i (from vg, stage_rows).
  Scalar row_value(Index i, const Iterate& z, const Work& w) const {
    if (i < nx_) return z.x(i);
    if (i < nx_ + nu_) return z.u(i - nx_);
    return w.vg(i - nx_ - nu_);
  }

  /// Entry i of the row space [x; u; g] in the three per-part vectors.
  template <class VX, class VU, class VG>
  Scalar& row_entry(Index i, VX& x, VU& u, VG& g) const {
    if (i < nx_) return x(i);
    if (i < nx_ + nu_) return u(i - nx_);
    return g(i - nx_ - nu_);
  }

  /// Inequality directions of stage k from dx_k, du_k; step-to-boundary ratio into `a`;
  /// with `affine`, the sums c1 += t dlam + lam dt, c2 += dt dlam of the affine mu.
  RTOC_FLATTEN void recover(const Qp& qp, Index k, bool affine, Scalar& a) {
    const auto& s = qp[k];
    const Iterate& z = iterate(k);
    Work& w = work_[idx(k)];
    // Row step dv = [dx; du; C dx + D du] (general part in the scratch vg).
    if constexpr (NG != 0) {
      w.vg.noalias() = s.C * w.dx;
      if (k < n_) w.vg.noalias() += s.D * w.du;
    }
    // Separate sums per side and kind, each term formed before it is added: the sums are
    // the only values carried from row to row, and one chain of dependent additions through
    // all rows of a stage was the latency that bounded this loop.
    Scalar c1l = 0, c1u = 0, c2l = 0, c2u = 0, c1s = 0, c2s = 0, wdv = 0;
    for (Index j = 0; j < w.nrows; ++j) {
      const Index i = w.rows(j);
      const Scalar dv = row_entry(i, w.dx, w.du, w.vg);
      Scalar wi = 0;
      if (w.ml(i) > 0) {
        wi = w.wl(i);
        Scalar ds = 0;
        if (w.msl(i) > 0) {
          ds = -(w.wl(i) * dv + w.rhol(i)) / w.wsl(i);
          w.dls_l(i) = -(w.rcsl(i) + z.ls_l(i) * ds) / z.s_l(i);
          ratio(z.s_l(i), ds, a);
          ratio(z.ls_l(i), w.dls_l(i), a);
          c1s += z.s_l(i) * w.dls_l(i) + z.ls_l(i) * ds;
          c2s += ds * w.dls_l(i);
        }
        w.ds_l(i) = ds;
        const Scalar dlam = -w.wl(i) * (dv + ds) - w.gl(i), dt = dv + ds + w.rql(i);
        w.dlam_l(i) = dlam;
        w.dt_l(i) = dt;
        ratio(z.t_l(i), dt, a);
        ratio(z.lam_l(i), dlam, a);
        const Scalar t1 = z.t_l(i) * dlam + z.lam_l(i) * dt;
        c1l += t1;
        c2l += dt * dlam;
      }
      if (w.mu(i) > 0) {
        wi = std::max(wi, w.wuu(i));
        Scalar ds = 0;
        if (w.msu(i) > 0) {
          ds = -(-w.wuu(i) * dv + w.rhou(i)) / w.wsu(i);
          w.dls_u(i) = -(w.rcsu(i) + z.ls_u(i) * ds) / z.s_u(i);
          ratio(z.s_u(i), ds, a);
          ratio(z.ls_u(i), w.dls_u(i), a);
          c1s += z.s_u(i) * w.dls_u(i) + z.ls_u(i) * ds;
          c2s += ds * w.dls_u(i);
        }
        w.ds_u(i) = ds;
        const Scalar dlam = -w.wuu(i) * (-dv + ds) - w.gu(i), dt = -dv + ds + w.rqu(i);
        w.dlam_u(i) = dlam;
        w.dt_u(i) = dt;
        ratio(z.t_u(i), dt, a);
        ratio(z.lam_u(i), dlam, a);
        const Scalar t1 = z.t_u(i) * dlam + z.lam_u(i) * dt;
        c1u += t1;
        c2u += dt * dlam;
      }
      wdv = std::max(wdv, wi * std::abs(dv));
    }
    if (affine) {
      aff_c1_ += (c1l + c1u) + c1s;
      aff_c2_ += (c2l + c2u) + c2s;
    } else {
      wdv_ = std::max(wdv_, wdv);
    }
  }

  // a = min(a, -v / dv) over dv < 0, for v > 0: -v / dv < a  <=>  v < -a dv, which is
  // false for every dv >= 0; the division runs only when the ratio binds (rarely, since a
  // only decreases), not for every side of every row.
  static void ratio(Scalar v, Scalar dv, Scalar& a) {
    if (v < -a * dv) a = std::min(a, -v / dv);  // min: the test rounds differently from the quotient
  }

  /// z <- z + a dz on stage k.
  RTOC_FLATTEN void update_stage(Index k, Scalar a) {
    Iterate& z = iterate(k);
    const Work& w = work_[idx(k)];
    z.x += a * w.dx;
    if (k < n_) {
      z.u += a * w.du;
      z.pi += a * w.dpi;
    }
    for (Index j = 0; j < w.nrows; ++j) update_row(z, w, w.rows(j), a);
  }

  /// t, lam (and s, ls on soft sides) of row i: z <- z + a dz.
  static void update_row(Iterate& z, const Work& w, Index i, Scalar a) {
    if (w.ml(i) > 0) {
      z.t_l(i) += a * w.dt_l(i);
      z.lam_l(i) += a * w.dlam_l(i);
      if (w.msl(i) > 0) {
        z.s_l(i) += a * w.ds_l(i);
        z.ls_l(i) += a * w.dls_l(i);
      }
    }
    if (w.mu(i) > 0) {
      z.t_u(i) += a * w.dt_u(i);
      z.lam_u(i) += a * w.dlam_u(i);
      if (w.msu(i) > 0) {
        z.s_u(i) += a * w.ds_u(i);
        z.ls_u(i) += a * w.dls_u(i);
      }
    }
  }

  /// Cost at the iterate, from the products the last residual pass left in hx = Q x + S'u
  /// and hu = R u + S x: 0.5 (x'hx + u'hu) = 0.5 x'Q x + u'S x + 0.5 u'R u.
  RTOC_FLATTEN Scalar objective(const Qp& qp) const {
    Scalar f = 0;
    for (Index k = 0; k <= n_; ++k) {
      const auto& s = qp[k];
      const Iterate& z = iterate(k);
      const Work& w = work_[idx(k)];
      f += Scalar(0.5) * z.x.dot(w.hx) + s.q.dot(z.x);
      if (k < n_) f += Scalar(0.5) * z.u.dot(w.hu) + s.r.dot(z.u);
      if (!std::isfinite(f)) return objective_by_terms(qp);
      f += penalty(s, z, w);
    }
    return f;
  }

  /// The same cost term by term, for when the sum from hx, hu is not finite: both carry
  /// the cross term, x'(S'u) in x'hx and u'(S x) in u'hu, and one order can overflow
  /// where the other does not (fuzz_riccati_ipm: S = DBL_MAX, x0 = DBL_MIN, u = 2:
  /// S'u = inf, S x = 4). Here the cross term is u'(S x), else x'(S'u); loops, no
  /// temporaries (solve() allocates nothing).
  Scalar objective_by_terms(const Qp& qp) const {
    Scalar f = 0;
    for (Index k = 0; k <= n_; ++k) {
      const auto& s = qp[k];
      const Iterate& z = iterate(k);
      f += Scalar(0.5) * bilinear(z.x, s.Q.transpose(), z.x) + s.q.dot(z.x);
      if (k < n_) {
        Scalar usx = bilinear(z.u, s.S, z.x);
        if (!std::isfinite(usx)) usx = bilinear(z.x, s.S.transpose(), z.u);
        f += usx + Scalar(0.5) * bilinear(z.u, s.R.transpose(), z.u) + s.r.dot(z.u);
      }
      f += penalty(s, z, work_[idx(k)]);
    }
    return f;
  }
  /// l'(M r) as sum_i l_i (sum_j M_ij r_j), by loops (M may be a transposed view).
  template <typename L, typename M, typename R>
  static Scalar bilinear(const L& l, const M& m, const R& r) {
    Scalar f = 0;
    for (Index i = 0; i < l.size(); ++i) {
      Scalar row = 0;
      for (Index j = 0; j < r.size(); ++j) row += m.coeff(i, j) * r(j);
      f += l(i) * row;
    }
    return f;
  }
  /// Soft-constraint cost of stage k: (Z s) s, not Z s^2: with Z = 0 (an L1-only side) a
  /// slack beyond 1e154 would give 0 * inf.
  template <typename S>
  static Scalar penalty(const S& s, const Iterate& z, const Work& w) {
    if (w.nrows == 0) return Scalar(0);
    return (s.zl.cwiseProduct(z.s_l) + Scalar(0.5) * s.Zl.cwiseProduct(z.s_l).cwiseProduct(z.s_l)).dot(w.msl) +
           (s.zu.cwiseProduct(z.s_u) + Scalar(0.5) * s.Zu.cwiseProduct(z.s_u).cwiseProduct(z.s_u)).dot(w.msu);
  }

  // n = max(n, |a|) with a NaN counting as +inf (see inf_norm).
  static void acc_abs(Scalar& n, Scalar a) {
    a = std::abs(a);
    if (!(a <= n)) n = std::isnan(a) ? std::numeric_limits<Scalar>::infinity() : a;
  }

  template <typename V>
  static Scalar inf_norm(const V& v) {
    // A NaN entry counts as +inf: std::max(n, NaN) would return n and hide it, and a
    // residual with NaN entries (0 * inf in a product with a non-finite iterate) must
    // fail the finiteness test in solve(), not pass the convergence test.
    Scalar n = 0;
    for (Index i = 0; i < v.size(); ++i) {
      const Scalar a = std::abs(v(i));
      if (!(a <= n)) n = std::isnan(a) ? std::numeric_limits<Scalar>::infinity() : a;
    }
    return n;
  }

  Settings settings_;
  Backend backend_;
  // Two iterate arrays: iterates_[cur_] is the current iterate, the other one the last
  // successful solution. A success swaps their roles (cur_ ^= 1) instead of copying
  // (N + 1) * (3 + 8 nc) values.
  StageArray<Iterate, N> iterates_[2];
  int cur_ = 0;
  StageArray<Work, N> work_;
  ResidualVectors rvec_;  // per-pass elementwise maxima (ResidualSums)
  Info info_;
  Index n_, nx_, nu_, ng_;
  Index m_ = 0;
  Scalar scale_stat_ = 1, scale_eq_ = 1, scale_ineq_ = 1;
  // The infeasibility test runs after steps shorter than this (file comment).
  static constexpr Scalar kFarkasStep = Scalar(0.5);
  Scalar wdv_ = 0;         // max W |dv| over the rows of the last corrector (recover)
  Scalar carry_ = 1;       // factor pending on the vectors rx, ru, rb (update_and_estimate)
  Scalar carried_st_ = 0, carried_eq_ = 0;  // max |rx, ru| and max |rb| as carried
  Scalar step_error_ = 0;  // rounding bound of the residuals carried since the last evaluation
  Scalar stat_floor_ = 0;  // 8 eps T of the last evaluated residuals (file comment)
  bool estimated_ = false; // rx, ru, rb (and their norms in info_) carried along the step
  Scalar aff_c1_ = 0, aff_c2_ = 0;  // affine-mu sums of the last predictor (newton_direction)
  bool plain_factor_ = false;       // the backend holds a factorisation without barrier terms
  bool plain_x0_fixed_ = true;      // ... made with this x0 mode
  Scalar plain_reg_ = 0;            // ... and this reg_primal
  bool has_solution_ = false;
  // iterates_[b] holds the placeholder rows of a problem without inequalities (lam, s,
  // ls = 0, t = 1) at every stage: start_plain() need not write them again. Cleared by the
  // writers of rows, initialise() and shift().
  bool placeholder_rows_[2] = {false, false};
  /// \endcond
};

}  // namespace rtoc
