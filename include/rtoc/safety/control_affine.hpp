#pragma once
/// \file
/// \brief Control-affine view `xdot = f(x) + g(x) u` of any rtoc model affine in u.
///
/// For a model whose dynamics are affine in the input (the cart-pole, the double
/// integrator and the quadrotor are), the drift and the input matrix follow from the
/// model concept (core/dynamics.hpp) without touching the model:
/// ```
///   f(x)     = model.f(x, 0)                  drift            (nx)
///   df/dx(x) = fx from model.jacobians(x, 0)  drift Jacobian   (nx x nx)
///   g(x)     = fu from model.jacobians(x, 0)  input matrix     (nx x nu)
/// ```
/// `g(x) = df/du` is exact because the dynamics are affine in u; the drift Jacobian
/// is what a relative-degree-2 barrier needs for `L_f^2 h` and `L_g L_f h`.
/// Precondition (not checked): the model is affine in u. `is_control_affine_at`
/// offers a numerical check for tests.

#include <Eigen/Core>

#include "rtoc/core/dynamics.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief Control-affine adapter around a model (see file comment).
/// \tparam Model a type satisfying the model concept, affine in its input
template <typename Model>
class ControlAffine {
  static_assert(is_model_v<Model>, "ControlAffine needs a type satisfying the model concept");

 public:
  using Scalar = typename Model::Scalar;                 ///< float or double
  static constexpr int nx = Model::nx;                   ///< state size (or Dynamic)
  static constexpr int nu = Model::nu;                   ///< input size (or Dynamic)
  using State = typename Model::State;                   ///< nx
  using Input = typename Model::Input;                   ///< nu
  using StateJacobian = typename Model::StateJacobian;   ///< nx x nx
  using InputJacobian = typename Model::InputJacobian;   ///< nx x nu

  /// \param[in] model the model (copied); allocates its zero input once
  explicit ControlAffine(const Model& model) : model_(model), u0_(model.input_dim()) {
    u0_.setZero();
  }

  Index state_dim() const noexcept { return model_.state_dim(); }  ///< run-time nx of the model
  Index input_dim() const noexcept { return model_.input_dim(); }  ///< run-time nu of the model
  const Model& model() const noexcept { return model_; }           ///< the wrapped model

  /// \brief Drift, drift Jacobian and input matrix at x (all outputs pre-sized).
  /// \param[in]  x     state (nx)
  /// \param[out] f0    drift f(x) (nx)
  /// \param[out] df0dx drift Jacobian (nx x nx)
  /// \param[out] g     input matrix g(x) (nx x nu)
  void evaluate(const State& x, State& f0, StateJacobian& df0dx, InputJacobian& g) const {
    model_.f(x, u0_, f0);
    model_.jacobians(x, u0_, df0dx, g);
  }

 private:
  Model model_;
  Input u0_;
};

/// \brief Convenience constructor (`auto sys = rtoc::make_control_affine(model);`).
template <typename Model>
ControlAffine<Model> make_control_affine(const Model& model) {
  return ControlAffine<Model>(model);
}

}  // namespace rtoc
