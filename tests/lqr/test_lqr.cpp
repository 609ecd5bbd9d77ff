// LQR module: DARE (Iterative, Doubling, Schur, Automatic), real Schur reordering,
// LQR gain and the finite-horizon Riccati recursion.
//
// References used: closed forms (scalar DARE, A = 0), the DAREX examples with known
// exact solutions (Benner, Laub & Mehrmann, "A collection of benchmark examples for
// the numerical solution of algebraic Riccati equations II: discrete-time case",
// TU Chemnitz SPC 95_23, 1995: the Jonckheere and Laub examples), cross-checks between the
// three algorithms (which share no iteration code), Eigen's EigenSolver for
// closed-loop eigenvalues, explicit-inverse formulas, and a dense batch solution of
// the finite-horizon problem obtained by exact second differences of its cost.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "lqr/lqr_test_util.hpp"
#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/lqr/dare.hpp"
#include "rtoc/lqr/lqr.hpp"
#include "rtoc/lqr/riccati_recursion.hpp"
#include "rtoc/lqr/schur_reorder.hpp"

namespace {

using namespace rtoc_test;  // NOLINT: test helpers

// ---------------------------------------------------------------------------------
// Real Schur reordering
// ---------------------------------------------------------------------------------

TEST(SchurReorder, SwapsEveryBlockPairAndKeepsTheFactorisation) {
  // Blocks 1x1 and 2x2 in every combination: T = diag blocks with known eigenvalues.
  // Reference: A = U T U' before and after, eigenvalues moved, U orthogonal.
  // Tolerance 1e-13: the swap is backward stable (Bai & Demmel), O(10 eps ||A||).
  for (int p = 1; p <= 2; ++p)
    for (int q = 1; q <= 2; ++q) {
      const int n = p + q + 1;
      MatrixXd t = MatrixXd::Zero(n, n);
      std::mt19937 gen(unsigned(10 * p + q));
      std::uniform_real_distribution<double> ud(-1, 1);
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < j; ++i) t(i, j) = ud(gen);
      // upper block at 0 (size p), eigenvalues 0.5 (+- 2i); lower block at p (size q): -3 (+- 1i)
      if (p == 1) t(0, 0) = 0.5;
      else t.block(0, 0, 2, 2) << 0.5, 2.0, -2.0, 0.5;
      if (q == 1) t(p, p) = -3.0;
      else t.block(p, p, 2, 2) << -3.0, 1.0, -1.0, -3.0;
      t(n - 1, n - 1) = 7.0;
      const MatrixXd a = t;  // U = I initially
      MatrixXd u = MatrixXd::Identity(n, n);
      ASSERT_EQ(rtoc::schur_swap_blocks(t, u, 0, p, q), Status::Success) << p << q;
      EXPECT_LT((u * t * u.transpose() - a).norm(), 1e-13 * a.norm());
      EXPECT_LT((u.transpose() * u - MatrixXd::Identity(n, n)).norm(), 1e-14);
      // leading block now carries the eigenvalue(s) -3 (+- 1i), then 0.5 (+- 2i)
      EXPECT_EQ(rtoc::schur_block_size(t, 0), q);
      EXPECT_EQ(rtoc::schur_block_size(t, q), p);
      const auto e1 = rtoc::schur_block_eigenvalue(t, 0, q);
      const auto e2 = rtoc::schur_block_eigenvalue(t, q, p);
      EXPECT_NEAR(e1.real, -3.0, 1e-13);
      EXPECT_NEAR(e1.imag, q == 2 ? 1.0 : 0.0, 1e-13);
      EXPECT_NEAR(e2.real, 0.5, 1e-13);
      EXPECT_NEAR(e2.imag, p == 2 ? 2.0 : 0.0, 1e-13);
      for (int c = 0; c < n; ++c)
        for (int r = c + 2; r < n; ++r) EXPECT_EQ(t(r, c), 0.0);
    }
}

TEST(SchurReorder, OrdersARandomMatrixLikeTheSelection) {
  // 20x20 random matrix; select Re(lambda) < 0. Reference: Eigen's eigenvalues of A
  // (independent), counted by sign; similarity preserved to 1e-12 relative
  // (~190 swaps, each O(10 eps) backward error).
  std::mt19937 gen(7);
  std::normal_distribution<double> nd;
  const int n = 20;
  MatrixXd a(n, n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) a(i, j) = nd(gen);
  Eigen::RealSchur<MatrixXd> rs(a);
  MatrixXd t = rs.matrixT(), u = rs.matrixU();
  Eigen::Index sel = -1;
  ASSERT_EQ(rtoc::schur_reorder(t, u, [](auto ev) { return ev.real < 0; }, sel), Status::Success);
  Eigen::EigenSolver<MatrixXd> es(a, false);
  Eigen::Index expected = 0;
  for (int i = 0; i < n; ++i) expected += es.eigenvalues()(i).real() < 0;
  EXPECT_EQ(sel, expected);
  EXPECT_LT((u * t * u.transpose() - a).norm(), 1e-12 * a.norm());
  for (Eigen::Index i = 0; i < n;) {
    const Eigen::Index sz = rtoc::schur_block_size(t, i);
    const auto ev = rtoc::schur_block_eigenvalue(t, i, sz);
    EXPECT_EQ(ev.real < 0, i < sel) << "block at " << i;
    i += sz;
  }
}

// ---------------------------------------------------------------------------------
// DARE: closed forms and DAREX
// ---------------------------------------------------------------------------------

// Scalar DARE: b^2 p^2 + (r(1 - a^2) - q b^2) p - q r = 0, positive root.
template <typename Scalar>
void check_scalar(DareMethod method, double tol) {
  const double av = 1.3, bv = 0.7, qv = 2.0, rv = 0.5;
  const double c1 = rv * (1 - av * av) - qv * bv * bv;
  const double p = (-c1 + std::sqrt(c1 * c1 + 4 * bv * bv * qv * rv)) / (2 * bv * bv);
  const double k = av * bv * p / (rv + bv * bv * p);
  using M1 = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  const M1 a = M1::Constant(1, 1, Scalar(av)), b = M1::Constant(1, 1, Scalar(bv)), q = M1::Constant(1, 1, Scalar(qv)),
           r = M1::Constant(1, 1, Scalar(rv));
  const auto res = rtoc::solve_dare(a, b, q, r, with<Scalar>(method));
  ASSERT_EQ(res.status, Status::Success) << rtoc::to_string(method);
  EXPECT_NEAR(double(res.P(0, 0)), p, tol * p) << rtoc::to_string(method);
  EXPECT_NEAR(double(res.K(0, 0)), k, tol * k) << rtoc::to_string(method);
  EXPECT_NEAR(double(res.spectral_radius), std::abs(av - bv * k), 10 * tol);
}

TEST(Dare, ScalarClosedFormDouble) {
  // 1e-13 relative: a few roundings of O(1) numbers; the Iterative method stops at a
  // change of 100 eps with contraction rate (a - bk)^2 = 0.18, so its error is < 1e-13.
  for (DareMethod m : kAllMethods) check_scalar<double>(m, 1e-13);
}

TEST(Dare, DarexJonckheere) {
  // DAREX (Benner, Laub, Mehrmann 1995), Jonckheere's example: exact X = [1 2; 2 2+sqrt5].
  // Q is singular (rank 1). Tolerance 1e-13 relative: well conditioned (cond(X) ~ 30).
  Eigen::Matrix2d a, q, x;
  a << 0, 1, 0, 0;
  q << 1, 2, 2, 4;
  x << 1, 2, 2, 2 + std::sqrt(5.0);
  const Eigen::Vector2d b(0, 1);
  const Eigen::Matrix<double, 1, 1> r = Eigen::Matrix<double, 1, 1>::Ones();
  for (DareMethod m : kAllMethods) {
    const auto res = rtoc::solve_dare(a, Eigen::Matrix<double, 2, 1>(b), q, r, with(m));
    ASSERT_EQ(res.status, Status::Success) << rtoc::to_string(m);
    EXPECT_LT(rel_err(res.P, x), 1e-13) << rtoc::to_string(m);
    EXPECT_LT(res.residual, 1e-14) << rtoc::to_string(m);
  }
}

TEST(Dare, DarexLaubFamilyIncludingNearlySingularR) {
  // DAREX, Laub's example: A = [4 3; -4.5 -3.5], B = [1; -1], Q = [9 6; 6 4], R = r,
  // exact X = (1 + sqrt(1 + 4r)) / 2 Q. A has an eigenvalue on the unit circle (1) and
  // Q is singular. r -> 0 makes R nearly singular; all methods must still get it.
  // Tolerance: 1e-12 relative for r >= 1e-4; for tiny r the problem's own condition
  // grows ~ 1/r (the closed form's derivative), and we allow 1e-16 / r + 1e-12.
  Eigen::Matrix2d a, q;
  a << 4, 3, -4.5, -3.5;
  q << 9, 6, 6, 4;
  const Eigen::Matrix<double, 2, 1> b(1, -1);
  for (double rv : {1e4, 1e2, 1.0, 1e-2, 1e-4, 1e-6, 1e-8}) {
    const Eigen::Matrix<double, 1, 1> r = Eigen::Matrix<double, 1, 1>::Constant(rv);
    const Eigen::Matrix2d x = 0.5 * (1 + std::sqrt(1 + 4 * rv)) * q;
    const double tol = 1e-12 + 1e-16 / rv;
    for (DareMethod m : kAllMethods) {
      if (m == DareMethod::Iterative && rv > 1e2) continue;  // rho(A-BK) ~ 1: 1e6 iterations
      const auto res = rtoc::solve_dare(a, b, q, r, with(m));
      ASSERT_EQ(res.status, Status::Success) << rtoc::to_string(m) << " r=" << rv;
      EXPECT_LT(rel_err(res.P, x), tol) << rtoc::to_string(m) << " r=" << rv;
      EXPECT_LT(res.spectral_radius, 1.0);
    }
  }
}

TEST(Dare, BadlyScaledWeightsAreSolvedToFullRelativeAccuracy) {
  // Laub's example with Q and R multiplied by 1e12 and by 1e-12: X scales exactly.
  // Tolerance as for r = 1 unscaled (1e-12): the solver's cost scaling makes the
  // computation identical up to the power-of-ten factor's rounding.
  Eigen::Matrix2d a, q;
  a << 4, 3, -4.5, -3.5;
  q << 9, 6, 6, 4;
  const Eigen::Matrix<double, 2, 1> b(1, -1);
  for (double scale : {1e12, 1e-12}) {
    const Eigen::Matrix<double, 1, 1> r = Eigen::Matrix<double, 1, 1>::Constant(scale);
    const Eigen::Matrix2d x = scale * 0.5 * (1 + std::sqrt(5.0)) * q;
    for (DareMethod m : kAllMethods) {
      const auto res = rtoc::solve_dare(a, b, Eigen::Matrix2d(scale * q), r, with(m));
      ASSERT_EQ(res.status, Status::Success) << rtoc::to_string(m);
      EXPECT_LT(rel_err(res.P, x), 1e-12) << rtoc::to_string(m) << " scale " << scale;
    }
  }
}

TEST(Dare, ZeroStateMatrixGivesPEqualQ) {
  // Singular A in the extreme: A = 0 => P = Q, K = 0 exactly (one Riccati step).
  const int n = 3;
  MatrixXd q(3, 3), b(3, 2);
  q << 2, 0.5, 0, 0.5, 1, 0.2, 0, 0.2, 3;
  b << 1, 0, 0, 1, 1, 1;
  const MatrixXd r = MatrixXd::Identity(2, 2);
  for (DareMethod m : kAllMethods) {
    const auto res = rtoc::solve_dare(MatrixXd(MatrixXd::Zero(n, n)), b, q, r, with(m));
    ASSERT_EQ(res.status, Status::Success) << rtoc::to_string(m);
    EXPECT_LT(rel_err(res.P, q), 1e-14) << rtoc::to_string(m);
    EXPECT_LT(res.K.norm(), 1e-14) << rtoc::to_string(m);
  }
}

TEST(Dare, PureDelayChainSingularA) {
  // x1+ = x2, x2+ = x3, x3+ = u (nilpotent A, no inverse). Doubling and the Schur pencil
  // must agree with the fixed-point iteration (needs no A^-1 either) to 1e-12.
  MatrixXd a = MatrixXd::Zero(3, 3);
  a(0, 1) = 1;
  a(1, 2) = 1;
  MatrixXd b = MatrixXd::Zero(3, 1);
  b(2, 0) = 1;
  MatrixXd q = MatrixXd::Zero(3, 3);
  q(0, 0) = 1;  // only the delayed output is weighted: Q singular too
  const MatrixXd r = MatrixXd::Constant(1, 1, 0.1);
  const auto ref = rtoc::solve_dare(a, b, q, r, with(DareMethod::Iterative));
  ASSERT_EQ(ref.status, Status::Success);
  EXPECT_LT(dare_residual(a, b, q, r, MatrixXd::Zero(3, 1), ref.P), 1e-14);
  for (DareMethod m : {DareMethod::Doubling, DareMethod::Schur, DareMethod::Automatic}) {
    const auto res = rtoc::solve_dare(a, b, q, r, with(m));
    ASSERT_EQ(res.status, Status::Success) << rtoc::to_string(m);
    EXPECT_LT(rel_err(res.P, ref.P), 1e-12) << rtoc::to_string(m);
  }
}

TEST(Dare, SingularRSolvedBySchurAndAutomatic) {
  // Scalar with r = 0: P = q and K = a / b exactly (deadbeat). Doubling needs R^-1 and
  // must report NotPositiveDefinite; Schur works on the extended pencil, Iterative needs
  // only R + B'PB > 0; Automatic falls back to Schur. Tolerance 1e-13 (O(eps) data).
  const MatrixXd a = MatrixXd::Constant(1, 1, 2.0), b = MatrixXd::Constant(1, 1, 1.0),
                 q = MatrixXd::Constant(1, 1, 3.0), r = MatrixXd::Zero(1, 1);
  EXPECT_EQ(rtoc::solve_dare(a, b, q, r, with(DareMethod::Doubling)).status, Status::NotPositiveDefinite);
  for (DareMethod m : {DareMethod::Schur, DareMethod::Iterative, DareMethod::Automatic}) {
    const auto res = rtoc::solve_dare(a, b, q, r, with(m));
    ASSERT_EQ(res.status, Status::Success) << rtoc::to_string(m);
    EXPECT_NEAR(res.P(0, 0), 3.0, 3e-13) << rtoc::to_string(m);
    EXPECT_NEAR(res.K(0, 0), 2.0, 2e-13) << rtoc::to_string(m);
  }
  EXPECT_EQ(rtoc::solve_dare(a, b, q, r).method, DareMethod::Schur);
}

TEST(Dare, SingularRMatrixCaseAgreesWithIteration) {
  // 4x2 random system with R = diag(1, 0): Schur (no R^-1) vs fixed-point iteration
  // (needs R + B'PB > 0 only) to 1e-11 relative (iteration error ~ tol / (1 - rho^2)).
  RandomSystem s = random_system(4, 2, 11);
  s.R << 1, 0, 0, 0;
  const MatrixXd &a = s.A, &q = s.Q, &b = s.B, &r = s.R;
  const auto it = rtoc::solve_dare(a, b, q, r, with(DareMethod::Iterative));
  const auto sc = rtoc::solve_dare(a, b, q, r, with(DareMethod::Schur));
  const auto au = rtoc::solve_dare(a, b, q, r);
  ASSERT_EQ(it.status, Status::Success);
  ASSERT_EQ(sc.status, Status::Success);
  ASSERT_EQ(au.status, Status::Success);
  EXPECT_LT(rel_err(sc.P, it.P), 1e-11);
  EXPECT_LT(rel_err(au.P, it.P), 1e-11);
  EXPECT_LT(dare_residual(a, b, q, r, s.S, sc.P), 1e-12);
  EXPECT_EQ(rtoc::solve_dare(a, b, q, r, with(DareMethod::Doubling)).status, Status::NotPositiveDefinite);
}

// ---------------------------------------------------------------------------------
// DARE: random systems, three methods, properties
// ---------------------------------------------------------------------------------

TEST(Dare, ThreeMethodsAgreeOnRandomSystems) {
  // n up to 30, m = max(1, n/3), with and without cross term. Agreement 1e-10 relative
  // (the bar); residual 1e-12 for each method (well-conditioned data:
  // cond(R + B'PB) < 1e4 and rho(A - BK) < 0.95 are asserted so that the bound applies).
  int case_id = 0;
  for (int n : {2, 3, 5, 8, 12, 20, 30})
    for (bool cross : {false, true}) {
      const int m = std::max(1, n / 3);
      const RandomSystem s = random_system(n, m, unsigned(100 + case_id++), cross);
      rtoc::DareSolver<double, rtoc::Dynamic, rtoc::Dynamic> solver({}, n, m);
      std::vector<MatrixXd> ps;
      for (DareMethod meth : {DareMethod::Doubling, DareMethod::Schur, DareMethod::Iterative}) {
        solver.set_settings(with(meth));
        const auto& res = solver.solve(s.A, s.B, s.Q, s.R, s.S);
        ASSERT_EQ(res.status, Status::Success) << rtoc::to_string(meth) << " n=" << n;
        EXPECT_LT(res.residual, 1e-12) << rtoc::to_string(meth) << " n=" << n;
        EXPECT_LT(dare_residual(s.A, s.B, s.Q, s.R, s.S, res.P), 1e-12) << rtoc::to_string(meth);
        EXPECT_LT(res.condition, 1e4);
        EXPECT_LT(res.spectral_radius, 0.95);
        ps.push_back(res.P);
      }
      EXPECT_LT(rel_err(ps[0], ps[1]), 1e-10) << "Doubling vs Schur n=" << n;
      EXPECT_LT(rel_err(ps[2], ps[1]), 1e-10) << "Iterative vs Schur n=" << n;
    }
}

TEST(Dare, ClosedLoopStableAndPSymmetricPositiveDefinite) {
  // Properties checked with independent Eigen solvers: eig(A - BK) inside the unit
  // circle and equal to the reported spectral radius (1e-10: both O(eps) accurate,
  // eigenvalue condition of a random matrix ~ 1e2..1e4); P = P' exactly
  // (symmetrised); min eig(P) > 0 (Q > 0).
  const RandomSystem s = random_system(6, 2, 5);
  for (DareMethod m : kAllMethods) {
    rtoc::DareSolver<double, rtoc::Dynamic, rtoc::Dynamic> solver(with(m), 6, 2);
    const auto& res = solver.solve(s.A, s.B, s.Q, s.R);
    ASSERT_EQ(res.status, Status::Success);
    const double rho = spectral_radius(s.A - s.B * res.K);
    EXPECT_LT(rho, 1.0);
    EXPECT_NEAR(rho, res.spectral_radius, 1e-10);
    EXPECT_EQ((res.P - res.P.transpose()).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_GT(min_eig_sym(res.P), 0.0);
    // K from its definition with an explicit inverse (independent).
    const MatrixXd k = (s.R + s.B.transpose() * res.P * s.B).inverse() * (s.B.transpose() * res.P * s.A);
    EXPECT_LT(rel_err(res.K, k), 1e-12);
    // cond(R + B'PB): the estimate is within a factor 3 of the 1-norm condition number
    // (LAPACK-style estimators are exact or underestimate by small factors in practice).
    const MatrixXd h = s.R + s.B.transpose() * res.P * s.B;
    const double cond1 = h.cwiseAbs().colwise().sum().maxCoeff() *
                         h.inverse().cwiseAbs().colwise().sum().maxCoeff();
    EXPECT_LE(res.condition, 1.0001 * cond1);
    EXPECT_GE(res.condition, cond1 / 3);
  }
}

TEST(Dare, CrossTermEqualsTransformedProblem) {
  // Independent reference for S: u = v - R^-1 S' x turns the problem into one without
  // cross term with A~ = A - B R^-1 S', Q~ = Q - S R^-1 S' and the same P.
  const RandomSystem s = random_system(5, 2, 9, true);
  const MatrixXd rinv_st = s.R.ldlt().solve(s.S.transpose());
  const MatrixXd at = s.A - s.B * rinv_st, qt = s.Q - s.S * rinv_st;
  rtoc::DareSolver<double, rtoc::Dynamic, rtoc::Dynamic> solver(with(DareMethod::Schur), 5, 2);
  const MatrixXd p_ref = solver.solve(at, s.B, qt, s.R).P;
  for (DareMethod m : kAllMethods) {
    solver.set_settings(with(m));
    const auto& res = solver.solve(s.A, s.B, s.Q, s.R, s.S);
    ASSERT_EQ(res.status, Status::Success);
    EXPECT_LT(rel_err(res.P, p_ref), 1e-11) << rtoc::to_string(m);
  }
}

TEST(Dare, IterationCountsReflectConvergenceOrder) {
  // Doubling converges quadratically: for rho(A - BK) ~ 0.5..0.9 it needs < 12
  // iterations; the fixed-point iteration needs many more (linear rate rho^2).
  const RandomSystem s = random_system(8, 3, 2);
  rtoc::DareSolver<double, rtoc::Dynamic, rtoc::Dynamic> solver(with(DareMethod::Doubling), 8, 3);
  const int it_doubling = solver.solve(s.A, s.B, s.Q, s.R).iterations;
  solver.set_settings(with(DareMethod::Iterative));
  const int it_fixed = solver.solve(s.A, s.B, s.Q, s.R).iterations;
  EXPECT_LE(it_doubling, 12);
  EXPECT_GT(it_fixed, 3 * it_doubling);
}

TEST(LqrGain, MatchesDareAndExplicitFormula) {
  const RandomSystem s = random_system(3, 1, 4, true);
  const MatrixXd &a = s.A, &q = s.Q, &b = s.B, &sx = s.S, &r = s.R;
  MatrixXd k = MatrixXd::Zero(1, 3), k2;
  ASSERT_EQ(rtoc::lqr_gain(a, b, q, r, sx, k), Status::Success);
  const auto res = rtoc::solve_dare(a, b, q, r, sx);
  EXPECT_LT(rel_err(k, res.K), 1e-15);
  ASSERT_EQ(rtoc::lqr_gain_from_p(a, b, r, sx, res.P, k2), Status::Success);
  const MatrixXd kref = (r + b.transpose() * res.P * b).inverse() * (b.transpose() * res.P * a + sx.transpose());
  EXPECT_LT(rel_err(k2, kref), 1e-13);
  // failure leaves k untouched
  MatrixXd a_bad = a;
  a_bad(0, 0) = std::numeric_limits<double>::quiet_NaN();
  const MatrixXd before = k;
  EXPECT_EQ(rtoc::lqr_gain(a_bad, b, q, r, k), Status::InvalidInput);
  EXPECT_EQ(k, before);
}

// ---------------------------------------------------------------------------------
// DARE: every rejected precondition, previous solution kept
// ---------------------------------------------------------------------------------

class DareRejects : public ::testing::Test {
 protected:
  using Solver = rtoc::DareSolver<double, 2, 1>;
  void SetUp() override {
    a << 1.1, 0.3, 0, 0.9;
    b << 0, 1;
    q = Eigen::Matrix2d::Identity();
    r(0, 0) = 1;
    s.setZero();
  }
  // Solve a good problem with `method`, then the bad one, and check status + P, K kept.
  void expect_rejected(DareMethod method, const Eigen::Matrix2d& a2, const Eigen::Vector2d& b2,
                       const Eigen::Matrix2d& q2, const Eigen::Matrix<double, 1, 1>& r2,
                       const Eigen::Vector2d& s2, Status expected) {
    Solver solver(with(method));
    ASSERT_EQ(solver.solve(a, b, q, r).status, Status::Success);
    const Eigen::Matrix2d p0 = solver.P();
    const Eigen::Matrix<double, 1, 2> k0 = solver.K();
    const auto& res = solver.solve(a2, b2, q2, r2, s2);
    EXPECT_EQ(res.status, expected) << rtoc::to_string(method) << ": got " << rtoc::to_string(res.status);
    EXPECT_EQ(solver.P(), p0);
    EXPECT_EQ(solver.K(), k0);
  }
  void expect_rejected_all(const Eigen::Matrix2d& a2, const Eigen::Vector2d& b2, const Eigen::Matrix2d& q2,
                           const Eigen::Matrix<double, 1, 1>& r2, const Eigen::Vector2d& s2, Status expected) {
    for (DareMethod m : kAllMethods) expect_rejected(m, a2, b2, q2, r2, s2, expected);
  }
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  static constexpr double inf = std::numeric_limits<double>::infinity();
  Eigen::Matrix2d a, q;
  Eigen::Vector2d b, s;
  Eigen::Matrix<double, 1, 1> r;
};

TEST_F(DareRejects, NanInA) {
  Eigen::Matrix2d a2 = a;
  a2(1, 0) = nan;
  expect_rejected_all(a2, b, q, r, s, Status::InvalidInput);
}
TEST_F(DareRejects, InfInB) {
  Eigen::Vector2d b2 = b;
  b2(0) = inf;
  expect_rejected_all(a, b2, q, r, s, Status::InvalidInput);
}
TEST_F(DareRejects, NanInQ) {
  Eigen::Matrix2d q2 = q;
  q2(0, 0) = nan;
  expect_rejected_all(a, b, q2, r, s, Status::InvalidInput);
}
TEST_F(DareRejects, InfInR) {
  Eigen::Matrix<double, 1, 1> r2 = r;
  r2(0, 0) = inf;
  expect_rejected_all(a, b, q, r2, s, Status::InvalidInput);
}
TEST_F(DareRejects, NanInS) {
  Eigen::Vector2d s2 = s;
  s2(1) = nan;
  expect_rejected_all(a, b, q, r, s2, Status::InvalidInput);
}
TEST_F(DareRejects, AsymmetricQ) {
  Eigen::Matrix2d q2 = q;
  q2(0, 1) = 1e-6;  // 1e-6 relative >> 1e3 eps symmetry tolerance
  expect_rejected_all(a, b, q2, r, s, Status::InvalidInput);
}
TEST_F(DareRejects, AsymmetricR) {
  // R is 1x1 here; use a 2-input solver for an asymmetric R.
  rtoc::DareSolver<double, rtoc::Dynamic, rtoc::Dynamic> solver({}, 2, 2);
  const MatrixXd bb = MatrixXd::Identity(2, 2);
  ASSERT_EQ(solver.solve(a, bb, q, MatrixXd::Identity(2, 2)).status, Status::Success);
  const MatrixXd p0 = solver.P();
  MatrixXd r2 = MatrixXd::Identity(2, 2);
  r2(1, 0) = 1e-6;
  EXPECT_EQ(solver.solve(a, bb, q, r2).status, Status::InvalidInput);
  EXPECT_EQ(solver.P(), p0);
}
TEST_F(DareRejects, IndefiniteQ) {
  Eigen::Matrix2d q2;
  q2 << 1, 0, 0, -1e-6;  // far below -psd_tolerance (2.2e-14 after scaling)
  expect_rejected_all(a, b, q2, r, s, Status::InvalidInput);
}
TEST_F(DareRejects, IndefiniteR) {
  const Eigen::Matrix<double, 1, 1> r2 = Eigen::Matrix<double, 1, 1>::Constant(-0.5);
  expect_rejected_all(a, b, q, r2, s, Status::InvalidInput);
}
TEST_F(DareRejects, IndefiniteJointWeightWithCrossTerm) {
  // Q = I, R = 1 are PD, but S = (2, 0) makes [Q S; S' R] indefinite (Schur complement 1 - 4 < 0).
  expect_rejected_all(a, b, q, r, Eigen::Vector2d(2, 0), Status::InvalidInput);
}
TEST_F(DareRejects, PsdQWithRoundingLevelNegativePivotIsAccepted) {
  // The PSD test has a tolerance: a rank-deficient Q = v v' formed in floating point
  // (pivots of order -eps) must be accepted, otherwise Jonckheere-type data would fail.
  const Eigen::Vector2d v(1.0 / 3.0, std::sqrt(2.0));
  Solver solver;
  EXPECT_EQ(solver.solve(a, b, Eigen::Matrix2d(v * v.transpose() + 1e-3 * Eigen::Matrix2d::Identity()), r).status,
            Status::Success);
  EXPECT_EQ(solver.solve(Eigen::Matrix2d(0.5 * a), b, Eigen::Matrix2d(v * v.transpose()), r).status, Status::Success);
}
TEST_F(DareRejects, NotStabilizable) {
  // Mode 1.5 of A is uncontrollable (B = e2, A upper... decoupled): PBH fails at 1.5.
  Eigen::Matrix2d a2;
  a2 << 1.5, 0, 0, 0.9;
  expect_rejected_all(a2, b, q, r, s, Status::NotStabilizable);
}
TEST_F(DareRejects, UncontrollableUnitCircleModeIsNotStabilizable) {
  // |lambda| = 1 (a rotation by 90 degrees, uncontrollable from B = 0 on it... via a
  // 3-state system): the PBH test includes the unit circle.
  rtoc::DareSolver<double, rtoc::Dynamic, rtoc::Dynamic> solver({}, 3, 1);
  MatrixXd a3 = MatrixXd::Zero(3, 3), b3 = MatrixXd::Zero(3, 1);
  a3(0, 1) = -1;
  a3(1, 0) = 1;
  a3(2, 2) = 0.5;
  b3(2, 0) = 1;
  EXPECT_EQ(solver.solve(a3, b3, MatrixXd::Identity(3, 3), MatrixXd(r)).status, Status::NotStabilizable);
}
TEST_F(DareRejects, UncontrollableStableModeIsAccepted) {
  // Counter-check of the PBH test: an uncontrollable *stable* mode is stabilisable.
  Eigen::Matrix2d a2;
  a2 << 0.5, 0, 0, 1.2;
  for (DareMethod m : kAllMethods) {
    Solver solver(with(m));
    const auto& res = solver.solve(a2, b, q, r);
    EXPECT_EQ(res.status, Status::Success) << rtoc::to_string(m);
    EXPECT_NEAR(res.P(0, 0), 1.0 / (1.0 - 0.25), 1e-12);  // decoupled Lyapunov: p = 1/(1-a^2)
  }
}
TEST_F(DareRejects, ResultTheResidualCannotVerifyIsNotASuccess) {
  // fuzz_dare finding: A has entries 1e150 and 1e-300, B 1e150 and 0.37. The exact
  // solution is PD (P >= Q for S = 0: P = Q + K'RK + Acl'P Acl) with
  // P11 = (Q11 + R) / (1 - 0.37^2) = 2.3e8, but A'PA and G'K cancel from 1e308 (unscaled),
  // so no double P is distinguishable from it through the residual: Doubling returned
  // P11 = -2.2e7 (lambda_min -3.5e7) and Iterative P11 = 0, both with residual 0.
  // Every method must now refuse (NumericalFailure, or NotStabilizable from the PBH
  // test, which at |[A B]| = 1.4e150 sees no control on the second state) and keep the
  // previous solution.
  Eigen::Matrix2d a2, q2;
  a2 << -1.5, -1e150, -2.2121481363904806e-227, 1e-300;
  const Eigen::Vector2d b2(1e150, 0.37058060578316931);
  q2 << 99981545.559400246, 40765859.284890436, 40765859.284890436, 99981545.559400246;
  const Eigen::Matrix<double, 1, 1> r2 = Eigen::Matrix<double, 1, 1>::Constant(99981545.559400246);
  for (bool verify : {true, false})
    for (DareMethod m : kAllMethods) {
      DareSettings<double> st = with(m);
      st.verify_stability = verify;
      Solver solver(st);
      ASSERT_EQ(solver.solve(a, b, q, r).status, Status::Success);
      const Eigen::Matrix2d p0 = solver.P();
      const Eigen::Matrix<double, 1, 2> k0 = solver.K();
      const Status got = solver.solve(a2, b2, q2, r2).status;
      EXPECT_TRUE(got == Status::NumericalFailure || got == Status::NotStabilizable)
          << rtoc::to_string(m) << " verify " << verify << ": " << rtoc::to_string(got) << ", P = " << solver.P();
      EXPECT_EQ(solver.P(), p0);
      EXPECT_EQ(solver.K(), k0);
    }
  // fuzz_dare finding: A ~ 2e6 with B = 0.18 (1, 1)' and weights ~1e-10. Doubling
  // returned P 27 % off the exact one (1.26e20 / 1.35e20 on the diagonal, 100-digit
  // value iteration in mpmath) with residual 0.96, far above the residual's rounding
  // bound 4e-3: not a solution, so not a Success (before: Success, reported rho 0.64,
  // rho(A - BK) recomputed 1.10).
  Eigen::Matrix2d a3, q3;
  a3 << 0, -1890623.33104448, -2000000, 180392.15686274489;
  const Eigen::Vector2d b3(0.1803921568627449, 0.1803921568627449);
  q3 << 8.9075413302575941e-10, -4.509803921568623e-11, -4.509803921568623e-11, 3.190082660515186e-10;
  const Eigen::Matrix<double, 1, 1> r3 = Eigen::Matrix<double, 1, 1>::Constant(3.6233634768867114e-10);
  for (DareMethod m : kAllMethods) {
    Solver solver(with(m));
    ASSERT_EQ(solver.solve(a, b, q, r).status, Status::Success);
    const Eigen::Matrix2d p0 = solver.P();
    const Status got = solver.solve(a3, b3, q3, r3).status;
    EXPECT_TRUE(got == Status::NumericalFailure || got == Status::NotStabilizable)
        << rtoc::to_string(m) << ": " << rtoc::to_string(got) << ", residual " << solver.result().residual;
    EXPECT_EQ(solver.P(), p0);
  }
  // The same check accepts a badly scaled but verifiable problem: A = 1e5 ones(2) makes
  // A'PA ~ 1e10 |P| cancel, a rounding of ~1e-6 |P|. Schur (and Automatic through it)
  // solves it; Doubling (W = I + GH singular to rounding) and Iterative (rate ~1) fail on
  // it for their own reasons, as before the check. Reference: the residual, to its
  // rounding level 1e-5, and P >= Q (S = 0).
  for (DareMethod m : {DareMethod::Automatic, DareMethod::Schur}) {
    Solver solver(with(m));
    const auto& res = solver.solve(Eigen::Matrix2d::Constant(1e5), Eigen::Vector2d(1, 2), q, r);
    EXPECT_EQ(res.status, Status::Success) << rtoc::to_string(m);
    EXPECT_LT(res.residual, 1e-4);
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(res.P - q).eigenvalues().minCoeff(), -1e-4 * res.P.norm());
  }
}
TEST_F(DareRejects, MaxIterations) {
  expect_rejected(DareMethod::Iterative, a, b, q, r, s, Status::Success);  // sanity: converges
  DareSettings<double> st = with(DareMethod::Iterative);
  st.max_iterations = 3;
  Solver solver(with(DareMethod::Iterative));
  ASSERT_EQ(solver.solve(a, b, q, r).status, Status::Success);
  const Eigen::Matrix2d p0 = solver.P();
  solver.set_settings(st);
  EXPECT_EQ(solver.solve(Eigen::Matrix2d(1.01 * a), b, q, r).status, Status::MaxIterations);
  EXPECT_EQ(solver.result().iterations, 3);
  EXPECT_EQ(solver.P(), p0);
  st = with(DareMethod::Doubling);
  st.max_doubling_iterations = 1;
  solver.set_settings(st);
  EXPECT_EQ(solver.solve(Eigen::Matrix2d(1.01 * a), b, q, r).status, Status::MaxIterations);
  EXPECT_EQ(solver.P(), p0);
}
TEST_F(DareRejects, DoublingWithSingularRIsNotPositiveDefinite) {
  expect_rejected(DareMethod::Doubling, a, b, q, Eigen::Matrix<double, 1, 1>::Zero(), s,
                  Status::NotPositiveDefinite);
}
TEST_F(DareRejects, ZeroWeightsGiveNotPositiveDefinite) {
  // Q = 0, R = 0: R + B'PB = 0 for the solution P = 0; no method may divide by it.
  for (DareMethod m : kAllMethods) {
    Solver solver(with(m));
    ASSERT_EQ(solver.solve(a, b, q, r).status, Status::Success);
    const Eigen::Matrix2d p0 = solver.P();
    const Status st = solver.solve(Eigen::Matrix2d(0.5 * a), b, Eigen::Matrix2d::Zero(),
                                   Eigen::Matrix<double, 1, 1>::Zero()).status;
    EXPECT_NE(st, Status::Success) << rtoc::to_string(m);
    EXPECT_EQ(solver.P(), p0);
  }
}
TEST_F(DareRejects, InvalidSettings) {
  for (int field = 0; field < 8; ++field) {
    DareSettings<double> st;
    switch (field) {
      case 0: st.tolerance = 0; break;
      case 1: st.tolerance = nan; break;
      case 2: st.max_doubling_iterations = 0; break;
      case 3: st.max_iterations = 0; break;
      case 4: st.psd_tolerance = -1; break;
      case 5: st.accept_residual = 0; break;
      case 6: st.max_residual = 0; break;
      case 7: st.max_residual = nan; break;
    }
    EXPECT_EQ(st.validate(), Status::InvalidInput) << field;
    Solver solver;
    ASSERT_EQ(solver.solve(a, b, q, r).status, Status::Success);
    const Eigen::Matrix2d p0 = solver.P();
    solver.set_settings(st);
    EXPECT_EQ(solver.solve(a, b, q, r).status, Status::InvalidInput) << field;
    EXPECT_EQ(solver.P(), p0);
  }
  EXPECT_EQ(DareSettings<double>{}.validate(), Status::Success);
}

// ---------------------------------------------------------------------------------
// Zero allocation
// ---------------------------------------------------------------------------------

// ---------------------------------------------------------------------------------
// Finite-horizon Riccati recursion
// ---------------------------------------------------------------------------------

using Stage32 = rtoc::LqrStage<double, 3, 2>;

std::vector<Stage32> random_stages(int n_stages, unsigned seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> nd;
  auto fill = [&](auto& m) {
    for (Eigen::Index j = 0; j < m.cols(); ++j)
      for (Eigen::Index i = 0; i < m.rows(); ++i) m(i, j) = nd(gen);
  };
  std::vector<Stage32> st(static_cast<std::size_t>(n_stages), Stage32{});
  for (auto& s : st) {
    fill(s.A);
    fill(s.B);
    Eigen::Matrix3d c;
    fill(c);
    s.Q = c.transpose() * c / 3.0;
    Eigen::Matrix2d d;
    fill(d);
    s.R = Eigen::Matrix2d::Identity() + d.transpose() * d / 2.0;
    fill(s.S);
    s.S *= 0.1;
    fill(s.q);
    fill(s.r);
    fill(s.c);
  }
  return st;
}

TEST(FiniteHorizonLqr, OneStepEqualsHandFormula) {
  // N = 1: P_0 = Q + A'Qf A - G' H^-1 G, K_0 = H^-1 G, with H = R + B'Qf B, G = B'Qf A + S'
  // (explicit inverse, independent). 1e-13 relative: O(1) data, a few roundings.
  auto st = random_stages(1, 3);
  const Eigen::Matrix3d qf = Eigen::Vector3d(1, 2, 3).asDiagonal();
  const Eigen::Vector3d qvf(0.5, -1, 2);
  rtoc::FiniteHorizonLqr<double, 3, 2> lqr(1);
  ASSERT_EQ(lqr.solve(st, qf, qvf), Status::Success);
  const auto& s = st[0];
  const Eigen::Matrix2d h = s.R + s.B.transpose() * qf * s.B;
  const Eigen::Matrix<double, 2, 3> g = s.B.transpose() * qf * s.A + s.S.transpose();
  const Eigen::Vector3d e = qf * s.c + qvf;
  const Eigen::Vector2d hv = s.r + s.B.transpose() * e;
  EXPECT_LT(rel_err(lqr.K(0), Eigen::Matrix<double, 2, 3>(h.inverse() * g)), 1e-13);
  EXPECT_LT(rel_err(lqr.d(0), Eigen::Vector2d(h.inverse() * hv)), 1e-13);
  const Eigen::Matrix3d p0 = s.Q + s.A.transpose() * qf * s.A - g.transpose() * h.inverse() * g;
  EXPECT_LT(rel_err(lqr.P(0), p0), 1e-13);
  const Eigen::Vector3d pv0 = s.q + s.A.transpose() * e - g.transpose() * h.inverse() * hv;
  EXPECT_LT(rel_err(lqr.p(0), pv0), 1e-13);
  EXPECT_EQ(lqr.P(1), qf);
}

TEST(FiniteHorizonLqr, PolicyEqualsDenseBatchSolution) {
  // Independent reference: the cost J(U) of the N-stage problem as a function of the
  // stacked inputs is quadratic, so its Hessian and gradient follow *exactly* from
  // second differences with unit steps; solving H U = -g gives the optimal inputs,
  // which the rollout of u_k = -(K_k x_k + d_k) must reproduce (1e-9 relative: the
  // differences lose ~3 digits to cancellation on costs of size ~1e3).
  const int n_st = 4;
  auto st = random_stages(n_st, 17);
  for (auto& s : st) s.A *= 0.5;  // keep the rollout costs moderate
  const Eigen::Matrix3d qf = Eigen::Matrix3d::Identity();
  const Eigen::Vector3d qvf(0.1, 0.2, -0.3), x0(1, -0.5, 0.25);
  auto cost = [&](const VectorXd& u) {
    Eigen::Vector3d x = x0;
    double j = 0;
    for (int k = 0; k < n_st; ++k) {
      const auto& s = st[std::size_t(k)];
      const Eigen::Vector2d uk = u.segment<2>(2 * k);
      j += 0.5 * x.dot(s.Q * x) + x.dot(s.S * uk) + 0.5 * uk.dot(s.R * uk) + s.q.dot(x) + s.r.dot(uk);
      x = s.A * x + s.B * uk + s.c;
    }
    return j + 0.5 * x.dot(qf * x) + qvf.dot(x);
  };
  const int nu_all = 2 * n_st;
  MatrixXd hess(nu_all, nu_all);
  VectorXd grad(nu_all);
  const VectorXd z = VectorXd::Zero(nu_all);
  const double j0 = cost(z);
  for (int i = 0; i < nu_all; ++i) {
    const VectorXd ei = VectorXd::Unit(nu_all, i);
    grad(i) = 0.5 * (cost(ei) - cost(-ei));
    for (int j = 0; j < nu_all; ++j) {
      const VectorXd ej = VectorXd::Unit(nu_all, j);
      hess(i, j) = cost(ei + ej) - cost(ei) - cost(ej) + j0;
    }
  }
  const VectorXd u_ref = hess.ldlt().solve(-grad);
  rtoc::FiniteHorizonLqr<double, 3, 2> lqr(n_st);
  ASSERT_EQ(lqr.solve(st, qf, qvf), Status::Success);
  Eigen::Vector3d x = x0;
  VectorXd u(nu_all);
  for (int k = 0; k < n_st; ++k) {
    const Eigen::Vector2d uk = -(lqr.K(k) * x + lqr.d(k));
    u.segment<2>(2 * k) = uk;
    x = st[std::size_t(k)].A * x + st[std::size_t(k)].B * uk + st[std::size_t(k)].c;
  }
  EXPECT_LT(rel_err(u, u_ref), 1e-9);
  // value function: V_0(x0) = 1/2 x0'P0 x0 + p0'x0 + const; differences in x0 remove const.
  // Checked through the optimal cost's dependence on x0 is beyond this test; gradient check:
  EXPECT_TRUE(rtoc::all_finite(lqr.P(0)) && rtoc::all_finite(lqr.p(0)));
}

TEST(FiniteHorizonLqr, ConvergesToDareAsHorizonGrows) {
  // Time-invariant data, Qf = 0: ||P_0(N) - P_dare|| decreases monotonically and is
  // below 1e-10 relative at N = 200 (rate rho(A-BK)^2 <= 0.9 per stage for this system).
  const RandomSystem s = random_system(4, 2, 31);
  const MatrixXd &a = s.A, &q = s.Q, &b = s.B, &sx = s.S, &r = s.R;
  const auto dare = rtoc::solve_dare(a, b, q, r);
  ASSERT_EQ(dare.status, Status::Success);
  ASSERT_LT(dare.spectral_radius, 0.95);
  double prev = 1e300;
  for (int n_h : {1, 2, 5, 10, 20, 50, 200}) {
    rtoc::FiniteHorizonLqr<double, rtoc::Dynamic, rtoc::Dynamic> lqr(n_h, 4, 2);
    ASSERT_EQ(lqr.solve_time_invariant(a, b, q, r, sx, MatrixXd::Zero(4, 4)), Status::Success);
    const double err = rel_err(lqr.P(0), dare.P);
    EXPECT_LE(err, prev) << n_h;
    prev = err;
    if (n_h == 200) {
      EXPECT_LT(err, 1e-10);
      EXPECT_LT(rel_err(lqr.K(0), dare.K), 1e-10);
    }
  }
}

TEST(FiniteHorizonLqr, NonFiniteStageIsRejectedAndPreviousKept) {
  auto st = random_stages(3, 5);
  rtoc::FiniteHorizonLqr<double, 3, 2> lqr(3);
  const Eigen::Matrix3d qf = Eigen::Matrix3d::Identity();
  ASSERT_EQ(lqr.solve(st, qf), Status::Success);
  const Eigen::Matrix<double, 2, 3> k0 = lqr.K(0);
  const Eigen::Matrix3d p1 = lqr.P(1);
  st[1].c(0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(lqr.solve(st, qf), Status::InvalidInput);
  EXPECT_EQ(lqr.failed_stage(), 1);
  EXPECT_EQ(lqr.K(0), k0);
  EXPECT_EQ(lqr.P(1), p1);
  Eigen::Matrix3d qf_bad = qf;
  qf_bad(0, 2) = 0.1;  // asymmetric terminal weight
  EXPECT_EQ(lqr.solve(random_stages(3, 5), qf_bad), Status::InvalidInput);
  EXPECT_EQ(lqr.K(0), k0);
}

TEST(FiniteHorizonLqr, IndefiniteStageHessianIsNotPositiveDefinite) {
  auto st = random_stages(3, 6);
  rtoc::FiniteHorizonLqr<double, 3, 2> lqr(3);
  const Eigen::Matrix3d qf = Eigen::Matrix3d::Zero();
  ASSERT_EQ(lqr.solve(st, qf), Status::Success);
  const Eigen::Matrix3d p0 = lqr.P(0);
  st[2].R = -Eigen::Matrix2d::Identity();  // H_2 = R_2 + B'0B = -I
  EXPECT_EQ(lqr.solve(st, qf), Status::NotPositiveDefinite);
  EXPECT_EQ(lqr.failed_stage(), 2);
  EXPECT_EQ(lqr.P(0), p0);
  // An indefinite Q_k is allowed as long as every H_k is PD (iLQR use).
  auto st2 = random_stages(3, 6);
  st2[1].Q = -0.01 * Eigen::Matrix3d::Identity();
  EXPECT_EQ(lqr.solve(st2, qf), Status::Success);
}

TEST(FiniteHorizonLqr, DynamicSizesMatchFixedAndNoAllocation) {
  const auto st = random_stages(6, 8);
  using DynStage = rtoc::LqrStage<double, rtoc::Dynamic, rtoc::Dynamic>;
  std::vector<DynStage> sd;
  for (const auto& s : st) {
    DynStage d(3, 2);
    d.A = s.A; d.B = s.B; d.Q = s.Q; d.R = s.R; d.S = s.S; d.q = s.q; d.r = s.r; d.c = s.c;
    sd.push_back(d);
  }
  rtoc::FiniteHorizonLqr<double, 3, 2, 6> fixed;
  rtoc::FiniteHorizonLqr<double, rtoc::Dynamic, rtoc::Dynamic> dyn(6, 3, 2);
  const Eigen::Matrix3d qf = Eigen::Matrix3d::Identity();
  Status sf;
  {
    rtoc::testing::AllocationScope scope;
    sf = fixed.solve(st, qf);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  ASSERT_EQ(sf, Status::Success);
  ASSERT_EQ(dyn.solve(sd, MatrixXd(qf)), Status::Success);
  for (int k = 0; k < 6; ++k) {
    EXPECT_LT(rel_err(fixed.K(k), dyn.K(k)), 1e-13);  // rounding-level agreement
    EXPECT_LT(rel_err(fixed.P(k), dyn.P(k)), 1e-13);
  }
}

}  // namespace
