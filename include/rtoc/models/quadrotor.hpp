#pragma once
/// \file
/// \brief 13-state quadrotor with 4 rotor thrusts ("+" rotor layout, mixer below).
///
/// State `x = [p(3) world, q(4) = (w,x,y,z) body->world, v(3) world, w(3) body]`,
/// input `u = [T1..T4]` rotor thrusts [N]. Wrench from thrusts:
/// ```
///   [Fz; Mx; My; Mz] = [[ 1,  1,  1,  1],
///                       [ 0, -L,  0,  L],
///                       [ L,  0, -L,  0],
///                       [-c,  c, -c,  c]] u        (c = k_m / k_f)
///   pdot = v
///   qdot = 0.5 q ⊗ (0, w)
///   vdot = R(q) (0, 0, Fz) / m - (0, 0, g) + F_ext / m
///   wdot = J^-1 (M - w × J w)
/// ```
/// with `R(q)` the rotation matrix of `q` (core/quaternion.hpp) and `F_ext` a constant
/// world-frame force on the centre of mass (`external_force`, zero by default: wind or a
/// known disturbance in a simulated plant; it does not enter the Jacobians). The state lives on
/// `RigidBodyManifold` (tangent size 12); integrators renormalise `q` after a step.
/// Jacobians are analytic (derivation in docs/models.md).

#include <Eigen/Geometry>
#include <cmath>

#include "rtoc/core/manifold.hpp"
#include "rtoc/core/quaternion.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc::models {

/// \brief Quadrotor rigid body (see file comment).
/// \tparam S float or double
template <typename S = double>
struct Quadrotor {
  using Scalar = S;                            ///< float or double
  static constexpr int nx = 13;                ///< ambient state size
  static constexpr int nu = 4;                 ///< input size (rotor thrusts)
  using State = Vec<S, 13>;                    ///< `[p(3), q(4), v(3), w(3)]` (see file comment)
  using Input = Vec<S, 4>;                     ///< rotor thrusts T1..T4 [N]
  using StateJacobian = Mat<S, 13, 13>;        ///< df/dx (ambient)
  using InputJacobian = Mat<S, 13, 4>;         ///< df/du (ambient)
  using Manifold = RigidBodyManifold<S>;       ///< tangent size 12
  using V3 = Vec<S, 3>;                        ///< 3-vector

  S mass = S(1.5);                                  ///< m [kg], > 0
  S gravity = S(9.81);                              ///< g [m/s^2]
  V3 inertia = V3(S(0.029), S(0.029), S(0.055));    ///< diag(J) [kg m^2], > 0
  S arm_length = S(0.175);                          ///< L [m], rotor to centre
  S yaw_coefficient = S(0.01);                      ///< c = k_m / k_f [m]
  V3 external_force = V3::Zero();                   ///< F_ext, world frame, on the centre of mass [N]

  constexpr Index state_dim() const noexcept { return nx; }  ///< 13
  constexpr Index input_dim() const noexcept { return nu; }  ///< 4

  /// \brief True when all parameters (external_force included) are finite and mass, inertia,
  /// arm positive.
  bool valid() const noexcept {
    return mass > S(0) && std::isfinite(mass) && std::isfinite(gravity) &&
           (inertia.array() > S(0)).all() && inertia.allFinite() && arm_length > S(0) &&
           std::isfinite(arm_length) && std::isfinite(yaw_coefficient) && external_force.allFinite();
  }

  /// \brief Wrench allocation `[Fz; Mx; My; Mz] = mixer() u`.
  Mat<S, 4, 4> mixer() const noexcept {
    const S l = arm_length, c = yaw_coefficient;
    Mat<S, 4, 4> m;
    m << S(1), S(1), S(1), S(1),
         S(0), -l, S(0), l,
         l, S(0), -l, S(0),
         -c, c, -c, c;
    return m;
  }

  /// \brief Rotor thrust that holds hover: `m g / 4` each.
  Input hover_input() const noexcept { return Input::Constant(mass * gravity / S(4)); }

  /// \brief Hover state at position `p` (identity attitude, at rest).
  State hover_state(const V3& p = V3::Zero()) const noexcept {
    State x = State::Zero();
    x.template head<3>() = p;
    x(3) = S(1);
    return x;
  }

  /// \brief Continuous dynamics `xdot = f(x, u)`.
  void f(const State& x, const Input& u, State& xdot) const noexcept {
    const Quat<S> q = x.template segment<4>(3);
    const V3 w = x.template tail<3>();
    const Vec<S, 4> wrench = mixer() * u;
    xdot.template head<3>() = x.template segment<3>(7);
    xdot.template segment<4>(3) = S(0.5) * quat_multiply<S>(q, Quat<S>(S(0), w(0), w(1), w(2)));
    // (F_ext / m added last: with F_ext = 0 the rounding is that of the force-free model.)
    xdot.template segment<3>(7) = (wrench(0) / mass) * thrust_axis(q) + external_force / mass;
    xdot(9) -= gravity;
    const V3 jw = inertia.cwiseProduct(w);
    xdot.template tail<3>() = (wrench.template tail<3>() - w.cross(jw)).cwiseQuotient(inertia);
  }

  /// \brief Analytic Jacobians `fx = df/dx` (13x13), `fu = df/du` (13x4).
  void jacobians(const State& x, const Input& u, StateJacobian& fx, InputJacobian& fu) const noexcept {
    const Quat<S> q = x.template segment<4>(3);
    const S qw = q(0), qx = q(1), qy = q(2), qz = q(3);
    const V3 w = x.template tail<3>();
    const Mat<S, 4, 4> mix = mixer();
    const S fz = mix.row(0).dot(u);
    fx.setZero();
    fu.setZero();
    // pdot = v
    fx.template block<3, 3>(0, 7).setIdentity();
    // qdot = 0.5 R((0,w)) q = 0.5 L(q) (0, w)
    fx.template block<4, 4>(3, 3) = S(0.5) * quat_right<S>(Quat<S>(S(0), w(0), w(1), w(2)));
    fx.template block<4, 3>(3, 10) = S(0.5) * quat_left<S>(q).template rightCols<3>();
    // vdot = (Fz/m) r3(q) - g e3, r3 = third column of R(q)
    Mat<S, 3, 4> dr3;
    dr3 << S(2) * qy, S(2) * qz, S(2) * qw, S(2) * qx,
           -S(2) * qx, -S(2) * qw, S(2) * qz, S(2) * qy,
           S(0), -S(4) * qx, -S(4) * qy, S(0);
    fx.template block<3, 4>(7, 3) = (fz / mass) * dr3;
    fu.template block<3, 4>(7, 0) = (thrust_axis(q) / mass) * mix.row(0);
    // wdot = J^-1 (M - w x J w): d/dw = J^-1 (skew(J w) - skew(w) J)
    const V3 jw = inertia.cwiseProduct(w);
    const SqMat<S, 3> dw = skew<S>(jw) - skew<S>(w) * inertia.asDiagonal();
    fx.template block<3, 3>(10, 10) = inertia.cwiseInverse().asDiagonal() * dw;
    fu.template block<3, 4>(10, 0) = inertia.cwiseInverse().asDiagonal() * mix.template bottomRows<3>();
  }

  /// \brief `out = fx * m` for a state Jacobian `fx` of this model, skipping its
  /// structural zeros: rows 0..2 are `[0 0 I 0]` (pdot = v), rows 3..6 touch the
  /// quaternion and rate columns, rows 7..9 the quaternion, rows 10..12 the rates.
  /// About 650 instead of 2197 multiply-adds for a 13x13 `m` (used by Rk4).
  /// \param[in]  fx  13 x 13 Jacobian from `jacobians()`
  /// \param[in]  m   13 x k
  /// \param[out] out 13 x k (must not alias m)
  template <int K>
  static void jacobian_product(const StateJacobian& fx, const Mat<S, 13, K>& m, Mat<S, 13, K>& out) noexcept {
    out.template topRows<3>() = m.template middleRows<3>(7);
    out.template middleRows<4>(3).noalias() = fx.template block<4, 4>(3, 3) * m.template middleRows<4>(3);
    out.template middleRows<4>(3).noalias() += fx.template block<4, 3>(3, 10) * m.template bottomRows<3>();
    out.template middleRows<3>(7).noalias() = fx.template block<3, 4>(7, 3) * m.template middleRows<4>(3);
    out.template bottomRows<3>().noalias() = fx.template block<3, 3>(10, 10) * m.template bottomRows<3>();
  }

 private:
  /// Third column of R(q): the body z axis in the world frame.
  static V3 thrust_axis(const Quat<S>& q) noexcept {
    return V3(S(2) * (q(1) * q(3) + q(0) * q(2)), S(2) * (q(2) * q(3) - q(0) * q(1)),
              S(1) - S(2) * (q(1) * q(1) + q(2) * q(2)));
  }
};

}  // namespace rtoc::models
