#pragma once
/// \file
/// \brief Cart-pole: a point-mass pole on a massless rod, hinged on a cart on a rail.
///
/// State `x = [p, theta, pdot, thetadot]` (theta = 0 hanging down, pi upright),
/// input `u` = horizontal force on the cart [N]. With s = sin(theta), c = cos(theta),
/// D = m_c + m_p s^2 (Lagrange's equations of the cart-pole):
/// ```
///   pdd     = (u + m_p s (l thd^2 + g c)) / D
///   thetadd = (-u c - m_p l thd^2 s c - (m_c + m_p) g s) / (l D)
/// ```
/// Energy `E = 0.5 (m_c + m_p) pd^2 + m_p l c pd thd + 0.5 m_p l^2 thd^2 - m_p g l c`
/// is conserved for u = 0. Jacobians are analytic (derivation in docs/models.md).

#include <cmath>

#include "rtoc/core/manifold.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc::models {

/// \brief Cart-pole model (see file comment).
/// \tparam S float or double
template <typename S = double>
struct CartPole {
  using Scalar = S;                            ///< float or double
  static constexpr int nx = 4;                 ///< state size
  static constexpr int nu = 1;                 ///< input size
  using State = Vec<S, 4>;                     ///< `[p, theta, pdot, thetadot]` [m, rad, m/s, rad/s]
  using Input = Vec<S, 1>;                     ///< cart force [N]
  using StateJacobian = Mat<S, 4, 4>;          ///< df/dx
  using InputJacobian = Mat<S, 4, 1>;          ///< df/du
  using Manifold = EuclideanManifold<S, 4>;    ///< R^4

  S cart_mass = S(1.0);    ///< m_c [kg], > 0
  S pole_mass = S(0.1);    ///< m_p [kg], > 0
  S pole_length = S(0.5);  ///< l [m], hinge to point mass, > 0
  S gravity = S(9.81);     ///< g [m/s^2]

  constexpr Index state_dim() const noexcept { return nx; }  ///< 4
  constexpr Index input_dim() const noexcept { return nu; }  ///< 1

  /// \brief True when all parameters are finite and masses/length positive.
  bool valid() const noexcept {
    return cart_mass > S(0) && pole_mass > S(0) && pole_length > S(0) && std::isfinite(cart_mass) &&
           std::isfinite(pole_mass) && std::isfinite(pole_length) && std::isfinite(gravity);
  }

  /// \brief Continuous dynamics `xdot = f(x, u)`.
  void f(const State& x, const Input& u, State& xdot) const noexcept {
    f_sc(x, u, std::sin(x(1)), std::cos(x(1)), xdot);
  }

  /// \brief Analytic Jacobians `fx = df/dx` (4x4), `fu = df/du` (4x1).
  void jacobians(const State& x, const Input& u, StateJacobian& fx, InputJacobian& fu) const noexcept {
    jacobians_sc(x, u, std::sin(x(1)), std::cos(x(1)), fx, fu);
  }

  /// \brief `f` and `jacobians` in one call, sharing sin(theta) and cos(theta) (the
  /// integrators use it when a model has it; the same values, bit for bit).
  void f_and_jacobians(const State& x, const Input& u, State& xdot, StateJacobian& fx,
                       InputJacobian& fu) const noexcept {
    const S s = std::sin(x(1)), c = std::cos(x(1));
    f_sc(x, u, s, c, xdot);
    jacobians_sc(x, u, s, c, fx, fu);
  }

  /// \brief Total mechanical energy (conserved for u = 0), potential zero at the hinge.
  S energy(const State& x) const noexcept {
    const S mc = cart_mass, mp = pole_mass, l = pole_length, g = gravity;
    const S c = std::cos(x(1)), pd = x(2), thd = x(3);
    return S(0.5) * (mc + mp) * pd * pd + mp * l * c * pd * thd + S(0.5) * mp * l * l * thd * thd -
           mp * g * l * c;
  }

 private:
  void f_sc(const State& x, const Input& u, S s, S c, State& xdot) const noexcept {
    const S mc = cart_mass, mp = pole_mass, l = pole_length, g = gravity;
    const S thd = x(3);
    const S d = mc + mp * s * s;
    xdot(0) = x(2);
    xdot(1) = thd;
    xdot(2) = (u(0) + mp * s * (l * thd * thd + g * c)) / d;
    xdot(3) = (-u(0) * c - mp * l * thd * thd * s * c - (mc + mp) * g * s) / (l * d);
  }

  void jacobians_sc(const State& x, const Input& u, S s, S c, StateJacobian& fx, InputJacobian& fu) const noexcept {
    const S mc = cart_mass, mp = pole_mass, l = pole_length, g = gravity;
    const S thd = x(3);
    const S d = mc + mp * s * s;
    const S dd = S(2) * mp * s * c;  // dD/dtheta
    const S n1 = u(0) + mp * s * (l * thd * thd + g * c);
    const S n1_th = mp * l * c * thd * thd + mp * g * (c * c - s * s);
    const S n1_thd = S(2) * mp * l * s * thd;
    const S n2 = -u(0) * c - mp * l * thd * thd * s * c - (mc + mp) * g * s;
    const S n2_th = u(0) * s - mp * l * thd * thd * (c * c - s * s) - (mc + mp) * g * c;
    const S n2_thd = -S(2) * mp * l * thd * s * c;
    fx.setZero();
    fx(0, 2) = S(1);
    fx(1, 3) = S(1);
    fx(2, 1) = (n1_th * d - n1 * dd) / (d * d);
    fx(2, 3) = n1_thd / d;
    fx(3, 1) = (n2_th * d - n2 * dd) / (l * d * d);
    fx(3, 3) = n2_thd / (l * d);
    fu(0) = S(0);
    fu(1) = S(0);
    fu(2) = S(1) / d;
    fu(3) = -c / (l * d);
  }
};

}  // namespace rtoc::models
