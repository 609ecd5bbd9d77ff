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

  /// \brief Curvature of f at a point: the nonzero second derivatives of pdd (`f2`) and
  /// thetadd (`f3`) in (theta, thd, u), in the order (tt, tw, tu, ww); all others are 0
  /// (f0, f1 are linear, f is affine in u and does not depend on p or pdot).
  struct Curvature {
    S f2[4] = {S(0), S(0), S(0), S(0)};  ///< d^2 pdd / d(theta, thd, u)^2: tt, tw, tu, ww
    S f3[4] = {S(0), S(0), S(0), S(0)};  ///< d^2 thetadd / d(theta, thd, u)^2: tt, tw, tu, ww
  };

  /// \brief `f_and_jacobians` that also records the curvature at (x, u) (the same values
  /// of xdot, fx and fu, bit for bit), for `hessian_contraction(curvature, a, h)`: the
  /// integrators record it once per linearisation and contract it in every backward pass.
  void f_and_jacobians(const State& x, const Input& u, State& xdot, StateJacobian& fx, InputJacobian& fu,
                       Curvature& k) const noexcept {
    const S s = std::sin(x(1)), c = std::cos(x(1));
    f_sc(x, u, s, c, xdot);
    const Terms t = terms(x, u, s, c);
    jacobians_from(t, c, fx, fu);
    curvature_from(x, u, s, c, t, k);
  }

  /// \brief `h = sum_i a_i d^2 f_i / dz^2` from a recorded curvature (5 x 5, symmetric).
  void hessian_contraction(const Curvature& k, const State& a, Mat<S, 5, 5>& h) const noexcept {
    h.setZero();
    h(1, 1) = a(2) * k.f2[0] + a(3) * k.f3[0];
    h(1, 3) = h(3, 1) = a(2) * k.f2[1] + a(3) * k.f3[1];
    h(1, 4) = h(4, 1) = a(2) * k.f2[2] + a(3) * k.f3[2];
    h(3, 3) = a(2) * k.f2[3] + a(3) * k.f3[3];
  }

  /// \brief Second derivatives of f contracted with a weight vector:
  /// `h = sum_i a_i d^2 f_i / dz^2`, z = (x, u) (5 x 5, symmetric; used by the integrators'
  /// exact second-order pass). Only pdd and thetadd are nonlinear, in (theta, thd, u);
  /// derivation in docs/models.md.
  void hessian_contraction(const State& x, const Input& u, const State& a, Mat<S, 5, 5>& h) const noexcept {
    const S s = std::sin(x(1)), c = std::cos(x(1));
    Curvature k;
    curvature_from(x, u, s, c, terms(x, u, s, c), k);
    hessian_contraction(k, a, h);
  }

  /// \brief Total mechanical energy (conserved for u = 0), potential zero at the hinge.
  S energy(const State& x) const noexcept {
    const S mc = cart_mass, mp = pole_mass, l = pole_length, g = gravity;
    const S c = std::cos(x(1)), pd = x(2), thd = x(3);
    return S(0.5) * (mc + mp) * pd * pd + mp * l * c * pd * thd + S(0.5) * mp * l * l * thd * thd -
           mp * g * l * c;
  }

 private:
  // One division per evaluation: 1 / (l D), from which 1 / D = l / (l D) (the divider
  // is the slowest unit on this path; ten divisions per evaluation measured ~25 % of an
  // RK4 step with Jacobians and curvature).
  void f_sc(const State& x, const Input& u, S s, S c, State& xdot) const noexcept {
    const S mc = cart_mass, mp = pole_mass, l = pole_length, g = gravity;
    const S thd = x(3);
    const S d = mc + mp * s * s;
    const S ild = S(1) / (l * d), id = l * ild;
    xdot(0) = x(2);
    xdot(1) = thd;
    xdot(2) = (u(0) + mp * s * (l * thd * thd + g * c)) * id;
    xdot(3) = (-u(0) * c - mp * l * thd * thd * s * c - (mc + mp) * g * s) * ild;
  }

  // D, dD/dtheta and the numerators N1, N2 with their first derivatives (file comment),
  // shared by jacobians_sc and hessian_contraction; ild = 1 / (l D), id = 1 / D.
  struct Terms {
    S ild, id, dd, n1, n1_th, n1_thd, n2, n2_th, n2_thd;
  };
  Terms terms(const State& x, const Input& u, S s, S c) const noexcept {
    const S mc = cart_mass, mp = pole_mass, l = pole_length, g = gravity;
    const S thd = x(3);
    Terms t;
    const S d = mc + mp * s * s;
    t.ild = S(1) / (l * d);
    t.id = l * t.ild;
    t.dd = S(2) * mp * s * c;
    t.n1 = u(0) + mp * s * (l * thd * thd + g * c);
    t.n1_th = mp * l * c * thd * thd + mp * g * (c * c - s * s);
    t.n1_thd = S(2) * mp * l * s * thd;
    t.n2 = -u(0) * c - mp * l * thd * thd * s * c - (mc + mp) * g * s;
    t.n2_th = u(0) * s - mp * l * thd * thd * (c * c - s * s) - (mc + mp) * g * c;
    t.n2_thd = -S(2) * mp * l * thd * s * c;
    return t;
  }

  void jacobians_sc(const State& x, const Input& u, S s, S c, StateJacobian& fx, InputJacobian& fu) const noexcept {
    jacobians_from(terms(x, u, s, c), c, fx, fu);
  }

  // d(N / D) = (N' - (N / D) D') / D with N / D = N id.
  void jacobians_from(const Terms& t, S c, StateJacobian& fx, InputJacobian& fu) const noexcept {
    const S id = t.id, ild = t.ild, dd = t.dd;
    fx.setZero();
    fx(0, 2) = S(1);
    fx(1, 3) = S(1);
    fx(2, 1) = (t.n1_th - t.n1 * id * dd) * id;
    fx(2, 3) = t.n1_thd * id;
    fx(3, 1) = (t.n2_th - t.n2 * id * dd) * ild;
    fx(3, 3) = t.n2_thd * ild;
    fu(0) = S(0);
    fu(1) = S(0);
    fu(2) = id;
    fu(3) = -c * ild;
  }

  // Second derivatives of q1 = pdd = N1 / D and q2 = l thetadd = N2 / D (docs/models.md):
  // q_a = (N_a - q D_a) / D, q_ab = (N_ab - q_a D_b - q_b D_a - q D_ab) / D; D depends on
  // theta only; N is linear in u with N1_u = 1, N2_u = -c.
  void curvature_from(const State& x, const Input& u, S s, S c, const Terms& t, Curvature& k) const noexcept {
    const S mc = cart_mass, mp = pole_mass, l = pole_length, g = gravity, w = x(3);
    const S c2 = c * c - s * s;  // cos(2 theta)
    const S id = t.id, d_tt = S(2) * mp * c2;  // d2D/dtheta2
    // second derivatives of N1 = u + mp s (l w^2 + g c) and N2 = -u c - mp l w^2 s c - (mc + mp) g s
    const S n1_tt = -mp * l * w * w * s - S(4) * mp * g * s * c;
    const S n1_tw = S(2) * mp * l * w * c, n1_ww = S(2) * mp * l * s;
    const S n2_tt = u(0) * c + S(4) * mp * l * w * w * s * c + (mc + mp) * g * s;
    const S n2_tw = -S(2) * mp * l * w * c2, n2_ww = -S(2) * mp * l * s * c;
    const S d_t = t.dd;
    const S q1 = t.n1 * id, q2 = t.n2 * id;
    const S q1_t = (t.n1_th - q1 * d_t) * id, q2_t = (t.n2_th - q2 * d_t) * id;
    const S q1_w = t.n1_thd * id, q2_w = t.n2_thd * id;
    const S q1_u = id, q2_u = -c * id;
    const S ild = t.ild;  // thetadd = q2 / l
    k.f2[0] = (n1_tt - S(2) * q1_t * d_t - q1 * d_tt) * id;
    k.f2[1] = (n1_tw - q1_w * d_t) * id;
    k.f2[2] = (-q1_u * d_t) * id;
    k.f2[3] = n1_ww * id;
    k.f3[0] = (n2_tt - S(2) * q2_t * d_t - q2 * d_tt) * ild;
    k.f3[1] = (n2_tw - q2_w * d_t) * ild;
    k.f3[2] = (s - q2_u * d_t) * ild;
    k.f3[3] = n2_ww * ild;
  }
};

}  // namespace rtoc::models
