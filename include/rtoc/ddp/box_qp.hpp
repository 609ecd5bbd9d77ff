#pragma once
/// \file
/// \brief `rtoc::BoxQp`: projected-Newton solver for small box-constrained QPs,
/// `min_x 0.5 x'Hx + g'x  s.t.  lb <= x <= ub`, H symmetric positive definite.
///
/// Implements Algorithm 1 of Y. Tassa, N. Mansard, E. Todorov, "Control-Limited
/// Differential Dynamic Programming", ICRA 2014, Sec. III-B, with the defaults of
/// the authors' reference code (boxQP.m). Math-to-code map of one iteration:
/// ```
///   grad = g + H x                                        gradient_
///   clamped_i = (x_i == lb_i && grad_i > 0) || (x_i == ub_i && grad_i < 0)
///   if all clamped                         -> AllClamped (converged)
///   if clamped set changed (or first iter) -> Cholesky of H_ff (free block), packed
///   if |grad_f| < max(min_gradient, 64 eps sqrt(nf) max_f(|g_i| + |(Hx)_i|))
///                                          -> SmallGradient (converged; the second term is
///                                             the rounding level of grad, not in boxQP.m)
///   search_f = -H_ff^-1 (g_f + H_fc x_c) - x_f,  search_c = 0   (Newton step on the free set)
///   sdotg = search' grad;  sdotg >= 0      -> NoDescent
///   projected Armijo: step = 1, 0.6, 0.36, ... until
///     (q(clamp(x + step search)) - q(x)) / (step sdotg) >= armijo;  step < min_step -> LineSearchFailed
///   relative improvement (q_old - q) < min_rel_improve |q_old| -> SmallImprovement (converged)
/// ```
/// One variable (n = 1, the cart-pole's force) is solved in closed form, x = clamp(-g/h,
/// lb, ub) with the same result codes as the iteration above reaches (AllClamped when x0
/// or the minimiser is clamped, SmallGradient otherwise, NotPositiveDefinite for h <= 0
/// unless x0 is clamped): the projected Newton step of the first iteration lands there.
///
/// The Cholesky factor of the free block of the final iteration is kept: DDP uses
/// it to compute the feedback gain rows of the free inputs, `K_f = -H_ff^-1 Q_ux,f`.
/// The factorisation is a hand-written in-place Cholesky on the leading `nf x nf`
/// block of an `NU x NU` buffer, so no allocation happens for fixed or Dynamic `NU`.

#include <Eigen/Core>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief Why `BoxQp::solve` stopped (the result codes of Tassa et al.'s boxQP.m).
enum class BoxQpResult : int {
  InvalidInput = -2,         ///< NaN/Inf data, lb > ub, or sizes/settings invalid (nothing solved)
  NotPositiveDefinite = -1,  ///< the free block H_ff failed its Cholesky factorisation
  NoDescent = 0,             ///< Newton direction is not a descent direction (numerical breakdown)
  MaxIterations = 1,         ///< `max_iterations` reached
  LineSearchFailed = 2,      ///< projected Armijo step fell below `min_step`
  SmallImprovement = 4,      ///< converged: relative improvement below `min_rel_improve`
  SmallGradient = 5,         ///< converged: norm of the free gradient below `min_gradient`
  AllClamped = 6,            ///< converged: every variable is clamped at a bound
};

/// \brief Stable name of a BoxQpResult (never null).
constexpr const char* to_string(BoxQpResult r) noexcept {
  switch (r) {
    case BoxQpResult::InvalidInput: return "InvalidInput";
    case BoxQpResult::NotPositiveDefinite: return "NotPositiveDefinite";
    case BoxQpResult::NoDescent: return "NoDescent";
    case BoxQpResult::MaxIterations: return "MaxIterations";
    case BoxQpResult::LineSearchFailed: return "LineSearchFailed";
    case BoxQpResult::SmallImprovement: return "SmallImprovement";
    case BoxQpResult::SmallGradient: return "SmallGradient";
    case BoxQpResult::AllClamped: return "AllClamped";
  }
  return "Unknown";
}

/// \brief Map a BoxQpResult to the shared rtoc::Status: the three converged results
/// are Success; MaxIterations -> MaxIterations; LineSearchFailed -> MinStepReached;
/// NotPositiveDefinite -> NotPositiveDefinite; NoDescent -> NumericalFailure.
constexpr Status to_status(BoxQpResult r) noexcept {
  switch (r) {
    case BoxQpResult::SmallImprovement:
    case BoxQpResult::SmallGradient:
    case BoxQpResult::AllClamped: return Status::Success;
    case BoxQpResult::MaxIterations: return Status::MaxIterations;
    case BoxQpResult::LineSearchFailed: return Status::MinStepReached;
    case BoxQpResult::NotPositiveDefinite: return Status::NotPositiveDefinite;
    case BoxQpResult::NoDescent: return Status::NumericalFailure;
    case BoxQpResult::InvalidInput: return Status::InvalidInput;
  }
  return Status::NumericalFailure;
}

/// \brief Settings of BoxQp. Defaults are those of boxQP.m (Tassa et al. 2014).
template <typename Scalar>
struct BoxQpSettings {
  int max_iterations = 100;                 ///< iteration cap (>= 1); boxQP.m `maxIter`
  Scalar min_gradient = Scalar(1e-8);       ///< stop when |grad_free|_2 < this (>= 0); `minGrad`
  Scalar min_rel_improve = Scalar(1e-8);    ///< stop when improvement < this |q| (>= 0); `minRelImprove`
  Scalar step_decrease = Scalar(0.6);       ///< line-search backtracking factor in (0, 1); `stepDec`
  Scalar min_step = Scalar(1e-22);          ///< smallest step before LineSearchFailed (> 0); `minStep`
  Scalar armijo = Scalar(0.1);              ///< sufficient-decrease fraction in (0, 1); `Armijo`

  /// \brief Success, or InvalidInput when a field is outside its documented range.
  Status validate() const noexcept {
    const bool good = max_iterations >= 1 && min_gradient >= Scalar(0) &&
                      min_rel_improve >= Scalar(0) && step_decrease > Scalar(0) &&
                      step_decrease < Scalar(1) && min_step > Scalar(0) && armijo > Scalar(0) &&
                      armijo < Scalar(1) && std::isfinite(min_gradient) &&
                      std::isfinite(min_rel_improve) && std::isfinite(min_step);
    return good ? Status::Success : Status::InvalidInput;
  }
};

/// \brief Outcome of BoxQp::solve.
template <typename Scalar>
struct BoxQpInfo {
  BoxQpResult result = BoxQpResult::InvalidInput;  ///< why the solver stopped
  Status status = Status::InvalidInput;            ///< `to_status(result)`
  int iterations = 0;                              ///< projected-Newton iterations
  int factorizations = 0;                          ///< Cholesky factorisations of H_ff
  Scalar value = Scalar(0);                        ///< q(x) = 0.5 x'Hx + g'x at the solution
  Scalar gradient_norm = Scalar(0);                ///< |grad_free|_2 at the last check
  Index free_count = 0;                            ///< number of free (unclamped) variables
};

/// \brief Projected-Newton box-QP solver (Tassa, Mansard & Todorov 2014, Alg. 1).
///
/// `min_x 0.5 x'Hx + g'x  s.t.  lb <= x <= ub` (bounds may be +-infinity).
/// \tparam Scalar float or double
/// \tparam NU     number of variables, fixed or Dynamic (then passed to the constructor)
template <typename Scalar, int NU>
class BoxQp {
 public:
  using Vector = Vec<Scalar, NU>;              ///< n-vector (x, g, bounds)
  using Matrix = SqMat<Scalar, NU>;            ///< n x n matrix (H)
  using Mask = Eigen::Matrix<bool, NU, 1>;     ///< per-variable flag (true = free)

  /// \param[in] settings solver settings (copied; validated in solve())
  /// \param[in] n        number of variables (must equal NU when NU is fixed); allocates once
  explicit BoxQp(const BoxQpSettings<Scalar>& settings = {}, Index n = (NU == Dynamic ? 0 : NU))
      : settings_(settings),
        n_(n),
        x_(n), grad_(n), search_(n), trial_(n), hx_(n), rhs_(n),
        free_(n), old_clamped_(n), clamped_(n),
        index_(n), chol_(n, n) {
    assert((NU == Dynamic || n == NU) && "BoxQp: size mismatch");
    x_.setZero();
    grad_.setZero();
    search_.setZero();
    trial_.setZero();
    hx_.setZero();
    rhs_.setZero();
    free_.setConstant(true);
    clamped_.setConstant(false);
    old_clamped_.setConstant(false);
    index_.setZero();
    chol_.setZero();
  }

  /// \brief Solve the box QP.
  /// \param[in] h   Hessian (n x n), symmetric positive definite on the free set; lower triangle read
  /// \param[in] g   linear term (n)
  /// \param[in] lb  lower bounds (n), -inf allowed
  /// \param[in] ub  upper bounds (n), +inf allowed, lb <= ub
  /// \param[in] x0  initial guess (n); projected onto the box. Non-finite entries count as 0.
  /// \return info; `solution()` holds the minimiser for the three converged results,
  ///         and the best iterate otherwise (for InvalidInput it is left unchanged).
  template <typename DH, typename DG, typename DL, typename DU, typename DX>
  const BoxQpInfo<Scalar>& solve(const Eigen::MatrixBase<DH>& h, const Eigen::MatrixBase<DG>& g,
                                 const Eigen::MatrixBase<DL>& lb, const Eigen::MatrixBase<DU>& ub,
                                 const Eigen::MatrixBase<DX>& x0) {
    assert(h.rows() == n_ && h.cols() == n_ && g.size() == n_ && lb.size() == n_ &&
           ub.size() == n_ && x0.size() == n_ && "BoxQp::solve: size mismatch");
    info_ = BoxQpInfo<Scalar>{};
    if (settings_.validate() != Status::Success || !all_finite(h) || !all_finite(g) ||
        !bounds_ordered(lb, ub) || !no_nan(x0)) {
      info_.result = BoxQpResult::InvalidInput;
      info_.status = Status::InvalidInput;
      return info_;
    }
    for (Index i = 0; i < n_; ++i) {
      const Scalar xi = std::isfinite(x0.coeff(i)) ? x0.coeff(i) : Scalar(0);
      x_(i) = std::min(ub.coeff(i), std::max(lb.coeff(i), xi));
    }
    if (n_ == 1) return solve_scalar(h.coeff(0, 0), g.coeff(0), lb.coeff(0), ub.coeff(0));
    Scalar value = objective(h, g, x_);
    Scalar old_value(0);
    BoxQpResult result = BoxQpResult::MaxIterations;
    clamped_.setConstant(false);
    int iter = 0;
    for (iter = 1; iter <= settings_.max_iterations; ++iter) {
      // Relative improvement of the previous step.
      if (iter > 1 && (old_value - value) < settings_.min_rel_improve * std::abs(old_value)) {
        result = BoxQpResult::SmallImprovement;
        break;
      }
      old_value = value;
      grad_ = g;
      grad_.noalias() += h.template selfadjointView<Eigen::Lower>() * x_;
      old_clamped_ = clamped_;
      Index nf = 0;
      for (Index i = 0; i < n_; ++i) {
        const bool c = (x_(i) == lb.coeff(i) && grad_(i) > Scalar(0)) ||
                       (x_(i) == ub.coeff(i) && grad_(i) < Scalar(0));
        clamped_(i) = c;
        free_(i) = !c;
        if (!c) index_(nf++) = i;
      }
      if (nf == 0) {
        free_count_ = 0;
        result = BoxQpResult::AllClamped;
        break;
      }
      bool changed = iter == 1;
      for (Index i = 0; i < n_ && !changed; ++i) changed = clamped_(i) != old_clamped_(i);
      if (changed) {
        free_count_ = nf;
        if (!factor_free(h)) {
          result = BoxQpResult::NotPositiveDefinite;
          break;
        }
        ++info_.factorizations;
      }
      Scalar gn2(0);
      for (Index j = 0; j < nf; ++j) gn2 += grad_(index_(j)) * grad_(index_(j));
      info_.gradient_norm = std::sqrt(gn2);
      // Rounding floor of grad = g + Hx (an addition to boxQP.m): below it the Newton
      // direction is noise, and in float min_gradient = 1e-8 is not attainable.
      Scalar scale(0);
      for (Index j = 0; j < nf; ++j)
        scale = std::max(scale, Scalar(std::abs(g.coeff(index_(j))) + std::abs(grad_(index_(j)) - g.coeff(index_(j)))));
      const Scalar floor = Scalar(64) * std::numeric_limits<Scalar>::epsilon() * scale * std::sqrt(Scalar(nf));
      if (info_.gradient_norm < std::max(settings_.min_gradient, floor)) {
        result = BoxQpResult::SmallGradient;
        break;
      }
      // Newton step on the free set: H_ff x_f = -(g_f + H_fc x_c).
      for (Index i = 0; i < n_; ++i) trial_(i) = clamped_(i) ? x_(i) : Scalar(0);
      hx_.noalias() = h.template selfadjointView<Eigen::Lower>() * trial_;
      for (Index j = 0; j < nf; ++j) rhs_(j) = -(g.coeff(index_(j)) + hx_(index_(j)));
      packed_solve(rhs_);
      search_.setZero();
      for (Index j = 0; j < nf; ++j) search_(index_(j)) = rhs_(j) - x_(index_(j));
      const Scalar sdotg = search_.dot(grad_);
      if (!(sdotg < Scalar(0))) {
        result = BoxQpResult::NoDescent;
        break;
      }
      // Projected Armijo backtracking.
      Scalar step(1);
      Scalar trial_value(0);
      bool ls_failed = false;
      for (;;) {
        for (Index i = 0; i < n_; ++i)
          trial_(i) = std::min(ub.coeff(i), std::max(lb.coeff(i), x_(i) + step * search_(i)));
        trial_value = objective(h, g, trial_);
        if ((trial_value - value) / (step * sdotg) >= settings_.armijo) break;
        step *= settings_.step_decrease;
        if (step < settings_.min_step) {
          ls_failed = true;
          break;
        }
      }
      if (ls_failed) {
        result = BoxQpResult::LineSearchFailed;
        break;
      }
      x_ = trial_;
      value = trial_value;
    }
    info_.iterations = std::min(iter, settings_.max_iterations);
    info_.result = result;
    info_.status = to_status(result);
    info_.value = value;
    info_.free_count = free_count_;
    return info_;
  }

  /// \brief Minimiser (or last iterate, see solve()), size n.
  const Vector& solution() const noexcept { return x_; }
  /// \brief `free()(i)` is true when variable i is not clamped at the solution.
  const Mask& free() const noexcept { return free_; }
  /// \brief Number of free variables nf of the last factorisation.
  Index free_count() const noexcept { return free_count_; }
  /// \brief `i`-th free variable's index, `i < free_count()`.
  Index free_index(Index i) const noexcept { return index_(i); }
  /// \brief Info of the last solve().
  const BoxQpInfo<Scalar>& info() const noexcept { return info_; }
  /// \brief Settings in use (mutable between solves).
  BoxQpSettings<Scalar>& settings() noexcept { return settings_; }
  /// \brief Number of variables n.
  Index size() const noexcept { return n_; }

  /// \brief Solve `H_ff Y = B` in place with the factor of the last free block.
  /// \param[in,out] b `free_count() x k` block (rows ordered as `free_index`)
  /// Requires a converged (or MaxIterations / LineSearchFailed) solve with free_count() > 0.
  template <typename Derived>
  void solve_free_in_place(Eigen::MatrixBase<Derived>& b) const {
    assert(b.rows() == free_count_);
    for (Index c = 0; c < b.cols(); ++c) {
      auto col = b.col(c);
      triangular_solves(col);
    }
  }
  /// \brief Rvalue overload of solve_free_in_place() so that blocks can be passed.
  template <typename Derived>
  void solve_free_in_place(Eigen::MatrixBase<Derived>&& b) const {
    solve_free_in_place(b);
  }

 private:
  template <typename DH, typename DG, typename DX>
  static Scalar objective(const Eigen::MatrixBase<DH>& h, const Eigen::MatrixBase<DG>& g,
                          const Eigen::MatrixBase<DX>& x) {
    // 0.5 x'Hx + g'x with the lower triangle of H only.
    Scalar q(0);
    for (Index j = 0; j < x.size(); ++j) {
      Scalar s = Scalar(0.5) * h.coeff(j, j) * x.coeff(j);
      for (Index i = j + 1; i < x.size(); ++i) s += h.coeff(i, j) * x.coeff(i);
      q += x.coeff(j) * s + g.coeff(j) * x.coeff(j);
    }
    return q;
  }

  // n = 1 in closed form (see the file comment); x_ holds the projected x0.
  const BoxQpInfo<Scalar>& solve_scalar(Scalar h, Scalar g, Scalar lb, Scalar ub) {
    const auto clamped_at = [&](Scalar x) {
      const Scalar grad = g + h * x;
      return (x == lb && grad > Scalar(0)) || (x == ub && grad < Scalar(0));
    };
    BoxQpResult result;
    info_.iterations = 1;
    free_count_ = 1;
    if (clamped_at(x_(0))) {
      result = BoxQpResult::AllClamped;
      free_count_ = 0;
    } else if (!(h > Scalar(8) * std::numeric_limits<Scalar>::epsilon() * std::abs(h))) {
      result = BoxQpResult::NotPositiveDefinite;  // the factorisation's test, factor_free()
    } else {
      const Scalar x = std::min(ub, std::max(lb, -g / h));
      if (!std::isfinite(x)) {
        result = BoxQpResult::NoDescent;  // -g/h overflowed with an unbounded side
      } else {
        chol_(0, 0) = std::sqrt(h);
        info_.factorizations = 1;
        x_(0) = x;
        if (clamped_at(x)) {
          result = BoxQpResult::AllClamped;
          free_count_ = 0;
        } else {
          result = BoxQpResult::SmallGradient;
          info_.gradient_norm = std::abs(g + h * x);
        }
      }
    }
    clamped_(0) = free_count_ == 0;
    free_(0) = free_count_ == 1;
    index_(0) = 0;
    info_.result = result;
    info_.status = to_status(result);
    info_.value = (Scalar(0.5) * h * x_(0) + g) * x_(0);
    info_.free_count = free_count_;
    return info_;
  }

  // In-place Cholesky of H_ff, packed into the leading nf x nf block of chol_ (lower).
  template <typename DH>
  bool factor_free(const Eigen::MatrixBase<DH>& h) {
    const Index nf = free_count_;
    Scalar scale = std::numeric_limits<Scalar>::min();
    for (Index j = 0; j < nf; ++j) scale = std::max(scale, Scalar(std::abs(h.coeff(index_(j), index_(j)))));
    const Scalar floor = Scalar(8) * std::numeric_limits<Scalar>::epsilon() * scale;
    for (Index j = 0; j < nf; ++j) {
      Scalar d = h.coeff(index_(j), index_(j));
      for (Index p = 0; p < j; ++p) d -= chol_(j, p) * chol_(j, p);
      if (!(d > floor)) return false;
      const Scalar ljj = std::sqrt(d);
      chol_(j, j) = ljj;
      for (Index i = j + 1; i < nf; ++i) {
        // lower triangle of h: row max, column min of the original indices
        const Index a = std::max(index_(i), index_(j)), b = std::min(index_(i), index_(j));
        Scalar s = h.coeff(a, b);
        for (Index p = 0; p < j; ++p) s -= chol_(i, p) * chol_(j, p);
        chol_(i, j) = s / ljj;
      }
    }
    return true;
  }

  template <typename Derived>
  void triangular_solves(Derived& b) const {
    const Index nf = free_count_;
    for (Index i = 0; i < nf; ++i) {  // L y = b
      Scalar s = b(i);
      for (Index p = 0; p < i; ++p) s -= chol_(i, p) * b(p);
      b(i) = s / chol_(i, i);
    }
    for (Index i = nf - 1; i >= 0; --i) {  // L' x = y
      Scalar s = b(i);
      for (Index p = i + 1; p < nf; ++p) s -= chol_(p, i) * b(p);
      b(i) = s / chol_(i, i);
    }
  }

  void packed_solve(Vector& r) const { triangular_solves(r); }

  BoxQpSettings<Scalar> settings_;
  Index n_;
  Vector x_, grad_, search_, trial_, hx_, rhs_;
  Mask free_, old_clamped_, clamped_;
  Eigen::Matrix<Index, NU, 1> index_;
  Matrix chol_;
  Index free_count_ = 0;
  BoxQpInfo<Scalar> info_;
};

}  // namespace rtoc
