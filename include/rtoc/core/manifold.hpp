#pragma once
/// \file
/// \brief State manifolds: how a state is moved along a tangent vector and how two
/// states are compared. DDP and NMPC work in the tangent space.
///
/// Interface of a manifold `M` (all static, allocation-free):
/// | member                                   | math                                   |
/// |------------------------------------------|----------------------------------------|
/// | `nx`, `ndx`                              | ambient and tangent sizes              |
/// | `integrate(x, dx, y)`                    | `y = x ⊕ dx`                           |
/// | `difference(x0, x1, dx)`                 | `dx = x1 ⊖ x0` (so `x0 ⊕ dx = x1`)     |
/// | `jacobian_integrate_dx(x, dx, J)`        | `J = d(x ⊕ dx)/d dx`, nx x ndx         |
/// | `jacobian_difference(x0, x1, J0, J1)`    | `J0 = d(x1 ⊖ x0)/dx0`, `J1 = .../dx1`, ndx x nx |
/// | `tangent_map(x, T)`                      | `T = d(x ⊕ dx)/d dx` at dx = 0         |
/// | `tangent_map_inverse(x, Ti)`             | `Ti = d(y ⊖ x)/dy` at y = x; `Ti T = I`|
/// | `tangent_jacobians(x, y, Fx, Fu, A, B)`  | `A = Ti(y) Fx T(x)`, `B = Ti(y) Fu` (discrete-map Jacobians in tangent coordinates) |
/// | `normalize(x)`                           | project onto the manifold; Status      |
/// | `normalize_jacobian_apply(x_raw, M)`     | `M <- dN(x_raw)/dx * M` (N = normalize)|
/// | `is_euclidean`                           | true when all maps above are trivial   |
/// | `tangent_columns(x, M, out)`             | `out = M T(x)`: ambient Jacobian rows to tangent columns |
/// | `tangent_hessian(x, H, g, Q, q)`         | `Q = T' H T`, `q = T' g` at x (ambient cost derivatives to tangent; the curvature term of the map is dropped, as Gauss–Newton does) |
/// | `tangent_index(i)`                       | tangent coordinate j with `(x ⊕ dx)_i = x_i + dx_j`, or -1 when ambient entry i is not such a coordinate (quaternion) |
///
/// Jacobians are in ambient coordinates, so that they chain with model Jacobians.

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <type_traits>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/quaternion.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief R^N: `x ⊕ dx = x + dx`, `x1 ⊖ x0 = x1 - x0`.
/// \tparam N size, fixed or Dynamic (then sizes come from the arguments)
template <typename Scalar, int N>
struct EuclideanManifold {
  static constexpr int nx = N;                ///< ambient size
  static constexpr int ndx = N;               ///< tangent size (= nx)
  static constexpr bool is_euclidean = true;  ///< every map is trivial
  using State = Vec<Scalar, N>;               ///< point of R^N
  using Tangent = Vec<Scalar, N>;             ///< tangent vector (same type as State)

  /// \brief Tangent coordinate of ambient entry `i`: `i` itself.
  static constexpr Index tangent_index(Index i) noexcept { return i; }
  /// \brief `out = m` (T is the identity).
  template <typename MM, typename OM>
  static void tangent_columns(const State&, const MM& m, OM& out) {
    out = m;
  }
  /// \brief `q = h`, `qv = g` (T is the identity).
  template <typename HM, typename GV, typename QM, typename QV>
  static void tangent_hessian(const State&, const HM& h, const GV& g, QM& q, QV& qv) {
    q = h;
    qv = g;
  }
  /// \brief `y = x + dx`.
  static void integrate(const State& x, const Tangent& dx, State& y) { y = x + dx; }
  /// \brief `dx = x1 - x0`.
  static void difference(const State& x0, const State& x1, Tangent& dx) { dx = x1 - x0; }
  /// \brief `j = I` (size of `x`).
  static void jacobian_integrate_dx(const State& x, const Tangent&, SqMat<Scalar, N>& j) {
    j.setIdentity(x.size(), x.size());
  }
  /// \brief `j0 = -I`, `j1 = I` (size of `x0`).
  static void jacobian_difference(const State& x0, const State&, SqMat<Scalar, N>& j0,
                                  SqMat<Scalar, N>& j1) {
    j1.setIdentity(x0.size(), x0.size());
    j0 = -j1;
  }
  /// \brief `t = I` (size of `x`).
  static void tangent_map(const State& x, SqMat<Scalar, N>& t) { t.setIdentity(x.size(), x.size()); }
  /// \brief `t = I` (size of `x`).
  static void tangent_map_inverse(const State& x, SqMat<Scalar, N>& t) {
    t.setIdentity(x.size(), x.size());
  }
  /// \brief `a = fx`, `b = fu` (tangent and ambient coordinates coincide).
  template <int NU>
  static void tangent_jacobians(const State&, const State&, const SqMat<Scalar, N>& fx,
                                const Mat<Scalar, N, NU>& fu, SqMat<Scalar, N>& a,
                                Mat<Scalar, N, NU>& b) {
    a = fx;
    b = fu;
  }
  /// Nothing to project; InvalidInput when `x` holds NaN/Inf.
  static Status normalize(State& x) { return all_finite(x) ? Status::Success : Status::InvalidInput; }
  /// \brief No-op: the projection is the identity.
  template <typename Derived>
  static void normalize_jacobian_apply(const State&, Eigen::MatrixBase<Derived>&) {}
};

/// \brief Rigid-body state `x = [p(3), q(4) (w,x,y,z) unit, v(3) world, w(3) body]`,
/// tangent `dx = [dp(3), dtheta(3) body-frame rotation vector, dv(3), dw(3)]`.
///
/// `x ⊕ dx = [p + dp, q ⊗ Exp(dtheta), v + dv, w + dw]`,
/// `x1 ⊖ x0 = [p1 - p0, Log(q0* ⊗ q1), v1 - v0, w1 - w0]`.
/// `integrate` keeps a unit quaternion unit (up to rounding); `normalize` projects
/// `q <- q / |q|` and returns InvalidInput for a zero, NaN or Inf quaternion.
template <typename Scalar>
struct RigidBodyManifold {
  static constexpr int nx = 13;                ///< ambient size: p, q, v, w
  static constexpr int ndx = 12;               ///< tangent size: dp, dtheta, dv, dw
  static constexpr bool is_euclidean = false;  ///< the quaternion block is not a vector space
  using State = Vec<Scalar, 13>;               ///< `[p(3), q(4), v(3), w(3)]`
  using Tangent = Vec<Scalar, 12>;             ///< `[dp(3), dtheta(3), dv(3), dw(3)]`
  using Q = Quat<Scalar>;                      ///< quaternion (w, x, y, z)
  using V3 = Vec<Scalar, 3>;                   ///< 3-vector

  /// \brief Copy of the quaternion entries 3..6 of `x` (not normalised).
  static Q quat(const State& x) { return x.template segment<4>(3); }

  /// Position and velocities are vector-space coordinates; the quaternion (3..6) is not.
  static constexpr Index tangent_index(Index i) noexcept { return i < 3 ? i : (i < 7 ? Index(-1) : i - 1); }

  /// \brief `y = x ⊕ dx = [p + dp, q ⊗ Exp(dtheta), v + dv, w + dw]`.
  static void integrate(const State& x, const Tangent& dx, State& y) {
    y.template head<3>() = x.template head<3>() + dx.template head<3>();
    y.template segment<4>(3) = quat_multiply<Scalar>(quat(x), quat_exp<Scalar>(dx.template segment<3>(3)));
    y.template tail<6>() = x.template tail<6>() + dx.template tail<6>();
  }

  /// \brief `dx = x1 ⊖ x0 = [p1 - p0, Log(q0* ⊗ q1), v1 - v0, w1 - w0]`.
  static void difference(const State& x0, const State& x1, Tangent& dx) {
    dx.template head<3>() = x1.template head<3>() - x0.template head<3>();
    const Q r = quat_multiply<Scalar>(quat_conjugate<Scalar>(quat(x0)), quat(x1));
    dx.template segment<3>(3) = quat_log<Scalar>(r);
    dx.template tail<6>() = x1.template tail<6>() - x0.template tail<6>();
  }

  /// \brief `j = d(x ⊕ dx)/d dx` (13 x 12) at the given `dx`.
  static void jacobian_integrate_dx(const State& x, const Tangent& dx, Mat<Scalar, 13, 12>& j) {
    j.setZero();
    j.template block<3, 3>(0, 0).setIdentity();
    j.template block<4, 3>(3, 3).noalias() =
        quat_left<Scalar>(quat(x)) * quat_exp_jacobian<Scalar>(dx.template segment<3>(3));
    j.template block<6, 6>(7, 6).setIdentity();
  }

  /// \brief `j0 = d(x1 ⊖ x0)/dx0`, `j1 = d(x1 ⊖ x0)/dx1` (12 x 13 each, ambient coordinates).
  static void jacobian_difference(const State& x0, const State& x1, Mat<Scalar, 12, 13>& j0,
                                  Mat<Scalar, 12, 13>& j1) {
    const Q q0c = quat_conjugate<Scalar>(quat(x0));
    const Q q1 = quat(x1);
    const Q r = quat_multiply<Scalar>(q0c, q1);
    const Mat<Scalar, 3, 4> dlog = quat_log_jacobian<Scalar>(r);
    j0.setZero();
    j1.setZero();
    j1.template block<3, 3>(0, 0).setIdentity();
    j1.template block<3, 4>(3, 3).noalias() = dlog * quat_left<Scalar>(q0c);
    j1.template block<6, 6>(6, 7).setIdentity();
    // r = R(q1) q0*, and d q0*/d q0 = diag(1, -1, -1, -1)
    Mat<Scalar, 4, 4> dr = quat_right<Scalar>(q1);
    dr.template rightCols<3>() *= Scalar(-1);
    j0.template block<3, 3>(0, 0) = -SqMat<Scalar, 3>::Identity();
    j0.template block<3, 4>(3, 3).noalias() = dlog * dr;
    j0.template block<6, 6>(6, 7) = -SqMat<Scalar, 6>::Identity();
  }

  /// `out = M T(x)` block by block (T is the identity but on the quaternion rows).
  template <typename MM, typename OM>
  static void tangent_columns(const State& x, const MM& m, OM& out) {
    const Mat<Scalar, 4, 3> tq = Scalar(0.5) * quat_left<Scalar>(quat(x)).template rightCols<3>();
    out.template leftCols<3>() = m.template leftCols<3>();
    out.template middleCols<3>(3).noalias() = m.template middleCols<4>(3).lazyProduct(tq);
    out.template rightCols<6>() = m.template rightCols<6>();
  }

  /// `Q = T' H T`, `q = T' g` block by block (~0.4k instead of ~8k multiply-adds).
  template <typename HM, typename GV, typename QM, typename QV>
  static void tangent_hessian(const State& x, const HM& h, const GV& g, QM& q, QV& qv) {
    const Mat<Scalar, 4, 3> tq = Scalar(0.5) * quat_left<Scalar>(quat(x)).template rightCols<3>();
    Mat<Scalar, 13, 12> ht;  // H T
    tangent_columns(x, h, ht);
    q.template topRows<3>() = ht.template topRows<3>();
    q.template middleRows<3>(3).noalias() = tq.transpose().lazyProduct(ht.template middleRows<4>(3));
    q.template bottomRows<6>() = ht.template bottomRows<6>();
    qv.template head<3>() = g.template head<3>();
    qv.template segment<3>(3).noalias() = tq.transpose() * g.template segment<4>(3);
    qv.template tail<6>() = g.template tail<6>();
  }

  /// `T = d(x ⊕ dx)/d dx |_{dx=0}`: quaternion block `0.5 L(q)[:, 1:4]`.
  static void tangent_map(const State& x, Mat<Scalar, 13, 12>& t) {
    t.setZero();
    t.template block<3, 3>(0, 0).setIdentity();
    t.template block<4, 3>(3, 3) = Scalar(0.5) * quat_left<Scalar>(quat(x)).template rightCols<3>();
    t.template block<6, 6>(7, 6).setIdentity();
  }

  /// `Ti = d(y ⊖ x)/dy |_{y=x}`: quaternion block `2 L(q*)[1:4, :]`; `Ti T = I` for unit q.
  static void tangent_map_inverse(const State& x, Mat<Scalar, 12, 13>& t) {
    t.setZero();
    t.template block<3, 3>(0, 0).setIdentity();
    t.template block<3, 4>(3, 3) =
        Scalar(2) * quat_left<Scalar>(quat_conjugate<Scalar>(quat(x))).template bottomRows<3>();
    t.template block<6, 6>(6, 7).setIdentity();
  }

  /// `A = Ti(y) Fx T(x)` and `B = Ti(y) Fu`, block by block: `T` and `Ti` are the
  /// identity except on the quaternion rows/columns (3..6), so only those blocks are
  /// multiplied (about 0.3k instead of 4k multiply-adds for the dense product).
  template <int NU>
  static void tangent_jacobians(const State& x, const State& y, const SqMat<Scalar, 13>& fx,
                                const Mat<Scalar, 13, NU>& fu, SqMat<Scalar, 12>& a,
                                Mat<Scalar, 12, NU>& b) {
    const Mat<Scalar, 4, 3> t = Scalar(0.5) * quat_left<Scalar>(quat(x)).template rightCols<3>();
    const Mat<Scalar, 3, 4> ti =
        Scalar(2) * quat_left<Scalar>(quat_conjugate<Scalar>(quat(y))).template bottomRows<3>();
    Mat<Scalar, 12, 13> m;  // Ti(y) Fx
    m.template topRows<3>() = fx.template topRows<3>();
    m.template middleRows<3>(3).noalias() = ti * fx.template middleRows<4>(3);
    m.template bottomRows<6>() = fx.template bottomRows<6>();
    a.template leftCols<3>() = m.template leftCols<3>();
    a.template middleCols<3>(3).noalias() = m.template middleCols<4>(3) * t;
    a.template rightCols<6>() = m.template rightCols<6>();
    b.template topRows<3>() = fu.template topRows<3>();
    b.template middleRows<3>(3).noalias() = ti * fu.template middleRows<4>(3);
    b.template bottomRows<6>() = fu.template bottomRows<6>();
  }

  /// \brief `q <- q / |q|`; InvalidInput (x unchanged) for NaN/Inf in `x` or `|q| <= eps`.
  /// Finite entries of any size are accepted: when `|q|^2` overflows (entries beyond
  /// ~1e154 in double), q is first divided by its largest entry.
  static Status normalize(State& x) {
    if (!all_finite(x)) return Status::InvalidInput;
    auto q = x.template segment<4>(3);
    Scalar n = q.norm();
    if (!(n > std::numeric_limits<Scalar>::epsilon())) return Status::InvalidInput;
    if (!std::isfinite(n)) {  // |q|^2 overflowed: q / inf would be a zero quaternion
      q /= q.cwiseAbs().maxCoeff();
      n = q.norm();
    }
    q /= n;
    return Status::Success;
  }

  /// `M <- dN/dx M` with `N(q) = q/|q|`, `dN/dq = (I - qh qh') / |q|` (rows 3..6 of M).
  template <typename Derived>
  static void normalize_jacobian_apply(const State& x_raw, Eigen::MatrixBase<Derived>& m) {
    const Q q = quat(x_raw);
    const Scalar n = q.norm();
    const Q qh = q / n;
    auto rows = m.template middleRows<4>(3);
    // rows <- (rows - qh (qh' rows)) / n, column by column (no temporaries).
    for (Index c = 0; c < m.cols(); ++c) {
      const Scalar d = qh.dot(rows.col(c));
      rows.col(c) = (rows.col(c) - d * qh) / n;
    }
  }
};

namespace detail {
template <typename Model, typename = void>
struct manifold_of {
  using type = EuclideanManifold<typename Model::Scalar, Model::nx>;
};
template <typename Model>
struct manifold_of<Model, std::void_t<typename Model::Manifold>> {
  using type = typename Model::Manifold;
};
}  // namespace detail

/// \brief The state manifold of a model: `Model::Manifold` when declared, else R^nx.
template <typename Model>
using ManifoldOf = typename detail::manifold_of<Model>::type;

}  // namespace rtoc
