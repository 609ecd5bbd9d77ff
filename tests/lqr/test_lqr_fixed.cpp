// LQR module, fixed-size and single-precision instantiations: the cart-pole (4x1) and
// hover quadrotor (12x4) linearisations, fixed vs Dynamic agreement, float, and the
// zero-allocation checks. Kept apart from test_lqr.cpp so that the two translation
// units (each a few distinct Eigen instantiations) compile in parallel.
//
// References: the Dynamic-size solver (same algorithms, different Eigen kernels), the
// double solution for float, the other DARE methods, the counting allocator.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "lqr/lqr_test_util.hpp"
#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/lqr/dare.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/models/quadrotor.hpp"

namespace {

using namespace rtoc_test;  // NOLINT: test helpers

TEST(Dare, CartPoleAndQuadrotorLinearisations) {
  // The benchmark problems: residual <= 1e-13 relative for Doubling and Schur and the
  // methods agree to 1e-10 (cond(P) ~ 1e5 for the cart-pole).
  using CP = rtoc::models::CartPole<double>;
  rtoc::Rk4<CP> rk(CP{}, 0.02);
  CP::State x0(0, M_PI, 0, 0), xn;
  CP::StateJacobian a;
  CP::InputJacobian b;
  ASSERT_EQ(rk.step(x0, CP::Input::Zero(), xn, a, b), Status::Success);
  const Eigen::Matrix4d q = Eigen::Vector4d(10, 10, 1, 1).asDiagonal();
  const Eigen::Matrix<double, 1, 1> r = Eigen::Matrix<double, 1, 1>::Constant(0.1);
  rtoc::DareSolver<double, 4, 1> s4;
  std::vector<Eigen::Matrix4d> ps;
  for (DareMethod m : {DareMethod::Doubling, DareMethod::Schur, DareMethod::Iterative}) {
    s4.set_settings(with(m));
    const auto& res = s4.solve(a, b, q, r);
    ASSERT_EQ(res.status, Status::Success) << rtoc::to_string(m);
    if (m != DareMethod::Iterative) {
      EXPECT_LT(res.residual, 1e-13) << rtoc::to_string(m);
    }
    ps.push_back(res.P);
  }
  EXPECT_LT(rel_err(ps[0], ps[1]), 1e-10);
  EXPECT_LT(rel_err(ps[2], ps[1]), 1e-9);  // iteration: slow mode, rho^2 ~ 0.99

  using Quad = rtoc::models::Quadrotor<double>;
  Quad quad;
  rtoc::Rk4<Quad> rq(quad, 0.05);
  Quad::State xq = quad.hover_state(), xqn;
  rtoc::Rk4<Quad>::TangentJacobian aq;
  rtoc::Rk4<Quad>::TangentInputJacobian bq;
  ASSERT_EQ(rq.step_tangent(xq, quad.hover_input(), xqn, aq, bq), Status::Success);
  const Eigen::Matrix<double, 12, 12> qq = Eigen::Matrix<double, 12, 12>::Identity();
  const Eigen::Matrix4d rr = 0.1 * Eigen::Matrix4d::Identity();
  rtoc::DareSolver<double, 12, 4> s12;
  s12.set_settings(with(DareMethod::Doubling));
  const Eigen::Matrix<double, 12, 12> pd = s12.solve(aq, bq, qq, rr).P;
  EXPECT_EQ(s12.result().status, Status::Success);
  EXPECT_LT(s12.result().residual, 1e-13);
  s12.set_settings(with(DareMethod::Schur));
  const auto& rs = s12.solve(aq, bq, qq, rr);
  ASSERT_EQ(rs.status, Status::Success);
  EXPECT_LT(rs.residual, 1e-13);
  EXPECT_LT(rel_err(pd, rs.P), 1e-10);
}

TEST(Dare, FixedAndDynamicSizesAgree) {
  // Same algorithm, different Eigen kernels (vectorised fixed-size vs generic):
  // agreement to 1e-13 relative, i.e. rounding level.
  const RandomSystem s = random_system(4, 1, 3, true);
  for (DareMethod m : kAllMethods) {
    rtoc::DareSolver<double, 4, 1> fixed(with(m));
    rtoc::DareSolver<double, rtoc::Dynamic, rtoc::Dynamic> dyn(with(m), 4, 1);
    const auto& rf = fixed.solve(s.A, s.B, s.Q, s.R, s.S);
    const auto& rd = dyn.solve(s.A, s.B, s.Q, s.R, s.S);
    ASSERT_EQ(rf.status, Status::Success);
    ASSERT_EQ(rd.status, Status::Success);
    EXPECT_LT(rel_err(rf.P, rd.P), 1e-13) << rtoc::to_string(m);
    EXPECT_LT(rel_err(rf.K, rd.K), 1e-13) << rtoc::to_string(m);
    EXPECT_EQ(rf.iterations, rd.iterations);
  }
}

TEST(Dare, FloatMatchesDouble) {
  // float instantiation on a 4x1 random system: relative error vs the double solution
  // <= 1e-4 (cond(P) ~ 1e2 times float eps 1.2e-7, with margin); residual <= 1e-5.
  const RandomSystem s = random_system(4, 1, 21);
  rtoc::DareSolver<double, 4, 1> sd(with(DareMethod::Schur));
  const Eigen::Matrix4d pref = sd.solve(s.A, s.B, s.Q, s.R).P;
  for (DareMethod m : kAllMethods) {
    rtoc::DareSolver<float, 4, 1> sf(with<float>(m));
    const auto& rf = sf.solve(s.A.cast<float>(), s.B.cast<float>(), s.Q.cast<float>(), s.R.cast<float>());
    ASSERT_EQ(rf.status, Status::Success) << rtoc::to_string(m);
    EXPECT_LT(rel_err(rf.P.cast<double>(), pref), 1e-4) << rtoc::to_string(m);
    EXPECT_LT(rf.residual, 1e-5f) << rtoc::to_string(m);
  }
}

TEST(DareAllocation, SolveAllocatesNothingForFixedSizes) {
  const RandomSystem s = random_system(4, 1, 8, true);
  const Eigen::Matrix4d a = s.A, q = s.Q;
  const Eigen::Matrix<double, 4, 1> b = s.B, sx = s.S;
  const Eigen::Matrix<double, 1, 1> r = s.R;
  for (DareMethod m : kAllMethods) {
    rtoc::DareSolver<double, 4, 1> solver(with(m));
    rtoc::testing::AllocationScope scope;
    const Status st = solver.solve(a, b, q, r, sx).status;
    EXPECT_EQ(scope.allocations(), 0u) << rtoc::to_string(m);
    EXPECT_EQ(st, Status::Success);
  }
  // 12x4 (Schur pencil 28x28) and the failure path with the PBH test.
  const RandomSystem s12 = random_system(12, 4, 12);
  const Eigen::Matrix<double, 12, 12> a12 = s12.A, q12 = s12.Q;
  const Eigen::Matrix<double, 12, 4> b12 = s12.B;
  const Eigen::Matrix4d r12 = s12.R;
  rtoc::DareSolver<double, 12, 4> solver12(with(DareMethod::Schur));
  Eigen::Matrix<double, 12, 12> a_bad = a12;
  a_bad.row(0).setZero();
  a_bad.col(0).setZero();
  a_bad(0, 0) = 2.0;
  Eigen::Matrix<double, 12, 4> b_bad = b12;
  b_bad.row(0).setZero();  // mode 2 uncontrollable
  rtoc::testing::AllocationScope scope;
  const Status ok = solver12.solve(a12, b12, q12, r12).status;
  const Status bad = solver12.solve(a_bad, b_bad, q12, r12).status;
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(ok, Status::Success);
  EXPECT_EQ(bad, Status::NotStabilizable);
}

}  // namespace
