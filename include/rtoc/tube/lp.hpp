#pragma once
/// \file
/// \brief `rtoc::DenseLp`: small dense linear programs in inequality form, by a primal
/// active-set (simplex-type) method with exact vertices.
///
/// Problem (x free, m rows):
/// ```
///   minimise  c' x   subject to  A x <= b        (A: m x n; a row with b_i = +inf is absent)
/// ```
/// Used by the tube module for support functions of half-space polytopes
/// (`h_P(a) = max a'x = -min (-a)'x`), emptiness tests and redundancy removal.
///
/// Method (the primal active-set method for LPs, Nocedal & Wright, "Numerical
/// Optimization", 2nd ed., Sec. 13 and 16.5 with a zero Hessian; at a vertex it is the
/// simplex method on the dual of the standard form). Working set W (q linearly
/// independent active rows), math-to-code map:
/// ```
///   A_W' = U R           (U: n x q orthonormal, R upper triangular)    u_, r_  (Gram–Schmidt, twice)
///   d = -(I - U U') c    projected steepest descent                    d_
///   |d| > 0:  t = min_{i not in W, a_i'd > 0} (b_i - a_i'x) / a_i'd    ratio test, blocking row joins W
///             no blocking row  ->  Status::Unbounded
///   d = 0:    A_W' lam = -c,  R lam = -U'c                               lam_
///             all lam >= 0  ->  optimal (KKT: c + A'lam = 0, lam >= 0, lam'(Ax - b) = 0)
///             else the row with the most negative (scaled) lam leaves W
/// ```
/// Anti-cycling: after `n + 2` consecutive degenerate steps (t = 0) entering and leaving
/// rows are chosen by Bland's smallest-index rule, which terminates.
///
/// Phase 1 (no feasible start given): the auxiliary LP in (x, t)
/// ```
///   min t   s.t.  a_i'x - |a_i| t <= b_i,  t >= -1,       started at x = x_guess (0), t = max_i (a_i'x - b_i)/|a_i|
/// ```
/// whose optimum is minus the (capped at 1) radius of the largest ball inside the
/// polytope: `t* > tol` proves it empty (`Status::Infeasible`); otherwise its x is
/// feasible, strictly interior when `t* < 0`.
///
/// Memory: storage is sized in the constructor (`Dynamic` sizes allocate there only);
/// `solve()` never allocates. Not thread-safe.

#include <Eigen/Core>
#include <cassert>
#include <cmath>
#include <limits>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief Settings of `DenseLp`.
template <typename Scalar>
struct DenseLpSettings {
  /// Cap on working-set changes per phase, >= 0; 0 means `10 (n + m) + 50`.
  int max_iterations = 0;
  /// Relative feasibility tolerance (> 0): row i counts as satisfied when
  /// `a_i'x - b_i <= tol * max(1, |b_i|)`; phase 1 declares emptiness when `t* > tol`.
  Scalar feasibility_tolerance = Scalar(1e3) * std::numeric_limits<Scalar>::epsilon();
  /// Relative optimality tolerance (> 0): projected gradients below `tol |c|` are zero,
  /// multipliers `lam_i |a_i| >= -tol |c|` count as non-negative.
  Scalar optimality_tolerance = Scalar(1e3) * std::numeric_limits<Scalar>::epsilon();

  /// \brief Success when every field is in its documented range, else InvalidInput.
  Status validate() const noexcept {
    const bool good = max_iterations >= 0 && feasibility_tolerance > 0 && std::isfinite(feasibility_tolerance) &&
                      optimality_tolerance > 0 && std::isfinite(optimality_tolerance);
    return good ? Status::Success : Status::InvalidInput;
  }
};

/// \brief Result summary of `DenseLp::solve`.
template <typename Scalar>
struct DenseLpInfo {
  Status status = Status::InvalidInput;  ///< Success, Infeasible, Unbounded, MaxIterations, InvalidInput
  int iterations = 0;                    ///< working-set changes, both phases
  int phase1_iterations = 0;             ///< of which in phase 1
  Scalar objective = 0;                  ///< c'x at the solution
  Scalar max_violation = 0;              ///< max_i (a_i'x - b_i)_+ at the solution
};

/// \brief Dense LP `min c'x s.t. A x <= b` (see the file comment).
/// \tparam Scalar float or double
/// \tparam NV number of variables n (fixed or Dynamic)
/// \tparam NC number of rows m (fixed or Dynamic)
template <typename Scalar, int NV, int NC>
class DenseLp {
  static constexpr int MV = size_add(NV, 1);  // phase 1 adds t
  static constexpr int MC = size_add(NC, 1);  // and its bound t >= -1

 public:
  using Settings = DenseLpSettings<Scalar>;  ///< solver settings
  using Info = DenseLpInfo<Scalar>;          ///< result summary of a solve
  using VarVec = Vec<Scalar, NV>;            ///< n
  using RowVec = Vec<Scalar, NC>;            ///< m (one value per row)

  /// \param[in] settings see DenseLpSettings, \param[in] nv, nc sizes (for Dynamic ones)
  explicit DenseLp(const Settings& settings = {}, Index nv = (NV == Dynamic ? 0 : NV),
                   Index nc = (NC == Dynamic ? 0 : NC))
      : settings_(settings), a_(nc + 1, nv + 1), b_(nc + 1), c_(nv + 1), x_(nv + 1), d_(nv + 1),
        tmp_(nv + 1), u_(nv + 1, nv + 1), r_(nv + 1, nv + 1), lam_w_(nv + 1), norm_(nc + 1),
        in_w_(nc + 1), w_(nv + 1), xs_(VarVec::Zero(nv)), xg_(VarVec::Zero(nv)), lam_(RowVec::Zero(nc)), nv_(nv), nc_(nc) {
    assert((NV == Dynamic || nv == NV) && (NC == Dynamic || nc == NC) && "DenseLp: size mismatch");
  }

  /// \brief Current settings.
  const Settings& settings() const noexcept { return settings_; }
  /// \brief Replace the settings (checked by the next solve()).
  void set_settings(const Settings& s) noexcept { settings_ = s; }

  /// \brief Solves `min c'x s.t. A x <= b` from scratch (phase 1 from x = 0, then phase 2).
  /// \return info: Success (x(), multipliers() valid), Infeasible, Unbounded, MaxIterations,
  ///         InvalidInput (NaN/Inf in c or A, NaN or -inf in b, bad settings). On any status
  ///         but Success the previous solution is kept.
  template <typename Dc, typename DA, typename Db>
  const Info& solve(const Eigen::MatrixBase<Dc>& c, const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<Db>& b) {
    return solve_impl(c, A, b, nullptr);
  }

  /// \brief As `solve(c, A, b)`, starting phase 1 at `x_guess` (skipped when x_guess is feasible).
  template <typename Dc, typename DA, typename Db, typename Dx>
  const Info& solve(const Eigen::MatrixBase<Dc>& c, const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<Db>& b,
                    const Eigen::MatrixBase<Dx>& x_guess) {
    xg_ = x_guess;
    return solve_impl(c, A, b, &xg_);
  }

  /// \brief Phase 1 only: a point of `{A x <= b}` as deep inside as the unit-capped
  /// largest inscribed ball allows (Success), or Infeasible. `depth()` is that radius.
  template <typename DA, typename Db>
  const Info& find_feasible(const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<Db>& b) {
    info_ = Info{};
    if (!load(A, b)) return fail(Status::InvalidInput);
    xg_.setZero(nv_);
    const Status s = phase1(xg_);
    if (s != Status::Success) return fail(s);
    xs_ = x_.head(nv_);
    lam_.setZero();
    info_.status = Status::Success;
    info_.max_violation = violation(nv_);
    return info_;
  }

  /// \brief Info of the last solve() or find_feasible().
  const Info& info() const noexcept { return info_; }
  /// \brief Minimiser of the last successful solve.
  const VarVec& x() const noexcept { return xs_; }
  /// \brief Multipliers `lam >= 0` of the rows (c + A'lam = 0) of the last successful solve.
  const RowVec& multipliers() const noexcept { return lam_; }
  /// \brief Inscribed-ball radius (capped at 1) found by the last phase 1 (0 when skipped).
  Scalar depth() const noexcept { return depth_; }
  Index nv() const noexcept { return nv_; }  ///< number of variables n
  Index nc() const noexcept { return nc_; }  ///< number of rows m

 private:
  using Storage = Mat<Scalar, MC, MV>;

  template <typename Dc, typename DA, typename Db>
  const Info& solve_impl(const Eigen::MatrixBase<Dc>& c, const Eigen::MatrixBase<DA>& A,
                         const Eigen::MatrixBase<Db>& b, const VarVec* guess) {
    info_ = Info{};
    assert(c.size() == nv_);
    if (settings_.validate() != Status::Success || !all_finite(c) || !load(A, b)) return fail(Status::InvalidInput);
    // Phase 1 unless the guess is feasible.
    depth_ = 0;
    bool feasible = false;
    if (guess != nullptr && all_finite(*guess)) {
      x_.head(nv_) = *guess;
      feasible = violation(nv_) <= Scalar(0);
    }
    if (!feasible) {
      if (guess == nullptr || !all_finite(*guess)) xg_.setZero(nv_);
      const Status s = phase1(xg_);
      if (s != Status::Success) return fail(s);
    }
    // Phase 2.
    c_.head(nv_) = c;
    const Status s = run(nv_, nc_);
    info_.iterations += iter_;
    if (s != Status::Success) return fail(s);
    xs_ = x_.head(nv_);
    lam_.setZero();
    for (Index j = 0; j < q_; ++j) lam_(w_(j)) = std::max(lam_w_(j), Scalar(0));
    info_.objective = c.dot(xs_);
    info_.max_violation = violation(nv_);
    info_.status = Status::Success;
    return info_;
  }

  // Copies A, b into the storage; b_i = +inf rows become zero rows with b = 1.
  template <typename DA, typename Db>
  bool load(const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<Db>& b) {
    assert(A.rows() == nc_ && A.cols() == nv_ && b.size() == nc_);
    if (!all_finite(A)) return false;
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    for (Index i = 0; i < nc_; ++i) {
      if (std::isnan(b(i)) || b(i) == -inf) return false;
      if (b(i) == inf) {
        a_.row(i).head(nv_).setZero();
        b_(i) = Scalar(1);
      } else {
        a_.row(i).head(nv_) = A.row(i);
        b_(i) = b(i);
      }
      norm_(i) = a_.row(i).head(nv_).norm();
    }
    return true;
  }

  const Info& fail(Status s) {
    info_.status = s;
    return info_;
  }

  Scalar row_tol(Index i) const { return settings_.feasibility_tolerance * std::max(Scalar(1), std::abs(b_(i))); }

  // max_i (a_i'x - b_i - tol_i)_+ over the first nc_ rows, for the first n entries of x_.
  Scalar violation(Index n) const {
    Scalar v = 0;
    for (Index i = 0; i < nc_; ++i) {
      const Scalar e = a_.row(i).head(n).dot(x_.head(n)) - b_(i);
      if (e > row_tol(i)) v = std::max(v, e);
    }
    return v;
  }

  Status phase1(const VarVec& guess) {
    const Index n = nv_ + 1, m = nc_ + 1;
    Scalar t0 = Scalar(-1);
    for (Index i = 0; i < nc_; ++i) {
      if (norm_(i) == Scalar(0)) {
        if (b_(i) < -row_tol(i)) return Status::Infeasible;
        continue;
      }
      t0 = std::max(t0, (a_.row(i).head(nv_).dot(guess) - b_(i)) / norm_(i));
    }
    for (Index i = 0; i < nc_; ++i) a_(i, nv_) = -norm_(i);
    a_.row(nc_).head(nv_).setZero();
    a_(nc_, nv_) = Scalar(-1);
    b_(nc_) = Scalar(1);
    norm_(nc_) = Scalar(1);
    x_.head(nv_) = guess;
    x_(nv_) = t0;
    c_.head(n).setZero();
    c_(nv_) = Scalar(1);
    const Status s = run(n, m);
    info_.iterations += iter_;
    info_.phase1_iterations = iter_;
    // Restore the phase-2 view (column nv_ and row nc_ are not read by phase 2).
    if (s == Status::Unbounded) return Status::NumericalFailure;  // t >= -1 bounds phase 1
    if (s != Status::Success) return s;
    const Scalar t = x_(nv_);
    if (t > settings_.feasibility_tolerance) return Status::Infeasible;
    depth_ = std::max(-t, Scalar(0));
    return Status::Success;
  }

  // Orthonormal basis u_(:, 0:q) and R of A_W' from scratch (classical Gram-Schmidt, twice).
  void rebuild(Index n) {
    r_.topLeftCorner(q_, q_).setZero();
    for (Index j = 0; j < q_; ++j) {
      d_.head(n) = a_.row(w_(j)).head(n).transpose();
      for (int pass = 0; pass < 2; ++pass) {
        for (Index l = 0; l < j; ++l) {
          const Scalar p = u_.col(l).head(n).dot(d_.head(n));
          r_(l, j) += p;
          d_.head(n) -= p * u_.col(l).head(n);
        }
      }
      r_(j, j) = d_.head(n).norm();
      u_.col(j).head(n) = d_.head(n) / r_(j, j);
    }
  }

  Status run(Index n, Index m) {
    const int cap = settings_.max_iterations > 0 ? settings_.max_iterations : int(10 * (n + m) + 50);
    iter_ = 0;
    q_ = 0;
    for (Index i = 0; i < m; ++i) in_w_(i) = false;
    const Scalar cnorm = c_.head(n).norm();
    if (cnorm == Scalar(0)) {
      lam_w_.setZero();
      return Status::Success;
    }
    const Scalar opt_tol = settings_.optimality_tolerance * cnorm;
    int degenerate = 0;
    for (;;) {
      // d = -(I - U U') c
      d_.head(n) = -c_.head(n);
      for (int pass = 0; pass < 2; ++pass)
        for (Index l = 0; l < q_; ++l) d_.head(n) -= u_.col(l).head(n).dot(d_.head(n)) * u_.col(l).head(n);
      const Scalar dn = d_.head(n).norm();
      if (q_ < n && dn > opt_tol) {
        Index enter = -1;
        Scalar tmin = std::numeric_limits<Scalar>::infinity();
        for (Index i = 0; i < m; ++i) {
          if (in_w_(i) || norm_(i) == Scalar(0)) continue;
          const Scalar ad = a_.row(i).head(n).dot(d_.head(n));
          if (!(ad > Scalar(64) * std::numeric_limits<Scalar>::epsilon() * norm_(i) * dn)) continue;
          const Scalar slack = std::max(b_(i) - a_.row(i).head(n).dot(x_.head(n)), Scalar(0));
          const Scalar t = slack / ad;
          // A smaller step wins; on a (relative 1e-12) tie the smallest index, seen first, stays.
          if (enter < 0 || t < tmin * (Scalar(1) - Scalar(1e-12))) {
            tmin = t;
            enter = i;
          }
        }
        if (enter < 0) return Status::Unbounded;
        if (++iter_ > cap) return Status::MaxIterations;
        x_.head(n) += tmin * d_.head(n);
        degenerate = (tmin * dn <= Scalar(16) * std::numeric_limits<Scalar>::epsilon() *
                                       std::max(Scalar(1), x_.head(n).cwiseAbs().maxCoeff()))
                         ? degenerate + 1
                         : 0;
        w_(q_++) = enter;
        in_w_(enter) = true;
        rebuild(n);
        continue;
      }
      // Stationary on the working set: multipliers from R lam = -U'c.
      for (Index l = 0; l < q_; ++l) tmp_(l) = -u_.col(l).head(n).dot(c_.head(n));
      for (Index l = q_ - 1; l >= 0; --l) {
        Scalar v = tmp_(l);
        for (Index j = l + 1; j < q_; ++j) v -= r_(l, j) * lam_w_(j);
        lam_w_(l) = v / r_(l, l);
      }
      const bool bland = degenerate > n + 1;
      Index leave = -1;
      Scalar most = -opt_tol;
      for (Index l = 0; l < q_; ++l) {
        const Scalar scaled = lam_w_(l) * norm_(w_(l));
        if (bland) {
          if (scaled < -opt_tol && (leave < 0 || w_(l) < w_(leave))) leave = l;
        } else if (scaled < most) {
          most = scaled;
          leave = l;
        }
      }
      if (leave < 0) {
        if (!all_finite(x_.head(n))) return Status::NumericalFailure;
        return Status::Success;
      }
      if (++iter_ > cap) return Status::MaxIterations;
      in_w_(w_(leave)) = false;
      for (Index l = leave; l + 1 < q_; ++l) w_(l) = w_(l + 1);
      --q_;
      rebuild(n);
    }
  }

  Settings settings_;
  Storage a_;
  Vec<Scalar, MC> b_;
  Vec<Scalar, MV> c_, x_, d_, tmp_;
  SqMat<Scalar, MV> u_, r_;
  Vec<Scalar, MV> lam_w_;
  Vec<Scalar, MC> norm_;
  Eigen::Matrix<bool, MC, 1> in_w_;
  Eigen::Matrix<Index, MV, 1> w_;  // working-set row indices, first q_ entries
  VarVec xs_, xg_;
  RowVec lam_;
  Info info_;
  Scalar depth_ = 0;
  Index nv_, nc_;
  Index q_ = 0;
  int iter_ = 0;
};

}  // namespace rtoc
