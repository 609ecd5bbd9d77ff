// Cross-check of the NMPC module against Ipopt (ext/ipopt): the full SQP of RtiNmpc and
// Ipopt, on the same OCP transcribed independently (tangent-space multiple shooting on the
// Riccati interior-point QP vs ambient multiple shooting on Ipopt's sparse interior-point
// method), must reach the same optimum; and the RTI closed loop must stay close to the
// ideal NMPC that solves every tick to convergence.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "rtoc/core/integrator.hpp"
#include "rtoc/ext/ipopt/ipopt_ocp.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/models/quadrotor.hpp"
#include "rtoc/nmpc/least_squares_cost.hpp"
#include "rtoc/nmpc/ocp.hpp"
#include "rtoc/nmpc/rti_nmpc.hpp"

namespace {

using rtoc::Index;
using rtoc::Status;
using rtoc::ext::IpoptHessian;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kN = 20;

// ---------------------------------------------------------------------------------------
// Cart-pole OCP: y = [x; u], one linear row and one path row (both inert unless set).
using CartPole = rtoc::models::CartPole<double>;
using CpCost = rtoc::LinearLeastSquaresCost<double, 4, 1, 5, 4>;
using Vec1 = Eigen::Matrix<double, 1, 1>;

/// h(x, u) = p^2 - radius^2 <= 0: the cart position limit |p| <= radius, nonlinear.
struct CartRadius {
  static constexpr int nh = 1;
  double radius = 1e3;
  Index size() const { return 1; }
  void eval(const Eigen::Vector4d& x, const Vec1&, Vec1& h, Eigen::Matrix<double, 1, 4>& hx, Vec1& hu) const {
    h(0) = x(0) * x(0) - radius * radius;
    hx.setZero();
    hx(0) = 2 * x(0);
    hu.setZero();
  }
};
using CpOcp = rtoc::NmpcOcp<rtoc::Rk4<CartPole>, CpCost, 1, CartRadius>;
using CpMpc = rtoc::RtiNmpc<CpOcp, kN>;
using CpIpopt = rtoc::ext::IpoptOcpSolver<CpOcp>;

// Hanging pole at rest at the origin; the cart is to move 1 m within the 1 s horizon with
// |u| <= 10 N. The position weight asks for more than 10 N at the start (checked below).
CpOcp cart_move_ocp() {
  Eigen::Matrix<double, 5, 4> vx = Eigen::Matrix<double, 5, 4>::Zero();
  vx.topRows<4>().setIdentity();
  Eigen::Matrix<double, 5, 1> vu = Eigen::Matrix<double, 5, 1>::Zero();
  vu(4) = 1;
  const Eigen::Matrix<double, 5, 5> w = Eigen::Matrix<double, 5, 1>(100, 10, 1, 1, 0.001).asDiagonal();
  const Eigen::Matrix4d wn = Eigen::Vector4d(200, 20, 2, 2).asDiagonal();
  CpCost cost(vx, vu, w, Eigen::Matrix4d::Identity(), wn);
  const Eigen::Vector4d xref(1, 0, 0, 0);
  Eigen::Matrix<double, 5, 1> y;
  y << xref, 0;
  cost.set_reference(0, y);
  cost.set_terminal_reference(xref);
  CpOcp ocp{rtoc::Rk4<CartPole>(CartPole{}, 0.05), cost};
  ocp.lbu(0) = -10;
  ocp.ubu(0) = 10;
  return ocp;
}

// ---------------------------------------------------------------------------------------
// Quadrotor OCP: W on [state; input], terminal weight the state part of W, thrusts [0, 10].
using Quad = rtoc::models::Quadrotor<double>;
using QCost = rtoc::LinearLeastSquaresCost<double, 13, 4, 17, 13>;
using QOcp = rtoc::NmpcOcp<rtoc::Rk4<Quad>, QCost>;
using QMpc = rtoc::RtiNmpc<QOcp, kN>;
using QIpopt = rtoc::ext::IpoptOcpSolver<QOcp>;

QOcp quad_ocp(const Eigen::Vector3d& target) {
  const Quad quad;
  Eigen::Matrix<double, 17, 13> vx = Eigen::Matrix<double, 17, 13>::Zero();
  vx.topRows<13>().setIdentity();
  Eigen::Matrix<double, 17, 4> vu = Eigen::Matrix<double, 17, 4>::Zero();
  vu.bottomRows<4>().setIdentity();
  Eigen::Matrix<double, 17, 1> wd;
  wd << 100, 100, 100, 10, 10, 10, 10, 1, 1, 1, 0.1, 0.1, 0.1, 0.01, 0.01, 0.01, 0.01;
  QCost cost(vx, vu, wd.asDiagonal(), Eigen::Matrix<double, 13, 13>::Identity(), wd.head<13>().asDiagonal());
  Eigen::Matrix<double, 17, 1> y;
  y << quad.hover_state(target), quad.hover_input();
  cost.set_reference(0, y);
  cost.set_terminal_reference(y.head<13>());
  QOcp ocp{rtoc::Rk4<Quad>(quad, 0.05), cost};
  ocp.lbu.setZero();
  ocp.ubu.setConstant(10);
  return ocp;
}

// ---------------------------------------------------------------------------------------
// Comparison helpers.

/// max_k |x_k^a - x_k^b|_inf and |u_k^a - u_k^b|_inf (ambient coordinates).
template <class A, class B>
double plan_difference(const A& a, const B& b, Index n) {
  double d = 0;
  for (Index k = 0; k <= n; ++k) {
    d = std::max(d, (a.x(k) - b.x(k)).template lpNorm<Eigen::Infinity>());
    if (k < n) d = std::max(d, (a.u(k) - b.u(k)).template lpNorm<Eigen::Infinity>());
  }
  return d;
}

/// The NLP objective (cost + soft penalties) of solver s's plan, evaluated by the adapter.
template <class Ipopt, class Solver>
double plan_objective(Ipopt& ipopt, const Solver& s, Index n) {
  typename Ipopt::StateTrajectory xs;
  typename Ipopt::InputTrajectory us;
  for (Index k = 0; k <= n; ++k) xs.push_back(s.x(k));
  for (Index k = 0; k < n; ++k) us.push_back(s.u(k));
  return ipopt.objective(xs, us);
}

/// max_k |x_{k+1} - F(x_k, u_k)|_inf of a plan (independent of both solvers' bookkeeping).
template <class Ocp, class Solver>
double dynamics_gap(Ocp ocp, const Solver& s, Index n) {
  double g = 0;
  typename Ocp::State xn = Ocp::State::Zero();
  for (Index k = 0; k < n; ++k) {
    EXPECT_EQ(ocp.integrator.step(s.x(k), s.u(k), xn), Status::Success);
    g = std::max(g, (s.x(k + 1) - xn).template lpNorm<Eigen::Infinity>());
  }
  return g;
}

std::string fmt(const Eigen::VectorXd& v) {
  std::string out;
  char buf[32];
  for (Index i = 0; i < v.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.4f", i ? " " : "", v(i));
    out += buf;
  }
  return out;
}

/// The SQP's info in one line, for failure messages.
template <class Info>
std::string describe(const Info& i) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s after %d SQP iterations (last QP %s, %d iterations; step %.2e, alpha %.2e, gap %.2e)",
                rtoc::to_string(i.status), i.sqp_iterations, rtoc::to_string(i.qp_status), i.qp_iterations,
                i.step_norm, i.step_length, i.gap);
  return buf;
}

template <class Mpc, class Ipopt>
void report(const char* name, const Mpc& mpc, const Ipopt& ipopt, double cost_sqp, double diff) {
  std::printf("[ %s ] SQP: %d iterations (%d QP iterations), cost %.12g | Ipopt: %d iterations, "
              "objective %.12g, %.2f ms | rel. cost diff %.2e, plan diff %.2e\n",
              name, mpc.info().sqp_iterations, mpc.info().qp_iterations_total, cost_sqp,
              ipopt.result().iterations, ipopt.result().objective, 1e3 * ipopt.result().solve_time,
              std::abs(cost_sqp - ipopt.result().objective) / std::abs(ipopt.result().objective), diff);
}

// Tolerances of the SQP-vs-Ipopt comparisons. Both solvers stop on tight criteria: the SQP
// on |dz|_inf <= 1e-8 max(1, |z|) and gaps <= 1e-8 (its Gauss–Newton convergence is linear,
// so the remaining error is of the order of the last step), Ipopt on a scaled KKT error of
// 1e-10 with exact bounds (bound_relax_factor = 0). Both errors are O(1e-8) in the plan
// (measured 2e-8 .. 7e-8 below), and the cost is stationary at the optimum (its error is
// second order, plus the multiplier times the constraint error; measured <= 3e-12
// relative). 1e-6 leaves more than an order of magnitude on the plan and six on the cost,
// and still fails on an inexact fixed point such as the one the default QP tolerances give
// (5.9e-6, see tight_sqp_settings).
constexpr double kPlanTol = 1e-6;
constexpr double kCostRelTol = 1e-6;

// SQP settings of the comparisons: the defaults. Each SQP iteration solves its QP with
// RiccatiIpm, an interior-point method whose solution keeps active bounds ~mu / lambda
// inside; the SQP therefore caps the QP tolerances at settings.sqp_qp_tolerance = 1e-12.
// Measured with the QP default 1e-8 instead: cart-pole plan 5.9e-6 from Ipopt's optimum
// (finite-difference KKT violation 1.2: two active inputs > 1e-7 inside their bound),
// quadrotor 7.6e-4; with 1e-10: 6.9e-8 and 4.2e-6; with 1e-12: 3.2e-10 and 2.3e-8.
template <class Mpc>
typename Mpc::Settings tight_sqp_settings() {
  return typename Mpc::Settings{};
}

/// True when every input of the plan lies within [lbu, ubu] (no tolerance).
template <class Ocp, class Solver>
bool inputs_within_bounds(const Ocp& ocp, const Solver& s, Index n) {
  for (Index k = 0; k < n; ++k)
    if ((s.u(k).array() < ocp.lbu.array()).any() || (s.u(k).array() > ocp.ubu.array()).any()) return false;
  return true;
}

// ---------------------------------------------------------------------------------------

TEST(NmpcIpopt, CartPoleSqpMatchesIpoptWithActiveInputBounds) {
  const CpOcp ocp = cart_move_ocp();
  const Eigen::Vector4d x0 = Eigen::Vector4d::Zero();
  CpMpc mpc(ocp, tight_sqp_settings<CpMpc>());
  ASSERT_EQ(mpc.initialize(x0, Vec1::Zero()), Status::Success);
  const auto& info = mpc.solve(x0);
  ASSERT_EQ(info.status, Status::Success) << describe(info);

  CpIpopt ipopt(ocp, kN);
  ASSERT_EQ(ipopt.initialize(x0, Vec1::Zero()), Status::Success);
  const auto& r = ipopt.solve(x0);
  ASSERT_EQ(r.status, Status::Success) << "Ipopt status " << r.ipopt_status;

  // The scenario is constrained: the first stages sit at the 10 N bound in both solutions
  // (1e-7: Ipopt's interior iterate approaches an active bound to about its complementarity
  // tolerance; the SQP's QP solution is on it to the QP tolerance).
  int at_bound = 0;
  for (Index k = 0; k < kN; ++k) at_bound += std::abs(ipopt.u(k)(0)) > 10 - 1e-7;
  EXPECT_GE(at_bound, 2);
  EXPECT_GT(mpc.u(0)(0), 10 - 1e-7);

  const double diff = plan_difference(mpc, ipopt, kN);
  const double cost_sqp = plan_objective(ipopt, mpc, kN);
  report("cart-pole", mpc, ipopt, cost_sqp, diff);
  std::printf("[ cart-pole ] stages at |u| = 10: %d, SQP gap %.1e, Ipopt gap %.1e\n", at_bound,
              dynamics_gap(ocp, mpc, kN), dynamics_gap(ocp, ipopt, kN));
  EXPECT_LE(diff, kPlanTol);
  EXPECT_NEAR(cost_sqp, r.objective, kCostRelTol * std::abs(r.objective));
  // The SQP's own cost bookkeeping (at its last linearisation point, one step of
  // |dz| <= 1e-8 before the returned plan) agrees as well.
  EXPECT_NEAR(info.cost, r.objective, kCostRelTol * std::abs(r.objective));
  // Ipopt's plan is feasible: dynamics to its constraint tolerance, x_0 exact.
  EXPECT_LE(dynamics_gap(ocp, ipopt, kN), 1e-8);
  EXPECT_EQ((ipopt.x(0) - x0).norm(), 0.0);
  EXPECT_TRUE(inputs_within_bounds(ocp, ipopt, kN));

  // Dynamics multipliers: Ipopt's lambda_k (Lagrangian f + lambda'(x_{k+1} - F)) is -pi_k of
  // the SQP's last QP (rows A dx + B du + b - dx_{k+1}; state Euclidean: tangent = ambient).
  // Measured |lambda + pi| 2.3e-7 on |lambda| 1530 (1.5e-10 relative); asserted 1e-7
  // relative: multipliers are first-order in the plan error (6.6e-8) times the curvature.
  double lam_max = 0, d_plus = 0, d_minus = 0;
  for (Index k = 0; k < kN; ++k) {
    const Eigen::VectorXd l = ipopt.dynamics_multiplier(k);
    const Eigen::Vector4d p = mpc.qp_solver().pi(k);
    lam_max = std::max(lam_max, l.lpNorm<Eigen::Infinity>());
    d_plus = std::max(d_plus, (l + p).lpNorm<Eigen::Infinity>());
    d_minus = std::max(d_minus, (l - p).lpNorm<Eigen::Infinity>());
  }
  std::printf("[ cart-pole ] multipliers: max |lambda| %.4g, |lambda + pi| %.2e, |lambda - pi| %.2e\n", lam_max,
              d_plus, d_minus);
  EXPECT_LE(d_plus, 1e-7 * lam_max);
  EXPECT_GT(d_minus, 1.0);  // and not +pi
}

TEST(NmpcIpopt, HessianModesReachTheSameOptimum) {
  // The Hessian only changes Ipopt's path, not the KKT point it stops at. Gauss–Newton and
  // the exact (finite-difference) Hessian both reach the 1e-10 tolerance: they must agree to
  // kPlanTol (measured 1.2e-10). L-BFGS does not get there on this problem (at tol 1e-8 it
  // ends in a failed restoration phase with dual infeasibility ~4e-5); at tol 1e-6 it stops
  // with dual infeasibility ~3e-6, which moves the plan by up to ~3e-5 (measured 2.9e-5) in
  // the weakly curved directions: asserted within 1e-4, and the cost within 1e-8 relative
  // (measured 1.8e-9; first order in the dual error times the plan error).
  const CpOcp ocp = cart_move_ocp();
  const Eigen::Vector4d x0 = Eigen::Vector4d::Zero();
  CpIpopt gn(ocp, kN), fd(ocp, kN), lbfgs(ocp, kN);
  fd.settings().hessian = IpoptHessian::FiniteDifference;
  lbfgs.settings().hessian = IpoptHessian::LimitedMemory;
  lbfgs.settings().tolerance = lbfgs.settings().acceptable_tolerance = 1e-6;
  for (CpIpopt* s : {&gn, &fd, &lbfgs}) {
    ASSERT_EQ(s->initialize(x0, Vec1::Zero()), Status::Success);
    const auto& r = s->solve(x0);
    ASSERT_EQ(r.status, Status::Success) << "Ipopt status " << r.ipopt_status;
  }
  std::printf("[ hessian modes ] iterations: Gauss-Newton %d (%.2f ms), finite-difference %d (%.2f ms), "
              "L-BFGS %d (%.2f ms); plan diff FD %.2e, L-BFGS %.2e; cost diff FD %.2e, L-BFGS %.2e\n",
              gn.result().iterations, 1e3 * gn.result().solve_time, fd.result().iterations,
              1e3 * fd.result().solve_time, lbfgs.result().iterations, 1e3 * lbfgs.result().solve_time,
              plan_difference(gn, fd, kN), plan_difference(gn, lbfgs, kN),
              std::abs(fd.result().objective / gn.result().objective - 1),
              std::abs(lbfgs.result().objective / gn.result().objective - 1));
  EXPECT_LE(plan_difference(gn, fd, kN), kPlanTol);
  EXPECT_NEAR(fd.result().objective, gn.result().objective, kCostRelTol * gn.result().objective);
  EXPECT_LE(plan_difference(gn, lbfgs, kN), 1e-4);
  EXPECT_NEAR(lbfgs.result().objective, gn.result().objective, 1e-8 * gn.result().objective);
}

TEST(NmpcIpopt, CartPoleSoftAndPathRowsMatchIpopt) {
  // Every kind of general row at once: a soft bound on the cart velocity |pdot| <= 1.5
  // (L1 0.5 below its multiplier, so it is violated, + L2 20), a hard linear row
  // theta - 0.1 pdot in [-0.3, 0.3] (inactive guard), a soft terminal row p_N <= 0.95
  // (L2 only) and the nonlinear path row p^2 <= 0.9^2 (hard, active on the way to 1 m).
  CpOcp ocp = cart_move_ocp();
  ocp.lbx(2) = ocp.lbx_terminal(2) = -1.5;
  ocp.ubx(2) = ocp.ubx_terminal(2) = 1.5;
  ocp.soft_l1_x(2) = 0.5;
  ocp.soft_l2_x(2) = 20;
  ocp.C << 0, 1, -0.1, 0;
  ocp.D << 0;
  ocp.lg << -0.3;
  ocp.ug << 0.3;
  ocp.C_terminal << 1, 0, 0, 0;
  ocp.lg_terminal << -kInf;
  ocp.ug_terminal << 0.95;
  ocp.soft_l2_g << 100;
  ocp.path.radius = 0.9;
  const Eigen::Vector4d x0 = Eigen::Vector4d::Zero();

  CpMpc mpc(ocp, tight_sqp_settings<CpMpc>());
  ASSERT_EQ(mpc.initialize(x0, Vec1::Zero()), Status::Success);
  const auto& info = mpc.solve(x0);
  ASSERT_EQ(info.status, Status::Success) << describe(info);
  CpIpopt ipopt(ocp, kN);
  ASSERT_EQ(ipopt.initialize(x0, Vec1::Zero()), Status::Success);
  const auto& r = ipopt.solve(x0);
  ASSERT_EQ(r.status, Status::Success) << "Ipopt status " << r.ipopt_status;

  // The rows matter: the velocity bound and the terminal row are exceeded (soft), the path
  // row is active.
  double vmax = 0, pmax = 0;  // the path row holds at k < N only
  for (Index k = 1; k <= kN; ++k) vmax = std::max(vmax, std::abs(ipopt.x(k)(2)));
  for (Index k = 1; k < kN; ++k) pmax = std::max(pmax, std::abs(ipopt.x(k)(0)));
  std::printf("[ soft/path rows ] max |pdot| %.4f (soft bound 1.5), max |p| %.6f (path bound 0.9), "
              "p_N %.4f (soft bound 0.95)\n",
              vmax, pmax, ipopt.x(kN)(0));
  EXPECT_GT(vmax, 1.5 + 1e-3);
  EXPECT_GT(ipopt.x(kN)(0), 0.95 + 1e-3);  // the soft terminal row is violated too
  EXPECT_NEAR(pmax, 0.9, 1e-7);  // active hard row, met to Ipopt's complementarity tolerance

  const double diff = plan_difference(mpc, ipopt, kN);
  const double cost_sqp = plan_objective(ipopt, mpc, kN);
  report("soft/path rows", mpc, ipopt, cost_sqp, diff);
  EXPECT_LE(diff, kPlanTol);
  EXPECT_NEAR(cost_sqp, r.objective, kCostRelTol * std::abs(r.objective));
}

TEST(NmpcIpopt, QuadrotorSqpMatchesIpopt) {
  // Hover at (0, 0, 1) to the set point (1, 0, 1); the SQP is Gauss–Newton and converges
  // linearly (its default cap of 100 iterations is enough), with its line search on: near
  // convergence the merit's decrease falls below its rounding noise (nu ~ 2e3 times 252
  // rounded gap entries), which the Armijo test allows for.
  const Quad quad;
  const QOcp ocp = quad_ocp(Eigen::Vector3d(1, 0, 1));
  const Eigen::Matrix<double, 13, 1> x0 = quad.hover_state(Eigen::Vector3d(0, 0, 1));
  QMpc mpc(ocp, tight_sqp_settings<QMpc>());
  ASSERT_EQ(mpc.initialize(x0, quad.hover_input()), Status::Success);
  const auto& info = mpc.solve(x0);
  ASSERT_EQ(info.status, Status::Success) << describe(info);

  QIpopt ipopt(ocp, kN);
  ASSERT_EQ(ipopt.initialize(x0, quad.hover_input()), Status::Success);
  const auto& r = ipopt.solve(x0);
  ASSERT_EQ(r.status, Status::Success) << "Ipopt status " << r.ipopt_status;

  int at_bound = 0;
  for (Index k = 0; k < kN; ++k)
    for (Index i = 0; i < 4; ++i) at_bound += ipopt.u(k)(i) < 1e-7 || ipopt.u(k)(i) > 10 - 1e-7;
  const double diff = plan_difference(mpc, ipopt, kN);
  const double cost_sqp = plan_objective(ipopt, mpc, kN);
  report("quadrotor", mpc, ipopt, cost_sqp, diff);
  std::printf("[ quadrotor ] thrusts at a bound: %d, SQP gap %.1e, Ipopt gap %.1e, |q_N| - 1 = %.1e\n",
              at_bound, dynamics_gap(ocp, mpc, kN), dynamics_gap(ocp, ipopt, kN),
              ipopt.x(kN).segment<4>(3).norm() - 1);
  EXPECT_LE(diff, kPlanTol);
  EXPECT_NEAR(cost_sqp, r.objective, kCostRelTol * std::abs(r.objective));
  // Ipopt's ambient solution lies on the manifold (the integrator normalises F's output).
  for (Index k = 0; k <= kN; ++k) EXPECT_NEAR(ipopt.x(k).segment<4>(3).norm(), 1.0, 1e-8);
}

TEST(NmpcIpopt, RtiClosedLoopStaysCloseToIdealNmpc) {
  // 40 ticks (2 s) of the cart-pole move on the Rk4 plant (no model mismatch), both
  // controllers started cold from the constant guess (x0, u = 0):
  //  (i)  RTI: prepare(); feedback(x); apply u(0); shift()  -- one QP per tick;
  //  (ii) ideal NMPC: Ipopt to convergence every tick, warm-started from its shifted plan.
  constexpr int kTicks = 40;
  const CpOcp ocp = cart_move_ocp();
  const Eigen::Vector4d x0 = Eigen::Vector4d::Zero();
  const Eigen::Vector4d xref(1, 0, 0, 0);
  auto plant = rtoc::Rk4<CartPole>(CartPole{}, 0.05);

  CpMpc mpc(ocp);
  ASSERT_EQ(mpc.initialize(x0, Vec1::Zero()), Status::Success);
  CpIpopt ipopt(ocp, kN);
  ASSERT_EQ(ipopt.initialize(x0, Vec1::Zero()), Status::Success);

  Eigen::Vector4d x_rti = x0, x_ideal = x0, xn = Eigen::Vector4d::Zero();
  double cost_rti = 0, cost_ideal = 0, max_du = 0, ipopt_time = 0;
  int ipopt_iterations = 0, max_du_tick = 0;
  for (int t = 0; t < kTicks; ++t) {
    ASSERT_EQ(mpc.prepare(), Status::Success);
    ASSERT_EQ(mpc.feedback(x_rti).status, Status::Success) << "tick " << t;
    const Vec1 u_rti = mpc.u(0);
    mpc.shift();
    const auto& r = ipopt.solve(x_ideal);
    ASSERT_EQ(r.status, Status::Success) << "tick " << t << ", Ipopt status " << r.ipopt_status;
    ipopt_iterations += r.iterations;
    ipopt_time += r.solve_time;
    const Vec1 u_ideal = ipopt.u(0);
    ipopt.shift();
    if (std::abs(u_rti(0) - u_ideal(0)) > max_du) {
      max_du = std::abs(u_rti(0) - u_ideal(0));
      max_du_tick = t;
    }
    cost_rti += ocp.cost.stage(0, x_rti, u_rti);
    cost_ideal += ocp.cost.stage(0, x_ideal, u_ideal);
    ASSERT_EQ(plant.step(x_rti, u_rti, xn), Status::Success);
    x_rti = xn;
    ASSERT_EQ(plant.step(x_ideal, u_ideal, xn), Status::Success);
    x_ideal = xn;
  }
  const double err_rti = (x_rti - xref).lpNorm<Eigen::Infinity>();
  const double err_ideal = (x_ideal - xref).lpNorm<Eigen::Infinity>();
  std::printf("[ closed loop ] final RTI %s | ideal %s\n", fmt(x_rti).c_str(), fmt(x_ideal).c_str());
  std::printf("[ closed loop ] %d ticks: cost RTI %.6f, ideal %.6f (ratio %.5f); final error RTI %.2e, "
              "ideal %.2e; max |u_rti - u_ideal| %.3f N (tick %d); Ipopt %.1f iterations, %.2f ms per tick\n",
              kTicks, cost_rti, cost_ideal, cost_rti / cost_ideal, err_rti, err_ideal, max_du, max_du_tick,
              double(ipopt_iterations) / kTicks, 1e3 * ipopt_time / kTicks);
  // Margins. The ideal controller minimises each tick's finite-horizon cost, not the
  // closed-loop sum, so RTI may even come out marginally lower; what RTI can lose is the
  // suboptimality of one Gauss–Newton QP per tick (largest on the first ticks, from the cold
  // guess) -- small here because the hanging pole keeps the dynamics mildly nonlinear.
  // Measured: cost ratio RTI / ideal 0.99998, final states within 3e-3, inputs within
  // 0.28 N (largest at tick 10). Asserted: the ratio within 1% of 1 (500x the measurement; a
  // broken RTI step, e.g. a wrong sign in the feedback or the shift, costs far more), and
  // the final tracking errors within 0.01 of each other (2 s is not long enough for the
  // swinging pole to settle: both end 0.31 from the set point, in the velocities).
  EXPECT_LE(std::abs(cost_rti / cost_ideal - 1), 0.01);
  EXPECT_LE(std::abs(err_rti - err_ideal), 0.01);
  EXPECT_LE((x_rti - x_ideal).lpNorm<Eigen::Infinity>(), 0.01);
}

TEST(NmpcIpopt, StatusesAndPlanKeptOnFailure) {
  const CpOcp ocp = cart_move_ocp();
  const Eigen::Vector4d x0 = Eigen::Vector4d::Zero();
  CpIpopt ipopt(ocp, kN);
  ASSERT_EQ(ipopt.initialize(x0, Vec1::Zero()), Status::Success);
  // Bad measurement, bad settings and bad problem data are InvalidInput before Ipopt runs.
  EXPECT_EQ(ipopt.solve(Eigen::Vector4d::Constant(std::nan(""))).status, Status::InvalidInput);
  ipopt.settings().tolerance = -1;
  EXPECT_EQ(ipopt.solve(x0).status, Status::InvalidInput);
  ipopt.settings().tolerance = 1e-10;
  ipopt.ocp().lbu(0) = 11;  // crossed bounds
  EXPECT_EQ(ipopt.solve(x0).status, Status::InvalidInput);
  ipopt.ocp().lbu(0) = -10;
  // An iteration cap: MaxIterations, and the plan is still the guess.
  ipopt.settings().max_iter = 2;
  EXPECT_EQ(ipopt.solve(x0).status, Status::MaxIterations);
  for (Index k = 0; k < kN; ++k) EXPECT_EQ(ipopt.u(k)(0), 0.0);
  // Infeasible: |u| <= 0.1 N cannot move the cart to p_N >= 1 m within 1 s.
  ipopt.settings().max_iter = 3000;
  ipopt.ocp().lbu(0) = -0.1;
  ipopt.ocp().ubu(0) = 0.1;
  ipopt.ocp().lbx_terminal(0) = 1;
  const Status s = ipopt.solve(x0).status;
  std::printf("[ statuses ] infeasible problem: %s (Ipopt status %d)\n", rtoc::to_string(s), ipopt.result().ipopt_status);
  EXPECT_TRUE(s == Status::Infeasible || s == Status::NumericalFailure) << rtoc::to_string(s);
  EXPECT_EQ(ipopt.x(kN)(0), 0.0);
}

}  // namespace
