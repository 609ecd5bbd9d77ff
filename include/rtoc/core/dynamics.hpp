#pragma once
/// \file
/// \brief The model concept: what every continuous-time model in rtoc provides.
///
/// \code
/// template <typename S = double>
/// struct MyModel {
///   using Scalar = S;
///   static constexpr int nx = ...;   // ambient state size (or rtoc::Dynamic)
///   static constexpr int nu = ...;   // input size (or rtoc::Dynamic)
///   using State = rtoc::Vec<S, nx>;
///   using Input = rtoc::Vec<S, nu>;
///   using StateJacobian = rtoc::Mat<S, nx, nx>;
///   using InputJacobian = rtoc::Mat<S, nx, nu>;
///   using Manifold = ...;            // optional; default rtoc::EuclideanManifold<S, nx>
///   Index state_dim() const;         // run-time nx
///   Index input_dim() const;         // run-time nu
///   void f(const State& x, const Input& u, State& xdot) const;          // xdot = f(x, u)
///   void jacobians(const State& x, const Input& u,
///                  StateJacobian& fx, InputJacobian& fu) const;         // df/dx, df/du
///   // optional: out = fx * m skipping the structural zeros of fx (used by Rk4)
///   template <int K> static void jacobian_product(const StateJacobian& fx,
///                                                 const Mat<S, nx, K>& m, Mat<S, nx, K>& out);
///   // optional: f and jacobians in one call, sharing work (used by Rk4 and Euler;
///   // must give the same values as the two calls)
///   void f_and_jacobians(const State& x, const Input& u, State& xdot,
///                        StateJacobian& fx, InputJacobian& fu) const;
///   // optional: h = sum_i a_i d^2 f_i / dz^2, z = (x, u), (nx+nu) x (nx+nu) symmetric
///   // (the integrators' exact second-order pass, DynamicsHessian::Exact of iLQR)
///   void hessian_contraction(const State& x, const Input& u, const State& a,
///                            rtoc::SqMat<S, rtoc::size_add(nx, nu)>& h) const;
///   // optional, with the above: the curvature of f at a point, recorded once per
///   // linearisation by the integrators' taped steps and contracted in every backward
///   // pass (the same xdot, fx, fu as f_and_jacobians; the same h as the point form)
///   struct Curvature { ... };
///   void f_and_jacobians(const State& x, const Input& u, State& xdot, StateJacobian& fx,
///                        InputJacobian& fu, Curvature& c) const;
///   void hessian_contraction(const Curvature& c, const State& a,
///                            rtoc::SqMat<S, rtoc::size_add(nx, nu)>& h) const;
/// };
/// \endcode
/// Jacobians are analytic and in ambient coordinates; `rtoc::Rk4` chains them into
/// exact discrete sensitivities and maps them to the tangent space of `Manifold`.
/// Preconditions: `x`, `u` finite and of the model's sizes; outputs pre-sized.

#include <type_traits>

#include "rtoc/core/manifold.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

namespace detail {
template <typename M, typename = void>
struct is_model : std::false_type {};
template <typename M>
struct is_model<M, std::void_t<typename M::Scalar, typename M::State, typename M::Input,
                               typename M::StateJacobian, typename M::InputJacobian,
                               decltype(M::nx), decltype(M::nu),
                               decltype(std::declval<const M&>().f(
                                   std::declval<const typename M::State&>(),
                                   std::declval<const typename M::Input&>(),
                                   std::declval<typename M::State&>())),
                               decltype(std::declval<const M&>().jacobians(
                                   std::declval<const typename M::State&>(),
                                   std::declval<const typename M::Input&>(),
                                   std::declval<typename M::StateJacobian&>(),
                                   std::declval<typename M::InputJacobian&>()))>>
    : std::true_type {};
}  // namespace detail

/// \brief True when `M` satisfies the model concept documented above.
template <typename M>
inline constexpr bool is_model_v = detail::is_model<M>::value;

}  // namespace rtoc
