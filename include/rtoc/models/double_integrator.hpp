#pragma once
/// \file
/// \brief D-dimensional double integrator: `pdd = u`.
///
/// State `x = [p (D), v (D)]`, input `u` (D) = acceleration; `xdot = [v; u]`,
/// `fx = [0 I; 0 0]`, `fu = [0; I]`. `D` may be `rtoc::Dynamic` (then the
/// constructor takes the dimension), which makes it the test model for fixed vs
/// Dynamic sizes.

#include <cassert>

#include "rtoc/core/manifold.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc::models {

/// \brief Double integrator in D dimensions.
/// \tparam S float or double
/// \tparam D spatial dimension, fixed (>= 1) or Dynamic
template <typename S = double, int D = 1>
struct DoubleIntegrator {
  using Scalar = S;                              ///< float or double
  static constexpr int dim = D;                  ///< spatial dimension D (or Dynamic)
  static constexpr int nx = size_mul(2, D);      ///< state size 2D (or Dynamic)
  static constexpr int nu = D;                   ///< input size D (or Dynamic)
  using State = Vec<S, nx>;                      ///< `[p (D), v (D)]`
  using Input = Vec<S, nu>;                      ///< acceleration (D)
  using StateJacobian = Mat<S, nx, nx>;          ///< df/dx = [0 I; 0 0]
  using InputJacobian = Mat<S, nx, nu>;          ///< df/du = [0; I]
  using Manifold = EuclideanManifold<S, nx>;     ///< R^2D

  /// \param[in] d dimension (must equal D when D is fixed)
  explicit DoubleIntegrator(Index d = (D == Dynamic ? 1 : D)) : d_(d) {
    assert((D == Dynamic || d == D) && d >= 1 && "DoubleIntegrator: bad dimension");
  }

  Index state_dim() const noexcept { return 2 * d_; }  ///< 2 d
  Index input_dim() const noexcept { return d_; }      ///< d

  /// \brief Continuous dynamics `xdot = [v; u]`.
  void f(const State& x, const Input& u, State& xdot) const noexcept {
    xdot.head(d_) = x.tail(d_);
    xdot.tail(d_) = u;
  }

  /// \brief Constant Jacobians `fx = [0 I; 0 0]` (2d x 2d), `fu = [0; I]` (2d x d).
  void jacobians(const State&, const Input&, StateJacobian& fx, InputJacobian& fu) const noexcept {
    fx.setZero();
    fx.topRightCorner(d_, d_).setIdentity();
    fu.setZero();
    fu.bottomRows(d_).setIdentity();
  }

  /// \brief `h = sum_i a_i d^2 f_i / dz^2 = 0` (3d x 3d): the model is linear.
  void hessian_contraction(const State&, const Input&, const State&,
                           SqMat<S, size_add(nx, nu)>& h) const noexcept {
    h.setZero(3 * d_, 3 * d_);
  }

 private:
  Index d_;
};

}  // namespace rtoc::models
