#pragma once
/// \file
/// \brief Barrier functions `h(x)` (safe set `{h >= 0}`) with analytic gradient and Hessian.
///
/// Built-in shapes (all closed form, x of size nx):
/// ```
///   half_space(a, b)         h = a'x - b                         grad = a             Hess = 0
///   upper_limit(i, xmax)     h = xmax - x_i                      (half space, a = -e_i)
///   lower_limit(i, xmin)     h = x_i - xmin                      (half space, a =  e_i)
///   ball_obstacle(c, w, r)   h = sum_i w_i (x_i - c_i)^2 - r^2    grad = 2 w.(x - c)   Hess = 2 diag(w)
///   ball_keep_in(c, w, r)    h = r^2 - sum_i w_i (x_i - c_i)^2    (negated)
///   user(fn, ctx)            h, grad, Hess from fn(ctx, x, grad, hess)
/// ```
/// `w` selects (w_i = 1) the position coordinates a ball acts on; other entries 0.
/// Joint/position limits `xmin <= x_i <= xmax` are the pair lower_limit + upper_limit.
/// A `Barrier` is a small value type (no heap, no virtual call); the user shape
/// is a plain function pointer with an opaque context pointer.

#include <Eigen/Core>
#include <cassert>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief Shape of a `Barrier`.
enum class BarrierShape : unsigned char { HalfSpace, Ball, User };

/// \brief Barrier function on an nx-dimensional state (see file comment).
/// \tparam Scalar float or double
/// \tparam NX     state size, fixed or Dynamic
template <typename Scalar, int NX>
struct Barrier {
  using State = Vec<Scalar, NX>;       ///< nx
  using Hessian = SqMat<Scalar, NX>;   ///< nx x nx
  /// User barrier: returns h(x) and writes grad (nx) and hess (nx x nx, symmetric).
  using UserFunction = Scalar (*)(const void* context, const State& x, State& grad, Hessian& hess);

  BarrierShape shape = BarrierShape::HalfSpace;  ///< which formula `evaluate` uses
  State a;           ///< half space: normal a; ball: centre c
  State w;           ///< ball: coordinate weights (1 on the position coordinates)
  Scalar b = 0;      ///< half space: offset b; ball: r^2
  Scalar sign = 1;   ///< ball: +1 obstacle (stay outside), -1 keep-in (stay inside)
  UserFunction fn = nullptr;     ///< user shape only
  const void* context = nullptr; ///< passed to fn

  /// \brief Evaluate h(x), its gradient and Hessian.
  /// \param[in]  x    state (nx)
  /// \param[out] grad dh/dx (nx)
  /// \param[out] hess d2h/dx2 (nx x nx)
  /// \return h(x)
  Scalar evaluate(const State& x, State& grad, Hessian& hess) const {
    switch (shape) {
      case BarrierShape::HalfSpace:
        grad = a;
        hess.setZero();
        return a.dot(x) - b;
      case BarrierShape::Ball: {
        grad = (Scalar(2) * sign) * w.cwiseProduct(x - a);
        hess.setZero();
        hess.diagonal() = (Scalar(2) * sign) * w;
        return sign * ((x - a).cwiseAbs2().dot(w) - b);
      }
      case BarrierShape::User: return fn(context, x, grad, hess);
    }
    return Scalar(0);
  }

  /// \brief h(x) and its gradient only, for the built-in shapes (whose Hessian is
  /// known in closed form: 0 or `2 sign diag(w)`); a user shape must use `evaluate`.
  Scalar evaluate_gradient(const State& x, State& grad) const {
    assert(shape != BarrierShape::User && "evaluate_gradient: user barriers need evaluate()");
    if (shape == BarrierShape::HalfSpace) {
      grad = a;
      return a.dot(x) - b;
    }
    grad = (Scalar(2) * sign) * w.cwiseProduct(x - a);
    return sign * ((x - a).cwiseAbs2().dot(w) - b);
  }

  /// \brief h(x) alone (for checks and logging; for a Dynamic user barrier it
  /// allocates its gradient/Hessian temporaries, so keep it off hot paths).
  Scalar value_at(const State& x) const {
    switch (shape) {
      case BarrierShape::HalfSpace: return a.dot(x) - b;
      case BarrierShape::Ball: return sign * ((x - a).cwiseAbs2().dot(w) - b);
      case BarrierShape::User: {
        State g(x.size());
        Hessian h(x.size(), x.size());
        return fn(context, x, g, h);
      }
    }
    return Scalar(0);
  }

  /// \brief `h = a'x - b`.
  static Barrier half_space(const State& normal, Scalar offset) {
    Barrier br;
    br.shape = BarrierShape::HalfSpace;
    br.a = normal;
    br.w = State::Zero(normal.size());
    br.b = offset;
    return br;
  }
  /// \brief `h = xmax - x_i` (nx given for Dynamic sizes).
  static Barrier upper_limit(Index i, Scalar xmax, Index nx = NX) {
    State n = State::Zero(nx);
    n(i) = Scalar(-1);
    return half_space(n, -xmax);
  }
  /// \brief `h = x_i - xmin`.
  static Barrier lower_limit(Index i, Scalar xmin, Index nx = NX) {
    State n = State::Zero(nx);
    n(i) = Scalar(1);
    return half_space(n, xmin);
  }
  /// \brief `h = sum w_i (x_i - c_i)^2 - r^2` (stay outside the ball).
  static Barrier ball_obstacle(const State& centre, const State& weights, Scalar radius) {
    Barrier br;
    br.shape = BarrierShape::Ball;
    br.a = centre;
    br.w = weights;
    br.b = radius * radius;
    br.sign = Scalar(1);
    return br;
  }
  /// \brief `h = r^2 - sum w_i (x_i - c_i)^2` (stay inside the ball).
  static Barrier ball_keep_in(const State& centre, const State& weights, Scalar radius) {
    Barrier br = ball_obstacle(centre, weights, radius);
    br.sign = Scalar(-1);
    return br;
  }
  /// \brief User-supplied analytic barrier.
  static Barrier user(UserFunction f, const void* ctx, Index nx = NX) {
    Barrier br;
    br.shape = BarrierShape::User;
    br.a = State::Zero(nx);
    br.w = State::Zero(nx);
    br.fn = f;
    br.context = ctx;
    return br;
  }

  /// \brief True when the parameters are finite (and a user function is set).
  bool valid() const noexcept {
    if (shape == BarrierShape::User) return fn != nullptr;
    return all_finite(a) && all_finite(w) && std::isfinite(b);
  }
};

}  // namespace rtoc
