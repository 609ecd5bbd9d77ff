#pragma once
/// \file
/// \brief The reference NMPC problems of rtoc's examples, tests and benchmarks, in one
/// place so that every figure quoted for them refers to the same problem.
///
/// | problem            | model, dt           | cost (y = [x; u], no factor 1/2)                              | constraints |
/// |--------------------|---------------------|---------------------------------------------------------------|-------------|
/// | `cartpole_ocp`     | CartPole, Rk4, 0.05 | W = diag(10, 10, 1, 1, 0.01), W_N = diag(20, 20, 2, 2)        | \|u\| <= u_max |
/// | `quadrotor_ocp`    | Quadrotor, Rk4, 0.05| W = diag(100,100,100, 10,10,10,10, 1,1,1, 0.1,0.1,0.1, 0.01 x4), W_N = its state part | 0 <= T_i <= 10 N |
///
/// References: the state reference `xref` with zero input (cart-pole) or the hover state
/// at `target` with the hover thrust m g / 4 (quadrotor). The quadrotor weights are those
/// of the NMPC problem statement (on the ambient quaternion, as written there).

#include "rtoc/core/integrator.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/models/quadrotor.hpp"
#include "rtoc/nmpc/least_squares_cost.hpp"
#include "rtoc/nmpc/ocp.hpp"

namespace rtoc::reference {

/// \brief Cost of the cart-pole problem: outputs y = [x (4); u (1)], terminal y_N = x.
template <typename S>
using CartPoleCost = LinearLeastSquaresCost<S, 4, 1, 5, 4>;
/// \brief Type of the cart-pole problem (Rk4 of `models::CartPole`), optionally with
/// NG linear rows and a path constraint.
template <typename S, int NG = 0, typename Path = NoPathConstraint<S, 4, 1>>
using CartPoleOcp = NmpcOcp<Rk4<models::CartPole<S>>, CartPoleCost<S>, NG, Path>;

/// \brief Cart-pole tracking `xref` (table above).
template <typename S, int NG = 0, typename Path = NoPathConstraint<S, 4, 1>>
CartPoleOcp<S, NG, Path> cartpole_ocp(const Vec<S, 4>& xref, S u_max, S dt = S(0.05)) {
  Mat<S, 5, 4> vx = Mat<S, 5, 4>::Zero();
  vx.template topRows<4>().setIdentity();
  Vec<S, 5> vu = Vec<S, 5>::Zero();
  vu(4) = S(1);
  const SqMat<S, 5> w = Vec<S, 5>(S(10), S(10), S(1), S(1), S(0.01)).asDiagonal();
  const SqMat<S, 4> wn = Vec<S, 4>(S(20), S(20), S(2), S(2)).asDiagonal();
  CartPoleCost<S> cost(vx, vu, w, SqMat<S, 4>::Identity(), wn);
  Vec<S, 5> y;
  y << xref, S(0);
  cost.set_reference(0, y);
  cost.set_terminal_reference(xref);
  CartPoleOcp<S, NG, Path> ocp{Rk4<models::CartPole<S>>(models::CartPole<S>{}, dt), cost};
  ocp.lbu(0) = -u_max;
  ocp.ubu(0) = u_max;
  return ocp;
}

/// \brief Cost of the quadrotor problem: outputs y = [x (13); u (4)], terminal y_N = x.
template <typename S>
using QuadrotorCost = LinearLeastSquaresCost<S, 13, 4, 17, 13>;
/// \brief Type of the quadrotor problem (Rk4 of `models::Quadrotor`).
template <typename S>
using QuadrotorOcp = NmpcOcp<Rk4<models::Quadrotor<S>>, QuadrotorCost<S>>;

/// \brief The quadrotor's stage weight diag(W) on [state (13); input (4)].
template <typename S>
Vec<S, 17> quadrotor_weights() {
  Vec<S, 17> w;
  w << S(100), S(100), S(100), S(10), S(10), S(10), S(10), S(1), S(1), S(1), S(0.1), S(0.1), S(0.1), S(0.01),
      S(0.01), S(0.01), S(0.01);
  return w;
}

/// \brief Output reference [hover state at `target`; hover thrust] of the quadrotor problem.
template <typename S>
Vec<S, 17> quadrotor_reference(const models::Quadrotor<S>& quad, const Vec<S, 3>& target) {
  Vec<S, 17> y;
  y << quad.hover_state(target), quad.hover_input();
  return y;
}

/// \brief Quadrotor flying to hover at `target` (table above).
template <typename S>
QuadrotorOcp<S> quadrotor_ocp(const Vec<S, 3>& target, S dt = S(0.05),
                              const models::Quadrotor<S>& quad = models::Quadrotor<S>{}) {
  Mat<S, 17, 13> vx = Mat<S, 17, 13>::Zero();
  vx.template topRows<13>().setIdentity();
  Mat<S, 17, 4> vu = Mat<S, 17, 4>::Zero();
  vu.template bottomRows<4>().setIdentity();
  const Vec<S, 17> wd = quadrotor_weights<S>();
  const SqMat<S, 17> w = wd.asDiagonal();
  const SqMat<S, 13> wn = wd.template head<13>().asDiagonal();
  QuadrotorCost<S> cost(vx, vu, w, SqMat<S, 13>::Identity(), wn);
  const Vec<S, 17> y = quadrotor_reference(quad, target);
  cost.set_reference(0, y);
  cost.set_terminal_reference(y.template head<13>());
  QuadrotorOcp<S> ocp{Rk4<models::Quadrotor<S>>(quad, dt), cost};
  ocp.lbu.setZero();
  ocp.ubu.setConstant(S(10));
  return ocp;
}

}  // namespace rtoc::reference
