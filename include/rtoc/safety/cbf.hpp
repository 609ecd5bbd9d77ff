#pragma once
/// \file
/// \brief CBF and HOCBF constraint builders: one linear row `a' u >= b` per barrier.
///
/// With `xdot = f(x) + g(x) u` (safety/control_affine.hpp), `grad = dh/dx`,
/// `Hh = d2h/dx2`, `F = df/dx`:
///
/// First order (relative degree 1; Ames et al., IEEE TAC 62(8) 2017, Eq. (14)):
/// ```
///   L_f h + L_g h u + alpha_1(h) >= 0
///   a = g' grad,   b = -(grad' f + alpha_1(h))
/// ```
/// Relative degree 2 (HOCBF, Xiao & Belta, "Control barrier functions for systems
/// with high relative degree", CDC 2019, Def. 3 / Thm. 2, with m = 2):
/// ```
///   psi_0 = h,  psi_1 = L_f h + alpha_1(h)          (L_g h = 0 is assumed)
///   psi_1_dot + alpha_2(psi_1) >= 0, with
///   psi_1_dot = dpsi_1/dx (f + g u),  dpsi_1/dx = f' Hh + grad' F + alpha_1'(h) grad'
///   a = g' (Hh f + F' grad + alpha_1'(h) grad)
///   b = -(f' Hh f + grad' F f + alpha_1'(h) grad' f + alpha_2(psi_1))
/// ```
/// An optional margin sigma >= 0 (`Cbf::margin`) replaces the right-hand side 0 of
/// either condition by sigma (robust CBF, Jankovic, Automatica 96 (2018)); it covers
/// the zero-order-hold error of a sampled filter (see `Cbf::margin`).
///
/// The forward-invariant set is `{psi_0 >= 0} ∩ {psi_1 >= 0}`: an initial state
/// must satisfy both (Xiao & Belta, Thm. 2).

#include <Eigen/Core>
#include <cmath>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/safety/barrier.hpp"
#include "rtoc/safety/class_k.hpp"

namespace rtoc {

/// \brief One control barrier function: a barrier, its relative degree (1 or 2)
/// and the class-K functions of its condition.
template <typename Scalar, int NX>
struct Cbf {
  Barrier<Scalar, NX> barrier;                          ///< h(x)
  int relative_degree = 1;                              ///< 1 (CBF) or 2 (HOCBF)
  ClassK<Scalar> alpha1 = ClassK<Scalar>::linear(1);    ///< alpha_1 (both degrees)
  ClassK<Scalar> alpha2 = ClassK<Scalar>::linear(1);    ///< alpha_2 (relative degree 2 only)
  bool soft = true;  ///< may use the filter's slack when slack is enabled
  /// Sampled-data margin sigma >= 0 [unit(h)/s for degree 1, unit(h)/s^2 for degree 2]:
  /// the condition becomes `... >= sigma`. With the input held over a period dt and
  /// `|d2h/dt2| <= M` (degree 1), `sigma >= dt M / 2` makes `{h >= 0}` invariant for
  /// the sampled loop too: `h(t) >= (1 - alpha t) h_k + t (sigma - M t / 2) >= 0`.
  Scalar margin = Scalar(0);

  /// \brief Success, or InvalidInput (bad barrier, degree not 1 or 2, bad gain).
  Status validate() const noexcept {
    if (!barrier.valid() || (relative_degree != 1 && relative_degree != 2))
      return Status::InvalidInput;
    if (!(margin >= Scalar(0)) || !std::isfinite(margin)) return Status::InvalidInput;
    if (alpha1.validate() != Status::Success) return Status::InvalidInput;
    if (relative_degree == 2 && alpha2.validate() != Status::Success) return Status::InvalidInput;
    return Status::Success;
  }
};

/// \brief Values of one evaluated CBF condition.
template <typename Scalar, int NU>
struct CbfRow {
  Vec<Scalar, NU> a;   ///< input coefficients (nu)
  Scalar b = 0;        ///< right-hand side: a' u >= b
  Scalar h = 0;        ///< psi_0 = h(x)
  Scalar psi1 = 0;     ///< psi_1 (relative degree 2; equals h for degree 1)
};

/// \brief Workspace of `build_cbf_row` (allocated once, for Dynamic sizes).
template <typename Scalar, int NX>
struct CbfWorkspace {
  ///@{
  /// `grad = dh/dx` and (relative degree 2 only) `t1 = dpsi_1/dx'` at the last x (nx each).
  Vec<Scalar, NX> grad, t1;
  ///@}
  SqMat<Scalar, NX> hess;  ///< d2h/dx2 of a user barrier at the last x (nx x nx)
  /// \param[in] nx state size (must be given for Dynamic NX); zero-initialised
  explicit CbfWorkspace(Index nx = (NX == Dynamic ? 0 : NX)) : grad(nx), t1(nx), hess(nx, nx) {
    grad.setZero();
    t1.setZero();
    hess.setZero();
  }
};

/// \brief Build the linear constraint `a' u >= b` of one CBF at x (see file comment).
/// \param[in]  cbf   barrier and gains
/// \param[in]  x     state (nx)
/// \param[in]  f0    drift f(x) (nx)
/// \param[in]  df0dx drift Jacobian (nx x nx), read for relative degree 2 only
/// \param[in]  g     input matrix (nx x nu)
/// \param[out] row   a (nu), b, h, psi_1
/// \param[in,out] ws workspace
/// \return Success, or NumericalFailure when a value is not finite
template <typename Scalar, int NX, int NU, typename JacX, typename JacU>
Status build_cbf_row(const Cbf<Scalar, NX>& cbf, const Vec<Scalar, NX>& x, const Vec<Scalar, NX>& f0,
                     const JacX& df0dx, const JacU& g, CbfRow<Scalar, NU>& row,
                     CbfWorkspace<Scalar, NX>& ws) {
  const BarrierShape shape = cbf.barrier.shape;
  const Scalar h = shape == BarrierShape::User ? cbf.barrier.evaluate(x, ws.grad, ws.hess)
                                               : cbf.barrier.evaluate_gradient(x, ws.grad);
  const Scalar lfh = ws.grad.dot(f0);
  row.h = h;
  if (cbf.relative_degree == 1) {
    row.a.noalias() = g.transpose() * ws.grad;
    row.b = cbf.margin - (lfh + cbf.alpha1(h));
    row.psi1 = h;
  } else {
    const Scalar da1 = cbf.alpha1.derivative(h);
    const Scalar psi1 = lfh + cbf.alpha1(h);
    // t1 = dpsi_1/dx' = Hh f + F' grad + alpha_1'(h) grad
    // Hh f: closed form for the built-in shapes (0, or 2 sign w.f), a product otherwise.
    if (shape == BarrierShape::User)
      ws.t1.noalias() = ws.hess * f0;
    else if (shape == BarrierShape::Ball)
      ws.t1 = (Scalar(2) * cbf.barrier.sign) * cbf.barrier.w.cwiseProduct(f0);
    else
      ws.t1.setZero();
    ws.t1.noalias() += df0dx.transpose() * ws.grad;
    ws.t1 += da1 * ws.grad;
    row.a.noalias() = g.transpose() * ws.t1;
    row.b = cbf.margin - (ws.t1.dot(f0) + cbf.alpha2(psi1));
    row.psi1 = psi1;
  }
  if (!all_finite(row.a) || !std::isfinite(row.b) || !std::isfinite(row.h))
    return Status::NumericalFailure;
  return Status::Success;
}

}  // namespace rtoc
