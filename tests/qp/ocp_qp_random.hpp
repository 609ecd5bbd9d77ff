#pragma once
// Random OCP-QP test problems shared by the OCP-QP solver tests (Riccati, dense-KKT and
// CHOLMOD backends): stage data, feasible bounds around a random trajectory, the tight
// settings the backends are compared at, and the distance between two solutions.
#include <Eigen/Dense>
#include <algorithm>
#include <limits>
#include <random>

#include "rtoc/core/types.hpp"
#include "rtoc/qp/ocp_qp.hpp"
#include "rtoc/qp/ocp_qp_ipm.hpp"

namespace ocp_qp_random {

using rtoc::Index;
using MatX = Eigen::MatrixXd;
using VecX = Eigen::VectorXd;

/// Random stage data: A with spectral radius ~1, Q = M M' + 0.1 I, R = M M' + 0.1 I, small S
/// keeping [Q S'; S R] positive definite, random gradients and offsets.
template <class Qp>
void fill_random(Qp& qp, std::mt19937& gen, bool time_varying = true) {
  std::normal_distribution<double> nd(0.0, 1.0);
  const Index nx = qp.nx(), nu = qp.nu(), ng = qp.ng(), n = qp.horizon();
  auto rnd = [&](Index r, Index c) {
    MatX m(r, c);
    for (Index j = 0; j < c; ++j)
      for (Index i = 0; i < r; ++i) m(i, j) = nd(gen);
    return m;
  };
  MatX a0 = rnd(nx, nx), b0 = rnd(nx, nu);
  for (Index k = 0; k <= n; ++k) {
    auto& s = qp[k];
    MatX a = time_varying ? rnd(nx, nx) : a0;
    const double rho = a.eigenvalues().cwiseAbs().maxCoeff();
    s.A = a / rho;
    s.B = time_varying ? rnd(nx, nu) : b0;
    s.b = 0.1 * rnd(nx, 1);
    MatX mq = rnd(nx, nx), mr = rnd(nu, nu);
    s.Q = mq * mq.transpose() / double(nx) + 0.1 * MatX::Identity(nx, nx);
    s.R = mr * mr.transpose() / double(nu) + 0.1 * MatX::Identity(nu, nu);
    s.S = 0.01 * rnd(nu, nx);
    s.q = rnd(nx, 1);
    s.r = rnd(nu, 1);
    s.C = rnd(ng, nx);
    s.D = rnd(ng, nu);
  }
  qp.x0 = rnd(nx, 1);
}

/// Bounds around a random feasible trajectory (margins in [0.05, 0.5]); the unconstrained
/// optimum of the random gradients violates many of them, so the active set is rich.
template <class Qp>
void add_feasible_bounds(Qp& qp, std::mt19937& gen, double soft_fraction = 0.0) {
  std::uniform_real_distribution<double> ud(0.0, 1.0);
  const Index nx = qp.nx(), nu = qp.nu(), ng = qp.ng(), n = qp.horizon();
  VecX x = qp.x0, u(nu);
  if (!qp.x0_fixed) x = VecX::Constant(nx, 0.2);
  for (Index k = 0; k <= n; ++k) {
    auto& s = qp[k];
    for (Index i = 0; i < nu; ++i) u(i) = 2 * ud(gen) - 1;
    if (k == n) u.setZero();
    const VecX g = s.C * x + s.D * u;
    for (Index i = 0; i < nx; ++i) {
      s.lbx(i) = x(i) - 0.05 - 0.45 * ud(gen);
      s.ubx(i) = ud(gen) < 0.2 ? std::numeric_limits<double>::infinity() : x(i) + 0.05 + 0.45 * ud(gen);
    }
    for (Index i = 0; i < nu; ++i) {
      s.lbu(i) = u(i) - 0.05 - 0.45 * ud(gen);
      s.ubu(i) = u(i) + 0.05 + 0.45 * ud(gen);
    }
    for (Index i = 0; i < ng; ++i) {
      s.lg(i) = ud(gen) < 0.2 ? -std::numeric_limits<double>::infinity() : g(i) - 0.05 - 0.45 * ud(gen);
      s.ug(i) = g(i) + 0.05 + 0.45 * ud(gen);
    }
    for (Index i = 0; i < nx + nu + ng; ++i)
      if (ud(gen) < soft_fraction) {
        s.zl(i) = 1 + ud(gen);
        s.Zl(i) = ud(gen);
        s.zu(i) = 1 + ud(gen);
        s.Zu(i) = ud(gen);
      }
    if (k < n) x = s.A * x + s.B * u + s.b;
  }
}

/// Max difference of the primal solutions (unique: the QPs are strictly convex); with
/// `duals`, also of the multipliers (unique only under LICQ, which random bounds do not ensure).
template <class S1, class S2>
double max_diff_solvers(const S1& a, const S2& b, bool duals = false) {
  double e = 0;
  for (Index k = 0; k <= a.horizon(); ++k) {
    e = std::max(e, (a.x(k) - b.x(k)).template lpNorm<Eigen::Infinity>());
    if (duals) {
      e = std::max(e, (a.lam_lower(k) - b.lam_lower(k)).template lpNorm<Eigen::Infinity>());
      e = std::max(e, (a.lam_upper(k) - b.lam_upper(k)).template lpNorm<Eigen::Infinity>());
    }
    if (k < a.horizon()) {
      e = std::max(e, (a.u(k) - b.u(k)).template lpNorm<Eigen::Infinity>());
      if (duals) e = std::max(e, (a.pi(k) - b.pi(k)).template lpNorm<Eigen::Infinity>());
    }
  }
  return e;
}

/// Trial `trial` of the cross-backend comparisons: nx = 2 + trial % 5, nu = 1 + trial % 3,
/// ng = trial % 3, N = 3 + trial; gradients x5 (more active constraints), x0 free every
/// third trial, soft rows on odd trials.
inline rtoc::OcpQp<double, rtoc::Dynamic, rtoc::Dynamic, rtoc::Dynamic, rtoc::Dynamic> trial_problem(
    int trial, std::mt19937& gen) {
  const Index nx = 2 + trial % 5, nu = 1 + trial % 3, ng = trial % 3, n = 3 + trial;
  rtoc::OcpQp<double, rtoc::Dynamic, rtoc::Dynamic, rtoc::Dynamic, rtoc::Dynamic> qp(n, nx, nu, ng);
  fill_random(qp, gen);
  for (Index k = 0; k <= n; ++k) {
    qp[k].q *= 5;
    qp[k].r *= 5;
  }
  qp.x0_fixed = (trial % 3 != 0);
  add_feasible_bounds(qp, gen, trial % 2 ? 0.2 : 0.0);
  return qp;
}

/// Tight tolerances for cross-solver comparisons. Complementarity is driven to 1e-13 because
/// random bounds produce nearly degenerate rows (a multiplier or a margin ~1e-4), and the
/// solution error behaves like mu / min(lam, t) on those rows.
inline rtoc::OcpQpIpmSettings<double> tight() {
  rtoc::OcpQpIpmSettings<double> st;
  st.tol_stationarity = st.tol_equality = st.tol_inequality = 1e-11;
  st.tol_complementarity = 1e-13;
  return st;
}

}  // namespace ocp_qp_random
