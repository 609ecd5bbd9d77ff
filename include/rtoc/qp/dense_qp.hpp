#pragma once
/// \file
/// \brief `rtoc::DenseQp`: small dense strictly convex QP, Goldfarb–Idnani dual active set.
///
/// Problem (H symmetric positive definite):
/// ```
///   minimise   0.5 z' H z + g' z
///   subject to lb <= C z <= ub        (nc general rows, either side may be +-inf)
///              zlb <= z <= zub         (box; +-inf disables a side)
/// ```
/// A row with `lb_i == ub_i` (or `zlb_j == zub_j`) is an equality constraint.
///
/// Method: the dual active-set method of D. Goldfarb and A. Idnani, "A numerically
/// stable dual method for solving strictly convex quadratic programs",
/// Math. Programming 27 (1983) 1–33, with the factorisation updates of their
/// Section 4 (the scheme also used by quadprog). Every two-sided row is split into
/// the two one-sided constraints `n' z >= b` with `(n, b) = (c, lb)` or `(-c, -ub)`;
/// at most one side of a row is active at a time.
///
/// Math-to-code map (q = number of active constraints, N = their normals):
/// ```
///   H = L L'                    chol_ (once per Hessian, set_hessian)
///   J0 = L^{-T}                 j0_   so that H^{-1} = J0 J0'
///   J' N = [R; 0],  J = J0 Q    j_, r_ (Givens updates, add_active / drop_active)
///   d = J' n_p                  d_
///   z = J2 d2  (primal step)    z_    J2 = last n-q columns of J
///   r = R^{-1} d1 (dual step)   rdir_
///   t1 = min_{j ineq, r_j>0} u_j / r_j     partial step (drops a constraint)
///   t2 = -s_p / (z' n_p),  z' n_p = |d2|^2 full step (adds constraint p)
///   z = 0 and no r_j > 0   ->   Status::Infeasible (GI 1983, Step 2(a))
///   at the optimum, once when gated: x -= J2 J2' (H x + g), u = R^{-1} J1' (H x + g)
///                                                  refine_stationarity
/// ```
/// Linear dependence: a constraint whose normal lies (to `dependency_tolerance`,
/// relative) in the span of the active normals has `|d2| <= tol |d|`; it is never
/// added to the factorisation, only dual (partial) steps are taken for it, exactly
/// as in GI's Step 2(b). Duplicated or parallel rows therefore do not break the
/// factorisation, and contradictory ones are reported as Infeasible. The test is in the
/// metric of H^{-1} (|d|^2 = n'H^{-1}n); before GI's infeasibility proof is accepted the
/// dependence is confirmed in R^n (residual H z, see dependent_in_rn), and when it is not
/// (H nearly singular) the solve ends in NumericalFailure.
///
/// Row scaling: the solver works with each general row divided by a power of two,
/// `s_i = 2^e`, `e = ilogb(max_j |c_ij|)` (at least `-max_exponent / 2`), and its bounds
/// divided by the same `s_i`. The division is exact, so for rows without overflow or
/// underflow every iterate is the one of the unscaled rows; it keeps `|c_i|_2`, `c_i'z`
/// and `|J' c_i|^2` finite for rows with entries up to the largest double, whose
/// overflow would otherwise hide a violated row from the constraint selection or
/// misreport its linear dependence. Multipliers are reported for the unscaled rows.
///
/// Warm start (default on, `DenseQpSettings::warm_start`): the active set of the
/// last successful solve is factorised directly (no steps), the equality-constrained
/// minimiser `x = x0 + J1 R u`, `u = (R'R)^{-1}(b - N' x0)`, `x0 = -H^{-1} g`, is
/// formed, and if all its inequality multipliers are >= 0 it is a valid GI start
/// (the optimum over the warm constraints taken as inequalities); otherwise, or when
/// `|x0|_inf > ptol / (64 eps) |x|_inf` (the multipliers' rounding, eps |n| |x0|, could
/// then flip their signs), the solver starts cold. Either way the result is the exact GI optimum; a warm start
/// only saves iterations.
///
/// Memory: everything is allocated in the constructor; `set_hessian()` and
/// `solve()` never allocate (also for `Dynamic` sizes). Not thread-safe.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/linalg.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief Settings of `DenseQp` (plain aggregate; defaults suit double and float).
template <typename Scalar>
struct DenseQpSettings {
  /// Cap on active-set changes (adds + drops) per solve, >= 1. GI needs at most
  /// a few per active constraint; the cap bounds the worst-case work.
  int max_iterations = 500;
  /// Relative feasibility tolerance, in [16 eps, 1): constraint `n'z >= b` counts as
  /// violated when `n'z - b < -tol * max(1, |b|, |n|_2 |z|_inf)`. Below 16 eps the test
  /// would see the rounding of `n'z` itself (a consistent redundant equality would read
  /// as violated and the problem as Infeasible), so such values are InvalidInput.
  Scalar primal_tolerance = Scalar(1e3) * std::numeric_limits<Scalar>::epsilon();
  /// Relative linear-dependence tolerance (> 0, < 1): a normal with
  /// `|J2' n| <= tol |J' n|` is treated as dependent on the active normals.
  Scalar dependency_tolerance = Scalar(1e4) * std::numeric_limits<Scalar>::epsilon();
  /// Reuse the active set of the last successful solve (see file comment).
  bool warm_start = true;

  /// \brief Success, or InvalidInput when a field is out of its range.
  Status validate() const noexcept {
    if (max_iterations < 1) return Status::InvalidInput;
    if (!(primal_tolerance >= Scalar(16) * std::numeric_limits<Scalar>::epsilon() && primal_tolerance < Scalar(1)))
      return Status::InvalidInput;
    if (!(dependency_tolerance > Scalar(0) && dependency_tolerance < Scalar(1)))
      return Status::InvalidInput;
    return Status::Success;
  }
};

/// \brief Result summary of `DenseQp::solve` (KKT residuals in infinity norms).
template <typename Scalar>
struct DenseQpInfo {
  Status status = Status::InvalidInput;  ///< outcome of the last solve
  int iterations = 0;                    ///< active-set changes (adds + drops), warm part excluded
  Index active_constraints = 0;          ///< size of the optimal active set (equalities included)
  bool warm_started = false;             ///< true when the warm active set was accepted
  Scalar objective = Scalar(0);          ///< 0.5 z'Hz + g'z at the solution
  Scalar stationarity = Scalar(0);       ///< |H z + g + C' y + w|_inf
  Scalar primal_residual = Scalar(0);    ///< max constraint violation (0 when feasible)
  Scalar dual_residual = Scalar(0);      ///< max sign violation of the multipliers
  Scalar complementarity = Scalar(0);    ///< max |multiplier * slack of its side|
};

/// \brief Fixed-size dense strictly convex QP solver (Goldfarb–Idnani, see file comment).
///
/// Multiplier convention (as OSQP): `H z + g + C' y + w = 0`, with `y_i < 0` when
/// the lower side of row i is active, `y_i > 0` for the upper side, 0 when inactive
/// (an equality row may carry either sign); `w` likewise for the box.
///
/// \tparam Scalar float or double
/// \tparam NV     number of variables, fixed (>= 1) or Dynamic
/// \tparam NC     number of general constraint rows, fixed (>= 0) or Dynamic
template <typename Scalar, int NV, int NC>
class DenseQp {
  static_assert(NV == Dynamic || NV >= 1, "DenseQp: NV must be >= 1 or Dynamic");
  static_assert(NC == Dynamic || NC >= 0, "DenseQp: NC must be >= 0 or Dynamic");

 public:
  using Settings = DenseQpSettings<Scalar>;  ///< solver settings
  using Info = DenseQpInfo<Scalar>;          ///< result summary of a solve
  using Hessian = SqMat<Scalar, NV>;         ///< nv x nv
  using VarVec = Vec<Scalar, NV>;            ///< nv
  using ConVec = Vec<Scalar, NC>;            ///< nc
  using ConMat = Mat<Scalar, NC, NV>;        ///< nc x nv
  using IndexVec = Eigen::Matrix<int, NV, 1>;  ///< nv integers (active-set workspace)
  using FlagVec = Eigen::Matrix<int, size_add(NC, NV), 1>;  ///< nc + nv integers, one per row and box entry

  /// \brief Allocate all workspace.
  /// \param[in] settings solver settings (checked in every solve)
  /// \param[in] nv       number of variables (must equal NV when fixed)
  /// \param[in] nc       number of general rows (must equal NC when fixed)
  explicit DenseQp(const Settings& settings = {}, Index nv = (NV == Dynamic ? 0 : NV),
                   Index nc = (NC == Dynamic ? 0 : NC))
      : settings_(settings),
        n_(nv),
        m_(nc),
        chol_(nv),
        h_(nv, nv),
        j0_(nv, nv),
        j_(nv, nv),
        r_(nv, nv),
        x_(nv),
        x0_(nv),
        d_(nv),
        z_(nv),
        rdir_(nv),
        u_(nv),
        tmp_(nv),
        sol_(nv),
        w_(nv),
        nrm_(nv),
        y_(nc),
        cx_(nc),
        row_norm_(nc),
        row_scale_(nc),
        row_inv_scale_(nc),
        act_idx_(nv),
        act_side_(nv),
        warm_idx_(nv),
        warm_side_(nv),
        flag_(nc + nv) {
    assert((NV == Dynamic || nv == NV) && "DenseQp: nv does not match NV");
    assert((NC == Dynamic || nc == NC) && "DenseQp: nc does not match NC");
    assert(nv >= 1 && nc >= 0 && "DenseQp: bad sizes");
    h_.setZero();
    j0_.setZero();
    j_.setZero();
    r_.setZero();
    x_.setZero();
    x0_.setZero();
    d_.setZero();
    z_.setZero();
    rdir_.setZero();
    u_.setZero();
    tmp_.setZero();
    sol_.setZero();
    w_.setZero();
    y_.setZero();
    cx_.setZero();
    row_norm_.setZero();
    row_scale_.setOnes();
    row_inv_scale_.setOnes();
    nrm_.setZero();
    act_idx_.setZero();
    act_side_.setZero();
    warm_idx_.setZero();
    warm_side_.setZero();
    flag_.setZero();
  }

  /// \brief Factorise the Hessian `H = L L'` and form `J0 = L^{-T}` (O(nv^3)).
  ///
  /// Call once when H is constant over many solves (the CBF filter), then use the
  /// `solve` overload without H.
  /// \param[in] h symmetric positive-definite Hessian (nv x nv)
  /// \return Success; InvalidInput (NaN/Inf, asymmetric); NotPositiveDefinite
  Status set_hessian(const Hessian& h) {
    hessian_status_ = Status::InvalidInput;
    if (!all_finite(h) || !is_symmetric(h)) return hessian_status_;
    const Status s = chol_.compute(h);
    if (s != Status::Success) return hessian_status_ = s;
    h_ = h;
    // J0 = L^{-T}: solve L' J0 = I column by column (upper-triangular back substitution).
    j0_.setIdentity();
    const auto l = chol_.matrix_l();
    l.transpose().solveInPlace(j0_);
    warm_q_ = 0;  // a new Hessian invalidates nothing in theory, but keep it simple
    return hessian_status_ = Status::Success;
  }

  /// \brief Set the Hessian and solve (see the other overload).
  /// \return as `set_hessian` when H is rejected, else as `solve(g, ...)`
  const Info& solve(const Hessian& h, const VarVec& g, const ConMat& c, const ConVec& lb,
                    const ConVec& ub, const VarVec& zlb, const VarVec& zub) {
    const Status hs = set_hessian(h);
    if (hs != Status::Success) return fail(hs, 0);
    return solve(g, c, lb, ub, zlb, zub);
  }

  /// \brief Solve with the Hessian of the last successful `set_hessian`.
  /// \param[in] g   linear cost (nv)
  /// \param[in] c   constraint matrix (nc x nv)
  /// \param[in] lb  row lower bounds (nc), -inf allowed
  /// \param[in] ub  row upper bounds (nc), +inf allowed, lb <= ub
  /// \param[in] zlb variable lower bounds (nv), -inf allowed
  /// \param[in] zub variable upper bounds (nv), +inf allowed, zlb <= zub
  /// \return info with status Success; Infeasible (constraints inconsistent, GI
  ///         Step 2(a), or a binding bound beyond DBL_MAX times its row's scale);
  ///         MaxIterations; InvalidInput (NaN/Inf data, lb > ub,
  ///         lb = +inf or ub = -inf, bad settings, no Hessian set);
  ///         NotPositiveDefinite (last set_hessian failed); NumericalFailure (an
  ///         iterate, step or multiplier overflows, the active constraints cannot be
  ///         met to the primal tolerance, or H is too ill-conditioned for the
  ///         dependency tolerance to tell a constraint from the active ones). On any status but
  ///         Success the previous solution and multipliers are kept.
  const Info& solve(const VarVec& g, const ConMat& c, const ConVec& lb, const ConVec& ub,
                    const VarVec& zlb, const VarVec& zub) {
    assert(g.size() == n_ && c.rows() == m_ && c.cols() == n_ && lb.size() == m_ &&
           ub.size() == m_ && zlb.size() == n_ && zub.size() == n_ && "DenseQp::solve: size mismatch");
    if (settings_.validate() != Status::Success) return fail(Status::InvalidInput, 0);
    if (hessian_status_ != Status::Success) return fail(hessian_status_, 0);
    if (!all_finite(g) || !all_finite(c) || !bounds_valid(lb, ub) || !bounds_valid(zlb, zub))
      return fail(Status::InvalidInput, 0);

    constexpr Scalar inf = std::numeric_limits<Scalar>::infinity();
    scaled_rows_ = false;
    for (Index i = 0; i < m_; ++i) {
      // Power-of-two row scale (file comment), exact. Rows whose squared norm is within
      // [2^(min_exponent/2), 2^(max_exponent/2)] keep s_i = 1 (nothing in the tests
      // below can overflow for them), so typical problems take the unscaled code paths.
      const Scalar sn = c.row(i).squaredNorm();
      if (sn >= kSafeLow && sn <= kSafeHigh) {
        row_scale_(i) = row_inv_scale_(i) = Scalar(1);
        row_norm_(i) = std::sqrt(sn);
      } else {
        Scalar big(0);
        for (Index j = 0; j < n_; ++j) big = std::max(big, Scalar(std::abs(c(i, j))));
        const int e = big > Scalar(0)
                          ? std::max(-std::numeric_limits<Scalar>::max_exponent / 2, int(std::ilogb(big)))
                          : 0;
        row_scale_(i) = std::ldexp(Scalar(1), e);
        row_inv_scale_(i) = std::ldexp(Scalar(1), -e);  // exact: b * (1/s) == b / s
        // Norm of the scaled row, computed relative to its largest entry: a row of
        // subnormals keeps e = -max_exponent/2 and scaled entries down to ~1e-166, whose
        // squares underflow to 0 -- such a row was taken for the zero row and its bounds
        // were never enforced (fuzz_dense_qp finding of 2026-12-17: 4.9e-320 z with z_3
        // fixed at DBL_MAX, Success at 8.8e-12 beyond the bound 9.8e-320).
        const Scalar bs = big * row_inv_scale_(i);
        Scalar ss(0);
        if (bs > Scalar(0))
          for (Index j = 0; j < n_; ++j) {
            const Scalar t = c(i, j) * row_inv_scale_(i) / bs;
            ss += t * t;
          }
        row_norm_(i) = bs * std::sqrt(ss);
        scaled_rows_ = scaled_rows_ || e != 0;
      }
      // A zero row is the constant 0: feasible iff lb <= 0 <= ub.
      if (!(row_norm_(i) > Scalar(0)) && (lb(i) > Scalar(0) || ub(i) < Scalar(0)))
        return fail(Status::Infeasible, 0);
      // A binding side whose scaled bound overflows (|b| > DBL_MAX s_i; the row's entries
      // are below 2 s_i) is met only by |z| > DBL_MAX / (2 nv): no representable point.
      if (lb(i) * row_inv_scale_(i) == inf || ub(i) * row_inv_scale_(i) == -inf)
        return fail(Status::Infeasible, 0);
    }

    // Unconstrained minimiser x0 = -J0 J0' g.
    tmp_.noalias() = j0_.transpose() * g;
    x0_.noalias() = -j0_ * tmp_;

    bool warm = false;
    Status st = Status::Success;
    if (settings_.warm_start && warm_q_ > 0) {
      st = start(c, lb, ub, zlb, zub, true);
      warm = (st == Status::Success);
    }
    if (!warm) {
      st = start(c, lb, ub, zlb, zub, false);
      if (st != Status::Success) return fail(st, 0);
    }

    int iter = 0, refinements = 0;
    bool stationarity_refined = false, dropped_step = false;
    const Scalar ptol = settings_.primal_tolerance;
    const Scalar dtol2 = settings_.dependency_tolerance * settings_.dependency_tolerance;
    // Refinement onto the active constraints (refine_active) matters only when the
    // rounding of the path from x0 to x, ~ 64 eps |n| reach with reach = the largest of
    // |x0| and the steps |t z| taken, can reach the primal tolerance, which is at least
    // ptol |n| |x|: when reach > ptol / (64 eps) |x|. Otherwise (the common case: x0 and the
    // steps of the size of x) the iterate meets its active constraints to rounding already.
    Scalar reach = n_ ? std::max(x0_.cwiseAbs().maxCoeff(), x_.cwiseAbs().maxCoeff()) : Scalar(0);
    const Scalar refine_ratio = ptol / (Scalar(64) * std::numeric_limits<Scalar>::epsilon());
    for (;;) {
      const bool refine = q_ > 0 && !(reach <= refine_ratio * x_.cwiseAbs().maxCoeff());
      if (refine) refine_active(c, lb, ub, zlb, zub);
      // ---- Step 1: choose the most violated constraint (scaled by |n|). ----
      // Rows in their scaled form (file comment): value, bounds and the "1" of the
      // tolerance divided by s_i, which is the unscaled test divided by s_i exactly.
      if (scaled_rows_) {
        for (Index i = 0; i < m_; ++i) cx_(i) = normal_dot(c, i, x_);
      } else {
        row_values(c, x_);
      }
      const Scalar xinf = x_.size() ? x_.cwiseAbs().maxCoeff() : Scalar(0);
      Index p = -1;
      int side_p = 0;
      Scalar worst(0);
      for (Index i = 0; i < m_; ++i) {
        if (flag_(i) != 0 || !(row_norm_(i) > Scalar(0)) || !(lb(i) > -inf || ub(i) < inf)) continue;
        // c_i'x / s_i overflows (inf - inf) only for |x| near DBL_MAX: nothing can be decided.
        if (std::isnan(cx_(i))) return fail(Status::NumericalFailure, iter);
        // ptol max(1/s, |n| |x|) with ptol applied first: |n| |x| alone may overflow.
        const Scalar inv = row_inv_scale_(i);
        // Capped at the largest double: ptol |n| |x| may overflow for an unscaled row with
        // |n| > 1 / ptol and |x| near DBL_MAX, and an infinite tolerance would accept a
        // value c'x that overflowed to inf.
        const Scalar tol = std::min(std::max(ptol * inv, ptol * row_norm_(i) * xinf), kMaxFinite);
        if (lb(i) > -inf) {
          const Scalar lbs = lb(i) * inv;
          const Scalar s = cx_(i) - lbs;
          if (s < -std::max(tol, ptol * std::abs(lbs)) && -s / row_norm_(i) > worst) {
            worst = -s / row_norm_(i);
            p = i;
            side_p = 1;
          }
        }
        if (ub(i) < inf) {
          const Scalar ubs = ub(i) * inv;
          const Scalar s = ubs - cx_(i);
          if (s < -std::max(tol, ptol * std::abs(ubs)) && -s / row_norm_(i) > worst) {
            worst = -s / row_norm_(i);
            p = i;
            side_p = -1;
          }
        }
      }
      const Scalar bscale = std::max(Scalar(1), xinf);
      for (Index j = 0; j < n_; ++j) {
        if (flag_(m_ + j) != 0) continue;
        if (zlb(j) > -inf) {
          const Scalar s = x_(j) - zlb(j);
          if (s < -ptol * std::max(bscale, std::abs(zlb(j))) && -s > worst) {
            worst = -s;
            p = m_ + j;
            side_p = 1;
          }
        }
        if (zub(j) < inf) {
          const Scalar s = zub(j) - x_(j);
          if (s < -ptol * std::max(bscale, std::abs(zub(j))) && -s > worst) {
            worst = -s;
            p = m_ + j;
            side_p = -1;
          }
        }
      }
      if (p < 0) {
        // Primal and dual feasible: optimal, once the active constraints hold to the same
        // tolerance (they are not part of the selection above). Each pass through the loop
        // refines x onto them; when a few passes do not suffice (|H^{-1} g| beyond ~1e60
        // |x|), the iterate is too inaccurate to report.
        // One null-space Newton step first (refine_stationarity), then Step 1 again: it
        // moves x along the active constraints only, by the rounding of the path. Only
        // when that can matter: a long path (the refinement gate above) or a primal step
        // dropped for a row taken as dependent (else +8..17 % on the benchmark solves).
        if (!stationarity_refined && (dropped_step || !(reach <= refine_ratio * xinf))) {
          stationarity_refined = true;
          if (refine_stationarity(g)) continue;
        }
        if (active_within_tolerance(c, lb, ub, zlb, zub)) break;
        if (++refinements > kMaxRefinements) return fail(Status::NumericalFailure, iter);
        refine_active(c, lb, ub, zlb, zub);  // then select again from the refined point
        continue;
      }

      // ---- Step 2: move towards satisfying constraint p. ----
      Scalar u_plus(0);
      const Scalar bp = bound_of(p, side_p, lb, ub, zlb, zub);
      for (;;) {
        if (iter >= settings_.max_iterations) return fail(Status::MaxIterations, iter);
        ++iter;
        compute_d(c, p, side_p);
        const Index q = q_;
        const bool dependent = is_dependent(dtol2);
        dropped_step = dropped_step || dependent;
        if (!dependent) z_.noalias() = j_.rightCols(n_ - q) * d_.tail(n_ - q);
        if (q > 0) {
          rdir_.head(q) = d_.head(q);
          r_.topLeftCorner(q, q).template triangularView<Eigen::Upper>().solveInPlace(rdir_.head(q));
        }
        // Partial (dual) step length t1 and the constraint it would drop.
        Scalar t1 = inf;
        Index l = -1;
        for (Index k = 0; k < q; ++k) {
          if (act_side_(k) == 0) continue;  // equalities have free multipliers
          if (rdir_(k) > Scalar(0)) {
            const Scalar ratio = u_(k) / rdir_(k);
            // A multiplier near DBL_MAX over a small r_j overflows: not a usable step, and
            // an infinite t1 would read as GI's infeasibility proof below.
            if (!(ratio < inf)) return fail(Status::NumericalFailure, iter);
            if (ratio < t1) {
              t1 = ratio;
              l = k;
            }
          }
        }
        // Full (primal) step length t2.
        Scalar t2 = inf;
        if (!dependent) {
          const Scalar sp = side_p * normal_dot(c, p, x_) - bp;
          t2 = full_step_length(-sp);
          if (!(t2 >= Scalar(0))) t2 = Scalar(0);  // already satisfied after partial steps
          // An infinite full step is an overflow (the multiplier it adds exceeds the largest
          // double, e.g. H ~ DBL_MAX), not GI's infeasibility proof, which needs dependence.
          if (t2 == inf) return fail(Status::NumericalFailure, iter);
        }
        if (t1 == inf && t2 == inf) {
          // GI's proof needs n_p in the span of the active normals; is_dependent measures
          // that in the metric of H^{-1}, in which distinct normals look parallel when H is
          // nearly singular. Infeasible only when the dependence holds in R^n as well
          // (dependent_in_rn); otherwise H is too ill-conditioned for the dependency
          // tolerance to tell the constraints apart, and nothing can be concluded.
          return fail(dependent_in_rn(c, p) ? Status::Infeasible : Status::NumericalFailure, iter);
        }
        if (t2 == inf) {  // dual step only
          if (q > 0) u_.head(q).noalias() -= t1 * rdir_.head(q);
          u_plus += t1;
          drop_active(l);
          continue;
        }
        const Scalar t = std::min(t1, t2);
        x_.noalias() += t * z_;
        reach = std::max(reach, t * z_.cwiseAbs().maxCoeff());
        if (q > 0) u_.head(q).noalias() -= t * rdir_.head(q);
        u_plus += t;
        if (t2 <= t1) {
          add_active(p, side_p, u_plus);
          break;
        }
        drop_active(l);
      }
      if (!all_finite(x_)) return fail(Status::NumericalFailure, iter);
    }

    // ---- Optimal: store solution, multipliers and KKT residuals. ----
    // Finite data can still give a non-finite result when it overflows: x = -H^{-1} g for
    // a tiny H, or the multipliers of an active set started without a step (H ~ DBL_MAX).
    if (!all_finite(x_)) return fail(Status::NumericalFailure, iter);
    for (Index k = 0; k < q_; ++k) {
      const Index i = act_idx_(k);
      if (!std::isfinite(i < m_ ? u_(k) * row_inv_scale_(i) : u_(k))) return fail(Status::NumericalFailure, iter);
    }
    sol_ = x_;
    y_.setZero();
    w_.setZero();
    for (Index k = 0; k < q_; ++k) {
      const Index i = act_idx_(k);
      const Scalar sgn = act_side_(k) == -1 ? Scalar(-1) : Scalar(1);
      if (i < m_)
        y_(i) = -sgn * u_(k) * row_inv_scale_(i);  // u_ belongs to the scaled row
      else
        w_(i - m_) = -sgn * u_(k);
    }
    warm_q_ = q_;
    warm_idx_.head(q_) = act_idx_.head(q_);
    warm_side_.head(q_) = act_side_.head(q_);
    kkt(g, c, lb, ub, zlb, zub);
    info_.status = Status::Success;
    info_.iterations = iter;
    info_.active_constraints = q_;
    info_.warm_started = warm;
    return info_;
  }

  /// \brief Solution z of the last successful solve (nv).
  const VarVec& solution() const noexcept { return sol_; }
  /// \brief Row multipliers y (nc) of the last successful solve (sign convention above).
  const ConVec& multipliers() const noexcept { return y_; }
  /// \brief Box multipliers w (nv) of the last successful solve.
  const VarVec& box_multipliers() const noexcept { return w_; }
  /// \brief Info of the last solve.
  const Info& info() const noexcept { return info_; }
  /// \brief Forget the warm active set (next solve starts cold).
  void clear_warm_start() noexcept { warm_q_ = 0; }
  /// \brief Size of the stored warm active set.
  Index warm_start_size() const noexcept { return warm_q_; }
  /// \brief Settings (changes are checked by the next solve).
  Settings& settings() noexcept { return settings_; }
  /// \brief Settings (read-only).
  const Settings& settings() const noexcept { return settings_; }
  Index num_variables() const noexcept { return n_; }    ///< nv
  Index num_constraints() const noexcept { return m_; }  ///< nc (general rows)

 private:
  template <typename V>
  static bool bounds_valid(const V& lo, const V& hi) noexcept {
    constexpr Scalar inf = std::numeric_limits<Scalar>::infinity();
    for (Index i = 0; i < lo.size(); ++i) {
      if (!(lo(i) <= hi(i))) return false;  // also NaN
      if (lo(i) == inf || hi(i) == -inf) return false;
    }
    return true;
  }

  const Info& fail(Status s, int iter) {
    info_.status = s;
    info_.iterations = iter;
    info_.warm_started = false;
    return info_;
  }

  /// Bound b of the one-sided constraint n'z >= b (side +1: lower, -1: upper, 0: equality);
  /// for a general row, of the scaled row (divided by row_scale_).
  Scalar bound_of(Index p, int side, const ConVec& lb, const ConVec& ub, const VarVec& zlb,
                  const VarVec& zub) const {
    if (p < m_) return (side == -1 ? -ub(p) : lb(p)) * row_inv_scale_(p);
    return side == -1 ? -zub(p - m_) : zlb(p - m_);
  }

  /// c_p' x / s_p (unsigned scaled row p; box rows are unit vectors).
  template <typename V>
  Scalar normal_dot(const ConMat& c, Index p, const V& x) const {
    if constexpr (NC != 0) {
      if (p < m_) {
        return row_dot(c.row(p), row_inv_scale_(p), x);
      }
    }
    return Scalar(x(p - m_));
  }

  /// (inv n)'x for a row n of C and a power of two inv, overflow-safe: terms or partial
  /// sums can overflow where the value does not (1.77 DBL_MAX + 4 (-0.44 DBL_MAX) + ...
  /// = 9e291 summed to +inf, which read as a met lower bound: Success 1e300 below it, a
  /// fuzz_dense_qp finding). The plain sum when it is finite; otherwise the terms summed at
  /// the power-of-two scale 2^-e that keeps their sum below 2^(max_exp - 2), then scaled
  /// back (+-inf only when the value itself is beyond the largest double).
  template <typename Row, typename V>
  static Scalar row_dot(const Row& n, Scalar inv, const V& x) {
    const Scalar v = inv == Scalar(1) ? Scalar(n.dot(x)) : Scalar((n * inv).dot(x));
    if (std::isfinite(v) || !all_finite(x) || x.size() == 0) return v;
    const Scalar a = n.cwiseAbs().maxCoeff() * inv, b = x.cwiseAbs().maxCoeff();
    if (!(a > Scalar(0) && b > Scalar(0)) || !std::isfinite(a)) return v;
    const int e = std::max(0, int(std::ilogb(a)) + int(std::ilogb(b)) + 5 + int(std::ilogb(Scalar(x.size()))) -
                                  std::numeric_limits<Scalar>::max_exponent);
    Scalar sum(0);
    for (Index j = 0; j < x.size(); ++j) sum += std::ldexp(Scalar(n(j)) * inv, -e) * x(j);
    return std::ldexp(sum, e);
  }

  /// cx_ = C x with the entries that overflowed recomputed by row_dot.
  void row_values(const ConMat& c, const VarVec& x) {
    if constexpr (NC != 0) {
      cx_.noalias() = c * x;
      for (Index i = 0; i < m_; ++i)
        if (!std::isfinite(cx_(i))) cx_(i) = row_dot(c.row(i), Scalar(1), x);
    }
  }

  /// d = J' n_p with n_p = sign * scaled row p.
  void compute_d(const ConMat& c, Index p, int side) {
    const Scalar sgn = side == -1 ? Scalar(-1) : Scalar(1);
    if constexpr (NC != 0) {
      if (p < m_) {
        if (row_scale_(p) == Scalar(1)) {
          d_.noalias() = sgn * (j_.transpose() * c.row(p).transpose());
        } else {
          nrm_ = c.row(p).transpose() * row_inv_scale_(p);
          d_.noalias() = sgn * (j_.transpose() * nrm_);
        }
        return;
      }
    }
    d_ = sgn * j_.row(p - m_).transpose();
  }

  /// Givens rotation with cs a + sn b = h, -sn a + cs b = 0, h = hypot(a, b). When both
  /// |a|, |b| are below DBL_MIN / eps, hypot is rounded on the subnormal grid and a / h,
  /// b / h would not be a rotation (cs^2 + sn^2 off by up to 1e-3, which scales the
  /// columns of J and costs the solution its accuracy); they are then formed from a and b
  /// multiplied by 2^-ilogb(max(|a|, |b|)) (exact).
  static void givens(Scalar a, Scalar b, Scalar& cs, Scalar& sn, Scalar& h) {
    const Scalar m = std::max(std::abs(a), std::abs(b));
    if (m >= std::numeric_limits<Scalar>::min() / std::numeric_limits<Scalar>::epsilon()) {
      h = std::hypot(a, b);
      cs = a / h;
      sn = b / h;
      return;
    }
    const int e = int(std::ilogb(m));
    const Scalar as = std::ldexp(a, -e), bs = std::ldexp(b, -e), hs = std::hypot(as, bs);
    cs = as / hs;
    sn = bs / hs;
    h = std::ldexp(hs, e);
  }

  /// Append constraint p (d_ = J' n_p must be current) to the factorisation:
  /// Givens rotations zero d(q+1..n-1) and are applied to the columns of J.
  void add_active(Index p, int side, Scalar mult) {
    const Index q = q_;
    for (Index j = n_ - 1; j > q; --j) {
      const Scalar a = d_(j - 1), b = d_(j);
      if (b == Scalar(0)) continue;
      Scalar cs, sn, h;
      givens(a, b, cs, sn, h);
      d_(j - 1) = h;
      d_(j) = Scalar(0);
      for (Index k = 0; k < n_; ++k) {
        const Scalar t1 = j_(k, j - 1), t2 = j_(k, j);
        j_(k, j - 1) = cs * t1 + sn * t2;
        j_(k, j) = -sn * t1 + cs * t2;
      }
    }
    r_.col(q).head(q + 1) = d_.head(q + 1);
    act_idx_(q) = int(p);
    act_side_(q) = side;
    u_(q) = mult;
    flag_(p) = side == 0 ? 2 : side;
    ++q_;
  }

  /// Remove active entry l: shift R's columns left, restore triangularity with
  /// Givens rotations on rows (l..q-2), applied to the matching columns of J.
  void drop_active(Index l) {
    assert(l >= 0 && l < q_);
    flag_(act_idx_(l)) = 0;
    const Index q = q_;
    for (Index k = l; k < q - 1; ++k) {
      r_.col(k).head(k + 2) = r_.col(k + 1).head(k + 2);
      act_idx_(k) = act_idx_(k + 1);
      act_side_(k) = act_side_(k + 1);
      u_(k) = u_(k + 1);
    }
    for (Index k = l; k < q - 1; ++k) {
      const Scalar a = r_(k, k), b = r_(k + 1, k);
      if (b == Scalar(0)) continue;
      Scalar cs, sn, h;
      givens(a, b, cs, sn, h);
      r_(k, k) = h;
      r_(k + 1, k) = Scalar(0);
      for (Index col = k + 1; col < q - 1; ++col) {
        const Scalar t1 = r_(k, col), t2 = r_(k + 1, col);
        r_(k, col) = cs * t1 + sn * t2;
        r_(k + 1, col) = -sn * t1 + cs * t2;
      }
      for (Index row = 0; row < n_; ++row) {
        const Scalar t1 = j_(row, k), t2 = j_(row, k + 1);
        j_(row, k) = cs * t1 + sn * t2;
        j_(row, k + 1) = -sn * t1 + cs * t2;
      }
    }
    r_.col(q - 1).head(q).setZero();
    --q_;
  }

  /// Pull x back onto the active constraints: x += J1 R^{-T} r with r_k = b_k - n_k'x
  /// (J1'N = R, so every active n_k'x = b_k again, up to rounding at the scale of x). The
  /// steps from the unconstrained minimiser -H^{-1} g meet the active constraints only to
  /// eps |H^{-1} g|, which can be far above eps |x| (H = 1e-3, g = -10: |H^{-1} g| = 1e4
  /// for |x| = 3), enough to make a consistent dependent row look violated (a false
  /// Infeasible) or to leave an active bound outside the primal tolerance.
  void refine_active(const ConMat& c, const ConVec& lb, const ConVec& ub, const VarVec& zlb,
                     const VarVec& zub) {
    const Index q = q_;
    if (q == 0) return;
    for (Index k = 0; k < q; ++k) {
      const Index p = act_idx_(k);
      const int side = act_side_(k);
      const Scalar sgn = side == -1 ? Scalar(-1) : Scalar(1);
      tmp_(k) = bound_of(p, side, lb, ub, zlb, zub) - sgn * normal_dot(c, p, x_);
    }
    r_.topLeftCorner(q, q).template triangularView<Eigen::Upper>().transpose().solveInPlace(tmp_.head(q));
    x_.noalias() += j_.leftCols(q) * tmp_.head(q);
  }

  /// Null-space Newton step on the active set, x -= J2 J2' (H x + g), then the multipliers
  /// of that point, u = R^{-1} J1' (H x + g). J2 = the last n - q columns of J (J'H J = I,
  /// J1'N = R, so J2'N = 0 and J2 J2' = Z (Z'H Z)^{-1} Z' for a basis Z of the null space
  /// of the active normals N'); GI's stationarity is H x + g = N u.
  ///
  /// The step lands on the minimiser of the active set, with an error of
  /// eps |J2|^2 |H x + g| instead of the rounding of the whole path of partial steps from
  /// x0 = -H^{-1} g, which the dual steps do not correct; and a row taken as dependent
  /// (|J2'n| <= tol |J'n|) had its primal step z = J2 J2'n dropped and its dual step taken
  /// as if n were in the span of N, an error of t |H z| in stationarity for a step length t
  /// (|H z| is the residual of n in that span, up to tol times the row scale).
  /// fuzz_dense_qp, tol = 5.2e-7: H = diag(1e-3 x 5, 7.6), |x0| = 1e4, x 8e-5 off along the
  /// active set, stationarity 6e-4 -> 3e-12; tol = 1.5e-7, six active constraints of six
  /// variables, three nearly dependent rows with multipliers ~2e5: the dual steps' ones a
  /// factor of two off, stationarity 0.39 -> 4e-9. The new multipliers are
  /// taken only when every inequality's stays >= 0 (else the dual steps' ones stand).
  /// Returns true when x changed (x unchanged when q = n or the step is not finite).
  bool refine_stationarity(const VarVec& g) {
    const Index q = q_, f = n_ - q;
    bool moved = false;
    if (f > 0) {
      nrm_.noalias() = h_ * x_;
      nrm_ += g;
      tmp_.head(f).noalias() = j_.rightCols(f).transpose() * nrm_;
      z_.noalias() = j_.rightCols(f) * tmp_.head(f);
      if (all_finite(z_)) {
        x_ -= z_;
        moved = true;
      }
    }
    if (q == 0) return moved;
    nrm_.noalias() = h_ * x_;
    nrm_ += g;
    rdir_.head(q).noalias() = j_.leftCols(q).transpose() * nrm_;
    r_.topLeftCorner(q, q).template triangularView<Eigen::Upper>().solveInPlace(rdir_.head(q));
    bool ok = all_finite(rdir_.head(q));
    for (Index k = 0; k < q && ok; ++k) ok = act_side_(k) == 0 || rdir_(k) >= Scalar(0);
    if (ok) u_.head(q) = rdir_.head(q);
    return moved;
  }

  /// True when every active constraint holds with equality, |n_k'x - b_k| within the
  /// primal tolerance of the Step-1 selection (NaN: false).
  bool active_within_tolerance(const ConMat& c, const ConVec& lb, const ConVec& ub, const VarVec& zlb,
                               const VarVec& zub) const {
    const Scalar ptol = settings_.primal_tolerance;
    const Scalar xinf = x_.size() ? x_.cwiseAbs().maxCoeff() : Scalar(0);
    for (Index k = 0; k < q_; ++k) {
      const Index p = act_idx_(k);
      const int side = act_side_(k);
      const Scalar sgn = side == -1 ? Scalar(-1) : Scalar(1);
      const Scalar b = bound_of(p, side, lb, ub, zlb, zub);
      const Scalar r = b - sgn * normal_dot(c, p, x_);  // > 0: violated
      const Scalar tol = std::min(
          p < m_ ? std::max({ptol * row_inv_scale_(p), ptol * row_norm_(p) * xinf, ptol * std::abs(b)})
                 : ptol * std::max({Scalar(1), xinf, Scalar(std::abs(b))}),
          kMaxFinite);  // capped as in Step 1
      if (!(std::abs(r) <= tol)) return false;  // active: tight (else the row's other side is unchecked)
    }
    return true;
  }

  /// Dependence test of d_ = J' n on the active normals, |d2|^2 <= tol^2 |d|^2, on d_
  /// scaled by a power of two (exact), so that |d|^2 neither overflows (|d| > 1e154: huge
  /// J = L^{-T} from a Hessian of subnormal scale) nor underflows.
  bool is_dependent(Scalar tol2) const {
    {  // common case: |d|^2 neither overflows nor underflows, no scaling needed
      const Scalar d1 = d_.head(q_).squaredNorm(), d2 = d_.tail(n_ - q_).squaredNorm();
      const Scalar t = d1 + d2;
      if (t >= kSafeLow && t <= kSafeHigh) return !(d2 > tol2 * t);
    }
    const Scalar big = n_ ? d_.cwiseAbs().maxCoeff() : Scalar(0);
    if (!(big > Scalar(0))) return true;  // zero (or NaN) direction
    if (!std::isfinite(big)) return false;  // non-finite: let the step fail visibly
    const Scalar s = std::ldexp(Scalar(1), -int(std::ilogb(big)));
    const Scalar d1 = (s * d_.head(q_)).squaredNorm(), d2 = (s * d_.tail(n_ - q_)).squaredNorm();
    return !(d2 > tol2 * (d1 + d2));
  }

  /// Confirms the dependence that is_dependent found (in the metric of H^{-1}) in R^n.
  /// With d = J'n_p = [d1; d2] and the dual direction r = R^{-1} d1, n_p - N r =
  /// J^{-T} [0; d2] = H z for the primal direction z = J2 d2, so the residual of n_p in the
  /// span of the active normals is H z, without forming N r. Dependent when
  /// |H z|_inf <= tol (|n_p|_inf + sum_k |r_k| |n_k|_inf), tol = dependency_tolerance.
  /// A nearly singular H makes |d2| <= tol |d| hold for normals that are far apart in R^n
  /// (fuzz_dense_qp finding: eigenvalues of H from 1e-24 to 4e-7, tol = 4e-7, a box-only
  /// problem reported Infeasible; taking the step instead ended in a wrong optimum, since
  /// every later direction is as ill-determined). Uses z_ and nrm_ as scratch. A
  /// non-finite residual keeps the dependence.
  bool dependent_in_rn(const ConMat& c, Index p) {
    const Index q = q_;
    z_.noalias() = j_.rightCols(n_ - q) * d_.tail(n_ - q);
    nrm_.noalias() = h_ * z_;
    const Scalar res = n_ ? nrm_.cwiseAbs().maxCoeff() : Scalar(0);
    if (!std::isfinite(res)) return true;
    auto normal_inf = [&](Index i) -> Scalar {
      if constexpr (NC != 0) {
        if (i < m_) return c.row(i).cwiseAbs().maxCoeff() * row_inv_scale_(i);
      }
      return Scalar(1);
    };
    Scalar scale = normal_inf(p);
    for (Index k = 0; k < q; ++k) scale += std::abs(rdir_(k)) * normal_inf(act_idx_(k));
    return !(res > settings_.dependency_tolerance * scale);
  }

  /// Full step length -sp / |d2|^2 of step 2, d2 = tail of d (the direction's part in the
  /// null space of the active rows). |d2|^2 = n' H^{-1} n for the row's normal n overflows
  /// for finite data (H = 1e-226 with |n| = 1.6e62 gives 2.4e350); the length must then
  /// come out as the tiny multiplier it is, not 0, which would add the row with a zero
  /// multiplier and report a non-stationary point as optimal. Scaled by a power of two
  /// outside the safe range, as in is_dependent().
  Scalar full_step_length(Scalar minus_sp) const {
    const auto d2 = d_.tail(n_ - q_);
    const Scalar d2n2 = d2.squaredNorm();
    if (d2n2 >= kSafeLow && d2n2 <= kSafeHigh) return minus_sp / d2n2;
    const Scalar big = d2.size() ? d2.cwiseAbs().maxCoeff() : Scalar(0);
    if (!(big > Scalar(0)) || !std::isfinite(big)) return minus_sp / d2n2;
    // |d2|^2 = (s |d2|)^2 / s^2 with s = 2^-ilogb(big), so (s|d2|)^2 is in [1, n].
    const Scalar s = std::ldexp(Scalar(1), -int(std::ilogb(big)));
    return minus_sp / (s * d2).squaredNorm() * s * s;
  }

  /// Try to factorise constraint (p, side) without a step; false if dependent.
  bool try_add_no_step(const ConMat& c, Index p, int side) {
    compute_d(c, p, side);
    const Scalar tol = settings_.dependency_tolerance;
    if (is_dependent(tol * tol)) return false;
    add_active(p, side, Scalar(0));
    return true;
  }

  /// Initial active set: equalities, plus (warm) the last optimal active set;
  /// x and u from the equality-constrained minimiser. Returns Success, or
  /// Infeasible (warm: rejected, caller restarts cold).
  Status start(const ConMat& c, const ConVec& lb, const ConVec& ub, const VarVec& zlb,
               const VarVec& zub, bool with_warm) {
    j_ = j0_;
    q_ = 0;
    flag_.setZero();
    for (Index i = 0; i < m_; ++i)
      if (lb(i) == ub(i) && row_norm_(i) > Scalar(0)) try_add_no_step(c, i, 0);
    for (Index j = 0; j < n_; ++j)
      if (zlb(j) == zub(j)) try_add_no_step(c, m_ + j, 0);
    const Index q_eq = q_;
    if (with_warm) {
      for (Index k = 0; k < warm_q_; ++k) {
        const Index p = warm_idx_(k);
        const int side = warm_side_(k);
        if (side == 0 || flag_(p) != 0 || q_ >= n_) continue;
        const Scalar b = bound_of(p, side, lb, ub, zlb, zub);
        if (!std::isfinite(b)) continue;
        try_add_no_step(c, p, side);
      }
      if (q_ == q_eq) return Status::Infeasible;  // nothing to warm start from
    }
    x_ = x0_;
    const Index q = q_;
    if (q > 0) {
      // u = (R'R)^{-1} (b - N' x0), x = x0 + J1 R u.
      for (Index k = 0; k < q; ++k) {
        const Index p = act_idx_(k);
        const int side = act_side_(k);
        const Scalar sgn = side == -1 ? Scalar(-1) : Scalar(1);
        u_(k) = bound_of(p, side, lb, ub, zlb, zub) - sgn * normal_dot(c, p, x0_);
      }
      auto rq = r_.topLeftCorner(q, q);
      rq.template triangularView<Eigen::Upper>().transpose().solveInPlace(u_.head(q));
      tmp_.head(q) = u_.head(q);  // = R u
      rq.template triangularView<Eigen::Upper>().solveInPlace(u_.head(q));
      x_.noalias() += j_.leftCols(q) * tmp_.head(q);
      if (with_warm) {
        // Rejected (cold start) when x0 = -H^{-1} g is farther than ptol / (64 eps) |x|
        // from x, where the main loop would refine x onto the active set: u then carries
        // the rounding eps |n| |x0| of N'x0, which can exceed its true value and flip its
        // sign (H = 1e-3, |g| = 1e150, |x| = 3.7: a row multiplier of -18.4 came out
        // +1.7e142 and a wrong active set was accepted). The cold start builds u by GI's
        // steps instead.
        const Scalar far = settings_.primal_tolerance / (Scalar(64) * std::numeric_limits<Scalar>::epsilon());
        if (!(x0_.cwiseAbs().maxCoeff() <= far * x_.cwiseAbs().maxCoeff())) return Status::Infeasible;
        for (Index k = q_eq; k < q; ++k)
          if (u_(k) < Scalar(0)) return Status::Infeasible;
      }
    }
    return Status::Success;
  }

  void kkt(const VarVec& g, const ConMat& c, const ConVec& lb, const ConVec& ub, const VarVec& zlb,
           const VarVec& zub) {
    constexpr Scalar inf = std::numeric_limits<Scalar>::infinity();
    tmp_.noalias() = h_ * sol_;
    info_.objective = Scalar(0.5) * sol_.dot(tmp_) + g.dot(sol_);
    tmp_ += g;
    tmp_.noalias() += c.transpose() * y_;
    tmp_ += w_;
    info_.stationarity = n_ ? tmp_.cwiseAbs().maxCoeff() : Scalar(0);
    row_values(c, sol_);
    Scalar pr(0), dr(0), cr(0);
    auto side_check = [&](Scalar v, Scalar lo, Scalar hi, Scalar mult) {
      if (lo > -inf) pr = std::max(pr, lo - v);
      if (hi < inf) pr = std::max(pr, v - hi);
      if (lo == hi) return;
      // mult < 0: lower active; mult > 0: upper active.
      if (mult < Scalar(0)) {
        if (lo == -inf) dr = std::max(dr, -mult);
        else cr = std::max(cr, std::abs(mult * (v - lo)));
      } else if (mult > Scalar(0)) {
        if (hi == inf) dr = std::max(dr, mult);
        else cr = std::max(cr, std::abs(mult * (hi - v)));
      }
    };
    for (Index i = 0; i < m_; ++i) side_check(cx_(i), lb(i), ub(i), y_(i));
    for (Index j = 0; j < n_; ++j) side_check(sol_(j), zlb(j), zub(j), w_(j));
    info_.primal_residual = pr;
    info_.dual_residual = dr;
    info_.complementarity = cr;
  }

  static constexpr int kMaxRefinements = 4;  ///< extra refinement passes at the optimum
  /// Squared norms in [kSafeLow, kSafeHigh] = [2^(min_exp/2), 2^(max_exp/2)] take the
  /// unscaled paths (their products with anything below 2^(max_exp/4) stay finite).
  static constexpr Scalar pow2(int e) noexcept {
    Scalar v(1);
    for (; e > 0; --e) v *= Scalar(2);
    for (; e < 0; ++e) v *= Scalar(0.5);
    return v;
  }
  static constexpr Scalar kMaxFinite = std::numeric_limits<Scalar>::max();
  static constexpr Scalar kSafeLow = pow2(std::numeric_limits<Scalar>::min_exponent / 2);
  static constexpr Scalar kSafeHigh = pow2(std::numeric_limits<Scalar>::max_exponent / 2);

  Settings settings_;
  Index n_, m_;
  Cholesky<Scalar, NV> chol_;
  Status hessian_status_ = Status::InvalidInput;
  Hessian h_, j0_, j_, r_;
  VarVec x_, x0_, d_, z_, rdir_, u_, tmp_, sol_, w_, nrm_;
  ConVec y_, cx_, row_norm_, row_scale_, row_inv_scale_;
  bool scaled_rows_ = false;  ///< some row of the current solve has s_i != 1
  IndexVec act_idx_, act_side_, warm_idx_, warm_side_;
  FlagVec flag_;
  Index q_ = 0, warm_q_ = 0;
  Info info_;
};

/// \brief One-off solve of the dense QP (allocates a solver; see `DenseQp`).
/// \param[in]  h        Hessian (nv x nv), symmetric positive definite
/// \param[in]  g        linear cost (nv)
/// \param[in]  c        constraint matrix (nc x nv)
/// \param[in]  lb, ub   row bounds (nc), +-inf allowed
/// \param[in]  zlb, zub variable bounds (nv), +-inf allowed
/// \param[out] z solution (nv), written only on Success
/// \param[in]  settings solver settings
/// \return the solve's status
template <typename Scalar, int NV, int NC>
Status solve_dense_qp(const SqMat<Scalar, NV>& h, const Vec<Scalar, NV>& g,
                      const Mat<Scalar, NC, NV>& c, const Vec<Scalar, NC>& lb,
                      const Vec<Scalar, NC>& ub, const Vec<Scalar, NV>& zlb,
                      const Vec<Scalar, NV>& zub, Vec<Scalar, NV>& z,
                      const DenseQpSettings<Scalar>& settings = {}) {
  DenseQp<Scalar, NV, NC> qp(settings, g.size(), c.rows());
  const auto& info = qp.solve(h, g, c, lb, ub, zlb, zub);
  if (info.status == Status::Success) z = qp.solution();
  return info.status;
}

}  // namespace rtoc
