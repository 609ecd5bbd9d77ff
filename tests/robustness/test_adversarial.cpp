// Adversarial unit tests across rtoc's public entry points (issue "Robustness"): badly
// scaled and ill-conditioned data (weights spanning 1e-8..1e8), near-infeasible
// constraints (bounds 1e-9 apart or crossing by 1e-9), rank-deficient constraint rows,
// uncontrollable modes, singular input weights, extreme step lengths, degenerate
// quaternions and states far outside any model's valid range.
//
// Every test states the Status the entry point documents for its input and checks the
// numbers against something independent of the code under test: a closed form, a
// long-double recomputation, a second algorithm of the library, or an exact property
// of floating point (a power-of-two scaling is exact, so a normalisation must give the
// same bits). Tolerances are derived in the comment next to each check.
//
// Sizes: one Dynamic instantiation per solver (DARE, OCP-QP IPM and its dense baseline,
// dense QP, CBF filter, iLQR on the double integrator) plus the quadrotor NMPC, so that
// this translation unit compiles in a modest time.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "rtoc/core/integrator.hpp"
#include "rtoc/core/manifold.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/ddp/ilqr.hpp"
#include "rtoc/ddp/quadratic_cost.hpp"
#include "rtoc/lqr/dare.hpp"
#include "rtoc/lqr/lqr.hpp"
#include "rtoc/models/double_integrator.hpp"
#include "rtoc/models/quadrotor.hpp"
#include "rtoc/nmpc/reference_problems.hpp"
#include "rtoc/nmpc/rti_nmpc.hpp"
#include "rtoc/qp/dense_qp.hpp"
#include "rtoc/qp/ocp_qp.hpp"
#include "rtoc/qp/ocp_qp_dense.hpp"
#include "rtoc/qp/riccati_ipm.hpp"
#include "rtoc/safety/cbf.hpp"
#include "rtoc/safety/cbf_qp_filter.hpp"
#include "rtoc/safety/control_affine.hpp"

namespace {

using rtoc::Dynamic;
using rtoc::Index;
using rtoc::Status;
using MatX = Eigen::MatrixXd;
using VecX = Eigen::VectorXd;
using LD = long double;
using MatXL = Eigen::Matrix<LD, Eigen::Dynamic, Eigen::Dynamic>;
using VecXL = Eigen::Matrix<LD, Eigen::Dynamic, 1>;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Bit-for-bit equality (also tells -0 from +0 and compares NaN payloads): "the previous
/// solution is kept" means exactly the same bytes, not merely close values.
template <typename A, typename B>
bool same_bits(const A& a, const B& b) {
  using S = typename A::Scalar;
  if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
  const auto ea = a.eval();
  const auto eb = b.eval();
  return std::memcmp(ea.data(), eb.data(), sizeof(S) * std::size_t(ea.size())) == 0;
}

template <typename M>
bool finite(const M& m) {
  return rtoc::all_finite(m);
}

MatX diag2(double a, double b) { return Eigen::Vector2d(a, b).asDiagonal(); }

// =======================================================================================
// DARE and LQR (lqr/dare.hpp, lqr/lqr.hpp).
//
// Reference: the Riccati map R(P) = Q + A'PA - A'PB (R + B'PB)^-1 B'PA evaluated in long
// double (64-bit mantissa, unit roundoff 5.4e-20) by plain value iteration, which has no
// stopping test to fool, and the first-order error bound of a DARE solution: with the
// Lyapunov operator L(X) = X - Acl' X Acl of the closed loop Acl = A - BK, a symmetric P
// with residual F(P) = R(P) - P satisfies P - P* = -L^-1(F(P)) + O(|P - P*|^2), so
//   |P - P*|_F <= |L^-1|_2 |F(P)|_F <= |L^-1|_F |F(P)|_F   (first order; factor 2 below).
// |L^-1| is the condition number of the DARE for this data; |F(P)| of the solver's P is
// recomputed here in long double, independent of the solver's own residual.
using Dare = rtoc::DareSolver<double, Dynamic, Dynamic>;
using DareResult = rtoc::DareResult<double, Dynamic, Dynamic>;

DareResult solve_dare(rtoc::DareMethod method, const MatX& a, const MatX& b, const MatX& q, const MatX& r) {
  rtoc::DareSettings<double> s;
  s.method = method;
  return rtoc::solve_dare<double, Dynamic, Dynamic>(a, b, q, r, s);
}

MatXL ld(const MatX& m) { return m.cast<LD>(); }

/// One application of the Riccati map in long double.
MatXL riccati_map(const MatXL& p, const MatXL& a, const MatXL& b, const MatXL& q, const MatXL& r) {
  const MatXL h = r + b.transpose() * p * b;
  const MatXL g = b.transpose() * p * a;
  const MatXL k = h.llt().solve(g);
  MatXL out = q + a.transpose() * p * a - g.transpose() * k;
  return 0.5L * (out + out.transpose());
}

/// Value iteration P <- R(P) from P = Q, a fixed number of times (no stopping test).
MatXL value_iteration(const MatX& a, const MatX& b, const MatX& q, const MatX& r, int iterations) {
  MatXL p = ld(q);
  for (int i = 0; i < iterations; ++i) p = riccati_map(p, ld(a), ld(b), ld(q), ld(r));
  return p;
}

/// |R(P) - P|_F in long double.
LD riccati_residual(const MatX& p, const MatX& a, const MatX& b, const MatX& q, const MatX& r) {
  return (riccati_map(ld(p), ld(a), ld(b), ld(q), ld(r)) - ld(p)).norm();
}

/// |L^-1|_F for L = I - kron(Acl', Acl') (vec(Acl' X Acl) = (Acl' kron Acl') vec(X)).
LD lyapunov_inverse_norm(const MatXL& acl) {
  const Index n = acl.rows();
  MatXL l = MatXL::Identity(n * n, n * n);
  for (Index i = 0; i < n; ++i)
    for (Index j = 0; j < n; ++j) l.block(i * n, j * n, n, n) -= acl(j, i) * acl.transpose();
  return l.partialPivLu().inverse().norm();
}

/// The first-order bound above for the solver's P against the long-double P*. F(P) is
/// itself evaluated in long double, with an error of a few roundoffs of its largest terms
/// (A'PA, Q, P): 16 u_ld (|A|^2 |P| + |Q| + |P|) is added to it, and 1e3 u_ld |P*| for the
/// reference's own rounding.
LD dare_error_bound(const MatX& p, const MatXL& p_ref, const MatX& a, const MatX& b, const MatX& q, const MatX& r) {
  constexpr LD u_ld = std::numeric_limits<LD>::epsilon();
  const MatXL bl = ld(b);
  const MatXL k = (ld(r) + bl.transpose() * p_ref * bl).llt().solve(bl.transpose() * p_ref * ld(a));
  const MatXL acl = ld(a) - bl * k;
  const LD pn = ld(p).norm(), an = ld(a).norm();
  const LD f = riccati_residual(p, a, b, q, r) + 16 * u_ld * (an * an * pn + ld(q).norm() + pn);
  return 2 * lyapunov_inverse_norm(acl) * f + 1e3L * u_ld * p_ref.norm();
}

/// Stabilising root of the scalar DARE p = q + a^2 p r / (r + p), i.e.
/// p^2 + (r - q - a^2 r) p - q r = 0, in long double with the cancellation-free form.
LD scalar_dare(LD a, LD q, LD r) {
  const LD beta = r - q - a * a * r;
  const LD disc = std::sqrt(beta * beta + 4 * q * r);
  return beta < 0 ? (disc - beta) / 2 : 2 * q * r / (disc + beta);
}

TEST(DareAdversarial, WeightsSpanning1e16AreSolvedToTheConditionNumberBound) {
  // x+ = [1.1 0.3; 0 0.95] x + [0; 1] u: the unstable mode (1.1) is controllable through
  // x2 and seen by Q only through its 1e-8 weight. Documented: Automatic = Doubling with
  // a Schur fallback; the result must be the stabilising P to the accuracy the DARE's
  // conditioning allows (bound derived in the section comment, itself required to be far
  // below |P| so that the check is not vacuous).
  MatX a(2, 2), b(2, 1), r(1, 1);
  a << 1.1, 0.3, 0, 0.95;
  b << 0, 1;
  r << 1;
  for (const MatX& q : {diag2(1e-8, 1e8), diag2(1e8, 1e-8)}) {
    const MatXL p_ref = value_iteration(a, b, q, r, 20000);  // rate rho(Acl)^2 <= 0.83
    for (const rtoc::DareMethod m : {rtoc::DareMethod::Automatic, rtoc::DareMethod::Schur}) {
      SCOPED_TRACE(rtoc::to_string(m));
      const DareResult res = solve_dare(m, a, b, q, r);
      ASSERT_EQ(res.status, Status::Success);
      const LD bound = dare_error_bound(res.P, p_ref, a, b, q, r);
      EXPECT_LT(bound, 1e-12L * p_ref.norm());
      EXPECT_LE((ld(res.P) - p_ref).norm(), bound);
      EXPECT_LT(res.spectral_radius, 1.0);
    }
  }
}

TEST(DareAdversarial, DoublingAndIterationStopEarlyOnA1e16WeightSpreadAndSayNumericalFailure) {
  // Same system, Q = diag(1e-8, 1e8). After the documented scaling by max|Q| the unstable
  // mode's weight is 1e-16: Doubling and value iteration see changes below their
  // normwise stopping test (tolerance (1 + |P|) 100 eps on the scaled data) and stop at
  // a P whose gain does not stabilise the 1.1 mode. verify_stability rejects it: the
  // documented outcome is NumericalFailure (not a wrong Success), and P, K keep the
  // previous successful solve bit for bit. (Automatic recovers through Schur, above.)
  MatX a(2, 2), b(2, 1), r(1, 1);
  a << 1.1, 0.3, 0, 0.95;
  b << 0, 1;
  r << 1;
  for (const rtoc::DareMethod m : {rtoc::DareMethod::Doubling, rtoc::DareMethod::Iterative}) {
    SCOPED_TRACE(rtoc::to_string(m));
    rtoc::DareSettings<double> s;
    s.method = m;
    Dare solver(s, 2, 1);
    ASSERT_EQ(solver.solve(a, b, MatX::Identity(2, 2), r).status, Status::Success);
    const MatX p0 = solver.P(), k0 = solver.K();
    EXPECT_EQ(solver.solve(a, b, diag2(1e-8, 1e8), r).status, Status::NumericalFailure);
    EXPECT_TRUE(same_bits(solver.P(), p0));
    EXPECT_TRUE(same_bits(solver.K(), k0));
  }
}

TEST(DareAdversarial, DecoupledStateAndInputWeightsSpanning1e16MatchTheScalarClosedForms) {
  // A = diag(1.2, 0.5), B = I: two scalar DAREs, with (q, r) = (1e-8, 1e8) and (1e8, 1e-8).
  // Reference: their stabilising roots in long double. Automatic must succeed (R is
  // numerically singular after scaling, R/1e8 = diag(1, 1e-16), so Doubling reports the
  // documented NotPositiveDefinite and Schur, which needs no R^-1, takes over).
  // Tolerance: the condition-number bound of the section comment (normwise: an error of
  // eps |P| ~ 1e-8 is allowed in the off-diagonal, exactly 0 in exact arithmetic).
  const MatX a = diag2(1.2, 0.5), b = MatX::Identity(2, 2), q = diag2(1e-8, 1e8), r = diag2(1e8, 1e-8);
  MatXL p_ref = MatXL::Zero(2, 2);
  p_ref(0, 0) = scalar_dare(1.2L, 1e-8L, 1e8L);
  p_ref(1, 1) = scalar_dare(0.5L, 1e8L, 1e-8L);
  const DareResult res = solve_dare(rtoc::DareMethod::Automatic, a, b, q, r);
  ASSERT_EQ(res.status, Status::Success);
  EXPECT_EQ(res.method, rtoc::DareMethod::Schur);
  const LD bound = dare_error_bound(res.P, p_ref, a, b, q, r);
  EXPECT_LT(bound, 1e-12L * p_ref.norm());
  EXPECT_LE((ld(res.P) - p_ref).norm(), bound);
  // The diagonal entries are each well conditioned: relative 1e-13 (measured 1e-16).
  EXPECT_NEAR(res.P(0, 0) / double(p_ref(0, 0)), 1.0, 1e-13);
  EXPECT_NEAR(res.P(1, 1) / double(p_ref(1, 1)), 1.0, 1e-13);
  EXPECT_EQ(solve_dare(rtoc::DareMethod::Doubling, a, b, q, r).status, Status::NotPositiveDefinite);
}

TEST(DareAdversarial, StableUncontrollableModeNextToTheUnitCircleIsSolved) {
  // A = diag(a1, 1.5), B = [0; 1], Q = I, R = 1 with the uncontrollable a1 = 1 - 1e-6 and
  // 1 - 1e-7: stabilisable (|a1| < 1), so the documented status is Success. Reference:
  // P11 = 1 / (1 - a1^2) (the Lyapunov equation of the uncontrolled mode) and P22 the
  // scalar DARE root; P12 = 0. Tolerance: the bound of the section comment, whose
  // |L^-1| ~ 1 / (1 - a1^2) = 5e5 and 5e6 here; checked to stay below 1e-6 |P|.
  for (const double gap : {1e-6, 1e-7}) {
    SCOPED_TRACE(gap);
    const double a1 = 1 - gap;
    MatX a = diag2(a1, 1.5), b(2, 1), r(1, 1);
    b << 0, 1;
    r << 1;
    const MatX q = MatX::Identity(2, 2);
    MatXL p_ref = MatXL::Zero(2, 2);
    p_ref(0, 0) = 1 / (1 - LD(a1) * LD(a1));
    p_ref(1, 1) = scalar_dare(1.5L, 1, 1);
    for (const rtoc::DareMethod m : {rtoc::DareMethod::Automatic, rtoc::DareMethod::Schur}) {
      SCOPED_TRACE(rtoc::to_string(m));
      const DareResult res = solve_dare(m, a, b, q, r);
      ASSERT_EQ(res.status, Status::Success);
      const LD bound = dare_error_bound(res.P, p_ref, a, b, q, r);
      EXPECT_LT(bound, 1e-6L * p_ref.norm());
      EXPECT_LE((ld(res.P) - p_ref).norm(), bound);
    }
  }
  // Value iteration converges at the rate a1^2: it runs into its cap (MaxIterations) for
  // 1 - 1e-6; for 1 - 1e-9 the mode lies within sqrt(eps) of the unit circle, where the
  // documented PBH test (consulted after the failure, edge 1 - sqrt(eps)) calls it
  // uncontrollable and unstable: NotStabilizable.
  MatX b(2, 1), r(1, 1);
  b << 0, 1;
  r << 1;
  EXPECT_EQ(solve_dare(rtoc::DareMethod::Iterative, diag2(1 - 1e-6, 1.5), b, MatX::Identity(2, 2), r).status,
            Status::MaxIterations);
  EXPECT_EQ(solve_dare(rtoc::DareMethod::Iterative, diag2(1 - 1e-9, 1.5), b, MatX::Identity(2, 2), r).status,
            Status::NotStabilizable);
  // Every method agrees there: a closed-loop mode at or above 1 - sqrt(eps) = 1 - 1.5e-8 is
  // accepted only when the PBH test finds (A, B) stabilisable (DareResult::spectral_radius).
  for (const rtoc::DareMethod m : {rtoc::DareMethod::Automatic, rtoc::DareMethod::Doubling, rtoc::DareMethod::Schur})
    EXPECT_EQ(solve_dare(m, diag2(1 - 1e-9, 1.5), b, MatX::Identity(2, 2), r).status, Status::NotStabilizable)
        << rtoc::to_string(m);
}

TEST(DareAdversarial, UnstableUncontrollableModeIsNotStabilizableForEveryMethodAndKeepsP) {
  // (1) The uncontrollable mode 1.3 hidden by a similarity T (A = T diag(1.3, 0.4) T^-1,
  // B = T [0; 1]) and weights spanning 1e-8..1e8; (2) an uncontrollable mode 1 + 1e-9,
  // outside the unit circle by 1e-9. No stabilising solution exists: every method must
  // end with the documented NotStabilizable (the PBH test), and P, K keep the previous
  // successful solve bit for bit.
  MatX t(2, 2), a0 = diag2(1.3, 0.4), b0(2, 1);
  t << 1, 2, 0.5, 3;
  b0 << 0, 1;
  const MatX a_hidden = t * a0 * t.inverse(), b_hidden = t * b0;
  MatX b1(2, 1);
  b1 << 0, 1;
  const MatX r = MatX::Identity(1, 1);
  for (const rtoc::DareMethod m : {rtoc::DareMethod::Automatic, rtoc::DareMethod::Doubling,
                                   rtoc::DareMethod::Schur, rtoc::DareMethod::Iterative}) {
    SCOPED_TRACE(rtoc::to_string(m));
    rtoc::DareSettings<double> s;
    s.method = m;
    Dare solver(s, 2, 1);
    ASSERT_EQ(solver.solve(diag2(0.5, 0.5), b1, MatX::Identity(2, 2), r).status, Status::Success);
    const MatX p0 = solver.P(), k0 = solver.K();
    EXPECT_EQ(solver.solve(a_hidden, b_hidden, diag2(1e-8, 1e8), r).status, Status::NotStabilizable);
    EXPECT_EQ(solver.solve(diag2(1 + 1e-9, 1.5), b1, MatX::Identity(2, 2), r).status, Status::NotStabilizable);
    EXPECT_TRUE(same_bits(solver.P(), p0));
    EXPECT_TRUE(same_bits(solver.K(), k0));
  }
}

TEST(DareAdversarial, ZeroInputWeightIsSolvedBySchurAndByIterationAlike) {
  // R = 0 with B of full column rank: R + B'PB = B'PB > 0 for P >= Q > 0, so the DARE
  // has its stabilising solution. Documented: Doubling needs R^-1 (NotPositiveDefinite),
  // Schur does not (Automatic falls back to it), Iterative needs only R + B'P_kB > 0.
  // Reference: long-double value iteration; tolerance: the section's bound.
  MatX a(2, 2), b(2, 1);
  a << 1.1, 0.3, 0, 0.95;
  b << 0, 1;
  const MatX q = MatX::Identity(2, 2), r = MatX::Zero(1, 1);
  const MatXL p_ref = value_iteration(a, b, q, r, 2000);
  EXPECT_EQ(solve_dare(rtoc::DareMethod::Doubling, a, b, q, r).status, Status::NotPositiveDefinite);
  for (const rtoc::DareMethod m : {rtoc::DareMethod::Automatic, rtoc::DareMethod::Schur, rtoc::DareMethod::Iterative}) {
    SCOPED_TRACE(rtoc::to_string(m));
    const DareResult res = solve_dare(m, a, b, q, r);
    ASSERT_EQ(res.status, Status::Success);
    const LD bound = dare_error_bound(res.P, p_ref, a, b, q, r);
    EXPECT_LT(bound, 1e-12L * p_ref.norm());
    EXPECT_LE((ld(res.P) - p_ref).norm(), bound);
  }
}

TEST(DareAdversarial, ZeroInputWeightWithDependentInputsHasNoGainAndLeavesTheOutputAlone) {
  // R = 0 and B = [b b]: R + B'PB = (b'Pb) [1 1; 1 1] is singular for every P, so no gain
  // K = (R + B'PB)^-1 B'PA exists. Documented statuses: Doubling and Iterative
  // NotPositiveDefinite (R, resp. R + B'P_0B, not PD), Schur (and Automatic, which ends
  // on it) NumericalFailure (the Cayley matrices of the singular pencil). lqr_gain passes
  // the status on and leaves k untouched; lqr_gain_from_p with R = 0, P = 0 reports
  // NotPositiveDefinite and leaves k untouched too.
  MatX a(2, 2), b(2, 2);
  a << 1.1, 0.3, 0, 0.95;
  b << 0, 0, 1, 1;
  const MatX q = MatX::Identity(2, 2), r = MatX::Zero(2, 2);
  EXPECT_EQ(solve_dare(rtoc::DareMethod::Doubling, a, b, q, r).status, Status::NotPositiveDefinite);
  EXPECT_EQ(solve_dare(rtoc::DareMethod::Iterative, a, b, q, r).status, Status::NotPositiveDefinite);
  EXPECT_EQ(solve_dare(rtoc::DareMethod::Schur, a, b, q, r).status, Status::NumericalFailure);
  EXPECT_EQ(solve_dare(rtoc::DareMethod::Automatic, a, b, q, r).status, Status::NumericalFailure);
  MatX k = MatX::Constant(2, 2, 7.0);
  const MatX k0 = k;
  EXPECT_EQ((rtoc::lqr_gain<double, Dynamic, Dynamic>(a, b, q, r, k)), Status::NumericalFailure);
  EXPECT_TRUE(same_bits(k, k0));
  EXPECT_EQ((rtoc::lqr_gain_from_p<double, Dynamic, Dynamic>(a, b, r, MatX::Zero(2, 2), MatX::Zero(2, 2), k)),
            Status::NotPositiveDefinite);
  EXPECT_TRUE(same_bits(k, k0));
}

// =======================================================================================
// OCP-QP interior point (qp/riccati_ipm.hpp) and its dense-KKT baseline (qp/ocp_qp_dense.hpp),
// on the double integrator x+ = [1 0.1; 0 1] x + [0.005; 0.1] u.
using Qp = rtoc::OcpQp<double, Dynamic, Dynamic, Dynamic, Dynamic>;
using Ipm = rtoc::RiccatiIpm<double, Dynamic, Dynamic, Dynamic, Dynamic>;
using DenseIpm = rtoc::OcpQpDenseIpm<double, Dynamic, Dynamic, Dynamic, Dynamic>;
using IpmSettings = rtoc::OcpQpIpmSettings<double>;

Qp di_qp(Index n, Index ng, double q1, double q2, double r, double p0, double v0) {
  Qp qp(n, 2, 1, ng);
  for (Index k = 0; k <= n; ++k) {
    auto& s = qp[k];
    s.A << 1, 0.1, 0, 1;
    s.B << 0.005, 0.1;
    s.Q = diag2(q1, q2);
    s.R(0, 0) = r;
  }
  qp.x0 << p0, v0;
  return qp;
}

IpmSettings tight(double tol) {
  IpmSettings s;
  s.tol_stationarity = s.tol_equality = s.tol_inequality = s.tol_complementarity = tol;
  return s;
}

/// Condensed form of an OcpQp without inequalities, b = 0, q = r = 0, S = 0 (x0 fixed):
/// J(u) = 0.5 u'Hc u + gc'u + const over u = (u_0..u_{N-1}), in long double.
struct Condensed {
  MatXL h;
  VecXL g;
};
Condensed condense(const Qp& qp) {
  const Index n = qp.horizon(), nx = qp.nx(), nu = qp.nu();
  Condensed c{MatXL::Zero(n * nu, n * nu), VecXL::Zero(n * nu)};
  MatXL phi = MatXL::Zero(nx, n * nu);  // d x_k / d u
  VecXL free = qp.x0.cast<LD>();       // x_k for u = 0
  for (Index k = 0; k < n; ++k) {
    c.h.block(k * nu, k * nu, nu, nu) += qp[k].R.cast<LD>();
    const MatXL a = qp[k].A.cast<LD>(), b = qp[k].B.cast<LD>();
    phi = (a * phi).eval();
    phi.block(0, k * nu, nx, nu) += b;
    free = (a * free).eval();
    const MatXL q = qp[k + 1].Q.cast<LD>();
    c.h += phi.transpose() * q * phi;
    c.g += phi.transpose() * q * free;
  }
  return c;
}

/// Spectral condition number of a symmetric positive-definite matrix (double precision).
double condition(const MatXL& h) {
  Eigen::SelfAdjointEigenSolver<MatX> eig(h.cast<double>(), Eigen::EigenvaluesOnly);
  return eig.eigenvalues().maxCoeff() / eig.eigenvalues().minCoeff();
}

TEST(RiccatiIpmAdversarial, WeightsSpanning1e16MatchTheExactOptimumAndTheDenseBaseline) {
  // Q = diag(1e-8, 1e8), R = 1, N = 10, x0 = (1, 1). Without inequalities the IPM takes
  // one Newton step, i.e. solves the KKT system once; the reference is the condensed
  // optimum u* = -Hc^-1 gc solved in long double. A backward-stable solve of a system
  // with condition kappa(Hc) meets |u - u*| <= c eps kappa |u*|; c = 100 covers the
  // dimension factors (N nu = 10). The bound is checked to be far below |u*|.
  Qp qp = di_qp(10, 0, 1e-8, 1e8, 1, 1, 1);
  const Condensed c = condense(qp);
  const VecXL u_ref = -c.h.llt().solve(c.g);
  const double kappa = condition(c.h);
  const double u_inf = double(u_ref.cwiseAbs().maxCoeff());
  const double tol = 100 * kEps * kappa * u_inf;
  EXPECT_LT(tol, 1e-4 * u_inf);
  Ipm riccati({}, 10, 2, 1, 0);
  DenseIpm dense({}, 10, 2, 1, 0);
  ASSERT_EQ(riccati.solve(qp).status, Status::Success);
  ASSERT_EQ(dense.solve(qp).status, Status::Success);
  for (Index k = 0; k < 10; ++k) {
    EXPECT_NEAR(riccati.u(k)(0), double(u_ref(k)), tol) << "k = " << k;
    EXPECT_NEAR(dense.u(k)(0), double(u_ref(k)), tol) << "k = " << k;
  }
  // With an active input bound both backends run the same interior-point iterations and
  // differ only by the rounding of their Newton solves: the same kappa bound applies to
  // their difference (|u| <= 3 here, so the absolute bound is c eps kappa 3).
  for (Index k = 0; k < 10; ++k) {
    qp[k].lbu(0) = -3;
    qp[k].ubu(0) = 3;
  }
  ASSERT_EQ(riccati.solve(qp).status, Status::Success);
  ASSERT_EQ(dense.solve(qp).status, Status::Success);
  // The lower bound binds at k = 0 (unconstrained u0* ~ -9.9): the IPM stops with
  // mu <= 1e-8 (problem scales 1), so t lam <= m mu and u_0 sits at most m 1e-8 / lam
  // above -3, plus the primal residual 1e-8 max(1, 3).
  const double lam = riccati.lam_lower(0)(2);
  ASSERT_GT(lam, 1.0);
  EXPECT_NEAR(riccati.u(0)(0), -3, double(riccati.info().inequality_count) * 1e-8 / lam + 3e-8);
  for (Index k = 0; k < 10; ++k) EXPECT_NEAR(riccati.u(k)(0), dense.u(k)(0), 100 * kEps * kappa * 3) << k;
}

TEST(RiccatiIpmAdversarial, BoundsMeetingWithinAGapOf1e9GiveThePointOnTheBoundary) {
  // u_0 in [0.5, 0.5 + 1e-9] and u_0 in [0.5, 0.5] (an equality through the bounds);
  // the unconstrained optimum is u_0 < 0 (x0 = (1, 0) is pushed back), so the constrained
  // optimum is u_0 = 0.5. Documented termination: |rq| <= tol_inequality max(1, |bounds|)
  // (1e-8 here), so u_0 may leave [lb, ub] by at most that, and |u_0 - 0.5| <= 1e-9 + 1e-8.
  Qp qp = di_qp(5, 0, 1, 1, 1, 1, 0);
  Ipm ipm({}, 5, 2, 1, 0);
  ASSERT_EQ(ipm.solve(qp).status, Status::Success);
  ASSERT_LT(ipm.u(0)(0), 0.0);
  for (const double width : {1e-9, 0.0}) {
    SCOPED_TRACE(width);
    qp[0].lbu(0) = 0.5;
    qp[0].ubu(0) = 0.5 + width;
    ASSERT_EQ(ipm.solve(qp).status, Status::Success);
    EXPECT_GE(ipm.u(0)(0), 0.5 - 1e-8);
    EXPECT_LE(ipm.u(0)(0), 0.5 + width + 1e-8);
    EXPECT_LE(ipm.info().res_inequality, 1e-8);
  }
}

TEST(RiccatiIpmAdversarial, BoundsCrossedBy1e9AreInvalidInputAndKeepTheSolution) {
  // lb = ub + 1e-9 on one variable: OcpQp::validate documents "a lower bound exceeds its
  // upper bound" as InvalidInput (bad data, not an infeasible problem); the solution of
  // the previous successful solve stays bit for bit.
  Qp qp = di_qp(5, 0, 1, 1, 1, 1, 0);
  Ipm ipm({}, 5, 2, 1, 0);
  ASSERT_EQ(ipm.solve(qp).status, Status::Success);
  const VecX u0 = ipm.u(0), x3 = ipm.x(3);
  qp[0].lbu(0) = 0.5 + 1e-9;
  qp[0].ubu(0) = 0.5;
  EXPECT_EQ(ipm.solve(qp).status, Status::InvalidInput);
  qp[0].lbu(0) = -kInf;
  qp[0].ubu(0) = kInf;
  qp[2].lbx(1) = 1e-9;
  qp[2].ubx(1) = 0;
  EXPECT_EQ(ipm.solve(qp).status, Status::InvalidInput);
  EXPECT_TRUE(same_bits(ipm.u(0), u0));
  EXPECT_TRUE(same_bits(ipm.x(3), x3));
}

TEST(RiccatiIpmAdversarial, ContradictionOf1e9ThroughTheDynamicsIsInfeasibleOnceAboveTheTolerance) {
  // N = 1, x0 = 0, |u_0| <= 1: v_1 = 0.1 u_0 <= 0.1, while the terminal bound asks
  // v_1 >= 0.1 + d. For d = 1e-9 the violation is below the default tol_inequality (1e-8,
  // relative to max(1, |bounds|)): by the documented termination test a point violating
  // by <= 1e-8 is a Success, and it must violate by no more than that. With all
  // tolerances 1e-12 the same problem is infeasible beyond tolerance: the documented
  // Farkas test must say Infeasible; so must d = 1e-3 with the defaults. The solution of
  // the last Success stays bit for bit.
  Qp qp = di_qp(1, 0, 1, 1, 1, 0, 0);
  qp[0].lbu(0) = -1;
  qp[0].ubu(0) = 1;
  qp[1].lbx(1) = 0.1 + 1e-9;
  Ipm ipm({}, 1, 2, 1, 0);
  ASSERT_EQ(ipm.solve(qp).status, Status::Success);
  EXPECT_GE(ipm.x(1)(1), 0.1 + 1e-9 - 1e-8);
  EXPECT_LE(ipm.u(0)(0), 1 + 1e-8);
  const VecX u0 = ipm.u(0);
  ipm.settings() = tight(1e-12);
  EXPECT_EQ(ipm.solve(qp).status, Status::Infeasible);
  ipm.settings() = IpmSettings{};
  qp[1].lbx(1) = 0.1 + 1e-3;
  EXPECT_EQ(ipm.solve(qp).status, Status::Infeasible);
  EXPECT_TRUE(same_bits(ipm.u(0), u0));
  // Touching (d = 0) and a 1e-9 gap (d = -1e-9) are feasible: Success with v_1 on the
  // bound to the tightened tolerance.
  ipm.settings() = tight(1e-12);
  for (const double d : {0.0, -1e-9}) {
    qp[1].lbx(1) = 0.1 + d;
    ASSERT_EQ(ipm.solve(qp).status, Status::Success) << d;
    EXPECT_NEAR(ipm.x(1)(1), 0.1 + d, 1e-11) << d;
  }
}

/// N = 3 stages with the general row g_k = u_k + 0.5 v_k bounded by [lo, hi] (one row),
/// or the same row three times: twice verbatim and once scaled by 1e3 (bounds too).
/// x0 = (p0, 0), Q = I, R = 1.
Qp row_qp(Index ng, double p0, double lo, double hi) {
  Qp qp = di_qp(3, ng, 1, 1, 1, p0, 0);
  for (Index k = 0; k < 3; ++k) {
    for (Index i = 0; i < ng; ++i) {
      const double s = (i == 2) ? 1e3 : 1.0;
      qp[k].D(i, 0) = s;
      qp[k].C(i, 1) = 0.5 * s;
      qp[k].lg(i) = lo * s;
      qp[k].ug(i) = hi * s;
    }
  }
  return qp;
}

/// Inputs when the row is held at g_k = c at every stage (v_0 = 0): u_k = c - 0.5 v_k,
/// v_{k+1} = v_k + 0.1 u_k, whatever the cost (the constraints determine them).
std::vector<double> row_pinned_inputs(double c) {
  std::vector<double> u;
  double v = 0;
  for (int k = 0; k < 3; ++k) {
    u.push_back(c - 0.5 * v);
    v += 0.1 * u.back();
  }
  return u;
}

TEST(RiccatiIpmAdversarial, DuplicatedAndScaledGeneralRowsGiveTheConstraintDeterminedSolution) {
  // |u_k + 0.5 v_k| <= 0.2 with x0 = (100, 0): the cost pushes as hard as allowed, the
  // lower side binds at every stage (multiplier >= 0.1, checked), so the optimum is the
  // closed form row_pinned_inputs(-0.2). With the duplicated and scaled rows the feasible
  // set and the optimum are the same. Tolerance: the IPM stops with mu <= tol (1e-12,
  // problem scales 1), so each side has t lam <= m mu (m = inequality_count) and the row,
  // pinned by its copies with multipliers s_i lam_i summing to lam (>= lam_min), sits at
  // most 3 m tol / lam_min inside its bound, plus the primal residual tol max(1, |bounds|);
  // an offset moves each later u by at most as much (|du_k / dg_j| <= 1 here): N times.
  const std::vector<double> u_ref = row_pinned_inputs(-0.2);
  for (const Index ng : {Index(1), Index(3)}) {
    SCOPED_TRACE(ng);
    Ipm ipm(tight(1e-12), 3, 2, 1, ng);
    ASSERT_EQ(ipm.solve(row_qp(ng, 100, -0.2, 0.2)).status, Status::Success);
    double lam_min = kInf;
    for (Index k = 0; k < 3; ++k) {
      double lam = 0;
      for (Index i = 0; i < ng; ++i) lam += (i == 2 ? 1e3 : 1.0) * ipm.lam_lower(k)(3 + i);
      lam_min = std::min(lam_min, lam);
    }
    ASSERT_GE(lam_min, 0.1);
    const double m = double(ipm.info().inequality_count), bounds = ng == 3 ? 200.0 : 1.0;
    const double tol = 3 * (3 * m * 1e-12 / lam_min + 1e-12 * bounds);
    EXPECT_LT(tol, 1e-8);
    for (Index k = 0; k < 3; ++k) EXPECT_NEAR(ipm.u(k)(0), u_ref[std::size_t(k)], tol) << k;
  }
}

TEST(RiccatiIpmAdversarial, DuplicatedAndScaledEqualityRowsGiveTheConstraintDeterminedSolution) {
  // u_k + 0.5 v_k = -0.1 (lg = ug) as one row, and as three (twice verbatim, once scaled
  // by 1e3): the equalities determine u completely, u = row_pinned_inputs(-0.1) in closed
  // form. At tolerance 1e-11 the rows are met to the primal residual tol max(1, |bounds|)
  // (|bounds| = 100 for the scaled copy), and an offset moves later inputs at most as
  // much: |u - u_ref| <= N tol max(1, |bounds|).
  const std::vector<double> u_ref = row_pinned_inputs(-0.1);
  for (const Index ng : {Index(1), Index(3)}) {
    SCOPED_TRACE(ng);
    Ipm ipm(tight(1e-11), 3, 2, 1, ng);
    ASSERT_EQ(ipm.solve(row_qp(ng, 1, -0.1, -0.1)).status, Status::Success);
    const double tol = 3 * 1e-11 * (ng == 3 ? 100.0 : 1.0);
    for (Index k = 0; k < 3; ++k) EXPECT_NEAR(ipm.u(k)(0), u_ref[std::size_t(k)], tol) << k;
  }
}

TEST(RiccatiIpmAdversarial, DuplicatedAndScaledEqualityRowsConvergeAtATightTolerance) {
  // The same three equality rows at tolerance 1e-12: the single row converges in 6
  // iterations; the duplicated problem, whose multipliers are not unique (any split of
  // lam over the copies), has the same solution and must too. Both sides of each copy
  // carry a multiplier growing like mu / t, so lam_l - lam_u rounds at eps |lam| times the
  // row entries (1e3): the stationarity test's rounding floor 8 eps T counts that term
  // (docs/qp.md). Before it, the residual stalled at 5e-12 and then grew (0.85 after 50
  // iterations, 1.7e45 after 200): MaxIterations. Reference: the closed form, to the
  // primal residual tol max(1, |bounds|) = 1e-10 carried over N = 3 stages.
  const std::vector<double> u_ref = row_pinned_inputs(-0.1);
  Ipm one(tight(1e-12), 3, 2, 1, 1), three(tight(1e-12), 3, 2, 1, 3);
  ASSERT_EQ(one.solve(row_qp(1, 1, -0.1, -0.1)).status, Status::Success);
  ASSERT_EQ(three.solve(row_qp(3, 1, -0.1, -0.1)).status, Status::Success);
  EXPECT_LE(three.info().iterations, 20);
  for (Index k = 0; k < 3; ++k) EXPECT_NEAR(three.u(k)(0), u_ref[std::size_t(k)], 3 * 1e-12 * 100) << k;
}

TEST(RiccatiIpmAdversarial, ZeroInputAndStateWeightsAreNotPositiveDefiniteAndKeepTheSolution) {
  // R = Q = 0 and no input bounds: Re_k = R + B'P B = 0 at every stage. Documented:
  // NotPositiveDefinite ("a stage Hessian of the Newton system is not positive
  // definite"); the previous solution stays bit for bit.
  Ipm ipm({}, 5, 2, 1, 0);
  ASSERT_EQ(ipm.solve(di_qp(5, 0, 1, 1, 1, 1, 0)).status, Status::Success);
  const VecX u0 = ipm.u(0), x5 = ipm.x(5);
  EXPECT_EQ(ipm.solve(di_qp(5, 0, 0, 0, 0, 1, 0)).status, Status::NotPositiveDefinite);
  EXPECT_TRUE(same_bits(ipm.u(0), u0));
  EXPECT_TRUE(same_bits(ipm.x(5), x5));
}

TEST(RiccatiIpmAdversarial, ZeroInputWeightWithATerminalWeightIsTheDeadbeatLaw) {
  // x+ = x + u, N = 1, R = 0, Q_N = 1, x0 = 0.7: Re = B'Q_N B = 1 > 0, so the QP is
  // strictly convex and its optimum is the deadbeat u_0 = -x0, x_1 = 0 (cost 0). Both
  // are a single Newton step of exact data: equal to 2 ulp of x0.
  Qp qp(1, 1, 1, 0);
  qp[0].A(0, 0) = 1;
  qp[0].B(0, 0) = 1;
  qp[1].Q(0, 0) = 1;
  qp.x0(0) = 0.7;
  Ipm ipm({}, 1, 1, 1, 0);
  ASSERT_EQ(ipm.solve(qp).status, Status::Success);
  EXPECT_NEAR(ipm.u(0)(0), -0.7, 2 * kEps * 0.7);
  EXPECT_NEAR(ipm.x(1)(0), 0.0, 2 * kEps * 0.7);
}

TEST(RiccatiIpmAdversarial, HugeInitialStateOfAFeasibleProblemIsNotInfeasible) {
  // States free, |u| <= 1, x0 = (s, s): every input sequence within the bounds is
  // feasible, so Status::Infeasible ("the constraints admit no solution") is wrong for
  // every s; the optimum saturates u at -1 for large s (reference: the bound binds, u_0 =
  // -1 to the tolerance 1e-6, the IPM's relative 1e-8 on a problem of scale s). Before the
  // Farkas test was made relative to the data scale max(|x0|, |b|, |bounds|), s = 1e8 was
  // declared Infeasible after one iteration (an absolute 1/(n_z tol_infeasibility)
  // threshold). Before the stationarity test had its rounding floor 8 eps T (T the largest
  // term |Q x|, |A'pi|, ... at the iterate; docs/qp.md), s >= 1e8 ended in MaxIterations:
  // the residual floor eps |Q x| N (2.4e-7 at 1e8) was above the data-relative 1e-8.
  for (const double s : {1e6, 1e8, 1e12}) {
    SCOPED_TRACE(s);
    Qp qp = di_qp(10, 0, 1, 1, 1, s, s);
    for (Index k = 0; k < 10; ++k) {
      qp[k].lbu(0) = -1;
      qp[k].ubu(0) = 1;
    }
    Ipm ipm({}, 10, 2, 1, 0);
    ASSERT_EQ(ipm.solve(qp).status, Status::Success);
    EXPECT_NEAR(ipm.u(0)(0), -1, 1e-6);
  }
}

// =======================================================================================
// Dense QP (qp/dense_qp.hpp), Goldfarb–Idnani.
using Dqp = rtoc::DenseQp<double, Dynamic, Dynamic>;
const VecX kFree2 = VecX::Constant(2, kInf);

TEST(DenseQpAdversarial, HessianWithCondition1e12MatchesTheClosedFormOnTheActiveRow) {
  // H = diag(1e-6, 1e6), g = (1e-6, -1e6), row z1 + z2 >= 3 (active: the unconstrained
  // minimiser -H^-1 g = (-1, 1) has z1 + z2 = 0). Closed form on the active row:
  // z = z0 + H^-1 a (b - a'z0) / (a'H^-1 a), evaluated in long double. The header states
  // that the steps from z0 = -H^-1 g are rounded at ~64 eps |z0|; with |z0| and |z| both
  // O(1) the tolerance is 64 eps max(|z|, |z0|).
  const MatX h = diag2(1e-6, 1e6);
  VecX g(2);
  g << 1e-6, -1e6;
  MatX c(1, 2);
  c << 1, 1;
  const VecX lb = VecX::Constant(1, 3.0), ub = VecX::Constant(1, kInf);
  Dqp qp({}, 2, 1);
  ASSERT_EQ(qp.solve(h, g, c, lb, ub, -kFree2, kFree2).status, Status::Success);
  const LD h1 = 1e-6L, h2 = 1e6L, z01 = -1e-6L / h1, z02 = 1e6L / h2;
  const LD t = (3 - z01 - z02) / (1 / h1 + 1 / h2);
  const double z1 = double(z01 + t / h1), z2 = double(z02 + t / h2);
  const double tol = 64 * kEps * std::max({std::abs(z1), std::abs(z2), 1.0});
  EXPECT_NEAR(qp.solution()(0), z1, tol);
  EXPECT_NEAR(qp.solution()(1), z2, tol);
  EXPECT_EQ(qp.info().active_constraints, 1);
}

TEST(DenseQpAdversarial, HessianBeyondThePivotThresholdIsNotPositiveDefiniteAndKeepsTheSolution) {
  // Documented (core/linalg.hpp, used by set_hessian): a Cholesky pivot with
  // L_ii^2 <= 8 eps max_i |H_ii| is numerically singular -> NotPositiveDefinite. For a
  // diagonal H that is max/min > 1 / (8 eps) = 5.6e14: diag(1e-6, 1e8) (1e14) passes,
  // diag(1e-7, 1e8) (1e15) and diag(1e-8, 1e8) (1e16) do not. A rejected Hessian keeps
  // the previous solution bit for bit.
  MatX c(1, 2);
  c << 1, 1;
  const VecX g = VecX::Constant(2, 1.0), lb = VecX::Constant(1, -1.0), ub = VecX::Constant(1, 1.0);
  Dqp qp({}, 2, 1);
  ASSERT_EQ(qp.solve(diag2(1e-6, 1e8), g, c, lb, ub, -kFree2, kFree2).status, Status::Success);
  const VecX z0 = qp.solution();
  EXPECT_EQ(qp.solve(diag2(1e-7, 1e8), g, c, lb, ub, -kFree2, kFree2).status, Status::NotPositiveDefinite);
  EXPECT_EQ(qp.solve(diag2(1e-8, 1e8), g, c, lb, ub, -kFree2, kFree2).status, Status::NotPositiveDefinite);
  EXPECT_TRUE(same_bits(qp.solution(), z0));
}

TEST(DenseQpAdversarial, RowBoundsMeetingWithinAGapOf1e9GiveThePointOnTheNearSide) {
  // H = I, g = (-5, -5): the unconstrained minimiser (5, 5) lies above the row
  // 1 <= z1 + z2 <= 1 + w, so the optimum is the projection onto z1 + z2 = 1 + w:
  // z = ((1 + w) / 2) (1, 1). Tolerance: the documented primal tolerance 1e3 eps max(1, |b|)
  // on the row and 64 eps |z0| (|z0| = 5) on z, whichever is larger: 64 eps 5.
  const MatX h = MatX::Identity(2, 2);
  const VecX g = VecX::Constant(2, -5.0);
  MatX c(1, 2);
  c << 1, 1;
  Dqp qp({}, 2, 1);
  for (const double w : {1e-9, 0.0}) {
    SCOPED_TRACE(w);
    const VecX lb = VecX::Constant(1, 1.0), ub = VecX::Constant(1, 1.0 + w);
    ASSERT_EQ(qp.solve(h, g, c, lb, ub, -kFree2, kFree2).status, Status::Success);
    EXPECT_NEAR(qp.solution()(0), (1 + w) / 2, 64 * kEps * 5);
    EXPECT_NEAR(qp.solution()(1), (1 + w) / 2, 64 * kEps * 5);
    EXPECT_LE(qp.solution().sum(), 1 + w + 1e3 * kEps);
  }
  // Box bounds meeting exactly (zlb_1 = zub_1 = 0.25) are an equality: z1 = 0.25 and
  // z2 = 5 (free, its unconstrained value), to the same 64 eps |z0|.
  VecX zl(2), zu(2);
  zl << 0.25, -kInf;
  zu << 0.25, kInf;
  ASSERT_EQ(qp.solve(h, g, c, VecX::Constant(1, -kInf), VecX::Constant(1, kInf), zl, zu).status, Status::Success);
  EXPECT_NEAR(qp.solution()(0), 0.25, 64 * kEps * 5);
  EXPECT_NEAR(qp.solution()(1), 5, 64 * kEps * 5);
}

TEST(DenseQpAdversarial, ParallelRowsCrossingBy1e9AreInfeasibleAtEveryRowScale) {
  // z1 + z2 >= 1 and s (z1 + z2) <= s (1 - 1e-9) for s = 1, 1e8, 1e-8: contradictory by
  // 1e-9, 4.5e6 times the primal tolerance (1e3 eps). The second normal is dependent on
  // the first, so GI's Step 2(a) applies: documented Infeasible. A row against a box
  // bound crossing by 1e-9 (z1 <= 0.5 - 1e-9, z2 <= 0.5, z1 + z2 >= 1) likewise. The
  // previous solution stays bit for bit.
  const MatX h = MatX::Identity(2, 2);
  const VecX g = VecX::Constant(2, -5.0);
  Dqp qp({}, 2, 2);
  MatX c(2, 2);
  c << 1, 1, 1, 1;
  VecX lb(2), ub(2);
  lb << 1, -kInf;
  ub << kInf, 1 + 1e-9;
  ASSERT_EQ(qp.solve(h, g, c, lb, ub, -kFree2, kFree2).status, Status::Success);  // a 1e-9 gap
  const VecX z0 = qp.solution();
  for (const double s : {1.0, 1e8, 1e-8}) {
    SCOPED_TRACE(s);
    c.row(1).setConstant(s);
    ub(1) = s * (1 - 1e-9);
    EXPECT_EQ(qp.solve(h, g, c, lb, ub, -kFree2, kFree2).status, Status::Infeasible);
  }
  Dqp one({}, 2, 1);
  MatX c1(1, 2);
  c1 << 1, 1;
  VecX zu(2);
  zu << 0.5 - 1e-9, 0.5;
  EXPECT_EQ(one.solve(h, g, c1, VecX::Constant(1, 1.0), VecX::Constant(1, kInf), -kFree2, zu).status,
            Status::Infeasible);
  zu(0) = 0.5 + 1e-9;
  ASSERT_EQ(one.solve(h, g, c1, VecX::Constant(1, 1.0), VecX::Constant(1, kInf), -kFree2, zu).status,
            Status::Success);
  EXPECT_NEAR(one.solution()(1), 0.5, 64 * kEps * 5);  // both the box and the row bind
  EXPECT_NEAR(one.solution()(0), 0.5 + 1e-9, 64 * kEps * 5);
  EXPECT_TRUE(same_bits(qp.solution(), z0));
}

TEST(DenseQpAdversarial, SameRowCrossedBy1e9IsInvalidInput) {
  // lb = ub + 1e-9 on one row or one box entry: documented InvalidInput ("lb > ub"),
  // previous solution kept bit for bit.
  const MatX h = MatX::Identity(2, 2);
  const VecX g = VecX::Constant(2, -5.0);
  MatX c(1, 2);
  c << 1, 1;
  Dqp qp({}, 2, 1);
  ASSERT_EQ(qp.solve(h, g, c, VecX::Constant(1, 1.0), VecX::Constant(1, 2.0), -kFree2, kFree2).status,
            Status::Success);
  const VecX z0 = qp.solution();
  EXPECT_EQ(qp.solve(h, g, c, VecX::Constant(1, 1.0 + 1e-9), VecX::Constant(1, 1.0), -kFree2, kFree2).status,
            Status::InvalidInput);
  VecX zl = -kFree2, zu = kFree2;
  zl(1) = 1e-9;
  zu(1) = 0;
  EXPECT_EQ(qp.solve(h, g, c, VecX::Constant(1, 1.0), VecX::Constant(1, 2.0), zl, zu).status, Status::InvalidInput);
  EXPECT_TRUE(same_bits(qp.solution(), z0));
}

TEST(DenseQpAdversarial, DuplicatedAndParallelRowsAtScales1e8And1eMinus8GiveTheSameSolution) {
  // Base: z1 + z2 + z3 = 2 and z1 - z2 >= 0.5 (both active). Then the same feasible set
  // with six rows: the equality twice, scaled by 1e8, and the inequality also as
  // 2 (z1 - z2) >= 1 and 1e-8 (z1 - z2) >= 0.5e-8. Rank-deficient rows change neither the
  // feasible set nor the optimum: z equal to 64 eps |z0| (the header's rounding of the
  // steps from z0; |z0| ~ 1), and the row forces C'y equal to the same tolerance scaled
  // by |H| (stationarity H z + g + C'y = 0 with the same z).
  MatX h(3, 3);
  h << 4, 1, 0, 1, 3, 0.5, 0, 0.5, 2;
  VecX g(3);
  g << -1, -2, -3;
  MatX c1(2, 3);
  c1 << 1, 1, 1, 1, -1, 0;
  VecX l1(2), u1(2);
  l1 << 2, 0.5;
  u1 << 2, kInf;
  MatX c6(6, 3);
  c6 << 1, 1, 1, 1, -1, 0, 1, 1, 1, 1e8, 1e8, 1e8, 2, -2, 0, 1e-8, -1e-8, 0;
  VecX l6(6), u6(6);
  l6 << 2, 0.5, 2, 2e8, 1, 0.5e-8;
  u6 << 2, kInf, 2, 2e8, kInf, kInf;
  const VecX free3 = VecX::Constant(3, kInf);
  Dqp base({}, 3, 2), dup({}, 3, 6);
  ASSERT_EQ(base.solve(h, g, c1, l1, u1, -free3, free3).status, Status::Success);
  ASSERT_EQ(dup.solve(h, g, c6, l6, u6, -free3, free3).status, Status::Success);
  const double tol = 64 * kEps * 4;
  EXPECT_NEAR((base.solution() - dup.solution()).lpNorm<Eigen::Infinity>(), 0, tol);
  const VecX f1 = c1.transpose() * base.multipliers(), f6 = c6.transpose() * dup.multipliers();
  EXPECT_NEAR((f1 - f6).lpNorm<Eigen::Infinity>(), 0, 8 * tol);
  EXPECT_EQ(dup.info().active_constraints, 2);  // dependent rows are never factorised
  // The duplicated equality moved by 1e-9 (z1 + z2 + z3 = 2 + 1e-9 next to = 2) is
  // inconsistent beyond the primal tolerance: documented Infeasible, solution kept.
  const VecX z0 = dup.solution();
  l6(2) = u6(2) = 2 + 1e-9;
  EXPECT_EQ(dup.solve(h, g, c6, l6, u6, -free3, free3).status, Status::Infeasible);
  EXPECT_TRUE(same_bits(dup.solution(), z0));
}

TEST(DenseQpAdversarial, SingularHessianIsNotPositiveDefiniteAndKeepsTheSolution) {
  // H = diag(1, 0) (an input without weight): documented NotPositiveDefinite from
  // set_hessian and from every solve until a valid Hessian is set; solution kept.
  MatX c(1, 2);
  c << 1, 1;
  const VecX g = VecX::Constant(2, 1.0), lb = VecX::Constant(1, -1.0), ub = VecX::Constant(1, 1.0);
  Dqp qp({}, 2, 1);
  ASSERT_EQ(qp.solve(MatX::Identity(2, 2), g, c, lb, ub, -kFree2, kFree2).status, Status::Success);
  const VecX z0 = qp.solution();
  EXPECT_EQ(qp.set_hessian(diag2(1, 0)), Status::NotPositiveDefinite);
  EXPECT_EQ(qp.solve(g, c, lb, ub, -kFree2, kFree2).status, Status::NotPositiveDefinite);
  EXPECT_EQ(qp.solve(diag2(1, 0), g, c, lb, ub, -kFree2, kFree2).status, Status::NotPositiveDefinite);
  EXPECT_TRUE(same_bits(qp.solution(), z0));
}

TEST(DenseQpAdversarial, SubnormalRowWithAVariableFixedAtDblMaxIsInfeasibleOrMetExactly) {
  // Row t (z1 + z2) with t = 4.9e-320 (subnormal) and both variables fixed by their boxes,
  // z1 = 2.03, z2 = DBL_MAX; H = t I, g = t 1. The row value is t (2.03 + DBL_MAX) = 8.8e-12
  // (rounding aside), 40 times the default primal tolerance 2.2e-13 (DenseQpSettings:
  // ptol max(1, |n| |z|), |n| |z| = 1.2e-11): with the upper bound 2t the problem is
  // Infeasible and the solution is kept; with the upper bound 1e-11 it is feasible and the
  // solution is the fixed point exactly. Regression of fuzz_dense_qp: the squared norm of
  // the scaled row (entries 6.6e-166) underflowed to 0, the row counted as the zero row and
  // Success came back 8.8e-12 over its bound.
  const double t = 4.9001430754534832e-320, big = std::numeric_limits<double>::max();
  MatX c(1, 2);
  c << t, t;
  const MatX h = t * MatX::Identity(2, 2);
  const VecX g = VecX::Constant(2, t), lb = VecX::Constant(1, 0.0);
  const VecX zfix = Eigen::Vector2d(2.0312046997787441, big);
  Dqp qp({}, 2, 1);
  ASSERT_EQ(qp.solve(h, g, c, lb, VecX::Constant(1, 1e-11), zfix, zfix).status, Status::Success);
  const VecX z = qp.solution();
  EXPECT_EQ(z(0), zfix(0));
  EXPECT_EQ(z(1), big);
  EXPECT_EQ(qp.solve(h, g, c, lb, VecX::Constant(1, 2 * t), zfix, zfix).status, Status::Infeasible);
  EXPECT_TRUE(same_bits(qp.solution(), z));
}

TEST(DenseQpAdversarial, TinyHessianAndHugeRowGiveTheTinyMultiplierOfTheActiveRow) {
  // H = 1e-226, g = -+2.5, one row 1e62 z in [1.75, 2.5]. The unconstrained minimiser
  // -g/H = +-2.5e226 puts the row at +-2.5e288, so the optimum is on the upper (g < 0) or
  // the lower (g > 0) bound b: z = b / 1e62, and stationarity H z + g + 1e62 y = 0 gives
  // y = -(g + H z) / 1e62 = -+2.5e-62 (H z = 2.5e-288 is below g's last bit). The step to
  // the row divides by n'H^{-1}n = 1e350, which overflows a double: computed unscaled the
  // step came out 0 and the row entered with multiplier 0, Success with stationarity 2.5
  // (regression of fuzz_dense_qp). Tolerances: z is one division (eps relative), the
  // multiplier comes from the two power-of-two-scaled divisions and the refinement of z
  // onto the row, a few eps relative; 16 eps, and the residual 16 eps |g|.
  const double h = 1e-226, c0 = 1e62;
  MatX c(1, 1);
  c << c0;
  const VecX lb = VecX::Constant(1, 1.75), ub = VecX::Constant(1, 2.5);
  const VecX free1 = VecX::Constant(1, kInf);
  for (const double g : {-2.5, 2.5}) {
    Dqp qp({}, 1, 1);
    ASSERT_EQ(qp.solve(MatX::Constant(1, 1, h), VecX::Constant(1, g), c, lb, ub, -free1, free1).status,
              Status::Success)
        << "g = " << g;
    const LD b = g < 0 ? 2.5L : 1.75L;
    const LD z = b / LD(c0), y = -(LD(g) + LD(h) * z) / LD(c0);
    EXPECT_NEAR(qp.solution()(0), double(z), 16 * kEps * double(z));
    EXPECT_NEAR(qp.multipliers()(0), double(y), 16 * kEps * std::abs(double(y)));
    EXPECT_LE(qp.info().stationarity, 16 * kEps * 2.5);
    EXPECT_EQ(qp.info().active_constraints, 1);
  }
}

TEST(DenseQpAdversarial, BoundsThatLookParallelInTheNearlySingularHessiansMetricAreNotInfeasible) {
  // H = V diag(1, 1e-14) V', V the 45-degree rotation, g = (1, 1), box [0, 1]^2. g + H z > 0
  // on the whole box, so the optimum is z = 0 with both lower bounds active and box
  // multipliers w = -(g + H 0) = (-1, -1). In the
  // metric of H^{-1} that the dependence test uses, e1 and e2 are both nearly the
  // eigenvector of 1e-14: once e1 is active, e2's part outside its span is sqrt(1e-14 / 1)
  // = 1e-7 of its length. A dependency_tolerance of 1e-6 or 1e-3 (valid settings) calls e2
  // dependent with a non-positive dual direction, GI's infeasibility proof; the box is
  // feasible, and in R^n e2 is orthogonal to e1. Regression of fuzz_dense_qp (6 variables,
  // eigenvalues of H 1e-24..4e-7, tolerance 4.2e-7: Infeasible for a box-only problem):
  // now NumericalFailure with the previous solution kept bit for bit. The default
  // tolerance (2.2e-12) separates them and solves it exactly. A row that truly contradicts
  // a bound (z1 >= 2 with z1 <= 1, z2 free: normals e1 and -e1) is still Infeasible.
  const double r = std::sqrt(0.5);
  MatX v(2, 2);
  v << r, -r, r, r;
  MatX h = v * Eigen::Vector2d(1, 1e-14).asDiagonal() * v.transpose();
  h = (0.5 * (h + h.transpose())).eval();
  const VecX g = VecX::Constant(2, 1.0), zlb = VecX::Zero(2), zub = VecX::Ones(2);
  const MatX none(0, 2);
  const VecX nb(0);
  {
    Dqp qp({}, 2, 0);
    ASSERT_EQ(qp.solve(h, g, none, nb, nb, zlb, zub).status, Status::Success);
    EXPECT_EQ(qp.solution()(0), 0.0);
    EXPECT_EQ(qp.solution()(1), 0.0);
    // The multipliers come from triangular solves with R, R'R = N'H^{-1}N of condition
    // 1e14: eps kappa(R) = 1e7 eps (observed 1.5 eps).
    EXPECT_NEAR(qp.box_multipliers()(0), -1.0, 1e7 * kEps);
    EXPECT_NEAR(qp.box_multipliers()(1), -1.0, 1e7 * kEps);
  }
  for (const double tol : {1e-6, 1e-3}) {
    rtoc::DenseQpSettings<double> st;
    st.dependency_tolerance = tol;
    Dqp qp(st, 2, 0);
    ASSERT_EQ(qp.solve(MatX::Identity(2, 2), -g, none, nb, nb, -zub, zub).status, Status::Success);
    const VecX z0 = qp.solution(), w0 = qp.box_multipliers();
    EXPECT_EQ(qp.solve(h, g, none, nb, nb, zlb, zub).status, Status::NumericalFailure) << "tol " << tol;
    EXPECT_TRUE(same_bits(qp.solution(), z0));
    EXPECT_TRUE(same_bits(qp.box_multipliers(), w0));
    Dqp qr(st, 2, 1);
    MatX c(1, 2);
    c << 1, 0;
    EXPECT_EQ(qr.solve(h, g, c, VecX::Constant(1, 2.0), VecX::Constant(1, kInf), -kFree2,
                       Eigen::Vector2d(1, kInf))
                  .status,
              Status::Infeasible)
        << "tol " << tol;
  }
}

TEST(DenseQpAdversarial, RowWhoseTermsOverflowButWhoseValueDoesNotIsEnforced) {
  // z fixed by its box at (DBL_MAX, 0.75 DBL_MAX); row 2 z1 - 2 z2 = 0.5 DBL_MAX exactly,
  // while its first term 2 DBL_MAX overflows. With the lower bound 0.6 DBL_MAX the problem
  // is Infeasible; with 0.4 DBL_MAX the fixed point is the solution, exactly. Regression
  // of fuzz_dense_qp: the row value summed to +inf and counted as meeting any lower bound
  // (Success 1e300 below one).
  const double big = std::numeric_limits<double>::max();
  MatX c(1, 2);
  c << 2, -2;
  const VecX zfix = Eigen::Vector2d(big, 0.75 * big);
  const MatX h = MatX::Identity(2, 2);
  const VecX g = VecX::Zero(2), ub = VecX::Constant(1, kInf);
  Dqp qp({}, 2, 1);
  ASSERT_EQ(qp.solve(h, g, c, VecX::Constant(1, 0.4 * big), ub, zfix, zfix).status, Status::Success);
  const VecX z = qp.solution();
  EXPECT_EQ(z(0), zfix(0));
  EXPECT_EQ(z(1), zfix(1));
  EXPECT_EQ(qp.solve(h, g, c, VecX::Constant(1, 0.6 * big), ub, zfix, zfix).status, Status::Infeasible);
  EXPECT_TRUE(same_bits(qp.solution(), z));
}

// =======================================================================================
// CBF-QP filter (safety/cbf_qp_filter.hpp) on the double integrator pdd = u (Dynamic sizes).
using DiModel = rtoc::models::DoubleIntegrator<double, Dynamic>;
using DiSystem = rtoc::ControlAffine<DiModel>;
using Filter = rtoc::CbfQpFilter<DiSystem, Dynamic>;
using CbfX = rtoc::Cbf<double, Dynamic>;
using BarrierX = rtoc::Barrier<double, Dynamic>;

CbfX cbf(const BarrierX& b) {
  CbfX c;
  c.barrier = b;
  return c;
}

/// Velocity window vmin <= v <= vmax by two first-order CBFs with alpha(h) = h:
/// u <= vmax - v and u >= vmin - v (a = -1, b = v - vmax and a = 1, b = vmin - v),
/// input box [-10, 10]. (The filter owns fixed storage and is neither copied nor moved.)
void velocity_window(Filter& f, double vmin, double vmax) {
  EXPECT_EQ(f.add_cbf(cbf(BarrierX::upper_limit(1, vmax, 2))), Status::Success);
  EXPECT_EQ(f.add_cbf(cbf(BarrierX::lower_limit(1, vmin, 2))), Status::Success);
  EXPECT_EQ(f.set_input_bounds(VecX::Constant(1, -10), VecX::Constant(1, 10)), Status::Success);
}
Filter::Settings filter_settings() { return {}; }

VecX state2(double p, double v) { return Eigen::Vector2d(p, v); }

TEST(CbfAdversarial, VelocityWindowOf1e9IsFeasibleAndTheInputLandsOnItsEdge) {
  // v = vmin = 1 - 1e-9, vmax = 1: u in [0, vmax - v], u_nom = 5 -> u = vmax - v. The
  // row's b = v - vmax is formed from x in double, so the reference is that difference
  // itself; tolerance: the QP's primal tolerance 1e3 eps max(1, |b|) = 1e3 eps.
  Filter f(DiSystem(DiModel(1)), filter_settings(), 2);
  velocity_window(f, 1 - 1e-9, 1);
  const VecX x = state2(0, 1 - 1e-9);
  const auto& info = f.filter(x, VecX::Constant(1, 5));
  ASSERT_EQ(info.status, Status::Success);
  EXPECT_FALSE(info.fallback);
  EXPECT_NEAR(f.input()(0), 1 - x(1), 1e3 * kEps);
  EXPECT_EQ(info.slack, 0.0);
}

TEST(CbfAdversarial, VelocityWindowCrossedBy1e9IsInfeasibleWithTheRelaxedClosedForm) {
  // vmin = vmax + 1e-9 (contradictory CBFs), v = vmax = 1: rows -u >= 0, u >= 1e-9. The
  // hard QP is infeasible (documented: then the relaxed problem, status Infeasible). The
  // relaxed QP min 0.5 (u - 5)^2 + 0.5 k d^2, -u + d >= 0, u + d >= 1e-9, k = 1e6 has the
  // first row active and the second slack: u = d = 5 / (1 + k). Tolerance: 1e3 eps
  // relative (the QP's primal tolerance; the data are O(1)).
  Filter f(DiSystem(DiModel(1)), filter_settings(), 2);
  velocity_window(f, 1 + 1e-9, 1);
  const auto& info = f.filter(state2(0, 1), VecX::Constant(1, 5));
  EXPECT_EQ(info.status, Status::Infeasible);
  EXPECT_EQ(info.qp_status, Status::Infeasible);
  EXPECT_TRUE(info.fallback);
  const double u = 5 / (1 + 1e6);
  EXPECT_NEAR(f.input()(0), u, 1e3 * kEps * u);
  EXPECT_NEAR(info.slack, u, 1e3 * kEps * u);
}

TEST(CbfAdversarial, HugeFiniteStatesGiveFiniteInputsInsideTheBounds) {
  // v = 1e8 far above vmax = 1 (window [-1, 1]): the hard problem needs u <= 1 - 1e8,
  // outside the box [-10, 10] -> documented Infeasible with the relaxed input, whose
  // closed form is the maximal braking u = -10 (the violation decreases with u, and at
  // this scale the QP still resolves a change of u). For v = 1e300 the documented status
  // is the same; the input must be finite and inside the box (the relaxed cost can no
  // longer resolve u next to a slack of 1e300, see the report). A ball obstacle at
  // p = 1e300 overflows h = p^2 - r^2: documented NumericalFailure, with the last input
  // kept bit for bit.
  Filter f(DiSystem(DiModel(1)), filter_settings(), 2);
  velocity_window(f, -1, 1);
  const VecX un = VecX::Constant(1, 5);
  const auto& info = f.filter(state2(0, 1e8), un);
  EXPECT_EQ(info.status, Status::Infeasible);
  EXPECT_NEAR(f.input()(0), -10, 1e3 * kEps * 10);
  for (const double big : {1e150, 1e300, -1e300}) {
    SCOPED_TRACE(big);
    EXPECT_EQ(f.filter(state2(0, big), un).status, Status::Infeasible);
    EXPECT_TRUE(finite(f.input()));
    EXPECT_GE(f.input()(0), -10);
    EXPECT_LE(f.input()(0), 10);
  }
  EXPECT_EQ(f.filter(state2(1e300, 0), un).status, Status::Success);  // p is not in these CBFs
  EXPECT_NEAR(f.input()(0), 1, 1e3 * kEps);                            // u <= vmax - v = 1 binds

  Filter ball(DiSystem(DiModel(1)), filter_settings(), 1);
  CbfX obstacle = cbf(BarrierX::ball_obstacle(VecX::Zero(2), Eigen::Vector2d(1, 0), 1.0));
  obstacle.relative_degree = 2;
  ASSERT_EQ(ball.add_cbf(obstacle), Status::Success);
  ASSERT_EQ(ball.filter(state2(5, 0), VecX::Constant(1, -3)).status, Status::Success);
  const VecX u0 = ball.input();
  EXPECT_EQ(ball.filter(state2(1e300, 0), VecX::Constant(1, -3)).status, Status::NumericalFailure);
  EXPECT_TRUE(same_bits(ball.input(), u0));
  EXPECT_TRUE(ball.info().fallback);
}

TEST(CbfAdversarial, InfAndNaNStatesAreInvalidInputAndKeepTheInputBitForBit) {
  // Documented: NaN/Inf in x or u_nom -> InvalidInput and the last returned input
  // (clamped to the bounds, which it already satisfies), i.e. the same bits.
  Filter f(DiSystem(DiModel(1)), filter_settings(), 2);
  velocity_window(f, -1, 1);
  ASSERT_EQ(f.filter(state2(0, 0.5), VecX::Constant(1, 5)).status, Status::Success);
  const VecX u0 = f.input();
  EXPECT_NEAR(u0(0), 0.5, 1e3 * kEps);  // u <= vmax - v
  for (const VecX& x : {state2(kInf, 0), state2(0, -kInf), state2(kNaN, 0), state2(0, kNaN)}) {
    EXPECT_EQ(f.filter(x, VecX::Constant(1, 5)).status, Status::InvalidInput);
    EXPECT_TRUE(same_bits(f.input(), u0));
  }
  EXPECT_EQ(f.filter(state2(0, 0.5), VecX::Constant(1, kNaN)).status, Status::InvalidInput);
  EXPECT_TRUE(same_bits(f.input(), u0));
}

TEST(CbfAdversarial, InputWeightsSpanning1e16AreRefusedAndTheOldWeightsStayInForce) {
  // 2-D double integrator, W = diag(1e-8, 1e8): the QP Hessian diag(W, k = 1e6) is beyond
  // the Cholesky pivot threshold (min/max <= 8 eps), so set_input_weights must refuse it
  // with NotPositiveDefinite and keep the previous weights (here the default I), with which
  // filter() still works. Reference: the one CBF h = 1 - v_2 with alpha(h) = h gives the
  // row u_2 <= 1 - v_2 = 0.5 at v_2 = 0.5; the weighted projection of u_nom = (3, 3) onto it
  // leaves the unconstrained u_1 = 3 and puts u_2 = 0.5 on the row, whatever the (positive,
  // diagonal) weights. The same for set_settings with a slack weight of 1e20
  // against W = I. With W = diag(1e-5, 1e5) (ratio 1e11 with k) the weights are accepted
  // and the filter gives the same input. Tolerance: 1e3 eps on O(1) values, the QP's
  // primal tolerance.
  Filter f(DiSystem(DiModel(2)), filter_settings(), 1);
  ASSERT_EQ(f.add_cbf(cbf(BarrierX::upper_limit(3, 1.0, 4))), Status::Success);
  const VecX x = Eigen::Vector4d(0, 0, 0, 0.5), un = Eigen::Vector2d(3, 3);
  EXPECT_EQ(f.set_input_weights(Eigen::Vector2d(1e-8, 1e8)), Status::NotPositiveDefinite);
  ASSERT_EQ(f.filter(x, un).status, Status::Success);
  EXPECT_FALSE(f.info().fallback);
  EXPECT_NEAR(f.input()(0), 3, 1e3 * kEps * 3);
  EXPECT_NEAR(f.input()(1), 0.5, 1e3 * kEps);
  auto bad = filter_settings();
  bad.slack_weight = 1e20;
  EXPECT_EQ(f.set_settings(bad), Status::NotPositiveDefinite);
  EXPECT_EQ(f.settings().slack_weight, filter_settings().slack_weight);
  ASSERT_EQ(f.filter(x, un).status, Status::Success);
  EXPECT_NEAR(f.input()(1), 0.5, 1e3 * kEps);
  EXPECT_EQ(f.set_input_weights(Eigen::Vector2d(1e-5, 1e5)), Status::Success);
  ASSERT_EQ(f.filter(x, un).status, Status::Success);
  EXPECT_NEAR(f.input()(0), 3, 1e3 * kEps * 3);
  EXPECT_NEAR(f.input()(1), 0.5, 1e3 * kEps);
}

// =======================================================================================
// iLQR / box-DDP (ddp/ilqr.hpp) on the double integrator with Rk4 (exact for it).
using DiRk4 = rtoc::Rk4<DiModel>;
using TrackingCost = rtoc::QuadraticTrackingCost<double, Dynamic, Dynamic>;
using DdpProblem = rtoc::DdpProblem<DiRk4, TrackingCost>;
using Ilqr = rtoc::IlqrSolver<DdpProblem>;
constexpr Index kDdpN = 20;

DdpProblem ddp_problem(double q1, double q2, double r, double dt) {
  const MatX q = diag2(q1, q2);
  TrackingCost cost(q, MatX::Constant(1, 1, r), q, VecX::Zero(2), VecX::Zero(1));
  return DdpProblem{DiRk4(DiModel(1), dt), cost};
}
std::vector<VecX> zero_inputs() { return std::vector<VecX>(std::size_t(kDdpN), VecX::Zero(1)); }

/// The iLQR problem as an OcpQp: l = x'Qx + u'Ru (no 1/2) is 0.5 x'(2Q)x + 0.5 u'(2R)u,
/// with the exact discretisation of the double integrator (A = [1 dt; 0 1], B = [dt^2/2; dt]).
Qp ddp_as_qp(double q1, double q2, double r, double dt, const VecX& x0) {
  Qp qp(kDdpN, 2, 1, 0);
  for (Index k = 0; k <= kDdpN; ++k) {
    qp[k].A << 1, dt, 0, 1;
    qp[k].B << dt * dt / 2, dt;
    qp[k].Q = 2 * diag2(q1, q2);
    qp[k].R(0, 0) = 2 * r;
  }
  qp.x0 = x0;
  return qp;
}

/// |u_ilqr - u*|_inf bound at iLQR's Success: for a quadratic J, J - J* = 0.5 |u - u*|^2_H
/// and the expected reduction of the last backward pass -dV1 = g'H^-1 g = |u - u*|^2_H,
/// so |u - u*|_2 <= sqrt(-dV1 / lambda_min(H)) (factor 2 for the regularisation lambda of
/// that pass), plus the rounding floor 100 eps kappa(H) |u*| of any backward-stable solve.
double ilqr_tolerance(const Ilqr& s, const Qp& qp, double u_inf) {
  const Condensed c = condense(qp);
  Eigen::SelfAdjointEigenSolver<MatX> eig(c.h.cast<double>(), Eigen::EigenvaluesOnly);
  const double lmin = eig.eigenvalues().minCoeff(), lmax = eig.eigenvalues().maxCoeff();
  return 2 * std::sqrt(std::max(s.info().expected_reduction, 0.0) / lmin) + 100 * kEps * (lmax / lmin) * u_inf;
}

TEST(IlqrAdversarial, WeightsSpanning1e16MatchTheLqOptimumOfTheRiccatiQp) {
  // Q = Qf = diag(1e-8, 1e8) with R = 1, and Q = diag(1e8, 1e-8) with R = 1e-8, N = 20,
  // dt = 0.1, x0 = (1, 1). The model is linear and Rk4 exact, so the problem is an LQ
  // problem; reference: its optimum from RiccatiIpm (one Newton step, exact up to
  // rounding). Tolerance: ilqr_tolerance (derived above from iLQR's own stopping rule).
  const VecX x0 = state2(1, 1);
  for (const auto& w : {Eigen::Vector3d(1e-8, 1e8, 1), Eigen::Vector3d(1e8, 1e-8, 1e-8)}) {
    SCOPED_TRACE(w.transpose());
    Ilqr s(ddp_problem(w(0), w(1), w(2), 0.1), {}, kDdpN);
    ASSERT_EQ(s.solve(x0, zero_inputs()).status, Status::Success);
    const Qp qp = ddp_as_qp(w(0), w(1), w(2), 0.1, x0);
    Ipm ref({}, kDdpN, 2, 1, 0);
    ASSERT_EQ(ref.solve(qp).status, Status::Success);
    double u_inf = 0;
    for (Index k = 0; k < kDdpN; ++k) u_inf = std::max(u_inf, std::abs(ref.u(k)(0)));
    const double tol = ilqr_tolerance(s, qp, u_inf);
    EXPECT_LT(tol, 1e-3 * u_inf);
    for (Index k = 0; k < kDdpN; ++k) EXPECT_NEAR(s.inputs()[std::size_t(k)](0), ref.u(k)(0), tol) << k;
  }
}

TEST(IlqrAdversarial, ZeroInputAndStageWeightsReachTheTerminalReference) {
  // R = 0, Q = 0, Qf = I: Q_uu = B'V_xx B is singular at all but the last stages, so only
  // the documented regularisation (lambda >= lambda_min) makes the backward pass succeed.
  // The double integrator reaches the origin exactly in two steps, so the optimal cost
  // is 0 (closed form): Success with J <= tolerance (1 + |J|) and |x_N| <= sqrt(J).
  DdpProblem p = ddp_problem(0, 0, 0, 0.1);
  p.cost.qf() = MatX::Identity(2, 2);
  Ilqr s(p, {}, kDdpN);
  ASSERT_EQ(s.solve(state2(1, 1), zero_inputs()).status, Status::Success);
  EXPECT_LE(s.info().cost, s.settings().tolerance);
  EXPECT_LE(s.states().back().norm(), std::sqrt(s.settings().tolerance));
}

TEST(IlqrAdversarial, IndefiniteInputWeightIsInvalidInputAndKeepsTheSolution) {
  // R = -1e-8: the cost's validate documents "an eigenvalue below -1e3 eps max(1, |W_ii|)"
  // as InvalidInput (the Gauss–Newton iLQR needs a PSD cost); the last valid solution
  // stays bit for bit.
  Ilqr s(ddp_problem(1, 1, 1, 0.1), {}, kDdpN);
  ASSERT_EQ(s.solve(state2(1, 1), zero_inputs()).status, Status::Success);
  const VecX u0 = s.inputs()[0], xn = s.states().back();
  s.problem().cost.r()(0, 0) = -1e-8;
  EXPECT_EQ(s.solve(state2(1, 1), zero_inputs()).status, Status::InvalidInput);
  EXPECT_TRUE(same_bits(s.inputs()[0], u0));
  EXPECT_TRUE(same_bits(s.states().back(), xn));
}

TEST(IlqrAdversarial, HugeInitialStatesScaleTheSolutionOrAreNumericalFailure) {
  // LQ problem with zero references: the optimal inputs are linear in x0, so x0 = 1e8 (1, 1)
  // must give 1e8 times the inputs of x0 = (1, 1); tolerance: ilqr_tolerance of each
  // solve, scaled (the stopping rule is relative to 1 + |J|, J ~ 1e16 here). x0 = 1e160
  // and 1e300 overflow the cost (x'Qx ~ 1e320): documented NumericalFailure ("non-finite
  // rollout"); Inf/NaN: InvalidInput. The last valid solution stays bit for bit. With
  // |u| <= 1 (box-DDP) and x0 = 1e8: Success with every input inside the box and u_0 = -1.
  Ilqr s(ddp_problem(1, 1, 1, 0.1), {}, kDdpN);
  const Qp qp = ddp_as_qp(1, 1, 1, 0.1, state2(1, 1));
  ASSERT_EQ(s.solve(state2(1, 1), zero_inputs()).status, Status::Success);
  const std::vector<VecX> u_unit = s.inputs();
  const double tol_unit = ilqr_tolerance(s, qp, 3);
  ASSERT_EQ(s.solve(state2(1e8, 1e8), zero_inputs()).status, Status::Success);
  const double tol_big = ilqr_tolerance(s, qp, 3e8);
  for (Index k = 0; k < kDdpN; ++k)
    EXPECT_NEAR(s.inputs()[std::size_t(k)](0), 1e8 * u_unit[std::size_t(k)](0), tol_big + 1e8 * tol_unit) << k;
  const std::vector<VecX> u_big = s.inputs();
  for (const double big : {1e160, 1e300}) {
    EXPECT_EQ(s.solve(state2(big, 0), zero_inputs()).status, Status::NumericalFailure) << big;
  }
  EXPECT_EQ(s.solve(state2(kInf, 0), zero_inputs()).status, Status::InvalidInput);
  EXPECT_EQ(s.solve(state2(0, kNaN), zero_inputs()).status, Status::InvalidInput);
  for (Index k = 0; k < kDdpN; ++k) EXPECT_TRUE(same_bits(s.inputs()[std::size_t(k)], u_big[std::size_t(k)])) << k;

  s.problem().lower = VecX::Constant(1, -1);
  s.problem().upper = VecX::Constant(1, 1);
  ASSERT_EQ(s.solve(state2(1e8, 1e8), zero_inputs()).status, Status::Success);
  EXPECT_EQ(s.inputs()[0](0), -1);
  for (const VecX& u : s.inputs()) {
    EXPECT_TRUE(finite(u));
    EXPECT_LE(std::abs(u(0)), 1);
  }
  EXPECT_EQ(s.solve(state2(1e300, 1e300), zero_inputs()).status, Status::NumericalFailure);
}

TEST(IlqrAdversarial, StepLengthsOf1e9And10SecondsMatchTheLqOptimum) {
  // dt = 1e-9: B ~ (5e-19, 1e-9), the inputs barely act (the optimum is u ~ 1e-8); dt = 10:
  // A = [1 10; 0 1], B = (50, 10). Both are valid data; documented Success and the LQ
  // optimum to ilqr_tolerance (reference as above).
  for (const double dt : {1e-9, 10.0}) {
    SCOPED_TRACE(dt);
    Ilqr s(ddp_problem(1, 1, 1, dt), {}, kDdpN);
    ASSERT_EQ(s.solve(state2(1, 1), zero_inputs()).status, Status::Success);
    const Qp qp = ddp_as_qp(1, 1, 1, dt, state2(1, 1));
    Ipm ref({}, kDdpN, 2, 1, 0);
    ASSERT_EQ(ref.solve(qp).status, Status::Success);
    const double tol = ilqr_tolerance(s, qp, 1);
    EXPECT_LT(tol, 1e-4);
    for (Index k = 0; k < kDdpN; ++k) EXPECT_NEAR(s.inputs()[std::size_t(k)](0), ref.u(k)(0), tol) << k;
  }
}

TEST(IlqrAdversarial, NonPositiveOrNaNStepLengthIsRejected) {
  // The integrator documents dt > 0 as a precondition (assert): with assertions on,
  // constructing it with dt = 0, -0.1 or NaN aborts. Without assertions (NDEBUG) the
  // problem carries the bad dt to the solver, whose validate() must return InvalidInput
  // (dt = 0 would otherwise "converge" with u = 0, dt < 0 optimise time running backwards).
  for (const double dt : {0.0, -0.1, kNaN}) {
    SCOPED_TRACE(dt);
    EXPECT_DEBUG_DEATH({ DiRk4 bad(DiModel(1), dt); (void)bad; }, "dt must be positive");
#ifdef NDEBUG
    Ilqr s(ddp_problem(1, 1, 1, dt), {}, kDdpN);
    EXPECT_EQ(s.problem().validate(kDdpN), Status::InvalidInput);
    EXPECT_EQ(s.solve(state2(1, 1), zero_inputs()).status, Status::InvalidInput);
#endif
  }
}

// =======================================================================================
// Integrators (core/integrator.hpp) and the quadrotor model / manifold.
using Quad = rtoc::models::Quadrotor<double>;
using QuadRk4 = rtoc::Rk4<Quad>;
using Manifold = rtoc::RigidBodyManifold<double>;

TEST(Rk4Adversarial, DoubleIntegratorStepsOf1e9And10SecondsAreExact) {
  // pdd = u with constant u is a polynomial of degree 2 in time, which RK4 integrates
  // exactly: x+ = (p + v dt + u dt^2 / 2, v + u dt), F_x = [1 dt; 0 1], F_u = (dt^2/2, dt).
  // Tolerance: the rounding of the stage sums, 4 eps times the largest term.
  DiRk4 rk(DiModel(1), 0.1);
  const VecX x = state2(1.5, -0.5), u = VecX::Constant(1, 2.0);
  for (const double dt : {1e-9, 10.0}) {
    SCOPED_TRACE(dt);
    rk.set_dt(dt);
    VecX xn(2);
    MatX fx(2, 2), fu(2, 1);
    ASSERT_EQ(rk.step(x, u, xn, fx, fu), Status::Success);
    const double p = 1.5 - 0.5 * dt + dt * dt, v = -0.5 + 2 * dt;
    const double scale = 1.5 + 0.5 * dt + dt * dt;
    EXPECT_NEAR(xn(0), p, 4 * kEps * scale);
    EXPECT_NEAR(xn(1), v, 4 * kEps * (0.5 + 2 * dt));
    EXPECT_NEAR(fx(0, 1), dt, 4 * kEps * dt);
    EXPECT_NEAR(fu(0), dt * dt / 2, 4 * kEps * dt * dt);
    EXPECT_NEAR(fu(1), dt, 4 * kEps * dt);
    EXPECT_EQ(fx(0, 0), 1);
    EXPECT_EQ(fx(1, 1), 1);
    EXPECT_EQ(fx(1, 0), 0);
  }
}

TEST(Rk4Adversarial, NonPositiveOrNaNStepLengthIsAnAssertion) {
  // Documented precondition dt > 0: Rk4(model, dt) and set_dt(dt) assert it. Without
  // assertions the documented step contract still holds: dt = NaN gives a non-finite
  // result -> NumericalFailure with the outputs untouched; dt = 0 is the identity map.
  for (const double dt : {0.0, -0.1, kNaN}) {
    SCOPED_TRACE(dt);
    EXPECT_DEBUG_DEATH({ DiRk4 bad(DiModel(1), dt); (void)bad; }, "dt must be positive");
    EXPECT_DEBUG_DEATH({ DiRk4 rk(DiModel(1), 0.1); rk.set_dt(dt); }, "dt");
  }
#ifdef NDEBUG
  const VecX x = state2(1.5, -0.5), u = VecX::Constant(1, 2.0);
  DiRk4 nan_rk(DiModel(1), kNaN);
  VecX xn = VecX::Constant(2, 7.0);
  EXPECT_EQ(nan_rk.step(x, u, xn), Status::NumericalFailure);
  EXPECT_TRUE(same_bits(xn, VecX::Constant(2, 7.0)));
  DiRk4 zero_rk(DiModel(1), 0.0);
  ASSERT_EQ(zero_rk.step(x, u, xn), Status::Success);
  EXPECT_TRUE(same_bits(xn, x));
#endif
}

TEST(QuadrotorAdversarial, ZeroQuaternionStepIsNumericalFailureWithTheOutputsUntouched) {
  // The model's f itself stays finite for q = 0 (qdot = 0.5 q (x) (0, w) = 0, the thrust
  // axis formula gives (0, 0, 1)), but the step's result has q = 0, which cannot be
  // projected onto the unit sphere: documented NumericalFailure ("or the quaternion
  // degenerates"), and the outputs are written only on Success.
  const Quad quad;
  Quad::State x = quad.hover_state(Eigen::Vector3d(0, 0, 1)), f = Quad::State::Zero();
  x.segment<4>(3).setZero();
  x.tail<3>() << 1, -2, 0.5;
  quad.f(x, quad.hover_input(), f);
  EXPECT_TRUE(finite(f));
  EXPECT_EQ(f.segment<4>(3).cwiseAbs().maxCoeff(), 0.0);
  QuadRk4 rk(quad, 0.05);
  Quad::State xn = Quad::State::Constant(7);
  QuadRk4::StateJacobian fx = QuadRk4::StateJacobian::Constant(7);
  QuadRk4::InputJacobian fu = QuadRk4::InputJacobian::Constant(7);
  EXPECT_EQ(rk.step(x, quad.hover_input(), xn), Status::NumericalFailure);
  EXPECT_EQ(rk.step(x, quad.hover_input(), xn, fx, fu), Status::NumericalFailure);
  EXPECT_TRUE(same_bits(xn, Quad::State::Constant(7)));
  EXPECT_TRUE(same_bits(fx, QuadRk4::StateJacobian::Constant(7)));
  EXPECT_TRUE(same_bits(fu, QuadRk4::InputJacobian::Constant(7)));
}

TEST(QuadrotorAdversarial, NonUnitQuaternionStepKeepsTheAttitudeOfTheNormalisedState) {
  // The integrator documents x "on the manifold" and neither rejects nor normalises a
  // non-unit q; it projects its result. The quaternion channel qdot = 0.5 q (x) (0, w) is
  // linear in q and the rates do not depend on q, so with q scaled by 2 (exact in floating
  // point) every RK4 stage of q is exactly twice the unit one: after the projection q+
  // and w+ must equal the unit-input step bit for bit, and the result is finite and unit.
  // (The thrust direction R(q) e3 is not scale-invariant, so p+ and v+ are not; see the
  // report: callers normalise, as RtiNmpc and IlqrSolver do.)
  const Quad quad;
  Quad::State x = quad.hover_state(Eigen::Vector3d(0, 0, 1));
  x.segment<4>(3) = Eigen::Vector4d(0.9, 0.3, -0.2, 0.1).normalized();
  x.tail<3>() << 0.4, -0.3, 0.2;
  Quad::State x2 = x;
  x2.segment<4>(3) *= 2;
  QuadRk4 rk(quad, 0.05);
  Quad::State xn = Quad::State::Zero(), xn2 = Quad::State::Zero();
  const Quad::Input u(2, 4, 3, 5);
  ASSERT_EQ(rk.step(x, u, xn), Status::Success);
  ASSERT_EQ(rk.step(x2, u, xn2), Status::Success);
  EXPECT_TRUE(same_bits(xn2.segment<4>(3), xn.segment<4>(3)));
  EXPECT_TRUE(same_bits(xn2.tail<3>(), xn.tail<3>()));
  EXPECT_TRUE(finite(xn2));
  EXPECT_NEAR(xn2.segment<4>(3).norm(), 1, 4 * kEps);
}

TEST(QuadrotorAdversarial, TenSecondStepOfAPrincipalAxisSpinStaysFiniteAndUnit) {
  // w = (5, 0, 0) rad/s about a principal axis with the hover thrusts (zero moments):
  // w x Jw = 0, so wdot = 0 at every RK4 stage and w+ = w exactly. The attitude
  // polynomial of a 10 s RK4 step is far from a rotation (|q| grows ~ (|w| dt)^4 / 24),
  // but the documented projection returns a unit quaternion (to 4 eps), and everything
  // stays finite, Jacobians included.
  const Quad quad;
  Quad::State x = quad.hover_state(Eigen::Vector3d(0, 0, 1)), xn = Quad::State::Zero();
  x(10) = 5;
  QuadRk4 rk(quad, 10.0);
  QuadRk4::StateJacobian fx = QuadRk4::StateJacobian::Zero();
  QuadRk4::InputJacobian fu = QuadRk4::InputJacobian::Zero();
  ASSERT_EQ(rk.step(x, quad.hover_input(), xn, fx, fu), Status::Success);
  EXPECT_TRUE(same_bits(xn.tail<3>(), x.tail<3>()));
  EXPECT_NEAR(xn.segment<4>(3).norm(), 1, 4 * kEps);
  EXPECT_TRUE(finite(xn));
  EXPECT_TRUE(finite(fx));
  EXPECT_TRUE(finite(fu));
}

TEST(RigidBodyManifoldAdversarial, NormalizeHandlesHugeTinyAndZeroQuaternions) {
  // Documented: q <- q / |q|, InvalidInput (x unchanged) for NaN/Inf or |q| <= eps.
  // Power-of-two scalings are exact, so the results are compared bit for bit with the
  // exact unit quaternion: 2^-40 (|q| = 9e-13 > eps) and 1e300 (1e300 / 1e300 = 1)
  // normalise to (1, 0, 0, 0); (1e300, 1e300, 1e300, 1e300), whose |q|^2 overflows, to
  // (0.5, 0.5, 0.5, 0.5) (it divides by the largest entry first, exactly); DBL_MAX
  // entries to a finite unit quaternion. 2^-60 (|q| = 8.7e-19), 1e-300 and 0 are below
  // eps: InvalidInput and x untouched.
  auto state_with = [](const Eigen::Vector4d& q) {
    Manifold::State x = Manifold::State::Constant(0.25);
    x.segment<4>(3) = q;
    return x;
  };
  const Eigen::Vector4d e(1, 0, 0, 0);
  for (const double s : {std::ldexp(1.0, -40), 1e300, 2.0}) {
    Manifold::State x = state_with(s * e);
    ASSERT_EQ(Manifold::normalize(x), Status::Success) << s;
    EXPECT_TRUE(same_bits(x, state_with(e))) << s;
  }
  Manifold::State x = state_with(Eigen::Vector4d::Constant(1e300));
  ASSERT_EQ(Manifold::normalize(x), Status::Success);
  EXPECT_TRUE(same_bits(x, state_with(Eigen::Vector4d::Constant(0.5))));
  const double big = std::numeric_limits<double>::max();
  x = state_with(Eigen::Vector4d(big, -big, big, 0));
  ASSERT_EQ(Manifold::normalize(x), Status::Success);
  EXPECT_TRUE(finite(x));
  EXPECT_NEAR(x.segment<4>(3).norm(), 1, 4 * kEps);
  for (const double s : {std::ldexp(1.0, -60), 1e-300, 0.0}) {
    Manifold::State y = state_with(s * e);
    const Manifold::State y0 = y;
    EXPECT_EQ(Manifold::normalize(y), Status::InvalidInput) << s;
    EXPECT_TRUE(same_bits(y, y0)) << s;
  }
}

// =======================================================================================
// RTI NMPC (nmpc/rti_nmpc.hpp) on the quadrotor reference problem (13 states, 4 thrusts
// in [0, 10] N, hover target (1, 0, 1)), horizon 10.
using QuadOcp = rtoc::reference::QuadrotorOcp<double>;
using QuadMpc = rtoc::RtiNmpc<QuadOcp>;
constexpr Index kMpcN = 10;

QuadMpc make_mpc(double dt = 0.05) {
  QuadMpc mpc(rtoc::reference::quadrotor_ocp<double>(Eigen::Vector3d(1, 0, 1), dt), {}, kMpcN);
  const Quad quad;
  EXPECT_EQ(mpc.initialize(quad.hover_state(Eigen::Vector3d(0, 0, 1)), quad.hover_input()), Status::Success);
  return mpc;
}

/// The whole plan (x̄_0..x̄_N, ū_0..ū_{N-1}) as one vector, for bit-for-bit comparisons.
VecX plan(const QuadMpc& mpc) {
  VecX p((kMpcN + 1) * 13 + kMpcN * 4);
  for (Index k = 0; k <= kMpcN; ++k) p.segment(k * 13, 13) = mpc.x(k);
  for (Index k = 0; k < kMpcN; ++k) p.segment((kMpcN + 1) * 13 + k * 4, 4) = mpc.u(k);
  return p;
}

Quad::State hover() { return Quad().hover_state(Eigen::Vector3d(0, 0, 1)); }

/// Documented feedback contract: Success with a finite plan whose inputs respect the
/// hard bounds [0, 10] to the QP's inequality tolerance (1e-8 max(1, 10)), or the QP's
/// non-Success status with the plan unchanged bit for bit. Returns the status.
Status feedback_contract(QuadMpc& mpc, const Quad::State& x) {
  EXPECT_EQ(mpc.prepare(), Status::Success);
  const VecX before = plan(mpc);
  const auto& info = mpc.feedback(x);
  if (info.status == Status::Success) {
    EXPECT_TRUE(finite(plan(mpc)));
    for (Index k = 0; k < kMpcN; ++k) {
      EXPECT_GE(mpc.u(k).minCoeff(), -1e-7) << k;
      EXPECT_LE(mpc.u(k).maxCoeff(), 10 + 1e-7) << k;
    }
  } else {
    EXPECT_TRUE(same_bits(plan(mpc), before));
    if (info.status != Status::InvalidInput) {
      EXPECT_EQ(info.status, info.qp_status);
    }
  }
  return info.status;
}

TEST(RtiNmpcAdversarial, ZeroAndSubEpsilonQuaternionsAreInvalidInputAndKeepThePlan) {
  // Documented: feedback(x) projects x onto the manifold; a quaternion that cannot be
  // normalised (|q| <= eps: 0, 2^-60, 1e-300) or NaN/Inf anywhere is InvalidInput, and
  // the plan changes only on Success (checked bit for bit). A normal measurement
  // afterwards must still succeed (the controller is not left in a failed state).
  QuadMpc mpc = make_mpc();
  for (const double s : {0.0, std::ldexp(1.0, -60), 1e-300}) {
    Quad::State x = hover();
    x.segment<4>(3) *= s;
    EXPECT_EQ(feedback_contract(mpc, x), Status::InvalidInput) << s;
  }
  for (const Index i : {Index(0), Index(4), Index(12)}) {
    for (const double bad : {kInf, -kInf, kNaN}) {
      Quad::State x = hover();
      x(i) = bad;
      EXPECT_EQ(feedback_contract(mpc, x), Status::InvalidInput) << i << " " << bad;
    }
  }
  EXPECT_EQ(feedback_contract(mpc, hover()), Status::Success);
}

TEST(RtiNmpcAdversarial, QuaternionScaledByAPowerOfTwoOrNegatedGivesBitIdenticalCommands) {
  // Documented: a non-unit measurement is projected (q / |q|). Scaling by 2, 2^-40 or 2^40
  // is exact in floating point, so the projected measurement, the QP and the command must
  // equal those of the unit measurement bit for bit. -q is the same rotation: x̂ ⊖ x̄_0
  // uses the shortest-arc Log (sign-invariant), so the command is bit-identical too,
  // while x̄_0 records the measurement as given (-q).
  QuadMpc ref = make_mpc();
  ASSERT_EQ(feedback_contract(ref, hover()), Status::Success);
  const VecX u_ref = plan(ref).tail(kMpcN * 4);
  for (const double s : {2.0, std::ldexp(1.0, -40), std::ldexp(1.0, 40), -1.0}) {
    SCOPED_TRACE(s);
    QuadMpc mpc = make_mpc();
    Quad::State x = hover();
    x.segment<4>(3) *= s;
    ASSERT_EQ(feedback_contract(mpc, x), Status::Success);
    EXPECT_TRUE(same_bits(plan(mpc).tail(kMpcN * 4), u_ref));
    EXPECT_EQ(mpc.x(0)(3), s < 0 ? -1.0 : 1.0);
  }
}

TEST(RtiNmpcAdversarial, HugeFiniteStatesNeverGiveANonFiniteCommand) {
  // States far outside any flight envelope (1e8 m, 1e8 m/s, 1e300 rad/s, all entries
  // 1e8 or 1e300, a quaternion with entries 1e300). feedback documents no rejection of
  // finite states, so each call must meet the feedback contract: Success with a finite
  // plan inside the input bounds, or the QP's non-Success status with the plan kept bit
  // for bit. After each, a hover measurement must succeed again.
  QuadMpc mpc = make_mpc();
  std::vector<Quad::State> cases;
  for (const Index i : {Index(0), Index(7), Index(10)}) {
    for (const double big : {1e8, 1e300}) {
      Quad::State x = hover();
      x(i) = big;
      cases.push_back(x);
    }
  }
  cases.push_back(Quad::State::Constant(1e8));
  cases.push_back(Quad::State::Constant(1e300));
  Quad::State q_big = hover();
  q_big.segment<4>(3).setConstant(1e300);
  cases.push_back(q_big);
  for (const Quad::State& x : cases) {
    SCOPED_TRACE(::testing::Message() << x.transpose());
    const Status s = feedback_contract(mpc, x);
    RecordProperty("case_" + std::to_string(&x - cases.data()), rtoc::to_string(s));
    EXPECT_EQ(feedback_contract(mpc, hover()), Status::Success);
  }
}

TEST(RtiNmpcAdversarial, MeasurementWhoseDifferenceToThePlanOverflowsIsRejectedWithoutSideEffects) {
  // A plan at p = -1e308 with zero position weights (so that the cost stays finite) and a
  // finite measurement at p = +1e308: x̂ ⊖ x̄_0 overflows. Documented: InvalidInput, the
  // plan unchanged, and, since qp().x0 is written only with finite data, the next
  // prepare() and a measurement next to the plan succeed (the difference must not be left
  // in the QP, whose validation would reject every later prepare()).
  QuadMpc mpc = make_mpc();
  Eigen::Matrix<double, 17, 17> w = rtoc::reference::quadrotor_weights<double>().asDiagonal();
  w.topLeftCorner<3, 3>().setZero();
  mpc.ocp().cost.set_weight(0, w);
  mpc.ocp().cost.set_terminal_weight(w.topLeftCorner<13, 13>());
  Quad::State far = hover();
  far(0) = -1e308;
  ASSERT_EQ(mpc.initialize(far, Quad().hover_input()), Status::Success);
  Quad::State other_side = far;
  other_side(0) = 1e308;
  EXPECT_EQ(feedback_contract(mpc, other_side), Status::InvalidInput);
  EXPECT_EQ(feedback_contract(mpc, far), Status::Success);
  // The full SQP takes the same measurement path: InvalidInput, guess restored, and the
  // controller still works afterwards.
  ASSERT_EQ(mpc.initialize(far, Quad().hover_input()), Status::Success);
  const VecX before = plan(mpc);
  EXPECT_EQ(mpc.solve(other_side).status, Status::InvalidInput);
  EXPECT_TRUE(same_bits(plan(mpc), before));
  EXPECT_EQ(feedback_contract(mpc, far), Status::Success);
}

TEST(RtiNmpcAdversarial, StepLengthsOf1e9And10SecondsAreValidAndGiveBoundedCommands) {
  // dt = 1e-9 (inputs barely act within the horizon) and dt = 10 s (a coarse but finite
  // discretisation) are valid data: prepare() Success and a feedback meeting the
  // contract; both QPs are feasible and strictly convex, so Success is expected.
  for (const double dt : {1e-9, 10.0}) {
    SCOPED_TRACE(dt);
    QuadMpc mpc = make_mpc(dt);
    EXPECT_EQ(feedback_contract(mpc, hover()), Status::Success);
  }
}

TEST(RtiNmpcAdversarial, NonPositiveOrNaNStepLengthIsRejected) {
  // As for iLQR: an assertion in the integrator, and in NDEBUG builds InvalidInput from
  // prepare() (NmpcOcp::validate), with the plan unchanged.
  for (const double dt : {0.0, -0.05, kNaN}) {
    SCOPED_TRACE(dt);
    EXPECT_DEBUG_DEATH({ QuadRk4 bad(Quad{}, dt); (void)bad; }, "dt must be positive");
#ifdef NDEBUG
    QuadMpc mpc = make_mpc(dt);
    const VecX before = plan(mpc);
    EXPECT_EQ(mpc.prepare(), Status::InvalidInput);
    EXPECT_EQ(mpc.step(hover()).status, Status::InvalidInput);
    EXPECT_TRUE(same_bits(plan(mpc), before));
#endif
  }
}

TEST(RtiNmpcAdversarial, BoundChangedAfterPrepareTakesEffectAtTheNextPrepare) {
  // Documented (RtiNmpc::ocp, docs/nmpc.md): feedback() solves the QP the last prepare()
  // built. Lowering the thrust limit from 10 N to 2 N (below the hover thrust m g / 4 =
  // 3.68 N) between prepare() and feedback() leaves the prepared limit 10 N in force: the
  // hover plan keeps inputs above 2 N, within [0, 10]. The next prepare() applies 2 N to
  // every input of the plan (to the QP's inequality tolerance 1e-8 max(1, 2)). A feedback
  // that fails (NaN measurement) keeps the QP prepared: the retry needs no prepare().
  QuadMpc mpc = make_mpc();
  ASSERT_EQ(mpc.prepare(), Status::Success);
  mpc.ocp().ubu.setConstant(2.0);
  Quad::State bad = hover();
  bad(0) = kNaN;
  EXPECT_EQ(mpc.feedback(bad).status, Status::InvalidInput);
  EXPECT_TRUE(mpc.prepared());
  ASSERT_EQ(mpc.feedback(hover()).status, Status::Success);
  double umax = 0;
  for (Index k = 0; k < kMpcN; ++k) umax = std::max(umax, mpc.u(k).maxCoeff());
  EXPECT_GT(umax, 2.5);
  EXPECT_LE(umax, 10 + 1e-7);
  mpc.shift();
  ASSERT_EQ(mpc.prepare(), Status::Success);
  ASSERT_EQ(mpc.feedback(hover()).status, Status::Success);
  for (Index k = 0; k < kMpcN; ++k) {
    EXPECT_LE(mpc.u(k).maxCoeff(), 2 + 2e-8) << k;
    EXPECT_GE(mpc.u(k).minCoeff(), -1e-7) << k;
  }
}

TEST(RtiNmpcAdversarial, StepWithANonFiniteStateLeavesTheEarlierPreparationInForce) {
  // step(x̂) rejects a non-finite x̂ before prepare() (documented: the plan is not touched),
  // so a preparation made earlier stays in force, with the bounds of its moment, even when
  // the problem has since been given crossed bounds [+inf, -inf] that prepare() rejects.
  // fuzz_rti found its own harness assuming the opposite (regression input
  // step-with-nonfinite-state-keeps-earlier-preparation). The prepared limit 10 N holds
  // to the QP's inequality tolerance 1e-8 max(1, 10); the next step() prepares with the
  // crossed bounds and is InvalidInput, after which nothing is prepared.
  QuadMpc mpc = make_mpc();
  ASSERT_EQ(mpc.prepare(), Status::Success);
  mpc.ocp().lbu.setConstant(kInf);
  mpc.ocp().ubu.setConstant(-kInf);
  Quad::State bad = hover();
  bad(4) = kNaN;
  const VecX before = plan(mpc);
  EXPECT_EQ(mpc.step(bad).status, Status::InvalidInput);
  EXPECT_TRUE(mpc.prepared());
  EXPECT_TRUE(same_bits(plan(mpc), before));
  ASSERT_EQ(mpc.feedback(hover()).status, Status::Success);
  for (Index k = 0; k < kMpcN; ++k) {
    EXPECT_LE(mpc.u(k).maxCoeff(), 10 + 1e-7) << k;
    EXPECT_GE(mpc.u(k).minCoeff(), -1e-7) << k;
  }
  const VecX after = plan(mpc);
  EXPECT_EQ(mpc.step(hover()).status, Status::InvalidInput);
  EXPECT_FALSE(mpc.prepared());
  EXPECT_TRUE(same_bits(plan(mpc), after));
  EXPECT_EQ(mpc.feedback(hover()).status, Status::InvalidInput);
}

}  // namespace
