#pragma once
/// \file
/// \brief `rtoc::NmpcOcp`: the nonlinear optimal-control problem solved by `rtoc::RtiNmpc`
/// (and, through ext/ipopt, by Ipopt):
/// ```
///   min   sum_{k<N} l_k(x_k, u_k) + l_N(x_N)  + soft-constraint penalties
///   s.t.  x_0 = x̂ (the measurement),   x_{k+1} = F(x_k, u_k)       (F: Rk4 or Euler of the model)
///         lbu <= u_k <= ubu                                          k = 0..N-1 (hard)
///         lbx <= x_k <= ubx                                          k = 1..N-1
///         lbx_terminal <= x_N <= ubx_terminal
///         lg <= C x_k + D u_k <= ug                                  k = 0..N-1 (NG rows)
///         lg_terminal <= C_terminal x_N <= ug_terminal               (the same NG rows at N)
///         h(x_k, u_k) <= 0                                           k = 0..N-1 (NH rows, `path`)
/// ```
/// State bounds are in ambient coordinates, on entries that are vector-space coordinates
/// of the manifold (`Manifold::tangent_index(i) >= 0`): positions and velocities of the
/// quadrotor, not its quaternion (a bound there is InvalidInput).
///
/// Softening: a row is soft when its L1 weight `soft_l1_*` or L2 weight `soft_l2_*` is
/// positive; both of its sides then pay `l1 s + 0.5 l2 s^2` on the violation `s >= 0`
/// (the QP's soft constraints, qp/ocp_qp.hpp). An L1 weight above the row's multiplier
/// makes the penalty exact (the soft solution equals the hard one when that is feasible).
/// Inputs are always hard (actuator limits).
///
/// Path constraint concept (`NoPathConstraint` is the default, nh = 0):
/// \code
///   struct MyPath {
///     static constexpr int nh = ...;                     // rows, fixed or Dynamic
///     Index size() const;                                 // run-time nh
///     void eval(const State& x, const Input& u, Vec<nh>& h,
///               Mat<nh, nx>& hx, Mat<nh, nu>& hu) const;  // h(x,u) and its ambient Jacobians
///   };
/// \endcode
/// The problem is a plain aggregate of members with neutral defaults (no constraints,
/// no soft rows); `RtiNmpc` copies it at construction and gives mutable access to it.

#include <Eigen/Core>
#include <cmath>
#include <limits>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief The empty path constraint (nh = 0).
template <typename Scalar, int NX, int NU>
struct NoPathConstraint {
  static constexpr int nh = 0;                      ///< no rows
  Index size() const noexcept { return 0; }         ///< 0
  /// \brief Does nothing (all outputs are empty).
  void eval(const Vec<Scalar, NX>&, const Vec<Scalar, NU>&, Vec<Scalar, 0>&, Mat<Scalar, 0, NX>&,
            Mat<Scalar, 0, NU>&) const noexcept {}
};

/// \brief Nonlinear OCP for RTI / SQP (see file comment).
/// \tparam Integrator_ `Rk4<Model>` or `Euler<Model>`
/// \tparam Cost_       a cost satisfying the concept of ddp/quadratic_cost.hpp
/// \tparam NG_         linear rows `C x + D u` per stage (0 for none, or Dynamic)
/// \tparam Path_       path constraint `h(x, u) <= 0` (see file comment)
template <typename Integrator_, typename Cost_, int NG_ = 0,
          typename Path_ = NoPathConstraint<typename Integrator_::Scalar, Integrator_::NX, Integrator_::NU>>
struct NmpcOcp {
  using Integrator = Integrator_;                   ///< discrete dynamics type
  using Cost = Cost_;                               ///< cost type
  using Path = Path_;                               ///< path-constraint type
  using Scalar = typename Integrator::Scalar;       ///< float or double
  using Manifold = typename Integrator::Manifold;   ///< state manifold
  static constexpr int NX = Integrator::NX;         ///< ambient state size (or Dynamic)
  static constexpr int NU = Integrator::NU;         ///< input size (or Dynamic)
  static constexpr int NG = NG_;                    ///< linear rows per stage (or Dynamic)
  static constexpr int NH = Path::nh;               ///< path-constraint rows (or Dynamic)
  using State = typename Integrator::State;         ///< nx
  using Input = typename Integrator::Input;         ///< nu
  using RowVec = Vec<Scalar, NG>;                   ///< one value per linear row (ng)
  using PathVec = Vec<Scalar, NH>;                  ///< one value per path row (nh)

  Integrator integrator;  ///< discrete dynamics (owns the model and dt)
  Cost cost;              ///< running and terminal cost
  Path path{};            ///< nonlinear path constraint h(x, u) <= 0
  static constexpr Index ng0 = (NG == Dynamic ? 0 : NG);  ///< initial row count (Dynamic NG: assign
                                                          ///< C, D, lg, ug, ... with the run-time rows)

  Input lbu = inf_vec<Input>(integrator.input_dim(), -1);  ///< input lower bound, -inf = none
  Input ubu = inf_vec<Input>(integrator.input_dim(), 1);   ///< input upper bound, +inf = none
  State lbx = inf_vec<State>(integrator.state_dim(), -1);  ///< state lower bound at k = 1..N-1
  State ubx = inf_vec<State>(integrator.state_dim(), 1);   ///< state upper bound at k = 1..N-1
  State lbx_terminal = inf_vec<State>(integrator.state_dim(), -1);  ///< state lower bound at N
  State ubx_terminal = inf_vec<State>(integrator.state_dim(), 1);   ///< state upper bound at N
  Mat<Scalar, NG, NX> C = Mat<Scalar, NG, NX>::Zero(ng0, integrator.state_dim());  ///< rows, state part
  Mat<Scalar, NG, NU> D = Mat<Scalar, NG, NU>::Zero(ng0, integrator.input_dim());  ///< rows, input part
  RowVec lg = inf_vec<RowVec>(ng0, -1);  ///< rows lower bound, k < N
  RowVec ug = inf_vec<RowVec>(ng0, 1);   ///< rows upper bound, k < N
  Mat<Scalar, NG, NX> C_terminal = Mat<Scalar, NG, NX>::Zero(ng0, integrator.state_dim());  ///< rows at N
  RowVec lg_terminal = inf_vec<RowVec>(ng0, -1);  ///< terminal rows lower bound
  RowVec ug_terminal = inf_vec<RowVec>(ng0, 1);   ///< terminal rows upper bound
  State soft_l1_x = State::Zero(integrator.state_dim());  ///< L1 weights of the state bounds (0 = hard)
  State soft_l2_x = State::Zero(integrator.state_dim());  ///< L2 weights of the state bounds
  RowVec soft_l1_g = RowVec::Zero(ng0);                     ///< L1 weights of the linear rows
  RowVec soft_l2_g = RowVec::Zero(ng0);                     ///< L2 weights of the linear rows
  PathVec soft_l1_h = PathVec::Zero(path.size());          ///< L1 weights of the path rows
  PathVec soft_l2_h = PathVec::Zero(path.size());          ///< L2 weights of the path rows

  /// \brief Run-time number of linear rows (C.rows()).
  Index rows() const noexcept { return C.rows(); }

  /// \brief Success, or InvalidInput for: a step length dt that is not finite and positive
  /// (the integrator asserts it; release builds would integrate with it), NaN/crossed
  /// bounds, a finite bound on a non-vector-space state entry (quaternion), non-finite
  /// rows, negative or non-finite soft weights, or bad cost data. No allocation for fixed sizes.
  Status validate(Index horizon) const {
    const Scalar dt = integrator.dt();
    if (!(dt > Scalar(0)) || !std::isfinite(dt)) return Status::InvalidInput;
    if (!bounds_ok(lbu, ubu) || !bounds_ok(lbx, ubx) || !bounds_ok(lbx_terminal, ubx_terminal) ||
        !bounds_ok(lg, ug) || !bounds_ok(lg_terminal, ug_terminal))
      return Status::InvalidInput;
    for (Index i = 0; i < lbx.size(); ++i) {
      if (Manifold::tangent_index(i) >= 0) continue;
      if (std::isfinite(lbx(i)) || std::isfinite(ubx(i)) || std::isfinite(lbx_terminal(i)) ||
          std::isfinite(ubx_terminal(i)) || soft_l1_x(i) != 0 || soft_l2_x(i) != 0)
        return Status::InvalidInput;
    }
    const Index g = C.rows();
    if (D.rows() != g || C_terminal.rows() != g || lg.size() != g || ug.size() != g || lg_terminal.size() != g ||
        ug_terminal.size() != g || soft_l1_g.size() != g || soft_l2_g.size() != g ||
        soft_l1_h.size() != path.size() || soft_l2_h.size() != path.size())
      return Status::InvalidInput;
    if (!all_finite(C) || !all_finite(D) || !all_finite(C_terminal)) return Status::InvalidInput;
    if (!weights_ok(soft_l1_x) || !weights_ok(soft_l2_x) || !weights_ok(soft_l1_g) || !weights_ok(soft_l2_g) ||
        !weights_ok(soft_l1_h) || !weights_ok(soft_l2_h))
      return Status::InvalidInput;
    return cost.validate(horizon);
  }

 private:
  template <typename V>
  static V inf_vec(Index n, int sign) {
    return V::Constant(n, Scalar(sign) * std::numeric_limits<Scalar>::infinity());
  }
  template <typename V>
  static bool bounds_ok(const V& lb, const V& ub) {
    if (!bounds_ordered(lb, ub)) return false;
    for (Index i = 0; i < lb.size(); ++i)
      if (lb(i) == std::numeric_limits<Scalar>::infinity() || ub(i) == -std::numeric_limits<Scalar>::infinity())
        return false;
    return true;
  }
  template <typename V>
  static bool weights_ok(const V& w) {
    for (Index i = 0; i < w.size(); ++i)
      if (!(w(i) >= Scalar(0)) || !std::isfinite(w(i))) return false;
    return true;
  }
};

/// \brief Build an NmpcOcp without general rows or path constraint, deducing the types.
template <typename Integrator, typename Cost>
NmpcOcp<Integrator, Cost> make_nmpc_ocp(const Integrator& integrator, const Cost& cost) {
  return NmpcOcp<Integrator, Cost>{integrator, cost};
}

}  // namespace rtoc
