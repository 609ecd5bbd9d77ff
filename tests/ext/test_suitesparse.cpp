// CHOLMOD sparse-KKT backend of the OCP-QP interior point (ext/suitesparse.hpp). References:
// the Riccati backend and the dense-KKT LDLT backend on the same problems (three Newton
// solvers that share no factorisation code), a problem whose KKT matrix has no LDL'
// factorisation in a natural order without the quasi-definite regularisation, and counted
// allocations (operator new, Eigen, SuiteSparse's own malloc).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/ext/suitesparse.hpp"
#include "rtoc/qp/ocp_qp.hpp"
#include "rtoc/qp/ocp_qp_dense.hpp"
#include "rtoc/qp/riccati_ipm.hpp"
#include "../qp/ocp_qp_random.hpp"

namespace {

using ocp_qp_random::add_feasible_bounds;
using ocp_qp_random::fill_random;
using ocp_qp_random::max_diff_solvers;
using ocp_qp_random::tight;
using ocp_qp_random::trial_problem;
using rtoc::Index;
using rtoc::Status;
constexpr int D = rtoc::Dynamic;
using DynQp = rtoc::OcpQp<double, D, D, D, D>;
using DynRiccati = rtoc::RiccatiIpm<double, D, D, D, D>;
using DynDense = rtoc::OcpQpDenseIpm<double, D, D, D, D>;
using DynCholmod = rtoc::OcpQpCholmodIpm<D, D, D, D>;

TEST(CholmodIpm, MatchesRiccatiAndDenseKktOnRandomFeasibleProblems) {
  // The generator and the 1e-8 bound of RiccatiIpmConstrained.MatchesDenseKktBaseline...:
  // the three solvers stop at residuals <= 1e-11 (relative) of a strictly convex QP whose
  // solution is Lipschitz in the residuals with a constant ~ the KKT condition (~1e3).
  std::mt19937 gen(4);
  for (int trial = 0; trial < 12; ++trial) {
    SCOPED_TRACE(trial);
    const DynQp qp = trial_problem(trial, gen);
    const Index nx = qp.nx(), nu = qp.nu(), ng = qp.ng(), n = qp.horizon();
    DynRiccati ric(tight(), n, nx, nu, ng);
    DynDense dense(tight(), n, nx, nu, ng);
    DynCholmod chol(tight(), n, nx, nu, ng);
    ASSERT_TRUE(chol.backend().valid());
    const auto& ir = ric.solve(qp);
    const auto& id = dense.solve(qp);
    const auto& ic = chol.solve(qp);
    ASSERT_EQ(ir.status, Status::Success);
    ASSERT_EQ(id.status, Status::Success);
    ASSERT_EQ(ic.status, Status::Success);
    // Same iterations in exact arithmetic; round-off can move the endgame by two.
    EXPECT_NEAR(ic.iterations, id.iterations, 2);
    EXPECT_LE(max_diff_solvers(chol, dense), 1e-8);
    EXPECT_LE(max_diff_solvers(chol, ric), 1e-8);
    EXPECT_NEAR(ic.objective, id.objective, 1e-8 * (1 + std::abs(id.objective)));
  }
}

TEST(CholmodIpm, UnconstrainedProblemIsOneNewtonStepEqualToTheDenseKktSolve) {
  // Without inequalities the IPM takes one Newton step: the solution is the KKT solve
  // itself, so CHOLMOD (after refinement) and the pivoted dense LDLT must agree to the
  // rounding of a well-conditioned 1e2-sized system: 1e-10.
  std::mt19937 gen(7);
  for (const bool fixed : {true, false}) {
    SCOPED_TRACE(fixed);
    const Index n = 15, nx = 5, nu = 2;
    DynQp qp(n, nx, nu, 0);
    fill_random(qp, gen);
    qp.x0_fixed = fixed;
    DynDense dense(tight(), n, nx, nu, 0);
    DynCholmod chol(tight(), n, nx, nu, 0);
    ASSERT_EQ(dense.solve(qp).status, Status::Success);
    const auto& ic = chol.solve(qp);
    ASSERT_EQ(ic.status, Status::Success);
    EXPECT_LE(ic.iterations, 2);
    EXPECT_LE(max_diff_solvers(chol, dense, true), 1e-10);
    // K_d differs from K by 1e-8: at least one refinement step reaches the 16 eps
    // backward error (without refinement this comparison fails at 1e-5 regularisation).
    EXPECT_GE(chol.backend().refinements(), 1);
  }
}

TEST(CholmodIpm, SingularStateWeightsAreHandledByTheQuasiDefiniteForm) {
  // Q = 0 and S = 0 before the terminal stage, no state bounds (valid: R > 0 and the
  // terminal weight make the QP strictly convex; x follows from the dynamics): the state
  // blocks of Ht are exactly zero, so K is not quasi-definite and an LDL' without pivoting
  // in a fill-reducing order may meet a zero pivot. K_d is quasi-definite whatever the
  // data; the solution matches the Riccati recursion (which never forms K).
  std::mt19937 gen(11);
  const Index n = 20, nx = 4, nu = 2;
  DynQp qp(n, nx, nu, 0);
  fill_random(qp, gen);
  for (Index k = 0; k < n; ++k) {
    qp[k].Q.setZero();
    qp[k].S.setZero();
    qp[k].lbu.setConstant(-1);
    qp[k].ubu.setConstant(1);
  }
  qp[n].Q = Eigen::MatrixXd::Identity(nx, nx);
  DynRiccati ric(tight(), n, nx, nu, 0);
  DynCholmod chol(tight(), n, nx, nu, 0);
  ASSERT_EQ(ric.solve(qp).status, Status::Success);
  ASSERT_EQ(chol.solve(qp).status, Status::Success);
  EXPECT_LE(max_diff_solvers(chol, ric), 1e-8);
  EXPECT_GT(chol.backend().delta(), 0.0);
}

TEST(CholmodIpm, LargeDynamicProblemMatchesRiccati) {
  // A scaling-series size (nx = 24, nu = 12, N = 20, |u| <= 0.5 active): the case the
  // sparse backend exists for. The factor's fill after AMD stays O(N (2nx + nu)^2): at most
  // the block-tridiagonal fill of a stage-ordered factor, 2.5 N (2nx + nu)^2.
  std::mt19937 gen(3);
  const Index n = 20, nx = 24, nu = 12;
  DynQp qp(n, nx, nu, 0);
  fill_random(qp, gen, false);
  for (Index k = 0; k <= n; ++k) {
    qp[k].lbu.setConstant(-0.5);
    qp[k].ubu.setConstant(0.5);
    qp[k].r *= 5;
  }
  DynRiccati ric(tight(), n, nx, nu, 0);
  DynCholmod chol(tight(), n, nx, nu, 0);
  const auto& ir = ric.solve(qp);
  const auto& ic = chol.solve(qp);
  ASSERT_EQ(ir.status, Status::Success);
  ASSERT_EQ(ic.status, Status::Success);
  EXPECT_NEAR(ic.iterations, ir.iterations, 2);
  EXPECT_LE(max_diff_solvers(chol, ric), 1e-8);
  const double stage = double(2 * nx + nu);
  EXPECT_LE(double(chol.backend().factor_nonzeros()), 2.5 * double(n) * stage * stage);
}

TEST(CholmodIpm, InfeasibleProblemIsReportedAsByTheRiccatiBackend) {
  // x0 = 0 fixed, |u| <= 0.1, and x_1 required at >= 10 through x_1 = x_0 + u_0: no point
  // satisfies the constraints; both backends must say Infeasible (the detection is the
  // IPM's, the Newton steps are the backend's).
  const Index n = 5;
  DynQp qp(n, 1, 1, 0);
  for (Index k = 0; k <= n; ++k) {
    qp[k].A.setConstant(1);
    qp[k].B.setConstant(1);
    qp[k].Q.setConstant(1);
    qp[k].R.setConstant(1);
    qp[k].lbu.setConstant(-0.1);
    qp[k].ubu.setConstant(0.1);
  }
  qp[1].lbx.setConstant(10);
  qp.x0.setZero();
  DynRiccati ric({}, n, 1, 1, 0);
  DynCholmod chol({}, n, 1, 1, 0);
  EXPECT_EQ(ric.solve(qp).status, Status::Infeasible);
  EXPECT_EQ(chol.solve(qp).status, Status::Infeasible);
}

// SuiteSparse's allocation hooks (SuiteSparse_config), counted while the flag is set.
std::atomic<long> g_ss_allocs{0};
void* counting_malloc(std::size_t n) { return ++g_ss_allocs, std::malloc(n); }
void* counting_calloc(std::size_t n, std::size_t s) { return ++g_ss_allocs, std::calloc(n, s); }
void* counting_realloc(void* p, std::size_t n) { return ++g_ss_allocs, std::realloc(p, n); }

TEST(CholmodIpm, SolveAllocatesNothingIncludingSuiteSparse) {
  // operator new and Eigen (AllocationScope) and SuiteSparse's malloc/calloc/realloc
  // (its configuration hooks) are all counted over cold solves of a fixed-size and a
  // Dynamic solver and a warm-started solve; the constructors are the only allocating calls.
  SuiteSparse_config.malloc_func = counting_malloc;
  SuiteSparse_config.calloc_func = counting_calloc;
  SuiteSparse_config.realloc_func = counting_realloc;
  std::mt19937 gd(5), gf(5);  // the same draws for the Dynamic and the fixed-size QP
  DynQp qp(30, 4, 1, 1);
  fill_random(qp, gd);
  add_feasible_bounds(qp, gd, 0.2);
  rtoc::OcpQp<double, 4, 1, 1, 30> fq;
  fill_random(fq, gf);
  add_feasible_bounds(fq, gf, 0.2);
  DynCholmod ds(tight(), 30, 4, 1, 1);
  rtoc::OcpQpCholmodIpm<4, 1, 1, 30> fs(tight());
  const long after_setup = g_ss_allocs.load();
  EXPECT_GT(after_setup, 0);  // the hooks are live: the constructors went through them
  {
    rtoc::testing::AllocationScope scope;
    const Status a = ds.solve(qp).status;
    const Status b = fs.solve(fq).status;
    EXPECT_EQ(scope.allocations(), 0u);
    EXPECT_EQ(a, Status::Success);
    EXPECT_EQ(b, Status::Success);
  }
  // Same data through fixed-size and Dynamic code: the solver-comparison bound 1e-8.
  EXPECT_LE(max_diff_solvers(ds, fs), 1e-8);
  ds.settings().warm_start = rtoc::OcpQpWarmStart::PrimalDual;
  {
    rtoc::testing::AllocationScope scope;
    EXPECT_EQ(ds.solve(qp).status, Status::Success);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(g_ss_allocs.load(), after_setup);
  SuiteSparse_config.malloc_func = std::malloc;
  SuiteSparse_config.calloc_func = std::calloc;
  SuiteSparse_config.realloc_func = std::realloc;
}

}  // namespace
