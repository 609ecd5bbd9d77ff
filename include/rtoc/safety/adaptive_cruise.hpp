#pragma once
/// \file
/// \brief Adaptive cruise control benchmark of Ames, Grizzle and Tabuada (CDC 2014;
/// Ames et al., IEEE TAC 62(8) 2017, Sec. IV), as an rtoc model plus its barrier.
///
/// State `x = [v, z]`: ego speed v [m/s], gap z [m] to a lead car at constant speed v0;
/// input u = wheel force [N]:
/// ```
///   vdot = (u - F_r(v)) / m,   F_r(v) = f0 + f1 v + f2 v^2      (rolling + drag)
///   zdot = v0 - v
/// ```
/// Safety (headway T with maximal braking c_d g):
/// ```
///   h(x) = z - T v - 0.5 (v0 - v)^2 / (c_d g)        relative degree 1
///   dh/dx = [-T + (v0 - v)/(c_d g), 1],  d2h/dx2 = diag(-1/(c_d g), 0)
/// ```
/// Input bounds `-c_d m g <= u <= c_a m g`. Defaults are the paper's values.

#include <cmath>

#include "rtoc/core/manifold.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/safety/barrier.hpp"

namespace rtoc::safety_models {

/// \brief ACC model (see file comment).
template <typename S = double>
struct AdaptiveCruise {
  using Scalar = S;                            ///< float or double
  static constexpr int nx = 2;                 ///< state size
  static constexpr int nu = 1;                 ///< input size
  using State = Vec<S, 2>;                     ///< `[v, z]` [m/s, m]
  using Input = Vec<S, 1>;                     ///< wheel force [N]
  using StateJacobian = Mat<S, 2, 2>;          ///< df/dx
  using InputJacobian = Mat<S, 2, 1>;          ///< df/du
  using Manifold = EuclideanManifold<S, 2>;    ///< R^2

  S mass = S(1650);     ///< m [kg]
  S f0 = S(0.1);        ///< [N]
  S f1 = S(5);          ///< [N s/m]
  S f2 = S(0.25);       ///< [N s^2/m^2]
  S v_lead = S(14);     ///< v0 [m/s]
  S v_desired = S(24);  ///< vd [m/s] (for nominal controllers)
  S c_a = S(0.3);       ///< max acceleration / g
  S c_d = S(0.3);       ///< max deceleration / g
  S headway = S(1.8);   ///< T [s]
  S gravity = S(9.81);  ///< g [m/s^2]

  constexpr Index state_dim() const noexcept { return nx; }  ///< 2
  constexpr Index input_dim() const noexcept { return nu; }  ///< 1

  /// \brief Rolling resistance and drag F_r(v) [N].
  S resistance(S v) const noexcept { return f0 + f1 * v + f2 * v * v; }

  /// \brief Continuous dynamics `[vdot, zdot] = [(u - F_r(v)) / m, v0 - v]`.
  void f(const State& x, const Input& u, State& xdot) const noexcept {
    xdot(0) = (u(0) - resistance(x(0))) / mass;
    xdot(1) = v_lead - x(0);
  }
  /// \brief Analytic Jacobians `fx = [-(f1 + 2 f2 v)/m, 0; -1, 0]`, `fu = [1/m; 0]`.
  void jacobians(const State& x, const Input&, StateJacobian& fx, InputJacobian& fu) const noexcept {
    fx << -(f1 + S(2) * f2 * x(0)) / mass, S(0), S(-1), S(0);
    fu << S(1) / mass, S(0);
  }

  /// \brief Barrier h(x) with gradient and Hessian (file comment).
  S barrier(const State& x, State& grad, SqMat<S, 2>& hess) const noexcept {
    const S cg = c_d * gravity, dv = v_lead - x(0);
    grad << -headway + dv / cg, S(1);
    hess << -S(1) / cg, S(0), S(0), S(0);
    return x(1) - headway * x(0) - S(0.5) * dv * dv / cg;
  }

  /// \brief The barrier as an rtoc::Barrier (the model must outlive it).
  Barrier<S, 2> make_barrier() const {
    return Barrier<S, 2>::user(
        [](const void* ctx, const State& x, State& grad, SqMat<S, 2>& hess) -> S {
          return static_cast<const AdaptiveCruise*>(ctx)->barrier(x, grad, hess);
        },
        this);
  }
  /// \brief Input lower bound -c_d m g [N].
  Input u_min() const { return Input::Constant(-c_d * mass * gravity); }
  /// \brief Input upper bound c_a m g [N].
  Input u_max() const { return Input::Constant(c_a * mass * gravity); }
};

}  // namespace rtoc::safety_models
