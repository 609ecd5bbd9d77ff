// DDP module: BoxQp (projected Newton) and IlqrSolver (iLQR / box-DDP / FDDP).
// Every figure is checked against an independent reference: exhaustive active-set
// enumeration (BoxQp), the dense KKT system of the same LQ problem, finite
// differences of full nonlinear rollouts (first-order optimality), a second
// algorithm (FDDP vs iLQR), or a second instantiation (fixed vs Dynamic sizes).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/ddp/box_qp.hpp"
#include "rtoc/ddp/ilqr.hpp"
#include "rtoc/ddp/problem.hpp"
#include "rtoc/ddp/quadratic_cost.hpp"
#include "rtoc/lqr/riccati_recursion.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/models/double_integrator.hpp"
#include "rtoc/models/quadrotor.hpp"

namespace {

using rtoc::Index;
using rtoc::Status;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// ============================================================================ BoxQp

// Exhaustive reference: every assignment of {free, at lower, at upper} to the n
// variables; the free block is solved exactly (LDLT), infeasible candidates are
// dropped, and the feasible candidate of least objective is the global minimiser
// (the minimiser of a strictly convex box QP has *some* active set).
Eigen::VectorXd enumerate_box_qp(const Eigen::MatrixXd& h, const Eigen::VectorXd& g,
                                 const Eigen::VectorXd& lb, const Eigen::VectorXd& ub) {
  const Index n = g.size();
  Index combos = 1;
  for (Index i = 0; i < n; ++i) combos *= 3;
  double best = kInf;
  Eigen::VectorXd best_x = Eigen::VectorXd::Zero(n);
  for (Index c = 0; c < combos; ++c) {
    Eigen::VectorXi state(n);
    Index code = c;
    bool usable = true;
    for (Index i = 0; i < n; ++i) {
      state(i) = int(code % 3);
      code /= 3;
      if (state(i) == 1 && !std::isfinite(lb(i))) usable = false;
      if (state(i) == 2 && !std::isfinite(ub(i))) usable = false;
    }
    if (!usable) continue;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    std::vector<Index> fr;
    for (Index i = 0; i < n; ++i) {
      if (state(i) == 1) x(i) = lb(i);
      else if (state(i) == 2) x(i) = ub(i);
      else fr.push_back(i);
    }
    if (!fr.empty()) {
      const Index nf = Index(fr.size());
      Eigen::MatrixXd hf(nf, nf);
      Eigen::VectorXd rhs(nf);
      for (Index a = 0; a < nf; ++a) {
        rhs(a) = -g(fr[a]);
        for (Index i = 0; i < n; ++i)
          if (state(i) != 0) rhs(a) -= h(fr[a], i) * x(i);
        for (Index b = 0; b < nf; ++b) hf(a, b) = h(fr[a], fr[b]);
      }
      const Eigen::VectorXd xf = hf.ldlt().solve(rhs);
      for (Index a = 0; a < nf; ++a) x(fr[a]) = xf(a);
    }
    bool feasible = true;
    for (Index i = 0; i < n; ++i) feasible = feasible && x(i) >= lb(i) - 1e-12 && x(i) <= ub(i) + 1e-12;
    if (!feasible) continue;
    const double v = 0.5 * x.dot(h * x) + g.dot(x);
    if (v < best) {
      best = v;
      best_x = x;
    }
  }
  return best_x;
}

struct RandomBoxQp {
  Eigen::MatrixXd h;
  Eigen::VectorXd g, lb, ub, x0;
};

RandomBoxQp random_box_qp(Index n, std::mt19937& rng) {
  std::normal_distribution<double> nd(0.0, 1.0);
  std::uniform_real_distribution<double> ud(0.0, 1.0);
  RandomBoxQp p;
  Eigen::MatrixXd m(n, n);
  for (Index i = 0; i < n; ++i)
    for (Index j = 0; j < n; ++j) m(i, j) = nd(rng);
  p.h = m * m.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);  // lambda_min >= 0.1
  p.g.resize(n);
  p.lb.resize(n);
  p.ub.resize(n);
  p.x0.resize(n);
  for (Index i = 0; i < n; ++i) {
    p.g(i) = 3.0 * nd(rng);
    p.lb(i) = ud(rng) < 0.15 ? -kInf : -0.1 - 1.5 * ud(rng);
    p.ub(i) = ud(rng) < 0.15 ? kInf : 0.1 + 1.5 * ud(rng);
    p.x0(i) = nd(rng);
  }
  return p;
}

template <int NU>
void check_against_enumeration(Index n, int trials, unsigned seed) {
  std::mt19937 rng(seed);
  rtoc::BoxQp<double, NU> qp({}, n);
  int clamped_cases = 0;
  for (int t = 0; t < trials; ++t) {
    const RandomBoxQp p = random_box_qp(n, rng);
    const Eigen::VectorXd ref = enumerate_box_qp(p.h, p.g, p.lb, p.ub);
    const rtoc::Vec<double, NU> h_g = p.g, lb = p.lb, ub = p.ub, x0 = p.x0;
    const rtoc::SqMat<double, NU> h = p.h;
    const auto& info = qp.solve(h, h_g, lb, ub, x0);
    ASSERT_EQ(info.status, Status::Success) << rtoc::to_string(info.result) << " n=" << n << " t=" << t;
    // 1e-9: the final projected-Newton step solves the free block exactly (the
    // reference solves the same block by LDLT); both carry only rounding of size
    // eps * cond(H_ff) <= 1e-16 * 1e4 for these matrices.
    EXPECT_LE((qp.solution() - ref).template lpNorm<Eigen::Infinity>(), 1e-9) << "n=" << n << " t=" << t;
    EXPECT_NEAR(info.value, 0.5 * ref.dot(p.h * ref) + p.g.dot(ref), 1e-9 * (1 + std::abs(info.value)));
    // Bounds hold exactly (the iterate is a projection).
    for (Index i = 0; i < n; ++i) {
      EXPECT_GE(qp.solution()(i), p.lb(i));
      EXPECT_LE(qp.solution()(i), p.ub(i));
    }
    clamped_cases += info.free_count < n;
  }
  EXPECT_GT(clamped_cases, trials / 4) << "the random set must exercise active bounds";
}

TEST(BoxQp, MatchesExhaustiveEnumerationFixedSizes) {
  check_against_enumeration<1>(1, 200, 1);
  check_against_enumeration<2>(2, 200, 2);
  check_against_enumeration<3>(3, 200, 3);
  check_against_enumeration<4>(4, 200, 4);
  check_against_enumeration<5>(5, 150, 5);
  check_against_enumeration<6>(6, 100, 6);
}

TEST(BoxQp, MatchesExhaustiveEnumerationDynamicSize) {
  for (Index n = 1; n <= 6; ++n) check_against_enumeration<rtoc::Dynamic>(n, 60, unsigned(10 + n));
}

TEST(BoxQp, UnconstrainedIsTheNewtonPoint) {
  // Infinite bounds: the solution is -H^-1 g (closed form), reached by one Newton step.
  Eigen::Matrix3d h;
  h << 4, 1, 0.5, 1, 3, 0.2, 0.5, 0.2, 2;
  const Eigen::Vector3d g(1, -2, 0.5);
  const Eigen::Vector3d lb = Eigen::Vector3d::Constant(-kInf), ub = Eigen::Vector3d::Constant(kInf);
  rtoc::BoxQp<double, 3> qp;
  const auto& info = qp.solve(h, g, lb, ub, Eigen::Vector3d::Zero());
  EXPECT_EQ(info.result, rtoc::BoxQpResult::SmallGradient);
  EXPECT_EQ(info.factorizations, 1);
  EXPECT_LE((qp.solution() - h.ldlt().solve(-g)).norm(), 1e-14);  // a few ulps of a 3x3 solve
}

TEST(BoxQp, AllClampedIsReported) {
  // Minimiser of the unconstrained problem far outside the box in every coordinate.
  const Eigen::Matrix2d h = Eigen::Matrix2d::Identity();
  const Eigen::Vector2d g(-10, 10), lb(-1, -1), ub(1, 1);
  rtoc::BoxQp<double, 2> qp;
  const auto& info = qp.solve(h, g, lb, ub, Eigen::Vector2d::Zero());
  EXPECT_EQ(info.result, rtoc::BoxQpResult::AllClamped);
  EXPECT_EQ(info.status, Status::Success);
  EXPECT_EQ(qp.solution(), Eigen::Vector2d(1, -1));
  EXPECT_EQ(qp.free_count(), 0);
}

TEST(BoxQp, OneVariableClosedFormAgreesWithTheIterationOnADecoupledPair) {
  // n = 1 takes the closed form clamp(-g/h); the same variable inside a 2-variable problem
  // with a decoupled second variable (h22 = 1, g2 = 0, free at 0) goes through the
  // projected-Newton iteration. Same minimiser to a few ulps, same clamped/free status,
  // both converged; the free K row is the division by h.
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> ud(-3, 3);
  rtoc::BoxQp<double, 1> one;
  rtoc::BoxQp<double, 2> two;
  int clamped = 0;
  for (int t = 0; t < 300; ++t) {
    const double h = std::exp(ud(rng)), g = 3 * ud(rng), lb = -std::abs(ud(rng)), ub = std::abs(ud(rng));
    const double x0 = (t % 3 == 0) ? lb : (t % 3 == 1 ? ub : ud(rng));
    const auto& a = one.solve(Eigen::Matrix<double, 1, 1>(h), Eigen::Matrix<double, 1, 1>(g),
                              Eigen::Matrix<double, 1, 1>(lb), Eigen::Matrix<double, 1, 1>(ub),
                              Eigen::Matrix<double, 1, 1>(x0));
    const auto& b = two.solve(Eigen::Vector2d(h, 1).asDiagonal().toDenseMatrix(), Eigen::Vector2d(g, 0),
                              Eigen::Vector2d(lb, -1), Eigen::Vector2d(ub, 1), Eigen::Vector2d(x0, 0));
    ASSERT_EQ(a.status, Status::Success);
    ASSERT_EQ(b.status, Status::Success);
    EXPECT_NEAR(one.solution()(0), two.solution()(0), 1e-14 * (1 + std::abs(g / h))) << t;
    EXPECT_EQ(one.free()(0), two.free()(0)) << t;
    EXPECT_EQ(a.result == rtoc::BoxQpResult::AllClamped, !one.free()(0));
    if (one.free()(0)) {
      Eigen::Matrix<double, 1, 3> k(1.0, -2.0, 0.5);
      one.solve_free_in_place(k);
      EXPECT_NEAR((k - Eigen::Matrix<double, 1, 3>(1.0, -2.0, 0.5) / h).norm(), 0.0, 1e-14 * (1 + 2 / h));
    }
    clamped += !one.free()(0);
  }
  EXPECT_GT(clamped, 50);
  EXPECT_LT(clamped, 250);
  // h <= 0: NotPositiveDefinite, unless x0 sits at a bound with the gradient pushing outward.
  using V1 = Eigen::Matrix<double, 1, 1>;
  EXPECT_EQ(one.solve(V1(-1.0), V1(0.5), V1(-1.0), V1(1.0), V1(0.2)).result, rtoc::BoxQpResult::NotPositiveDefinite);
  EXPECT_EQ(one.solve(V1(0.0), V1(0.5), V1(-1.0), V1(1.0), V1(0.2)).result, rtoc::BoxQpResult::NotPositiveDefinite);
  EXPECT_EQ(one.solve(V1(-1.0), V1(2.0), V1(-1.0), V1(1.0), V1(-1.0)).result, rtoc::BoxQpResult::AllClamped);
  EXPECT_EQ(one.solution()(0), -1.0);
}

TEST(BoxQp, IndefiniteFreeBlockIsNotPositiveDefinite) {
  Eigen::Matrix2d h;
  h << 1, 2, 2, 1;  // eigenvalues 3, -1
  const Eigen::Vector2d g(0.1, 0.1), lb(-1, -1), ub(1, 1);
  rtoc::BoxQp<double, 2> qp;
  const auto& info = qp.solve(h, g, lb, ub, Eigen::Vector2d::Zero());
  EXPECT_EQ(info.result, rtoc::BoxQpResult::NotPositiveDefinite);
  EXPECT_EQ(info.status, Status::NotPositiveDefinite);
}

TEST(BoxQp, MaxIterationsIsReported) {
  // One iteration cannot both find the active set and take the exact step here.
  Eigen::Matrix2d h;
  h << 2, 1.9, 1.9, 2;
  const Eigen::Vector2d g(-5, 1), lb(-1, -1), ub(1, 1);
  rtoc::BoxQpSettings<double> s;
  s.max_iterations = 1;
  rtoc::BoxQp<double, 2> qp(s);
  const auto& info = qp.solve(h, g, lb, ub, Eigen::Vector2d::Zero());
  EXPECT_EQ(info.result, rtoc::BoxQpResult::MaxIterations);
  EXPECT_EQ(info.status, Status::MaxIterations);
}

TEST(BoxQp, RejectsBoundsOutOfOrder) {
  rtoc::BoxQp<double, 2> qp;
  const auto& info = qp.solve(Eigen::Matrix2d::Identity(), Eigen::Vector2d(1, 1), Eigen::Vector2d(0, 1),
                              Eigen::Vector2d(1, 0.5), Eigen::Vector2d::Zero());
  EXPECT_EQ(info.status, Status::InvalidInput);
}

TEST(BoxQp, RejectsNanHessian) {
  rtoc::BoxQp<double, 2> qp;
  Eigen::Matrix2d h = Eigen::Matrix2d::Identity();
  h(1, 0) = kNan;
  const auto& info = qp.solve(h, Eigen::Vector2d(1, 1), Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, 1),
                              Eigen::Vector2d::Zero());
  EXPECT_EQ(info.status, Status::InvalidInput);
}

TEST(BoxQp, RejectsNanGradient) {
  rtoc::BoxQp<double, 2> qp;
  const auto& info = qp.solve(Eigen::Matrix2d::Identity(), Eigen::Vector2d(1, kNan), Eigen::Vector2d(-1, -1),
                              Eigen::Vector2d(1, 1), Eigen::Vector2d::Zero());
  EXPECT_EQ(info.status, Status::InvalidInput);
}

TEST(BoxQp, RejectsInvalidSettings) {
  rtoc::BoxQpSettings<double> s;
  s.step_decrease = 1.5;
  EXPECT_EQ(s.validate(), Status::InvalidInput);
  rtoc::BoxQp<double, 2> qp(s);
  const auto& info = qp.solve(Eigen::Matrix2d::Identity(), Eigen::Vector2d(1, 1), Eigen::Vector2d(-1, -1),
                              Eigen::Vector2d(1, 1), Eigen::Vector2d::Zero());
  EXPECT_EQ(info.status, Status::InvalidInput);
}

TEST(BoxQp, SolveAllocatesNothing) {
  std::mt19937 rng(99);
  const RandomBoxQp p = random_box_qp(4, rng);
  const Eigen::Matrix4d h = p.h;
  const Eigen::Vector4d g = p.g, lb = p.lb, ub = p.ub, x0 = p.x0;
  rtoc::BoxQp<double, 4> fixed;
  rtoc::BoxQp<double, rtoc::Dynamic> dyn({}, 4);
  rtoc::testing::AllocationScope scope;
  const auto& a = fixed.solve(h, g, lb, ub, x0);
  const auto& b = dyn.solve(p.h, p.g, p.lb, p.ub, p.x0);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(a.status, Status::Success);
  EXPECT_EQ(b.status, Status::Success);
}

// ================================================================== helpers, iLQR

// Cart-pole swing-up, canonical problem of the issue.
template <typename S>
using CartPole = rtoc::models::CartPole<S>;
template <typename S>
using CartPoleCost = rtoc::QuadraticTrackingCost<S, 4, 1>;
template <typename S>
using CartPoleProblem = rtoc::DdpProblem<rtoc::Rk4<CartPole<S>>, CartPoleCost<S>>;
constexpr Index kCartPoleN = 200;

template <typename S>
CartPoleProblem<S> cartpole_problem(S bound, S terminal_weight = S(10)) {
  using V4 = rtoc::Vec<S, 4>;
  using V1 = rtoc::Vec<S, 1>;
  const V4 target(S(0), S(M_PI), S(0), S(0));
  CartPoleCost<S> cost(rtoc::SqMat<S, 4>::Zero(), rtoc::SqMat<S, 1>::Constant(S(0.01)),
                       terminal_weight * rtoc::SqMat<S, 4>::Identity(), target, V1::Zero());
  return rtoc::make_ddp_problem(rtoc::Rk4<CartPole<S>>(CartPole<S>{}, S(0.02)), cost, V1(-bound), V1(bound));
}

// Quadrotor point-to-point problem of the issue (dt = 0.05, N = 40, thrusts 0..10 N).
using Quad = rtoc::models::Quadrotor<double>;
using QuadCost = rtoc::QuadraticTrackingCost<double, 13, 4>;
using QuadProblem = rtoc::DdpProblem<rtoc::Rk4<Quad>, QuadCost>;
constexpr Index kQuadN = 40;

QuadProblem quad_problem() {
  const Quad quad;
  rtoc::Vec<double, 13> w;
  w << 100, 100, 100, 10, 10, 10, 10, 1, 1, 1, 0.1, 0.1, 0.1;
  const rtoc::SqMat<double, 13> wx = w.asDiagonal();
  QuadCost cost(wx, 0.01 * Eigen::Matrix4d::Identity(), 10 * wx, quad.hover_state(Quad::V3(2, 1, 1.5)),
                quad.hover_input());
  return rtoc::make_ddp_problem(rtoc::Rk4<Quad>(quad, 0.05), cost, Eigen::Vector4d::Zero(),
                                Eigen::Vector4d::Constant(10));
}

// Total cost of the nonlinear rollout of `us` from x0 (used for finite differences).
template <typename Problem, typename Inputs>
typename Problem::Scalar rollout_cost(const Problem& p, const typename Problem::Integrator::State& x0,
                                      const Inputs& us) {
  auto integ = p.integrator;
  auto x = x0, xn = x0;
  typename Problem::Scalar j(0);
  for (std::size_t k = 0; k < us.size(); ++k) {
    j += p.cost.stage(Index(k), x, us[k]);
    EXPECT_EQ(integ.step(x, us[k], xn), Status::Success);
    x = xn;
  }
  return j + p.cost.terminal(x);
}

struct GradientCheck {
  double max_free = 0;       // max |dJ/du| over inputs strictly inside the box
  double max_wrong_sign = 0; // max outward-violating gradient at active bounds
  int active = 0;            // number of inputs at a bound
};

// Central differences of full rollouts, h = 1e-6: truncation h^2 |J'''| / 6 ~ 1e-12,
// rounding ~ eps |J| / h ~ 2e-9 for |J| ~ 10; so |error| <~ 1e-8.
template <typename Problem, typename Inputs>
GradientCheck fd_gradient(const Problem& p, const typename Problem::Integrator::State& x0, const Inputs& us) {
  GradientCheck r;
  Inputs up = us;
  const double h = 1e-6;
  for (std::size_t k = 0; k < us.size(); ++k) {
    for (Index i = 0; i < us[k].size(); ++i) {
      up[k](i) = us[k](i) + h;
      const double jp = rollout_cost(p, x0, up);
      up[k](i) = us[k](i) - h;
      const double jm = rollout_cost(p, x0, up);
      up[k](i) = us[k](i);
      const double g = (jp - jm) / (2 * h);
      if (us[k](i) == p.lower(i)) {  // dJ/du must be >= 0 (pushing below the bound)
        ++r.active;
        r.max_wrong_sign = std::max(r.max_wrong_sign, -g);
      } else if (us[k](i) == p.upper(i)) {
        ++r.active;
        r.max_wrong_sign = std::max(r.max_wrong_sign, g);
      } else {
        r.max_free = std::max(r.max_free, std::abs(g));
      }
    }
  }
  return r;
}

// Records the per-iteration log through the callback (storage reserved up front).
template <typename Scalar>
struct Recorder {
  std::vector<rtoc::IlqrIterationLog<Scalar>> lines;
  Recorder() { lines.reserve(4096); }
  static void record(const rtoc::IlqrIterationLog<Scalar>& l, void* self) {
    auto* r = static_cast<Recorder*>(self);
    if (r->lines.size() < r->lines.capacity()) r->lines.push_back(l);
  }
};

template <typename Scalar>
void expect_monotone(const Recorder<Scalar>& rec) {
  for (const auto& l : rec.lines) {
    if (l.accepted) {
      EXPECT_GT(l.actual_reduction, Scalar(0)) << "iteration " << l.iteration;
    }
  }
}

// ====================================================================== LQ problem

// LQ tracking problem on the 2-D double integrator (RK4 of a nilpotent linear system
// is its exact zero-order-hold discretisation).
using DI = rtoc::models::DoubleIntegrator<double, 2>;
using DICost = rtoc::QuadraticTrackingCost<double, 4, 2>;
using DIProblem = rtoc::DdpProblem<rtoc::Rk4<DI>, DICost>;
using DIDyn = rtoc::models::DoubleIntegrator<double, rtoc::Dynamic>;
using DIDynCost = rtoc::QuadraticTrackingCost<double, rtoc::Dynamic, rtoc::Dynamic>;
using DIDynProblem = rtoc::DdpProblem<rtoc::Rk4<DIDyn>, DIDynCost>;
constexpr Index kLqN = 20;
constexpr double kLqDt = 0.1;

Eigen::Matrix4d lq_q() {
  Eigen::Matrix4d q;
  q << 2, 0.3, 0, 0.1, 0.3, 1, 0, 0, 0, 0, 0.5, 0, 0.1, 0, 0, 0.4;
  return q;
}
Eigen::Matrix2d lq_r() {
  Eigen::Matrix2d r;
  r << 0.3, 0.05, 0.05, 0.2;
  return r;
}

DIProblem lq_problem() {
  DICost cost(lq_q(), lq_r(), 5 * lq_q(), Eigen::Vector4d(1, -0.5, 0, 0), Eigen::Vector2d(0.1, -0.2));
  cost.make_time_varying(kLqN);
  for (Index k = 0; k <= kLqN; ++k)  // a moving reference
    cost.set_state_reference(k, Eigen::Vector4d(1 + 0.05 * double(k), -0.5, 0.05 / kLqDt, 0));
  return rtoc::make_ddp_problem(rtoc::Rk4<DI>(DI{}, kLqDt), cost);
}

const Eigen::Vector4d kLqX0(0.3, 0.2, -0.1, 0.4);

// Exact discretisation of the LQ double integrator: A = [I hI; 0 I], B = [h^2/2 I; h I].
void lq_discretisation(Eigen::Matrix4d& a, Eigen::Matrix<double, 4, 2>& b) {
  a.setIdentity();
  a.topRightCorner<2, 2>() = kLqDt * Eigen::Matrix2d::Identity();
  b << 0.5 * kLqDt * kLqDt * Eigen::Matrix2d::Identity(), kLqDt * Eigen::Matrix2d::Identity();
}

// Dense KKT system of the same LQ problem, with the exact discretisation written out:
// A = [I hI; 0 I], B = [h^2/2 I; h I]. Unknowns w = (x_0..x_N, u_0..u_{N-1}).
void lq_kkt(const DIProblem& p, std::vector<Eigen::Vector4d>& xs, std::vector<Eigen::Vector2d>& us) {
  const Index nx = 4, nu = 2, n = kLqN;
  const Index nw = (n + 1) * nx + n * nu, nc = (n + 1) * nx;
  Eigen::Matrix4d a;
  Eigen::Matrix<double, 4, 2> b;
  lq_discretisation(a, b);
  Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(nw + nc, nw + nc);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(nw + nc);
  auto xi = [&](Index k) { return k * nx; };
  auto ui = [&](Index k) { return (n + 1) * nx + k * nu; };
  for (Index k = 0; k <= n; ++k) {
    const Eigen::Matrix4d w = k < n ? p.cost.q() : p.cost.qf();
    kkt.block(xi(k), xi(k), nx, nx) = 2 * w;
    rhs.segment(xi(k), nx) = 2 * w * p.cost.state_reference(k);
  }
  for (Index k = 0; k < n; ++k) {
    kkt.block(ui(k), ui(k), nu, nu) = 2 * p.cost.r();
    rhs.segment(ui(k), nu) = 2 * p.cost.r() * p.cost.input_reference(k);
  }
  // constraints: x_0 = x0; x_{k+1} - A x_k - B u_k = 0
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(nc, nw);
  c.block(0, xi(0), nx, nx).setIdentity();
  rhs.segment(nw, nx) = kLqX0;
  for (Index k = 0; k < n; ++k) {
    const Index r = (k + 1) * nx;
    c.block(r, xi(k + 1), nx, nx).setIdentity();
    c.block(r, xi(k), nx, nx) = -a;
    c.block(r, ui(k), nx, nu) = -b;
  }
  kkt.topRightCorner(nw, nc) = c.transpose();
  kkt.bottomLeftCorner(nc, nw) = c;
  const Eigen::VectorXd sol = kkt.fullPivLu().solve(rhs);
  xs.resize(std::size_t(n + 1));
  us.resize(std::size_t(n));
  for (Index k = 0; k <= n; ++k) xs[std::size_t(k)] = sol.segment(xi(k), nx);
  for (Index k = 0; k < n; ++k) us[std::size_t(k)] = sol.segment(ui(k), nu);
}

TEST(Ilqr, LqProblemOneIterationMatchesDenseKkt) {
  const DIProblem p = lq_problem();
  std::vector<Eigen::Vector4d> xs_ref;
  std::vector<Eigen::Vector2d> us_ref;
  lq_kkt(p, xs_ref, us_ref);
  rtoc::IlqrSettings<double> s;
  s.lambda_init = 0;  // a pure Newton step: the LQ model is exact, so one step is optimal
  rtoc::IlqrSolver<DIProblem, kLqN> solver(p, s);
  const std::vector<Eigen::Vector2d> u0(kLqN, Eigen::Vector2d::Zero());
  const auto& info = solver.solve(kLqX0, u0);
  ASSERT_EQ(info.status, Status::Success);
  EXPECT_EQ(info.iterations, 1);
  // 1e-9: both are direct solves of the same well-conditioned linear system
  // (Riccati recursion vs dense LU of a 208 x 208 KKT matrix); rounding ~1e-13.
  double err = 0;
  for (Index k = 0; k < kLqN; ++k)
    err = std::max(err, (solver.inputs()[std::size_t(k)] - us_ref[std::size_t(k)]).lpNorm<Eigen::Infinity>());
  for (Index k = 0; k <= kLqN; ++k)
    err = std::max(err, (solver.states()[std::size_t(k)] - xs_ref[std::size_t(k)]).lpNorm<Eigen::Infinity>());
  EXPECT_LE(err, 1e-9);
  std::printf("[ LQ ] one iteration, max |w - w_kkt| = %.3e\n", err);
}

TEST(Ilqr, LqProblemMatchesFiniteHorizonRiccatiRecursion) {
  // Second independent reference: rtoc::FiniteHorizonLqr (lqr module, its own backward
  // pass with affine terms) on the same LQ problem in its 1/2-scaled form,
  // Q_lqr = 2Q, q_k = -2Q xref_k, R_lqr = 2R, r_k = -2R uref_k, Qf_lqr = 2Qf,
  // qf = -2Qf xref_N, with the exact discretisation lq_discretisation(). The rollout of
  // u_k = -(K_k x_k + d_k) from x0 must reproduce the iLQR plan; 1e-10 because both are
  // the same Riccati recursion in exact arithmetic, computed by different code.
  const DIProblem p = lq_problem();
  rtoc::IlqrSettings<double> s;
  s.lambda_init = 0;
  rtoc::IlqrSolver<DIProblem, kLqN> solver(p, s);
  ASSERT_EQ(solver.solve(kLqX0, std::vector<Eigen::Vector2d>(kLqN, Eigen::Vector2d::Zero())).status,
            Status::Success);
  std::vector<rtoc::LqrStage<double, 4, 2>> stages(static_cast<std::size_t>(kLqN));
  for (Index k = 0; k < kLqN; ++k) {
    auto& st = stages[std::size_t(k)];
    lq_discretisation(st.A, st.B);
    st.Q = 2 * p.cost.q();
    st.R = 2 * p.cost.r();
    st.q = -2 * p.cost.q() * p.cost.state_reference(k);
    st.r = -2 * p.cost.r() * p.cost.input_reference(k);
  }
  rtoc::FiniteHorizonLqr<double, 4, 2> lqr(kLqN);
  ASSERT_EQ(lqr.solve(stages, Eigen::Matrix4d(2 * p.cost.qf()),
                      Eigen::Vector4d(-2 * p.cost.qf() * p.cost.state_reference(kLqN))),
            Status::Success);
  Eigen::Vector4d x = kLqX0;
  double err = 0;
  for (Index k = 0; k < kLqN; ++k) {
    const Eigen::Vector2d u = -(lqr.K(k) * x + lqr.d(k));
    err = std::max(err, (u - solver.inputs()[std::size_t(k)]).lpNorm<Eigen::Infinity>());
    x = stages[std::size_t(k)].A * x + stages[std::size_t(k)].B * u;
  }
  err = std::max(err, (x - solver.states()[std::size_t(kLqN)]).lpNorm<Eigen::Infinity>());
  EXPECT_LE(err, 1e-10);
}

TEST(Ilqr, LqProblemDefaultRegularisationConvergesToKkt) {
  // With the default lambda0 = 1e-6 the first step is a slightly damped Newton step;
  // the contraction per step is ~lambda / lambda_min(Q_uu) ~ 1e-5, so two or three steps.
  const DIProblem p = lq_problem();
  std::vector<Eigen::Vector4d> xs_ref;
  std::vector<Eigen::Vector2d> us_ref;
  lq_kkt(p, xs_ref, us_ref);
  rtoc::IlqrSolver<DIProblem> solver(p, {}, kLqN);
  const auto& info = solver.solve(kLqX0, std::vector<Eigen::Vector2d>(kLqN, Eigen::Vector2d::Zero()));
  ASSERT_EQ(info.status, Status::Success);
  EXPECT_LE(info.iterations, 3);
  double err = 0;
  for (Index k = 0; k < kLqN; ++k)
    err = std::max(err, (solver.inputs()[std::size_t(k)] - us_ref[std::size_t(k)]).lpNorm<Eigen::Infinity>());
  EXPECT_LE(err, 1e-9);
}

TEST(Ilqr, LqProblemValueHessianRegularisationConverges) {
  const DIProblem p = lq_problem();
  std::vector<Eigen::Vector4d> xs_ref;
  std::vector<Eigen::Vector2d> us_ref;
  lq_kkt(p, xs_ref, us_ref);
  rtoc::IlqrSettings<double> s;
  s.regularization = rtoc::RegularizationMode::ValueHessian;
  // The default stop (-dV1 <= 2.2e-12 (1 + J)) allows |du| ~ sqrt(tol / Q_uu) ~ 1e-6; a
  // tolerance at the rounding level makes the solver take the final exact step.
  s.tolerance = 1e-20;
  rtoc::IlqrSolver<DIProblem, kLqN> solver(p, s);
  const auto& info = solver.solve(kLqX0, std::vector<Eigen::Vector2d>(kLqN, Eigen::Vector2d::Zero()));
  ASSERT_EQ(info.status, Status::Success);
  double err = 0;
  for (Index k = 0; k < kLqN; ++k)
    err = std::max(err, (solver.inputs()[std::size_t(k)] - us_ref[std::size_t(k)]).lpNorm<Eigen::Infinity>());
  EXPECT_LE(err, 1e-9);  // direct solves of the same system, as above
}

TEST(Ilqr, LqProblemFloatMatchesDouble) {
  using DIf = rtoc::models::DoubleIntegrator<float, 2>;
  using Costf = rtoc::QuadraticTrackingCost<float, 4, 2>;
  using Pf = rtoc::DdpProblem<rtoc::Rk4<DIf>, Costf>;
  const DIProblem pd = lq_problem();
  Costf cf(lq_q().cast<float>(), lq_r().cast<float>(), 5 * lq_q().cast<float>(), Eigen::Vector4f::Zero(),
           Eigen::Vector2f(0.1f, -0.2f));
  cf.make_time_varying(kLqN);
  for (Index k = 0; k <= kLqN; ++k) cf.set_state_reference(k, pd.cost.state_reference(k).cast<float>());
  const Pf pf = rtoc::make_ddp_problem(rtoc::Rk4<DIf>(DIf{}, float(kLqDt)), cf);
  rtoc::IlqrSolver<Pf, kLqN> sf(pf);
  rtoc::IlqrSolver<DIProblem, kLqN> sd(pd);
  ASSERT_EQ(sf.solve(kLqX0.cast<float>(), std::vector<Eigen::Vector2f>(kLqN, Eigen::Vector2f::Zero())).status,
            Status::Success);
  ASSERT_EQ(sd.solve(kLqX0, std::vector<Eigen::Vector2d>(kLqN, Eigen::Vector2d::Zero())).status, Status::Success);
  double err = 0, scale = 0;
  for (Index k = 0; k < kLqN; ++k) {
    err = std::max(err, (sf.inputs()[std::size_t(k)].cast<double>() - sd.inputs()[std::size_t(k)])
                            .lpNorm<Eigen::Infinity>());
    scale = std::max(scale, sd.inputs()[std::size_t(k)].lpNorm<Eigen::Infinity>());
  }
  // float: ~20 stages of Riccati recursion, each a few ulps of 6e-8, amplified by
  // cond(Q_uu) ~ 10: 1e-4 relative is a generous bound.
  EXPECT_LE(err, 1e-4 * scale);
}

TEST(Ilqr, DynamicModelSizesGiveIdenticalIterates) {
  // Same LQ problem, model and cost with Dynamic sizes: the same arithmetic, so
  // the same bits (fixed- and dynamic-size Eigen kernels sum in the same order at
  // these sizes; we require agreement to 1e-13, i.e. a few ulps).
  const DIProblem p = lq_problem();
  DIDynCost cost(lq_q(), lq_r(), 5 * lq_q(), p.cost.state_reference(0), p.cost.input_reference(0));
  cost.make_time_varying(kLqN);
  for (Index k = 0; k <= kLqN; ++k) cost.set_state_reference(k, p.cost.state_reference(k));
  const DIDynProblem pd = rtoc::make_ddp_problem(rtoc::Rk4<DIDyn>(DIDyn(2), kLqDt), cost);
  rtoc::IlqrSolver<DIProblem, kLqN> fixed(p);
  rtoc::IlqrSolver<DIDynProblem> dyn(pd, {}, kLqN);
  const auto& a = fixed.solve(kLqX0, std::vector<Eigen::Vector2d>(kLqN, Eigen::Vector2d::Zero()));
  const auto& b = dyn.solve(Eigen::VectorXd(kLqX0), std::vector<Eigen::VectorXd>(kLqN, Eigen::VectorXd::Zero(2)));
  ASSERT_EQ(a.status, Status::Success);
  ASSERT_EQ(b.status, Status::Success);
  EXPECT_EQ(a.iterations, b.iterations);
  for (Index k = 0; k < kLqN; ++k)
    EXPECT_LE((fixed.inputs()[std::size_t(k)] - dyn.inputs()[std::size_t(k)]).lpNorm<Eigen::Infinity>(), 1e-13);
}

// ======================================================================= cart-pole

TEST(Ilqr, CartPoleCanonicalIsFirstOrderStationary) {
  const auto p = cartpole_problem<double>(10.0);
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> solver(p);
  Recorder<double> rec;
  solver.set_callback(&Recorder<double>::record, &rec);
  const std::vector<Eigen::Matrix<double, 1, 1>> u0(kCartPoleN, Eigen::Matrix<double, 1, 1>::Zero());
  const auto& info = solver.solve(Eigen::Vector4d::Zero(), u0);
  ASSERT_EQ(info.status, Status::Success);
  const GradientCheck g = fd_gradient(p, Eigen::Vector4d::Zero(), solver.inputs());
  const GradientCheck g0 = fd_gradient(p, Eigen::Vector4d::Zero(), u0);
  // Converged: the free gradient is below 1e-5 of the gradient at the zero-control
  // start. The stop -dV1 <= 2.2e-12 (1 + J) allows |Q_u| ~ sqrt(2e-11 Q_uu) ~ 1e-6,
  // and the FD error is ~1e-8, so a solver that stopped early would fail this.
  EXPECT_LE(g.max_free, 1e-5 * g0.max_free);
  EXPECT_EQ(g.active, 0) << "with |u| <= 10 the bound is not active at the optimum";
  // Same cost from an independent rollout of the returned inputs.
  EXPECT_NEAR(rollout_cost(p, Eigen::Vector4d::Zero(), solver.inputs()), info.cost, 1e-12 * info.cost);
  expect_monotone(rec);
  double umax = 0;
  for (const auto& u : solver.inputs()) umax = std::max(umax, std::abs(u(0)));
  EXPECT_LE(umax, 10.0);
  std::printf("[ cart-pole |u|<=10 ] %d iterations, cost %.10f, max|dJ/du| (FD) %.2e (start %.2e), "
              "|u|max %.3f, theta_N %.4f\n",
              info.iterations, info.cost, g.max_free, g0.max_free, umax, solver.states().back()(1));
}

TEST(Ilqr, CartPoleActiveBoundIsRespectedAndStationary) {
  const auto p = cartpole_problem<double>(3.0);
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> solver(p);
  Recorder<double> rec;
  solver.set_callback(&Recorder<double>::record, &rec);
  const auto& info = solver.solve(Eigen::Vector4d::Zero(),
                                  std::vector<Eigen::Matrix<double, 1, 1>>(kCartPoleN, Eigen::Matrix<double, 1, 1>::Zero()));
  ASSERT_EQ(info.status, Status::Success);
  for (const auto& u : solver.inputs()) {
    EXPECT_LE(u(0), 3.0);  // exactly: the forward pass projects onto the box
    EXPECT_GE(u(0), -3.0);
  }
  const GradientCheck g = fd_gradient(p, Eigen::Vector4d::Zero(), solver.inputs());
  const GradientCheck g0 = fd_gradient(
      p, Eigen::Vector4d::Zero(), std::vector<Eigen::Matrix<double, 1, 1>>(kCartPoleN, Eigen::Matrix<double, 1, 1>::Zero()));
  EXPECT_GE(g.active, 20) << "the bound must be active over long stretches";
  EXPECT_LE(g.max_free, 1e-5 * g0.max_free);  // as in the canonical test
  EXPECT_LE(g.max_wrong_sign, 1e-7);   // multipliers have the right sign (FD error 1e-8)
  expect_monotone(rec);
  std::printf("[ cart-pole |u|<=3 ] %d iterations, cost %.10f, active %d, max free |dJ/du| %.2e, "
              "worst sign %.2e\n",
              info.iterations, info.cost, g.active, g.max_free, g.max_wrong_sign);
}

TEST(Ilqr, CartPoleFddpFromStraightLineReachesTheSameOptimum) {
  const auto p = cartpole_problem<double>(10.0);
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> ilqr(p);
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> fddp(p);
  const std::vector<Eigen::Matrix<double, 1, 1>> u0(kCartPoleN, Eigen::Matrix<double, 1, 1>::Zero());
  std::vector<Eigen::Vector4d> xs0(kCartPoleN + 1);
  const Eigen::Vector4d target(0, M_PI, 0, 0);
  for (Index k = 0; k <= kCartPoleN; ++k) xs0[std::size_t(k)] = (double(k) / double(kCartPoleN)) * target;
  const auto& a = ilqr.solve(Eigen::Vector4d::Zero(), u0);
  Recorder<double> rec;
  fddp.set_callback(&Recorder<double>::record, &rec);
  const auto& b = fddp.solve(Eigen::Vector4d::Zero(), xs0, u0);
  ASSERT_EQ(a.status, Status::Success);
  ASSERT_EQ(b.status, Status::Success);
  ASSERT_FALSE(rec.lines.empty());
  EXPECT_GT(rec.lines.front().gap_norm, 0.01) << "the guess must be infeasible";
  EXPECT_EQ(b.gap_norm, 0.0);
  EXPECT_NEAR(a.cost, b.cost, 1e-6);
  // The FDDP solution is dynamically feasible: an independent rollout gives its cost.
  EXPECT_NEAR(rollout_cost(p, Eigen::Vector4d::Zero(), fddp.inputs()), b.cost, 1e-9);
  std::printf("[ cart-pole FDDP ] %d iterations, cost %.10f (iLQR %.10f)\n", b.iterations, b.cost, a.cost);
}

TEST(Ilqr, CartPoleDemoSwingUpEndsUpright) {
  // Demo variant: terminal weight 1e3 so that the pole ends within 1e-2 of upright.
  const auto p = cartpole_problem<double>(10.0, 1e3);
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> solver(p);
  const auto& info = solver.solve(Eigen::Vector4d::Zero(),
                                  std::vector<Eigen::Matrix<double, 1, 1>>(kCartPoleN, Eigen::Matrix<double, 1, 1>::Zero()));
  ASSERT_EQ(info.status, Status::Success);
  EXPECT_LT(std::abs(solver.states().back()(1) - M_PI), 1e-2);
  std::printf("[ cart-pole demo Qf=1e3 ] %d iterations, cost %.6f, theta_N - pi = %.2e\n", info.iterations,
              info.cost, solver.states().back()(1) - M_PI);
}

TEST(Ilqr, FixedAndDynamicHorizonGiveIdenticalIterates) {
  const auto p = cartpole_problem<double>(3.0);
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> fixed(p);
  rtoc::IlqrSolver<CartPoleProblem<double>> dyn(p, {}, kCartPoleN);
  Recorder<double> ra, rb;
  fixed.set_callback(&Recorder<double>::record, &ra);
  dyn.set_callback(&Recorder<double>::record, &rb);
  const std::vector<Eigen::Matrix<double, 1, 1>> u0(kCartPoleN, Eigen::Matrix<double, 1, 1>::Zero());
  fixed.settings().max_iterations = 30;
  dyn.settings().max_iterations = 30;
  fixed.solve(Eigen::Vector4d::Zero(), u0);
  dyn.solve(Eigen::Vector4d::Zero(), u0);
  ASSERT_EQ(ra.lines.size(), rb.lines.size());
  // The horizon only changes the container's compile-time size: bitwise equality.
  for (std::size_t i = 0; i < ra.lines.size(); ++i) {
    EXPECT_EQ(ra.lines[i].cost, rb.lines[i].cost);
    EXPECT_EQ(ra.lines[i].alpha, rb.lines[i].alpha);
    EXPECT_EQ(ra.lines[i].gradient_norm, rb.lines[i].gradient_norm);
  }
  for (Index k = 0; k < kCartPoleN; ++k)
    EXPECT_EQ(fixed.iterate_inputs()[std::size_t(k)](0), dyn.iterate_inputs()[std::size_t(k)](0));
}

TEST(Ilqr, CartPoleFloatConverges) {
  // Float: the expected-reduction tolerance defaults to 1e4 eps = 1.2e-3 (1 + J), and
  // the cost must land near the double optimum.
  const auto pf = cartpole_problem<float>(10.0f);
  rtoc::IlqrSolver<CartPoleProblem<float>, kCartPoleN> solver(pf);
  const auto& info = solver.solve(Eigen::Vector4f::Zero(),
                                  std::vector<Eigen::Matrix<float, 1, 1>>(kCartPoleN, Eigen::Matrix<float, 1, 1>::Zero()));
  ASSERT_EQ(info.status, Status::Success);
  const auto pd = cartpole_problem<double>(10.0);
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> sd(pd);
  ASSERT_EQ(sd.solve(Eigen::Vector4d::Zero(),
                     std::vector<Eigen::Matrix<double, 1, 1>>(kCartPoleN, Eigen::Matrix<double, 1, 1>::Zero()))
                .status,
            Status::Success);
  // The float stop leaves J - J* <~ -dV1 / 2 <~ 1e-2 (1 + J) / 2 in the worst case.
  EXPECT_NEAR(double(info.cost), sd.info().cost, 0.05 * sd.info().cost);
}

// ======================================================================= quadrotor

TEST(Ilqr, QuadrotorPointToPointIsStationaryOnTheManifold) {
  const QuadProblem p = quad_problem();
  rtoc::IlqrSolver<QuadProblem, kQuadN> solver(p);
  Recorder<double> rec;
  solver.set_callback(&Recorder<double>::record, &rec);
  const Quad quad;
  const Quad::State x0 = quad.hover_state(Quad::V3(0, 0, 1));
  const auto& info = solver.solve(x0, std::vector<Eigen::Vector4d>(kQuadN, quad.hover_input()));
  ASSERT_EQ(info.status, Status::Success);
  for (const auto& u : solver.inputs()) {
    EXPECT_GE(u.minCoeff(), 0.0);
    EXPECT_LE(u.maxCoeff(), 10.0);
  }
  for (const auto& x : solver.states()) EXPECT_NEAR(x.segment<4>(3).norm(), 1.0, 1e-12);
  const GradientCheck g = fd_gradient(p, x0, solver.inputs());
  const GradientCheck g0 = fd_gradient(p, x0, std::vector<Eigen::Vector4d>(kQuadN, quad.hover_input()));
  // The tangent-space backward pass must drive the FD gradient of the *ambient*
  // cost to 1e-5 of its value at the hover start. FD error here: eps J / h with
  // J ~ 4.4e3 is ~1e-6, and the stop allows |Q_u| ~ sqrt(2.2e-12 J Q_uu) ~ 1e-4.
  EXPECT_LE(g.max_free, 1e-5 * g0.max_free);
  EXPECT_LE(g.max_wrong_sign, 1e-5);  // right-signed multipliers, within the FD error
  expect_monotone(rec);
  const Eigen::Vector3d pn = solver.states().back().head<3>();
  EXPECT_LT((pn - Eigen::Vector3d(2, 1, 1.5)).norm(), 0.1);
  std::printf("[ quadrotor ] %d iterations, cost %.8f, |p_N - p*| %.2e, active %d, max free |dJ/du| %.2e "
              "(start %.2e)\n",
              info.iterations, info.cost, (pn - Eigen::Vector3d(2, 1, 1.5)).norm(), g.active, g.max_free,
              g0.max_free);
}

// Replays the documented schedule (docs/ddp.md, "Regularisation schedule") over the
// logged iterations and checks that every backward pass used the lambda it predicts:
// f = 1.6, lambda_min = 1e-6, decrease after an accepted step with alpha > dec, increase
// after one with alpha <= inc or after a failed line search, keep otherwise. Returns the
// number of accepted steps that increased lambda.
int expect_schedule_replayed(const Recorder<double>& rec, double dec, double inc) {
  const double f = 1.6, lmin = 1e-6;
  double lambda = 1e-6, delta = 1;
  int increases = 0;
  for (const auto& l : rec.lines) {
    EXPECT_DOUBLE_EQ(l.lambda, lambda) << "iteration " << l.iteration;
    const bool up = !l.accepted || l.alpha <= inc, down = l.accepted && l.alpha > dec;
    if (down) {
      delta = std::min(delta / f, 1 / f);
      lambda *= delta;
      if (lambda < lmin) lambda = 0;
    } else if (up) {
      delta = std::max(delta * f, f);
      lambda = std::max(lambda * delta, lmin);
      increases += l.accepted ? 1 : 0;
    }
  }
  return increases;
}

TEST(Ilqr, ShortAcceptedStepsRaiseTheRegularisationAndFullStepsLowerIt) {
  // Far from the optimum the quadrotor's Gauss-Newton model is trusted too far: from
  // lambda = 1e-6 the first steps are accepted at alpha = 1/16 or 1/32 only. Each such
  // step now raises lambda as a failed line search would, until full steps are accepted
  // (then it decays again); the old schedule (decrease after every accepted step,
  // thresholds 0 and 0) kept lambda at ~0 and took 22 short steps before the first full one.
  const Quad quad;
  const Quad::State x0 = quad.hover_state(Quad::V3(0, 0, 1));
  const std::vector<Eigen::Vector4d> u0(kQuadN, quad.hover_input());
  rtoc::IlqrSettings<double> old_rule;
  old_rule.lambda_decrease_alpha = 0;
  old_rule.lambda_increase_alpha = 0;
  int steps[2] = {0, 0};
  for (int variant = 0; variant < 2; ++variant) {
    const rtoc::IlqrSettings<double> s = variant == 0 ? rtoc::IlqrSettings<double>{} : old_rule;
    rtoc::IlqrSolver<QuadProblem, kQuadN> solver(quad_problem(), s);
    Recorder<double> rec;
    solver.set_callback(&Recorder<double>::record, &rec);
    const auto& info = solver.solve(x0, u0);
    ASSERT_EQ(info.status, Status::Success);
    // Gauss-Newton Q_uu = R + B'V_xx B is definite here: no failed factorisation, so
    // every change of lambda is one of the logged line-search outcomes.
    ASSERT_EQ(info.backward_passes, info.iterations + info.line_search_failures + 1);
    const int raised = expect_schedule_replayed(rec, s.lambda_decrease_alpha, s.lambda_increase_alpha);
    if (variant == 0) {
      EXPECT_GE(raised, 3);  // the first short steps (1/16, 1/16, 1/16, 1/32)
    }
    steps[variant] = info.iterations;
    std::printf("[ quadrotor ] %s: %d accepted steps, %d of them raising lambda\n",
                variant == 0 ? "step-length thresholds 1/2, 1/4" : "decrease after every step", info.iterations,
                raised);
  }
  EXPECT_LT(steps[0], steps[1]);
}

// The quadrotor's cost, counting the stage evaluations and declaring itself nonnegative
// or not (the latter runs every trial rollout to the end).
template <bool Nonnegative>
struct CountingQuadCost : QuadCost {
  using QuadCost::QuadCost;
  explicit CountingQuadCost(const QuadCost& c) : QuadCost(c) {}
  mutable long stage_calls = 0;
  double stage(Index k, const Quad::State& x, const Eigen::Vector4d& u) const {
    ++stage_calls;
    return QuadCost::stage(k, x, u);
  }
  bool nonnegative() const noexcept { return Nonnegative; }
};

template <bool Nonnegative>
std::pair<Recorder<double>, long> counted_quad_solve() {
  using Cost = CountingQuadCost<Nonnegative>;
  using Problem = rtoc::DdpProblem<rtoc::Rk4<Quad>, Cost>;
  const QuadProblem q = quad_problem();
  const Problem p = rtoc::make_ddp_problem(q.integrator, Cost(q.cost), q.lower, q.upper);
  rtoc::IlqrSolver<Problem, kQuadN> solver(p);
  Recorder<double> rec;
  solver.set_callback(&Recorder<double>::record, &rec);
  const Quad quad;
  EXPECT_EQ(solver.solve(quad.hover_state(Quad::V3(0, 0, 1)), std::vector<Eigen::Vector4d>(kQuadN, quad.hover_input()))
                .status,
            Status::Success);
  return {rec, solver.problem().cost.stage_calls};
}

TEST(Ilqr, NonnegativeCostStopsRejectedTrialsEarlyWithTheSameIterates) {
  // Reference: the same cost declaring itself not nonnegative, whose trials all run to the
  // end. The iterates (every logged cost, alpha and reduction) must agree bit for bit, and
  // the early stop must have saved stage evaluations (the quadrotor's rejected trials pass
  // the acceptable cost ~20 stages into 40, measured).
  const auto [early, early_calls] = counted_quad_solve<true>();
  const auto [full, full_calls] = counted_quad_solve<false>();
  ASSERT_EQ(early.lines.size(), full.lines.size());
  for (std::size_t i = 0; i < early.lines.size(); ++i) {
    EXPECT_EQ(early.lines[i].cost, full.lines[i].cost) << i;
    EXPECT_EQ(early.lines[i].alpha, full.lines[i].alpha) << i;
    EXPECT_EQ(early.lines[i].actual_reduction, full.lines[i].actual_reduction) << i;
    EXPECT_EQ(early.lines[i].lambda, full.lines[i].lambda) << i;
  }
  EXPECT_LT(early_calls, full_calls);
  std::printf("[ quadrotor ] stage cost evaluations with the early stop %ld, without %ld\n", early_calls,
              full_calls);
}

TEST(Ilqr, RegularisationStepThresholdsAreValidated) {
  const QuadProblem p = quad_problem();
  const Quad quad;
  for (const auto& [dec, inc] : {std::pair{1.0, 0.25}, std::pair{0.5, 0.75}, std::pair{0.5, -0.1},
                                 std::pair{std::nan(""), 0.25}}) {
    rtoc::IlqrSettings<double> s;
    s.lambda_decrease_alpha = dec;
    s.lambda_increase_alpha = inc;
    EXPECT_EQ(s.validate(), Status::InvalidInput) << dec << " " << inc;
    rtoc::IlqrSolver<QuadProblem, kQuadN> solver(p, s);
    EXPECT_EQ(solver.solve(quad.hover_state(), std::vector<Eigen::Vector4d>(kQuadN, quad.hover_input())).status,
              Status::InvalidInput);
  }
}

// ==================================================== second-order (DDP) mode

rtoc::IlqrSettings<double> second_order_settings(
    rtoc::DynamicsHessian mode = rtoc::DynamicsHessian::FiniteDifference) {
  rtoc::IlqrSettings<double> s;
  s.dynamics_hessian = mode;
  return s;
}

class IlqrSecondOrder : public ::testing::TestWithParam<rtoc::DynamicsHessian> {};
INSTANTIATE_TEST_SUITE_P(Modes, IlqrSecondOrder,
                         ::testing::Values(rtoc::DynamicsHessian::FiniteDifference, rtoc::DynamicsHessian::Exact),
                         [](const auto& info) {
                           return std::string(info.param == rtoc::DynamicsHessian::Exact ? "Exact"
                                                                                         : "FiniteDifference");
                         });

TEST_P(IlqrSecondOrder, OnTheLqProblemItIsTheGaussNewtonStep) {
  // Linear dynamics: the Jacobians are the same at every point, so the stored differences
  // D_j are exactly 0 (and the double integrator's exact contraction is 0): the
  // second-order backward pass is the Gauss-Newton one, bit for bit; both equal the dense
  // KKT solve (1e-9 as in LqProblemOneIterationMatchesDenseKkt).
  const DIProblem p = lq_problem();
  std::vector<Eigen::Vector4d> xs_ref;
  std::vector<Eigen::Vector2d> us_ref;
  lq_kkt(p, xs_ref, us_ref);
  rtoc::IlqrSettings<double> gn;
  gn.lambda_init = 0;
  rtoc::IlqrSettings<double> so = second_order_settings(GetParam());
  so.lambda_init = 0;
  rtoc::IlqrSolver<DIProblem, kLqN> a(p, gn), b(p, so);
  const std::vector<Eigen::Vector2d> u0(kLqN, Eigen::Vector2d::Zero());
  ASSERT_EQ(a.solve(kLqX0, u0).status, Status::Success);
  const auto& info = b.solve(kLqX0, u0);
  ASSERT_EQ(info.status, Status::Success);
  EXPECT_EQ(info.iterations, 1);
  double err = 0;
  for (Index k = 0; k < kLqN; ++k) {
    EXPECT_EQ(b.inputs()[std::size_t(k)], a.inputs()[std::size_t(k)]);
    err = std::max(err, (b.inputs()[std::size_t(k)] - us_ref[std::size_t(k)]).lpNorm<Eigen::Infinity>());
  }
  EXPECT_LE(err, 1e-9);
}

template <typename Problem, int N, typename X, typename U>
void expect_second_order_reaches_the_gauss_newton_optimum(const Problem& p, const X& x0, const U& u0,
                                                           int min_ratio, const char* name,
                                                           rtoc::DynamicsHessian mode) {
  rtoc::IlqrSolver<Problem, N> gn(p), so(p, second_order_settings(mode));
  Recorder<double> rec;
  so.set_callback(&Recorder<double>::record, &rec);
  const auto& a = gn.solve(x0, u0);
  const auto& b = so.solve(x0, u0);
  ASSERT_EQ(a.status, Status::Success);
  ASSERT_EQ(b.status, Status::Success);
  // Both stop at -dV1 <= 2.2e-12 (1 + J), so each cost is within ~1e-11 (1 + J) of the
  // local minimum's: 1e-10 relative leaves a factor 10.
  EXPECT_NEAR(b.cost, a.cost, 1e-10 * (1 + a.cost)) << name;
  // Stationary by an independent measure (as CartPoleCanonicalIsFirstOrderStationary).
  const GradientCheck g = fd_gradient(p, x0, so.inputs());
  const GradientCheck g0 = fd_gradient(p, x0, u0);
  EXPECT_LE(g.max_free, 1e-5 * g0.max_free) << name;
  EXPECT_LE(g.max_wrong_sign, 1e-5) << name;
  for (const auto& u : so.inputs()) {
    EXPECT_TRUE((u.array() >= p.lower.array()).all() && (u.array() <= p.upper.array()).all()) << name;
  }
  double du = 0;
  for (std::size_t k = 0; k < so.inputs().size(); ++k)
    du = std::max(du, (so.inputs()[k] - gn.inputs()[k]).template lpNorm<Eigen::Infinity>());
  expect_monotone(rec);
  // The Newton step of the full model converges quadratically where Gauss-Newton is linear
  // (canonical cart-pole, measured: 29 against 413 accepted steps).
  EXPECT_LE(min_ratio * b.iterations, a.iterations) << name;
  std::printf("[ %s ] second order: %d iterations (Gauss-Newton %d), cost %.10f (GN %.10f), "
              "max |u - u_GN| %.2e, max free |dJ/du| %.2e\n",
              name, b.iterations, a.iterations, b.cost, a.cost, du, g.max_free);
}

TEST_P(IlqrSecondOrder, ReachesTheGaussNewtonOptimumOfTheCartPoleInAFractionOfTheSteps) {
  const std::vector<Eigen::Matrix<double, 1, 1>> u0(kCartPoleN, Eigen::Matrix<double, 1, 1>::Zero());
  expect_second_order_reaches_the_gauss_newton_optimum<CartPoleProblem<double>, kCartPoleN>(
      cartpole_problem<double>(10.0), Eigen::Vector4d::Zero(), u0, 8, "cart-pole |u|<=10", GetParam());
  expect_second_order_reaches_the_gauss_newton_optimum<CartPoleProblem<double>, kCartPoleN>(
      cartpole_problem<double>(3.0), Eigen::Vector4d::Zero(), u0, 4, "cart-pole |u|<=3", GetParam());
}

TEST(Ilqr, ExactAndFiniteDifferenceSecondOrderModesTakeTheSameSteps) {
  // The two modes differ only by the ~sqrt(eps) error of the differences in the Newton
  // matrix, so on the canonical cart-pole they reach the same optimum in nearly the same
  // steps: where a factorisation fails, the regularisation jump (3 times the shift of the
  // failing stage's Q_uu) follows that error, and the exact pass may save an iteration at
  // the end (quadratic rate without the differences' error floor); at most 2 apart
  // (measured 25 and 27).
  const auto p = cartpole_problem<double>(10.0);
  const std::vector<Eigen::Matrix<double, 1, 1>> u0(kCartPoleN, Eigen::Matrix<double, 1, 1>::Zero());
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> fd(p, second_order_settings()),
      ex(p, second_order_settings(rtoc::DynamicsHessian::Exact));
  const auto& a = fd.solve(Eigen::Vector4d::Zero(), u0);
  const auto& b = ex.solve(Eigen::Vector4d::Zero(), u0);
  ASSERT_EQ(a.status, Status::Success);
  ASSERT_EQ(b.status, Status::Success);
  EXPECT_NEAR(b.cost, a.cost, 1e-10 * (1 + a.cost));
  EXPECT_LE(std::abs(a.iterations - b.iterations), 2);
  double du = 0;
  for (std::size_t k = 0; k < ex.inputs().size(); ++k)
    du = std::max(du, (ex.inputs()[k] - fd.inputs()[k]).lpNorm<Eigen::Infinity>());
  // Both at -dV1 <= 2.2e-12 (1 + J): |u - u*| ~ sqrt(2 tol (1 + J) / lambda_min(Hessian))
  // with the reduced Hessian's smallest eigenvalue ~1e-2 here: ~1e-5.
  EXPECT_LE(du, 1e-4);
  std::printf("[ cart-pole ] exact second order: %d iterations, %d backward passes (differences %d, %d), "
              "max |u_exact - u_fd| %.2e\n",
              b.iterations, b.backward_passes, a.iterations, a.backward_passes, du);
}

TEST(Ilqr, SecondOrderModeReachesTheGaussNewtonOptimumOfTheQuadrotor) {
  // On the manifold the differences also carry the change of the tangent frames (the
  // retraction's second-order term, which Gauss-Newton drops too); the optimum is the same.
  const Quad quad;
  expect_second_order_reaches_the_gauss_newton_optimum<QuadProblem, kQuadN>(
      quad_problem(), quad.hover_state(Quad::V3(0, 0, 1)), std::vector<Eigen::Vector4d>(kQuadN, quad.hover_input()),
      2, "quadrotor", rtoc::DynamicsHessian::FiniteDifference);
}

// ============================================================= allocation, statuses

TEST(Ilqr, FullStepTrialLinearisationGivesTheBitsOfAFreshOne) {
  // The exact mode linearises at an accepted full-step trial during its rollout. Reference:
  // a second solver started from the converged inputs linearises there from scratch
  // (plain rollout, then linearize()); with lambda = 0 in both (the first ends at 0 after
  // its full steps) its single backward pass must reproduce the gains of the first
  // solver's last pass bit for bit, and it must stop at once.
  const auto p = cartpole_problem<double>(10.0);
  const auto s = second_order_settings(rtoc::DynamicsHessian::Exact);
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> first(p, s);
  Recorder<double> rec;
  first.set_callback(&Recorder<double>::record, &rec);
  const std::vector<Eigen::Matrix<double, 1, 1>> u0(kCartPoleN, Eigen::Matrix<double, 1, 1>::Zero());
  const auto& info = first.solve(Eigen::Vector4d::Zero(), u0);
  ASSERT_EQ(info.status, Status::Success);
  ASSERT_EQ(info.lambda, 0.0);
  // the last two accepted steps are full: the last linearisation came from a trial
  ASSERT_GE(rec.lines.size(), 2u);
  ASSERT_EQ(rec.lines[rec.lines.size() - 1].alpha, 1.0);
  ASSERT_EQ(rec.lines[rec.lines.size() - 2].alpha, 1.0);
  auto s0 = s;
  s0.lambda_init = 0;
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> fresh(p, s0);
  const auto& info2 = fresh.solve(Eigen::Vector4d::Zero(), first.inputs());
  ASSERT_EQ(info2.status, Status::Success);
  EXPECT_EQ(info2.iterations, 0);
  EXPECT_EQ(info2.backward_passes, 1);
  EXPECT_EQ(info2.cost, info.cost);
  EXPECT_EQ(info2.expected_reduction, info.expected_reduction);
  for (int k = 0; k < kCartPoleN; ++k) {
    EXPECT_EQ(fresh.states()[k], first.states()[k]) << k;
    EXPECT_EQ(fresh.feedback_gains()[k], first.feedback_gains()[k]) << k;
    EXPECT_EQ(fresh.feedforward()[k], first.feedforward()[k]) << k;
  }
}

TEST(Ilqr, SolveAllocatesNothingForFixedModelSizes) {
  const auto p = cartpole_problem<double>(3.0);
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> fixed(p);
  rtoc::IlqrSolver<CartPoleProblem<double>> dyn(p, {}, kCartPoleN);
  const QuadProblem pq = quad_problem();
  rtoc::IlqrSolver<QuadProblem, kQuadN> quad_solver(pq);
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> second_order(p, second_order_settings());
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> exact(p, second_order_settings(rtoc::DynamicsHessian::Exact));
  const Quad quad;
  const std::vector<Eigen::Matrix<double, 1, 1>> u0(kCartPoleN, Eigen::Matrix<double, 1, 1>::Zero());
  const std::vector<Eigen::Vector4d> uq(kQuadN, quad.hover_input());
  std::vector<Eigen::Vector4d> xs0(kCartPoleN + 1, Eigen::Vector4d::Zero());
  int calls = 0;
  fixed.set_callback([](const rtoc::IlqrIterationLog<double>&, void* c) { ++*static_cast<int*>(c); }, &calls);
  rtoc::testing::AllocationScope scope;
  const Status a = fixed.solve(Eigen::Vector4d::Zero(), u0).status;
  const Status b = dyn.solve(Eigen::Vector4d::Zero(), u0).status;
  const Status c = fixed.solve(Eigen::Vector4d::Zero(), xs0, u0).status;  // FDDP path
  const Status d = quad_solver.solve(quad.hover_state(Quad::V3(0, 0, 1)), uq).status;
  const Status e = fixed.solve(Eigen::Vector4d::Zero()).status;  // warm start
  const Status f = second_order.solve(Eigen::Vector4d::Zero(), u0).status;
  const Status g = exact.solve(Eigen::Vector4d::Zero(), u0).status;
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(f, Status::Success);
  EXPECT_EQ(g, Status::Success);
  EXPECT_EQ(a, Status::Success);
  EXPECT_EQ(b, Status::Success);
  EXPECT_EQ(c, Status::Success);
  EXPECT_EQ(d, Status::Success);
  EXPECT_EQ(e, Status::Success);
  EXPECT_GT(calls, 0);
}

// Fixture for the rejected preconditions: a solved LQ problem whose solution must
// survive every bad call unchanged.
class IlqrBadInput : public ::testing::Test {
 protected:
  IlqrBadInput() : solver_(lq_problem()), u0_(kLqN, Eigen::Vector2d::Zero()) {}
  void SetUp() override {
    ASSERT_EQ(solver_.solve(kLqX0, u0_).status, Status::Success);
    us_ = solver_.inputs();
    xs_ = solver_.states();
  }
  void expect_untouched() {
    EXPECT_EQ(solver_.info().status, Status::InvalidInput);
    for (Index k = 0; k < kLqN; ++k) EXPECT_EQ(solver_.inputs()[std::size_t(k)], us_[std::size_t(k)]);
    for (Index k = 0; k <= kLqN; ++k) EXPECT_EQ(solver_.states()[std::size_t(k)], xs_[std::size_t(k)]);
  }
  rtoc::IlqrSolver<DIProblem, kLqN> solver_;
  std::vector<Eigen::Vector2d> u0_, us_;
  std::vector<Eigen::Vector4d> xs_;
};

TEST_F(IlqrBadInput, NanInitialState) {
  solver_.solve(Eigen::Vector4d(0, kNan, 0, 0), u0_);
  expect_untouched();
}

TEST_F(IlqrBadInput, NanInStateReference) {
  solver_.problem().cost.set_state_reference(7, Eigen::Vector4d(kNan, 0, 0, 0));
  solver_.solve(kLqX0, u0_);
  expect_untouched();
}

TEST_F(IlqrBadInput, NanInInputReference) {
  solver_.problem().cost.set_input_reference(0, Eigen::Vector2d(0, kNan));
  solver_.solve(kLqX0, u0_);
  expect_untouched();
}

TEST_F(IlqrBadInput, LowerBoundAboveUpperBound) {
  solver_.problem().lower = Eigen::Vector2d(-1, 2);
  solver_.problem().upper = Eigen::Vector2d(1, 1);
  solver_.solve(kLqX0, u0_);
  expect_untouched();
}

TEST_F(IlqrBadInput, NegativeDefiniteStateWeight) {
  solver_.problem().cost.q() = -Eigen::Matrix4d::Identity();
  solver_.solve(kLqX0, u0_);
  expect_untouched();
}

TEST_F(IlqrBadInput, IndefiniteInputWeight) {
  solver_.problem().cost.r() << 1, 2, 2, 1;  // eigenvalues 3 and -1
  solver_.solve(kLqX0, u0_);
  expect_untouched();
}

TEST_F(IlqrBadInput, AsymmetricTerminalWeight) {
  solver_.problem().cost.qf()(0, 1) += 1.0;
  solver_.solve(kLqX0, u0_);
  expect_untouched();
}

TEST_F(IlqrBadInput, NanInControlGuess) {
  u0_[5](1) = kNan;
  solver_.solve(kLqX0, u0_);
  expect_untouched();
}

TEST_F(IlqrBadInput, NanInStateGuess) {
  std::vector<Eigen::Vector4d> xs(kLqN + 1, Eigen::Vector4d::Zero());
  xs[3](2) = kNan;
  solver_.solve(kLqX0, xs, u0_);
  expect_untouched();
}

TEST_F(IlqrBadInput, SecondOrderModeSelectedAfterConstructionIsInvalidInput) {
  // Its storage is allocated by the constructor only when the constructor's settings ask
  // for it (solve() never allocates).
  solver_.settings().dynamics_hessian = rtoc::DynamicsHessian::FiniteDifference;
  solver_.solve(kLqX0, u0_);
  expect_untouched();
}

TEST_F(IlqrBadInput, ExactSecondOrderModeSelectedAfterConstructionIsInvalidInput) {
  solver_.settings().dynamics_hessian = rtoc::DynamicsHessian::Exact;
  solver_.solve(kLqX0, u0_);
  expect_untouched();
}

// x' = -k u_0^2 (nu inputs, only u_0 acts): at u = 0, B = 0 and Q_u = 0, and the exact
// curvature of the Euler step makes Q_uu = R_00 - 2 k dt V_x indefinite at every stage.
template <int NU>
struct ConcaveInput {
  using Scalar = double;
  static constexpr int nx = 1;
  static constexpr int nu = NU;
  using State = rtoc::Vec<double, 1>;
  using Input = rtoc::Vec<double, NU>;
  using StateJacobian = rtoc::Mat<double, 1, 1>;
  using InputJacobian = rtoc::Mat<double, 1, NU>;
  double k = 1;
  rtoc::Index state_dim() const noexcept { return 1; }
  rtoc::Index input_dim() const noexcept { return NU; }
  void f(const State&, const Input& u, State& xdot) const { xdot(0) = -k * u(0) * u(0); }
  void jacobians(const State&, const Input& u, StateJacobian& fx, InputJacobian& fu) const {
    fx.setZero();
    fu.setZero();
    fu(0, 0) = -2 * k * u(0);
  }
  void hessian_contraction(const State&, const Input&, const State& a,
                           rtoc::SqMat<double, rtoc::size_add(1, NU)>& h) const {
    h.setZero();
    h(1, 1) = -2 * k * a(0);
  }
};

template <int NU>
void check_regularisation_jump() {
  // Euler, dt = 0.1, running cost 0.5 |u|^2 (l_uu = I), terminal 25 (x - (-1))^2, x0 = 0,
  // u = 0: V_x = 2 * 25 * 1 = 50 at every stage (A = 1, K = 0), so the exact Q_uu =
  // diag(1 - 0.1 * 50 * 2, 1, ...) = diag(-9, 1, ...), in exact binary arithmetic. The
  // first backward pass fails at stage N-1 with lambda_min(Q_uu) = -9; the documented
  // jump sets lambda = 3 * 9 = 27 (the schedule alone would reach 1.6e-6), with which
  // every stage is definite: two backward passes, and with Q_u = 0 the expected reduction
  // is 0, so the solve ends there (u = 0 is a saddle of this cost; first-order stationary).
  // Without the jump the schedule needs eight failed passes to get above 9 (22.2).
  using Model = ConcaveInput<NU>;
  using Cost = rtoc::QuadraticTrackingCost<double, 1, NU>;
  using Problem = rtoc::DdpProblem<rtoc::Euler<Model>, Cost>;
  using In = rtoc::Vec<double, NU>;
  static_assert(rtoc::Euler<Model>::has_exact_hessian, "");
  const Cost cost(rtoc::Mat<double, 1, 1>::Zero(), 0.5 * rtoc::SqMat<double, NU>::Identity(),
                  rtoc::Mat<double, 1, 1>::Constant(25), rtoc::Vec<double, 1>::Constant(-1), In::Zero());
  const Problem p = rtoc::make_ddp_problem(rtoc::Euler<Model>(Model{}, 0.1), cost);
  rtoc::IlqrSolver<Problem, 5> solver(p, second_order_settings(rtoc::DynamicsHessian::Exact), 5);
  const std::vector<In> u0(5, In::Zero());
  // The failed pass and the jump (for NU = 2 a fixed-size eigenvalue solver) allocate nothing.
  rtoc::testing::AllocationScope scope;
  const auto& info = solver.solve(rtoc::Vec<double, 1>::Zero(), u0);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(info.status, Status::Success);
  EXPECT_EQ(info.backward_passes, 2);
  EXPECT_EQ(info.iterations, 0);
  EXPECT_EQ(info.lambda, 27.0);
}

TEST(Ilqr, IndefiniteQuuRaisesTheRegularisationToThreeTimesItsShiftAtOnce) {
  check_regularisation_jump<1>();  // lambda_min is Q_uu itself
  check_regularisation_jump<2>();  // lambda_min from the eigenvalues of the 2 x 2 Q_uu
}

TEST(Ilqr, ExactSecondOrderModeWithoutTheExactPassIsInvalidInput) {
  // The quadrotor has no hessian_contraction and a manifold state: the constructor accepts
  // the settings, every solve reports InvalidInput.
  static_assert(!rtoc::Rk4<Quad>::has_exact_hessian, "");
  const Quad quad;
  rtoc::IlqrSolver<QuadProblem, kQuadN> solver(quad_problem(), second_order_settings(rtoc::DynamicsHessian::Exact));
  EXPECT_EQ(solver.solve(quad.hover_state(Quad::V3(0, 0, 1)), std::vector<Eigen::Vector4d>(kQuadN, quad.hover_input()))
                .status,
            Status::InvalidInput);
}

TEST_F(IlqrBadInput, InvalidSettings) {
  solver_.settings().armijo = 1.5;
  solver_.solve(kLqX0, u0_);
  expect_untouched();
}

TEST(Ilqr, OverflowingRolloutIsNumericalFailureAndKeepsTheSolution) {
  rtoc::IlqrSolver<DIProblem, kLqN> solver(lq_problem());
  const std::vector<Eigen::Vector2d> u0(kLqN, Eigen::Vector2d::Zero());
  ASSERT_EQ(solver.solve(kLqX0, u0).status, Status::Success);
  const auto us = solver.inputs();
  // Finite x0 whose squared error overflows to +inf in the cost.
  EXPECT_EQ(solver.solve(Eigen::Vector4d(1e200, 0, 0, 0), u0).status, Status::NumericalFailure);
  for (Index k = 0; k < kLqN; ++k) EXPECT_EQ(solver.inputs()[std::size_t(k)], us[std::size_t(k)]);
}

TEST(Ilqr, IterationCapIsMaxIterationsAndKeepsTheSolution) {
  const auto p = cartpole_problem<double>(10.0);
  rtoc::IlqrSolver<CartPoleProblem<double>, kCartPoleN> solver(p);
  const std::vector<Eigen::Matrix<double, 1, 1>> u0(kCartPoleN, Eigen::Matrix<double, 1, 1>::Zero());
  solver.settings().max_iterations = 3;
  EXPECT_EQ(solver.solve(Eigen::Vector4d::Zero(), u0).status, Status::MaxIterations);
  EXPECT_EQ(solver.info().iterations, 3);
  // Nothing valid yet: the solution is still the zero initial storage.
  for (const auto& u : solver.inputs()) EXPECT_EQ(u(0), 0.0);
  // The last iterate is available and better than the start.
  EXPECT_LT(solver.info().cost, rollout_cost(p, Eigen::Vector4d::Zero(), u0));
}

TEST(Ilqr, VerboseCallbackPrintsATable) {
  rtoc::IlqrSolver<DIProblem, kLqN> solver(lq_problem());
  solver.set_callback(&decltype(solver)::print_iteration);
  ::testing::internal::CaptureStdout();
  solver.solve(kLqX0, std::vector<Eigen::Vector2d>(kLqN, Eigen::Vector2d::Zero()));
  const std::string out = ::testing::internal::GetCapturedStdout();
  EXPECT_NE(out.find("lambda"), std::string::npos);
  EXPECT_NE(out.find("alpha"), std::string::npos);
}

}  // namespace
