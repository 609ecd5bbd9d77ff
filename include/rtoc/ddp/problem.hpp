#pragma once
/// \file
/// \brief `rtoc::DdpProblem`: the optimal-control problem solved by `rtoc::IlqrSolver`,
/// ```
///   min_{u_0..u_{N-1}}  sum_{k=0}^{N-1} l_k(x_k, u_k) + l_N(x_N)
///   s.t.  x_{k+1} = F(x_k, u_k)  (F = Rk4 or Euler step of the model),  x_0 given,
///         lower <= u_k <= upper  (optional, +-inf entries mean "unbounded")
/// ```
/// The problem is a plain aggregate: a discretised model (the integrator owns the
/// model and dt), a cost satisfying the concept of ddp/quadratic_cost.hpp, and the
/// input box. The solver copies it at construction; `IlqrSolver::problem()` gives
/// mutable access for new references, weights or bounds between solves (each solve
/// re-validates).

#include <Eigen/Core>
#include <cmath>
#include <limits>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief Discrete-time optimal-control problem for DDP (see file comment).
/// \tparam Integrator_ `rtoc::Rk4<Model>` or `rtoc::Euler<Model>` (anything with their interface)
/// \tparam Cost_       a cost satisfying the concept in ddp/quadratic_cost.hpp
template <typename Integrator_, typename Cost_>
struct DdpProblem {
  using Integrator = Integrator_;               ///< discrete dynamics type
  using Cost = Cost_;                           ///< cost type
  using Scalar = typename Integrator::Scalar;   ///< float or double
  using Input = typename Integrator::Input;     ///< input vector (nu)

  Integrator integrator;  ///< discrete dynamics x+ = F(x, u), with the model and dt
  Cost cost;              ///< running and terminal cost
  /// Input lower bound (nu); -inf = unbounded. Default: unbounded.
  Input lower = Input::Constant(integrator.input_dim(), -std::numeric_limits<Scalar>::infinity());
  /// Input upper bound (nu); +inf = unbounded. Default: unbounded.
  Input upper = Input::Constant(integrator.input_dim(), std::numeric_limits<Scalar>::infinity());

  /// \brief True when at least one bound is finite (the solver then runs box-DDP).
  bool bounded() const noexcept {
    for (Index i = 0; i < lower.size(); ++i)
      if (std::isfinite(lower(i)) || std::isfinite(upper(i))) return true;
    return false;
  }

  /// \brief Success, or InvalidInput for a step length dt that is not finite and positive
  /// (the integrator asserts it; release builds would integrate with it), NaN bounds,
  /// lower > upper, or bad cost data.
  Status validate(Index horizon) const {
    const Scalar dt = integrator.dt();
    if (!(dt > Scalar(0)) || !std::isfinite(dt)) return Status::InvalidInput;
    if (!bounds_ordered(lower, upper)) return Status::InvalidInput;
    return cost.validate(horizon);
  }
};

/// \brief Build a DdpProblem, deducing the types.
template <typename Integrator, typename Cost>
DdpProblem<Integrator, Cost> make_ddp_problem(const Integrator& integrator, const Cost& cost) {
  return DdpProblem<Integrator, Cost>{integrator, cost};
}

/// \brief Build a DdpProblem with an input box.
template <typename Integrator, typename Cost>
DdpProblem<Integrator, Cost> make_ddp_problem(const Integrator& integrator, const Cost& cost,
                                              const typename Integrator::Input& lower,
                                              const typename Integrator::Input& upper) {
  return DdpProblem<Integrator, Cost>{integrator, cost, lower, upper};
}

}  // namespace rtoc
