// Tests of the NMPC module (nmpc/): RtiNmpc in RTI and full-SQP mode.
// References: the finite-horizon LQR of the lqr module (linear-quadratic case), central
// finite differences of the single-shooting cost (first-order optimality), three
// different encodings of the same constraint (box, linear row, nonlinear path), exact
// L1 penalties, and the fallback chain of rt/. The Ipopt cross-check is test_nmpc_ipopt.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <vector>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/lqr/dare.hpp"
#include "rtoc/lqr/riccati_recursion.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/models/double_integrator.hpp"
#include "rtoc/models/quadrotor.hpp"
#include "rtoc/nmpc/least_squares_cost.hpp"
#include "rtoc/nmpc/ocp.hpp"
#include "rtoc/nmpc/reference_problems.hpp"
#include "rtoc/nmpc/rti_nmpc.hpp"
#include "rtoc/rt/fallback.hpp"

namespace {

using rtoc::Index;
using rtoc::Status;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------------------------------
// Cart-pole OCP: y = [x; u], one linear row and one path row (inactive unless set).
using CartPole = rtoc::models::CartPole<double>;
using Vec1 = Eigen::Matrix<double, 1, 1>;

/// h(x, u) = p^2 - radius^2 <= 0: the cart position limit |p| <= radius, nonlinear.
struct CartRadius {
  static constexpr int nh = 1;
  double radius = 1e3;
  Index size() const { return 1; }
  void eval(const Eigen::Vector4d& x, const Vec1&, Vec1& h, Eigen::Matrix<double, 1, 4>& hx,
            Vec1& hu) const {
    h(0) = x(0) * x(0) - radius * radius;
    hx.setZero();
    hx(0) = 2 * x(0);
    hu.setZero();
  }
};
using CpOcp = rtoc::reference::CartPoleOcp<double, 1, CartRadius>;
constexpr int kN = 20;
using CpMpc = rtoc::RtiNmpc<CpOcp, kN>;

CpOcp cartpole_ocp(const Eigen::Vector4d& xref, double u_max) {
  return rtoc::reference::cartpole_ocp<double, 1, CartRadius>(xref, u_max);
}

// Hanging pole, move the cart from 0 to 1 m in 1 s with |u| <= 2 N: the bound is active.
CpOcp cart_move_ocp() { return cartpole_ocp(Eigen::Vector4d(1, 0, 0, 0), 2.0); }

// Single-shooting cost J(u_0..u_{N-1}) from x0 (the SQP's optimum is a stationary point).
double shooting_cost(CpOcp& ocp, const Eigen::Vector4d& x0, const std::vector<double>& u) {
  Eigen::Vector4d x = x0, xn = Eigen::Vector4d::Zero();
  double j = 0;
  for (Index k = 0; k < Index(u.size()); ++k) {
    const Vec1 uk(u[size_t(k)]);
    j += ocp.cost.stage(k, x, uk);
    EXPECT_EQ(ocp.integrator.step(x, uk, xn), Status::Success);
    x = xn;
  }
  return j + ocp.cost.terminal(x);
}

template <class Mpc>
double plan_difference(const Mpc& a, const Mpc& b) {
  double d = 0;
  for (Index k = 0; k <= a.horizon(); ++k) {
    d = std::max(d, (a.x(k) - b.x(k)).template lpNorm<Eigen::Infinity>());
    if (k < a.horizon()) d = std::max(d, (a.u(k) - b.u(k)).template lpNorm<Eigen::Infinity>());
  }
  return d;
}

// ---------------------------------------------------------------------------------------
// Quadrotor OCP of the examples: W on [state; input] as the problem statement writes it.
using Quad = rtoc::models::Quadrotor<double>;
using QOcp = rtoc::reference::QuadrotorOcp<double>;
using QMpc = rtoc::RtiNmpc<QOcp, 20>;
QOcp quad_ocp(const Eigen::Vector3d& target) { return rtoc::reference::quadrotor_ocp<double>(target); }

// ---------------------------------------------------------------------------------------

TEST(Nmpc, LinearQuadraticProblemMatchesFiniteHorizonLqr) {
  // Double integrator (linear, so Rk4's map is linear and the Gauss–Newton QP is the
  // problem itself): one SQP step reaches the optimum, the second sees a zero step.
  // Reference: FiniteHorizonLqr on the 1/2-scaled data Q = 2Wx, R = 2Wu, q = -2Wx xref,
  // with A, B taken from the integrator. 1e-10: both are the same Riccati recursion in
  // exact arithmetic, computed by different code on O(1) data.
  using DI = rtoc::models::DoubleIntegrator<double, 1>;
  using Cost = rtoc::LinearLeastSquaresCost<double, 2, 1, 3, 2>;
  using Ocp = rtoc::NmpcOcp<rtoc::Rk4<DI>, Cost>;
  constexpr int n = 30;
  Eigen::Matrix<double, 3, 2> vx = Eigen::Matrix<double, 3, 2>::Zero();
  vx.topRows<2>().setIdentity();
  const Eigen::Matrix<double, 3, 1> vu(0, 0, 1);
  const Eigen::Matrix3d w = Eigen::Vector3d(3, 0.5, 0.2).asDiagonal();
  const Eigen::Matrix2d wn = Eigen::Vector2d(10, 1).asDiagonal();
  Cost cost(vx, vu, w, Eigen::Matrix2d::Identity(), wn);
  cost.set_reference(0, Eigen::Vector3d(1, 0, 0));
  cost.set_terminal_reference(Eigen::Vector2d(1, 0));
  Ocp ocp{rtoc::Rk4<DI>(DI{}, 0.1), cost};
  rtoc::RtiNmpc<Ocp, n> mpc(ocp);
  const Eigen::Vector2d x0(-0.5, 0.3);
  ASSERT_EQ(mpc.initialize(Eigen::Vector2d::Zero(), Vec1::Zero()), Status::Success);
  const auto& info = mpc.solve(x0);
  ASSERT_EQ(info.status, Status::Success);
  EXPECT_EQ(info.sqp_iterations, 2);

  std::vector<rtoc::LqrStage<double, 2, 1>> stages(static_cast<size_t>(n));
  Eigen::Vector2d xn = Eigen::Vector2d::Zero();
  for (auto& st : stages) {
    ASSERT_EQ(ocp.integrator.step(Eigen::Vector2d::Zero(), Vec1::Zero(), xn, st.A, st.B), Status::Success);
    st.Q = 2 * w.topLeftCorner<2, 2>();
    st.R = 2 * w.bottomRightCorner<1, 1>();
    st.q = -2 * w.topLeftCorner<2, 2>() * Eigen::Vector2d(1, 0);
  }
  rtoc::FiniteHorizonLqr<double, 2, 1> lqr(n);
  ASSERT_EQ(lqr.solve(stages, Eigen::Matrix2d(2 * wn), Eigen::Vector2d(-2 * wn * Eigen::Vector2d(1, 0))),
            Status::Success);
  Eigen::Vector2d x = x0;
  double err = 0;
  for (Index k = 0; k < n; ++k) {
    const Vec1 u = -(lqr.K(k) * x + lqr.d(k));
    err = std::max({err, std::abs(u(0) - mpc.u(k)(0)), (x - mpc.x(k)).lpNorm<Eigen::Infinity>()});
    x = stages[size_t(k)].A * x + stages[size_t(k)].B * u;
  }
  err = std::max(err, (x - mpc.x(n)).lpNorm<Eigen::Infinity>());
  EXPECT_LE(err, 1e-10);

  // One RTI step from the same guess is the same exact QP solve.
  rtoc::RtiNmpc<Ocp, n> rti(ocp);
  ASSERT_EQ(rti.initialize(Eigen::Vector2d::Zero(), Vec1::Zero()), Status::Success);
  ASSERT_EQ(rti.step(x0).status, Status::Success);
  EXPECT_LE(plan_difference(rti, mpc), 1e-10);
}

TEST(Nmpc, SqpOptimumSatisfiesKktByFiniteDifferences) {
  // The converged multiple-shooting plan has zero gaps, so it is a single-shooting
  // rollout; first-order optimality of min_u J(u) s.t. |u_k| <= 2 is checked with central
  // differences of J: g_k ~ 0 where u_k is free, g_k <= 0 at the upper bound, >= 0 at the
  // lower. Tolerance 1e-4 |g|_max: the SQP stops at |dz| <= 1e-8 (stationarity error
  // ~|H| 1e-8 ~ 1e-7 here) and the differences (h = 1e-5) carry ~1e-9 truncation and
  // ~1e-9 rounding error on a cost of O(10); |g|_max is O(1-10).
  CpOcp ocp = cart_move_ocp();
  CpMpc mpc(ocp);
  const Eigen::Vector4d x0 = Eigen::Vector4d::Zero();
  ASSERT_EQ(mpc.initialize(x0, Vec1::Zero()), Status::Success);
  const auto& info = mpc.solve(x0);
  ASSERT_EQ(info.status, Status::Success) << rtoc::to_string(info.status);
  EXPECT_LE(info.gap, 1e-9);
  std::vector<double> u(kN);
  for (Index k = 0; k < kN; ++k) u[size_t(k)] = mpc.u(k)(0);
  int active = 0;
  double gmax = 0;
  std::vector<double> g(kN);
  for (Index k = 0; k < kN; ++k) {
    const double h = 1e-5;
    std::vector<double> up = u, um = u;
    up[size_t(k)] += h;
    um[size_t(k)] -= h;
    g[size_t(k)] = (shooting_cost(ocp, x0, up) - shooting_cost(ocp, x0, um)) / (2 * h);
    gmax = std::max(gmax, std::abs(g[size_t(k)]));
  }
  const double tol = 1e-4 * std::max(1.0, gmax);
  for (Index k = 0; k < kN; ++k) {
    const double uk = u[size_t(k)], gk = g[size_t(k)];
    EXPECT_LE(std::abs(uk), 2 + 1e-9);
    // "At the bound" within 1e-5: the interior-point QP stops ~mu / lambda ~ 1e-7 inside.
    if (uk >= 2 - 1e-5) {
      ++active;
      EXPECT_LE(gk, tol) << "k " << k;
    } else if (uk <= -2 + 1e-5) {
      ++active;
      EXPECT_GE(gk, -tol) << "k " << k;
    } else {
      EXPECT_LE(std::abs(gk), tol) << "k " << k;
    }
  }
  EXPECT_GE(active, 2);  // the test would be vacuous about the bounds otherwise
  // The reported cost is the cost of the plan (same definition as the rollout).
  EXPECT_NEAR(info.cost, shooting_cost(ocp, x0, u), 1e-6 * info.cost);
}

TEST(Nmpc, BoxLinearRowAndPathConstraintGiveTheSameOptimum) {
  // |p| <= 0.3 on the cart, stated three ways: state box, linear row C x in [-0.3, 0.3],
  // path constraint p^2 - 0.09 <= 0. Same feasible set, so the same KKT point; 1e-7:
  // each SQP stops at |dz| <= 1e-8 and solves its QPs to relative tolerances of 1e-12
  // (settings.sqp_qp_tolerance; at the QP default 1e-8 the interior-point offset from the
  // active bound gave differences of 5.6e-6).
  CpOcp box = cart_move_ocp();
  box.lbx(0) = box.lbx_terminal(0) = -0.3;
  box.ubx(0) = box.ubx_terminal(0) = 0.3;
  CpOcp row = cart_move_ocp();
  row.C(0, 0) = row.C_terminal(0, 0) = 1;
  row.lg(0) = row.lg_terminal(0) = -0.3;
  row.ug(0) = row.ug_terminal(0) = 0.3;
  CpOcp path = cart_move_ocp();
  path.path.radius = 0.3;
  path.lbx_terminal(0) = -0.3;  // the path rows act at k < N only
  path.ubx_terminal(0) = 0.3;
  const Eigen::Vector4d x0 = Eigen::Vector4d::Zero();
  CpMpc a(box), b(row), c(path);
  for (CpMpc* m : {&a, &b, &c}) {
    ASSERT_EQ(m->initialize(x0, Vec1::Zero()), Status::Success);
    ASSERT_EQ(m->solve(x0).status, Status::Success) << rtoc::to_string(m->info().status);
  }
  double pmax = 0;
  for (Index k = 0; k <= kN; ++k) pmax = std::max(pmax, a.x(k)(0));
  EXPECT_NEAR(pmax, 0.3, 1e-7);  // the limit is active (the unconstrained plan reaches ~1)
  EXPECT_LE(plan_difference(a, b), 1e-7);
  EXPECT_LE(plan_difference(a, c), 1e-7);
}

TEST(Nmpc, SoftStateBoundIsExactWhenFeasibleAndRescuesAnInfeasibleStart) {
  // An L1 weight above the bound's multiplier (< 300 here) makes the soft bound exact:
  // the same optimum as the hard one. Tolerance 1e-6: the QP scales its stationarity
  // tolerance by the largest gradient entry, here the L1 weight (1e-12 * 1e3 = 1e-9
  // absolute), and the weakest curvature of the problem is the input weight 2 * 0.01, so
  // the soft QP's steps are accurate to ~1e-9 / 0.02 = 5e-8 (with QP tolerances of 1e-10
  // the measured difference was 3.8e-6, i.e. 100x this bound). (A much larger weight, 1e4, also is
  // exact but the QP's tolerances, relative to the largest gradient entry, then leave a
  // 1e-4 noise in the step that the SQP line search cannot resolve: keep L1 weights
  // within a few decades of the multipliers.) Starting outside the bound with a velocity that keeps
  // it outside at k = 1 makes the hard QP infeasible (plan kept), the soft one solvable.
  CpOcp hard = cart_move_ocp();
  hard.ubx(0) = hard.ubx_terminal(0) = 0.3;
  CpOcp soft = hard;
  soft.soft_l1_x(0) = 1e3;
  soft.soft_l2_x(0) = 1;
  const Eigen::Vector4d x0 = Eigen::Vector4d::Zero();
  CpMpc a(hard), b(soft);
  for (CpMpc* m : {&a, &b}) {
    ASSERT_EQ(m->initialize(x0, Vec1::Zero()), Status::Success);
    ASSERT_EQ(m->solve(x0).status, Status::Success);
  }
  EXPECT_LE(plan_difference(a, b), 1e-6);

  const Eigen::Vector4d x_out(0.5, 0, 2.0, 0);  // p = 0.5 moving outward at 2 m/s
  ASSERT_EQ(a.initialize(x_out, Vec1::Zero()), Status::Success);
  ASSERT_EQ(a.prepare(), Status::Success);
  const Eigen::Vector4d plan1 = a.x(1);
  EXPECT_EQ(a.feedback(x_out).status, Status::Infeasible);
  EXPECT_EQ(a.x(1), plan1);  // the plan is untouched
  ASSERT_EQ(b.initialize(x_out, Vec1::Zero()), Status::Success);
  ASSERT_EQ(b.step(x_out).status, Status::Success);
  EXPECT_GT(b.x(1)(0), 0.3);    // violated at k = 1 (unavoidable) ...
  EXPECT_LT(b.u(0)(0), -1.99);  // ... with full braking
}

TEST(Nmpc, PrepareFeedbackSplitEqualsMonolithicStepAndTouchesOnlyX0) {
  // Quadrotor hover (0,0,1) -> (1,0,1). feedback() after prepare() must give the same u0
  // and plan as step() (bit for bit: the same operations), and feedback must leave every
  // QP datum but x0 as prepare() built it.
  const QOcp ocp = quad_ocp(Eigen::Vector3d(1, 0, 1));
  const Quad quad;
  QMpc a(ocp), b(ocp);
  const Quad::State x0 = quad.hover_state(Eigen::Vector3d(0, 0, 1));
  ASSERT_EQ(a.initialize(x0, quad.hover_input()), Status::Success);
  ASSERT_EQ(b.initialize(x0, quad.hover_input()), Status::Success);
  Quad::State x = x0;
  x(0) += 0.01;  // a measurement that differs from the guess
  ASSERT_EQ(a.prepare(), Status::Success);
  const QMpc::Qp prepared = a.qp();
  ASSERT_EQ(a.feedback(x).status, Status::Success);
  ASSERT_EQ(b.step(x).status, Status::Success);
  EXPECT_EQ(plan_difference(a, b), 0.0);
  EXPECT_NE(a.qp().x0, prepared.x0);
  for (Index k = 0; k <= 20; ++k) {
    const auto &p = prepared[k], &q = a.qp()[k];
    EXPECT_TRUE(p.A == q.A && p.B == q.B && p.b == q.b && p.Q == q.Q && p.R == q.R && p.S == q.S &&
                p.q == q.q && p.r == q.r && p.lbu == q.lbu && p.ubu == q.ubu && p.lbx == q.lbx &&
                p.ubx == q.ubx)
        << "stage " << k;
  }
  EXPECT_FALSE(a.prepared());
  EXPECT_EQ(a.feedback(x).status, Status::InvalidInput);  // feedback needs a new prepare
}

TEST(Nmpc, QuadrotorRtiClosedLoopReachesSetpointWithUnitQuaternionsAndNoAllocation) {
  // 4 s of RTI (80 ticks, dt = 0.05) on the Rk4 plant from hover at (0,0,1) to (1,0,1).
  // Position error <= 1e-2 m at the end (the closed loop settles in ~2 s; measured
  // ~1e-4); planned quaternions unit to 1e-12 (Exp keeps |q| = 1 up to rounding);
  // inputs inside [0, 10] to 1e-9 (the IPM is interior up to its tolerance).
  const QOcp ocp = quad_ocp(Eigen::Vector3d(1, 0, 1));
  const Quad quad;
  QMpc mpc(ocp);
  rtoc::Rk4<Quad> plant(quad, 0.05);
  Quad::State x = quad.hover_state(Eigen::Vector3d(0, 0, 1)), xn = Quad::State::Zero();
  ASSERT_EQ(mpc.initialize(x, quad.hover_input()), Status::Success);
  double qerr = 0, umin = kInf, umax = -kInf;
  std::uint64_t allocations = 0;
  for (int t = 0; t < 80; ++t) {
    {
      rtoc::testing::AllocationScope scope;
      ASSERT_EQ(mpc.prepare(), Status::Success);
      ASSERT_EQ(mpc.feedback(x).status, Status::Success) << "tick " << t;
      allocations += scope.allocations();
    }
    for (Index k = 0; k <= 20; ++k) qerr = std::max(qerr, std::abs(mpc.x(k).segment<4>(3).norm() - 1));
    umin = std::min(umin, mpc.u(0).minCoeff());
    umax = std::max(umax, mpc.u(0).maxCoeff());
    ASSERT_EQ(plant.step(x, mpc.u(0), xn), Status::Success);
    x = xn;
    rtoc::testing::AllocationScope scope;
    mpc.shift();
    allocations += scope.allocations();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_LE((x.head<3>() - Eigen::Vector3d(1, 0, 1)).norm(), 1e-2);
  EXPECT_LE(qerr, 1e-12);
  EXPECT_GE(umin, -1e-9);
  EXPECT_LE(umax, 10 + 1e-9);
  // Full SQP allocates nothing either.
  rtoc::testing::AllocationScope scope;
  mpc.solve(x);
  EXPECT_EQ(scope.allocations(), 0u);
}

TEST(Nmpc, QuaternionStateInputsAreValidated) {
  const QOcp ocp = quad_ocp(Eigen::Vector3d(0, 0, 1));
  const Quad quad;
  QMpc mpc(ocp);
  ASSERT_EQ(mpc.initialize(quad.hover_state(), quad.hover_input()), Status::Success);
  ASSERT_EQ(mpc.prepare(), Status::Success);
  Quad::State bad = quad.hover_state();
  bad.segment<4>(3).setZero();  // no attitude
  EXPECT_EQ(mpc.feedback(bad).status, Status::InvalidInput);
  EXPECT_EQ(mpc.initialize(bad, quad.hover_input()), Status::InvalidInput);
  // A bound on a quaternion entry has no meaning in the tangent QP.
  mpc.ocp().ubx(4) = 0.5;
  EXPECT_EQ(mpc.prepare(), Status::InvalidInput);
  // A non-unit measurement is projected: feedback uses q / |q|.
  mpc.ocp().ubx(4) = kInf;
  ASSERT_EQ(mpc.prepare(), Status::Success);
  Quad::State scaled = quad.hover_state();
  scaled.segment<4>(3) *= 3;
  ASSERT_EQ(mpc.feedback(scaled).status, Status::Success);
  EXPECT_NEAR(mpc.x(0).segment<4>(3).norm(), 1, 1e-15);
}

TEST(Nmpc, FixedAndDynamicHorizonAreIdentical) {
  // Same stage code, only the container differs: identical to the last bit on the same
  // machine; 1e-14 leaves room for a compiler that contracts differently per instance.
  const CpOcp ocp = cartpole_ocp(Eigen::Vector4d(0, kPi, 0, 0), 10);
  CpMpc fixed(ocp);
  rtoc::RtiNmpc<CpOcp> dyn(ocp, {}, kN);
  const Eigen::Vector4d x0(0.1, kPi - 0.3, 0, 0);
  ASSERT_EQ(fixed.initialize(x0, Vec1::Zero()), Status::Success);
  ASSERT_EQ(dyn.initialize(x0, Vec1::Zero()), Status::Success);
  ASSERT_EQ(fixed.solve(x0).status, Status::Success);
  ASSERT_EQ(dyn.solve(x0).status, Status::Success);
  EXPECT_EQ(fixed.info().sqp_iterations, dyn.info().sqp_iterations);
  double d = 0;
  for (Index k = 0; k <= kN; ++k) {
    d = std::max(d, (fixed.x(k) - dyn.x(k)).lpNorm<Eigen::Infinity>());
    if (k < kN) d = std::max(d, std::abs(fixed.u(k)(0) - dyn.u(k)(0)));
  }
  EXPECT_LE(d, 1e-14);
  fixed.shift();
  dyn.shift();
  ASSERT_EQ(fixed.step(x0).status, Status::Success);
  ASSERT_EQ(dyn.step(x0).status, Status::Success);
  EXPECT_NEAR(fixed.u(0)(0), dyn.u(0)(0), 1e-14);
  rtoc::testing::AllocationScope scope;
  dyn.shift();
  dyn.step(x0);
  EXPECT_EQ(scope.allocations(), 0u);
}

TEST(Nmpc, BadDataReturnsStatusAndKeepsThePlan) {
  CpOcp ocp = cartpole_ocp(Eigen::Vector4d(0, kPi, 0, 0), 10);
  CpMpc mpc(ocp);
  const Eigen::Vector4d x0(0, kPi - 0.2, 0, 0);
  ASSERT_EQ(mpc.initialize(x0, Vec1::Zero()), Status::Success);
  ASSERT_EQ(mpc.step(x0).status, Status::Success);
  const double u0 = mpc.u(0)(0);
  const Eigen::Vector4d x5 = mpc.x(5);
  auto unchanged = [&] { return mpc.u(0)(0) == u0 && mpc.x(5) == x5; };

  EXPECT_EQ(mpc.feedback(x0).status, Status::InvalidInput);  // no prepare since the last step
  ASSERT_EQ(mpc.prepare(), Status::Success);
  EXPECT_EQ(mpc.feedback(Eigen::Vector4d(0, std::nan(""), 0, 0)).status, Status::InvalidInput);
  EXPECT_EQ(mpc.feedback(Eigen::Vector4d(kInf, 0, 0, 0)).status, Status::InvalidInput);
  EXPECT_TRUE(unchanged());

  mpc.ocp().lbu(0) = 11;  // crossed bounds
  EXPECT_EQ(mpc.step(x0).status, Status::InvalidInput);
  mpc.ocp().lbu(0) = -10;
  mpc.ocp().soft_l1_x(1) = -1;  // negative penalty
  EXPECT_EQ(mpc.step(x0).status, Status::InvalidInput);
  mpc.ocp().soft_l1_x(1) = 0;
  mpc.settings().armijo = 2;  // out of (0, 1)
  EXPECT_EQ(mpc.step(x0).status, Status::InvalidInput);
  EXPECT_EQ(mpc.solve(x0).status, Status::InvalidInput);
  mpc.settings().armijo = 1e-4;
  mpc.ocp().integrator.model().pole_length = std::nan("");  // the model outputs NaN
  EXPECT_EQ(mpc.prepare(), Status::NumericalFailure);
  EXPECT_EQ(mpc.solve(x0).status, Status::NumericalFailure);
  mpc.ocp().integrator.model().pole_length = 0.5;
  EXPECT_TRUE(unchanged());

  // A capped SQP reports MaxIterations and restores the guess it started from.
  mpc.settings().max_sqp_iterations = 1;
  EXPECT_EQ(mpc.solve(Eigen::Vector4d(0.3, kPi - 0.5, 0, 0)).status, Status::MaxIterations);
  EXPECT_TRUE(unchanged());
  // A QP iteration cap of 1 cannot converge: the QP's status is passed on.
  mpc.settings().max_sqp_iterations = 100;
  mpc.settings().qp.max_iterations = 1;
  mpc.ocp().ubu(0) = 0.5;  // active: the IPM needs several iterations
  EXPECT_EQ(mpc.step(x0).status, Status::MaxIterations);
  EXPECT_EQ(mpc.info().qp_status, Status::MaxIterations);
  EXPECT_TRUE(unchanged());
}

TEST(Nmpc, FallbackChainTakesOverOnEveryInjectedFailure) {
  // Cart-pole upright, RTI as the chain's primary, LQR (DARE gain about upright) second,
  // a braking safe stop last. Each injected failure must select the documented level,
  // and every applied input must be finite and inside [-10, 10].
  using Chain = rtoc::FallbackChain<double, rtoc::EuclideanManifold<double, 4>, 1>;
  CpOcp ocp = cartpole_ocp(Eigen::Vector4d(0, kPi, 0, 0), 10);
  CpMpc mpc(ocp);
  const Eigen::Vector4d xup(0, kPi, 0, 0);
  Eigen::Matrix4d a;
  Eigen::Vector4d b, xn = Eigen::Vector4d::Zero();
  ASSERT_EQ(ocp.integrator.step(xup, Vec1::Zero(), xn, a, b), Status::Success);
  const auto dare = rtoc::solve_dare<double, 4, 1>(a, b, Eigen::Vector4d(10, 10, 1, 1).asDiagonal(),
                                                   Eigen::Matrix<double, 1, 1>(0.01));
  ASSERT_EQ(dare.status, Status::Success);
  Chain::Settings cs;
  cs.u_min = Vec1(-10);
  cs.u_max = Vec1(10);
  cs.u_last_resort = Vec1(0);
  cs.recovery_ticks = 1;
  Chain chain(cs, dare.K, xup, Vec1::Zero());
  ASSERT_EQ(chain.status(), Status::Success);

  auto primary = [&](const Eigen::Vector4d& x, Vec1& u) {
    const Status s = mpc.prepare();
    if (s != Status::Success) return s;
    const auto& info = mpc.feedback(x);
    u = mpc.u(0);
    return info.status;
  };
  auto valid = [](const Eigen::Vector4d& x) { return std::abs(x(1) - kPi) < 1.0 && std::abs(x(0)) < 2; };
  auto brake = [](const Eigen::Vector4d& x, Vec1& u) { u(0) = -5 * x(2); };
  Eigen::Vector4d x(0, kPi - 0.1, 0, 0);
  ASSERT_EQ(mpc.initialize(x, Vec1::Zero()), Status::Success);
  Vec1 u;
  auto tick = [&](const Eigen::Vector4d& xm) {
    const auto& fi = chain.step(xm, primary, valid, brake, u);
    EXPECT_TRUE(std::isfinite(u(0)) && std::abs(u(0)) <= 10) << u(0);
    mpc.shift();
    return fi;
  };
  EXPECT_EQ(tick(x).level, rtoc::FallbackLevel::Primary);

  mpc.ocp().lbx(0) = mpc.ocp().ubx(0) = 1.5;  // cart at 1.5 m after one step: infeasible QP
  auto fi = tick(x);
  EXPECT_EQ(fi.level, rtoc::FallbackLevel::Lqr);
  EXPECT_EQ(fi.reason, rtoc::FallbackReason::PrimaryStatus);
  EXPECT_EQ(fi.primary_status, Status::Infeasible);
  mpc.ocp().lbx(0) = -kInf;
  mpc.ocp().ubx(0) = kInf;

  mpc.ocp().integrator.model().pole_length = std::nan("");  // NaN in the model output
  fi = tick(x);
  EXPECT_EQ(fi.level, rtoc::FallbackLevel::Lqr);
  EXPECT_EQ(fi.primary_status, Status::NumericalFailure);
  mpc.ocp().integrator.model().pole_length = 0.5;

  EXPECT_EQ(tick(x).level, rtoc::FallbackLevel::Primary);  // recovered (recovery_ticks = 1)

  Chain::Settings tight = cs;
  tight.time_budget_ns = 1;  // any real solve exceeds 1 ns
  Chain late(tight, dare.K, xup, Vec1::Zero());
  fi = late.step(x, primary, valid, brake, u);
  EXPECT_EQ(fi.level, rtoc::FallbackLevel::Lqr);
  EXPECT_EQ(fi.reason, rtoc::FallbackReason::TimeBudget);
  EXPECT_TRUE(std::isfinite(u(0)) && std::abs(u(0)) <= 10);
  mpc.shift();

  fi = tick(Eigen::Vector4d(0, kPi + 2.5, 3, 0));  // wild state jump: outside the valid set
  EXPECT_EQ(fi.level, rtoc::FallbackLevel::SafeStop);
  EXPECT_EQ(fi.reason, rtoc::FallbackReason::StateInvalid);
  EXPECT_EQ(u(0), -10);  // brake -5 * 3 = -15, clamped
}

// A user cost with an exact, indefinite Hessian: l = 0.1 u^2 + 0.5 cos(2 p) + 0.1 v^2,
// l_N = 10 (p - 1)^2 + v^2 on the double integrator.
struct WavyCost {
  using Scalar = double;
  using State = Eigen::Vector2d;
  using Input = Vec1;
  Status validate(Index) const { return Status::Success; }
  double stage(Index, const State& x, const Input& u) const {
    return 0.1 * u(0) * u(0) + 0.5 * std::cos(2 * x(0)) + 0.1 * x(1) * x(1);
  }
  double stage_derivatives(Index k, const State& x, const Input& u, State& lx, Input& lu, Eigen::Matrix2d& lxx,
                           Vec1& luu, Eigen::Matrix<double, 1, 2>& lux) const {
    lx << -std::sin(2 * x(0)), 0.2 * x(1);
    lu(0) = 0.2 * u(0);
    lxx << -2 * std::cos(2 * x(0)), 0, 0, 0.2;
    luu(0) = 0.2;
    lux.setZero();
    return stage(k, x, u);
  }
  double terminal(const State& x) const { return 10 * (x(0) - 1) * (x(0) - 1) + x(1) * x(1); }
  double terminal_derivatives(const State& x, State& lx, Eigen::Matrix2d& lxx) const {
    lx << 20 * (x(0) - 1), 2 * x(1);
    lxx << 20, 0, 0, 2;
    return terminal(x);
  }
};

TEST(Nmpc, ConvexifiedExactHessianConvergesToAStationaryPoint) {
  // With `convexify`, every stage Hessian of the QP is positive semi-definite (checked:
  // min eigenvalue >= -1e-12 |H|), and the SQP converges to a point where the central
  // differences of the single-shooting cost vanish (tolerance 1e-5: the step tolerance
  // 1e-8 times |H| ~ 20, plus ~1e-9 difference error).
  using DI = rtoc::models::DoubleIntegrator<double, 1>;
  using Ocp = rtoc::NmpcOcp<rtoc::Rk4<DI>, WavyCost>;
  constexpr int n = 25;
  Ocp ocp{rtoc::Rk4<DI>(DI{}, 0.1), WavyCost{}};
  rtoc::RtiNmpcSettings<double> s;
  s.convexify = true;
  rtoc::RtiNmpc<Ocp, n> mpc(ocp, s);
  const Eigen::Vector2d x0(0.1, 0);
  ASSERT_EQ(mpc.initialize(x0, Vec1::Zero()), Status::Success);
  ASSERT_EQ(mpc.prepare(), Status::Success);
  for (Index k = 0; k < n; ++k) {
    Eigen::Matrix3d h;
    h << mpc.qp()[k].Q, mpc.qp()[k].S.transpose(), mpc.qp()[k].S, mpc.qp()[k].R;
    EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(h).eigenvalues().minCoeff(), -1e-12);
  }
  const auto& info = mpc.solve(x0);
  ASSERT_EQ(info.status, Status::Success) << rtoc::to_string(info.status);
  auto j = [&](const std::vector<double>& u) {
    Eigen::Vector2d x = x0, xn = Eigen::Vector2d::Zero();
    double c = 0;
    for (Index k = 0; k < n; ++k) {
      c += ocp.cost.stage(k, x, Vec1(u[size_t(k)]));
      ocp.integrator.step(x, Vec1(u[size_t(k)]), xn);
      x = xn;
    }
    return c + ocp.cost.terminal(x);
  };
  std::vector<double> u(n);
  for (Index k = 0; k < n; ++k) u[size_t(k)] = mpc.u(k)(0);
  for (Index k = 0; k < n; ++k) {
    std::vector<double> up = u, um = u;
    up[size_t(k)] += 1e-5;
    um[size_t(k)] -= 1e-5;
    EXPECT_LE(std::abs(j(up) - j(um)) / 2e-5, 1e-5) << "k " << k;
  }
}

}  // namespace
