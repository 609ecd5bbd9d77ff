// Safety: class-K functions, barriers, control-affine adapter, CBF / HOCBF rows
// (against finite differences along the vector field), CbfQpFilter (closed-form
// projections, slack, infeasible fallback, bad input, zero allocation, float vs
// double) and closed-loop safety in simulation (cart-pole track limits, 2-D double
// integrator past three obstacles with HOCBFs, adaptive cruise control).
//
// Simulation size: RTOC_SAFETY_STATES random initial states per scenario (default
// 100, so the suite stays short under sanitizers); the examples in
// examples/safety run 10,000 by default.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <limits>
#include <random>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/models/double_integrator.hpp"
#include "rtoc/models/quadrotor.hpp"
#include "rtoc/safety/adaptive_cruise.hpp"
#include "rtoc/safety/barrier.hpp"
#include "rtoc/safety/cbf.hpp"
#include "rtoc/safety/cbf_qp_filter.hpp"
#include "rtoc/safety/class_k.hpp"
#include "rtoc/safety/control_affine.hpp"

namespace {

using rtoc::Status;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using CartPole = rtoc::models::CartPole<double>;
using DI2 = rtoc::models::DoubleIntegrator<double, 2>;
using Acc = rtoc::safety_models::AdaptiveCruise<double>;

int states_per_scenario() {
  if (const char* s = std::getenv("RTOC_SAFETY_STATES")) {
    const int n = std::atoi(s);
    if (n > 0) return n;
  }
  return 100;
}

// ---------------------------------------------------------------- class K
// Central differences with step 1e-6 on smooth functions of O(1) values: truncation
// ~1e-12 * |f'''|, cancellation ~1e-16/1e-6 = 1e-10, hence 1e-8.
TEST(ClassK, ValuesAndDerivatives) {
  const auto lin = rtoc::ClassK<double>::linear(2.5);
  const auto cub = rtoc::ClassK<double>::cubic(0.7);
  for (double h : {-1.3, -0.2, 0.0, 0.4, 2.0}) {
    EXPECT_DOUBLE_EQ(lin(h), 2.5 * h);
    EXPECT_DOUBLE_EQ(cub(h), 0.7 * h * h * h);
    const double e = 1e-6;
    EXPECT_NEAR(lin.derivative(h), (lin(h + e) - lin(h - e)) / (2 * e), 1e-8);
    EXPECT_NEAR(cub.derivative(h), (cub(h + e) - cub(h - e)) / (2 * e), 1e-8);
  }
  EXPECT_EQ(lin.validate(), Status::Success);
  EXPECT_EQ(rtoc::ClassK<double>::linear(0).validate(), Status::InvalidInput);
  EXPECT_EQ(rtoc::ClassK<double>::cubic(-1).validate(), Status::InvalidInput);
  EXPECT_EQ(rtoc::ClassK<double>::linear(kNaN).validate(), Status::InvalidInput);
}

// ---------------------------------------------------------------- barriers
template <int NX>
void check_barrier_derivatives(const rtoc::Barrier<double, NX>& b, const Eigen::Matrix<double, NX, 1>& x) {
  using V = Eigen::Matrix<double, NX, 1>;
  using M = Eigen::Matrix<double, NX, NX>;
  V grad, gp, gm;
  M hess, hp, hm;
  b.evaluate(x, grad, hess);
  const double e = 1e-6;
  for (int i = 0; i < NX; ++i) {
    V xp = x, xm = x;
    xp(i) += e;
    xm(i) -= e;
    const double fp = b.evaluate(xp, gp, hp), fm = b.evaluate(xm, gm, hm);
    // Central differences (see ClassK for the tolerance).
    EXPECT_NEAR(grad(i), (fp - fm) / (2 * e), 1e-7) << "grad " << i;
    EXPECT_LT(((gp - gm) / (2 * e) - hess.col(i)).cwiseAbs().maxCoeff(), 1e-7) << "hess col " << i;
  }
  EXPECT_LT((hess - hess.transpose()).norm(), 1e-15);
}

TEST(Barrier, BuiltInShapesMatchFiniteDifferences) {
  using B = rtoc::Barrier<double, 4>;
  const Eigen::Vector4d x(0.3, -1.2, 0.7, 0.1);
  const B hs = B::half_space(Eigen::Vector4d(1, -2, 0.5, 3), 0.4);
  EXPECT_NEAR(hs.value_at(x), 0.3 + 2.4 + 0.35 + 0.3 - 0.4, 1e-15);
  check_barrier_derivatives(hs, x);
  const B up = B::upper_limit(0, 1.0), lo = B::lower_limit(2, -0.5);
  EXPECT_DOUBLE_EQ(up.value_at(x), 0.7);
  EXPECT_DOUBLE_EQ(lo.value_at(x), 1.2);
  check_barrier_derivatives(up, x);
  const Eigen::Vector4d c(1, 1, 0, 0), w(1, 1, 0, 0);
  const B ob = B::ball_obstacle(c, w, 0.5), in = B::ball_keep_in(c, w, 3.0);
  const double d2 = 0.7 * 0.7 + 2.2 * 2.2;
  EXPECT_NEAR(ob.value_at(x), d2 - 0.25, 1e-14);
  EXPECT_NEAR(in.value_at(x), 9.0 - d2, 1e-14);
  check_barrier_derivatives(ob, x);
  check_barrier_derivatives(in, x);
  Acc acc;
  const auto ab = acc.make_barrier();
  check_barrier_derivatives(ab, Eigen::Vector2d(20.0, 80.0));
}

TEST(Barrier, Validity) {
  using B = rtoc::Barrier<double, 2>;
  EXPECT_TRUE(B::half_space(Eigen::Vector2d(1, 0), 0).valid());
  EXPECT_FALSE(B::half_space(Eigen::Vector2d(kNaN, 0), 0).valid());
  EXPECT_FALSE(B::user(nullptr, nullptr).valid());
}

// ---------------------------------------------------------------- control affine
// f(x) + g(x) u must reproduce the model's f(x, u) for models affine in u: same
// arithmetic up to reassociation, so 1e-12 relative to |xdot|.
template <class Model>
void check_affine(const Model& m, std::mt19937& rng, int trials) {
  rtoc::ControlAffine<Model> sys(m);
  std::uniform_real_distribution<double> U(-1, 1);
  for (int k = 0; k < trials; ++k) {
    typename Model::State x = Model::State::NullaryExpr(m.state_dim(), [&] { return U(rng); });
    if constexpr (Model::nx == 13) x.template segment<4>(3).normalize();
    const typename Model::Input u = Model::Input::NullaryExpr(m.input_dim(), [&] { return 3 * U(rng); });
    typename Model::State f0(m.state_dim()), xdot(m.state_dim());
    typename Model::StateJacobian fx(m.state_dim(), m.state_dim());
    typename Model::InputJacobian g(m.state_dim(), m.input_dim());
    sys.evaluate(x, f0, fx, g);
    m.f(x, u, xdot);
    EXPECT_LT((f0 + g * u - xdot).norm(), 1e-12 * (1 + xdot.norm()));
  }
}

TEST(ControlAffine, ReproducesModelDynamics) {
  std::mt19937 rng(1);
  check_affine(CartPole{}, rng, 50);
  check_affine(DI2{}, rng, 10);
  check_affine(rtoc::models::Quadrotor<double>{}, rng, 50);
  check_affine(Acc{}, rng, 10);
}

// ---------------------------------------------------------------- CBF rows
// The row a'u >= b encodes  d/dt h + alpha(h) >= 0  (degree 1) and
// d/dt psi_1 + alpha_2(psi_1) >= 0 (degree 2). Independent reference: central
// differences of h (resp. psi_1 computed from h alone) along xdot = f(x, u).
template <class Model>
double psi1_numeric(const rtoc::Cbf<double, Model::nx>& cbf, const Model& m, const typename Model::State& x) {
  // psi_1 = dh/dt along the drift + alpha_1(h), dh/dt by central differences.
  typename Model::State f0, g;
  typename Model::Input u0 = Model::Input::Zero();
  m.f(x, u0, f0);
  const double e = 1e-6;
  const double hp = cbf.barrier.value_at(typename Model::State(x + e * f0));
  const double hm = cbf.barrier.value_at(typename Model::State(x - e * f0));
  return (hp - hm) / (2 * e) + cbf.alpha1(cbf.barrier.value_at(x));
}

template <class Model>
void check_rows(const Model& m, const rtoc::Cbf<double, Model::nx>& cbf, const typename Model::State& x,
                const typename Model::Input& u) {
  rtoc::ControlAffine<Model> sys(m);
  typename Model::State f0, xdot;
  typename Model::StateJacobian fx;
  typename Model::InputJacobian g;
  sys.evaluate(x, f0, fx, g);
  m.f(x, u, xdot);
  rtoc::CbfRow<double, Model::nu> row;
  rtoc::CbfWorkspace<double, Model::nx> ws;
  ASSERT_EQ(rtoc::build_cbf_row(cbf, x, f0, fx, g, row, ws), Status::Success);
  EXPECT_NEAR(row.h, cbf.barrier.value_at(x), 1e-15);
  const double e = 1e-5;
  if (cbf.relative_degree == 1) {
    const double hdot = (cbf.barrier.value_at(typename Model::State(x + e * xdot)) -
                         cbf.barrier.value_at(typename Model::State(x - e * xdot))) / (2 * e);
    // a'u - b = hdot + alpha(h); 1e-6: nested central differences, step 1e-5.
    EXPECT_NEAR(row.a.dot(u) - row.b, hdot + cbf.alpha1(row.h), 1e-6 * (1 + std::abs(hdot)));
  } else {
    const double p1 = psi1_numeric(cbf, m, x);
    EXPECT_NEAR(row.psi1, p1, 1e-6 * (1 + std::abs(p1)));
    const double p1dot = (psi1_numeric(cbf, m, typename Model::State(x + e * xdot)) -
                          psi1_numeric(cbf, m, typename Model::State(x - e * xdot))) / (2 * e);
    // Nested differences (inner 1e-6, outer 1e-5): error ~ 1e-16/(1e-6*1e-5) = 1e-5.
    EXPECT_NEAR(row.a.dot(u) - row.b, p1dot + cbf.alpha2(row.psi1), 1e-4 * (1 + std::abs(p1dot)));
  }
}

TEST(CbfRow, FirstOrderAndHighOrderMatchFiniteDifferences) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> U(-1, 1);
  using CB4 = rtoc::Cbf<double, 4>;
  const CartPole cp;
  for (int k = 0; k < 20; ++k) {
    const CartPole::State x(0.5 * U(rng), 3 * U(rng), U(rng), 2 * U(rng));
    const CartPole::Input u(5 * U(rng));
    // Track limit (degree 2) with linear and cubic gains; a degree-1 barrier on a
    // combination of velocity and position.
    CB4 lim{rtoc::Barrier<double, 4>::upper_limit(0, 1.0), 2, rtoc::ClassK<double>::linear(2),
            rtoc::ClassK<double>::cubic(3)};
    check_rows(cp, lim, x, u);
    lim.alpha1 = rtoc::ClassK<double>::cubic(1.5);
    lim.alpha2 = rtoc::ClassK<double>::linear(4);
    check_rows(cp, lim, x, u);
    CB4 vel{rtoc::Barrier<double, 4>::half_space(CartPole::State(-1, 0, -0.5, 0.1), -0.8), 1,
            rtoc::ClassK<double>::linear(1.5)};
    check_rows(cp, vel, x, u);
  }
  using CB2 = rtoc::Cbf<double, 4>;
  const DI2 di;
  const Eigen::Vector4d c(1, 0.5, 0, 0), w(1, 1, 0, 0);
  for (int k = 0; k < 10; ++k) {
    const DI2::State x(U(rng) + 2.5, U(rng), U(rng), U(rng));
    const DI2::Input u(3 * U(rng), 3 * U(rng));
    CB2 ob{rtoc::Barrier<double, 4>::ball_obstacle(c, w, 0.6), 2, rtoc::ClassK<double>::linear(3),
           rtoc::ClassK<double>::linear(2)};
    check_rows(di, ob, x, u);
  }
  const Acc acc;
  for (int k = 0; k < 10; ++k) {
    const Acc::State x(20 + 5 * U(rng), 60 + 20 * U(rng));
    const Acc::Input u(3000 * U(rng));
    rtoc::Cbf<double, 2> hc{acc.make_barrier(), 1, rtoc::ClassK<double>::linear(1)};
    check_rows(acc, hc, x, u);
  }
}

TEST(Cbf, Validate) {
  rtoc::Cbf<double, 2> c{rtoc::Barrier<double, 2>::upper_limit(0, 1)};
  EXPECT_EQ(c.validate(), Status::Success);
  c.relative_degree = 3;
  EXPECT_EQ(c.validate(), Status::InvalidInput);
  c.relative_degree = 2;
  c.alpha2.gain = 0;
  EXPECT_EQ(c.validate(), Status::InvalidInput);
  c.alpha2.gain = 1;
  c.margin = -0.1;
  EXPECT_EQ(c.validate(), Status::InvalidInput);
  c.margin = kNaN;
  EXPECT_EQ(c.validate(), Status::InvalidInput);
}

// ---------------------------------------------------------------- filter, static cases
using DiSys = rtoc::ControlAffine<DI2>;
using DiFilter = rtoc::CbfQpFilter<DiSys, 4>;

rtoc::Cbf<double, 4> wall_x(double xmax, double a1 = 2, double a2 = 3) {
  return {rtoc::Barrier<double, 4>::upper_limit(0, xmax), 2, rtoc::ClassK<double>::linear(a1),
          rtoc::ClassK<double>::linear(a2)};
}

// With no CBF active the QP's minimiser is u_nom itself: x0 = -H^{-1} g with H = I
// evaluates exactly, so equality is exact.
TEST(CbfQpFilter, MinimalInterventionWhenInactive) {
  DiFilter f{DiSys(DI2{})};
  ASSERT_EQ(f.add_cbf(wall_x(5.0)), Status::Success);
  ASSERT_EQ(f.set_input_bounds(DI2::Input(-10, -10), DI2::Input(10, 10)), Status::Success);
  const DI2::State x(0, 0, 0.5, 0);
  const DI2::Input un(1.5, -2.0);
  const auto& info = f.filter(x, un);
  ASSERT_EQ(info.status, Status::Success);
  EXPECT_EQ(f.input(), un);
  EXPECT_EQ(info.active_cbfs, 0);
  EXPECT_EQ(info.intervention, 0.0);
  // Same with non-unit weights (W^{-1} W u_nom: round-off only, 1e-15 relative).
  ASSERT_EQ(f.set_input_weights(DI2::Input(3.0, 0.2)), Status::Success);
  f.filter(x, un);
  EXPECT_LT((f.input() - un).norm(), 1e-15 * un.norm());
}

// One active half-space constraint a'u >= b, no active bounds: the weighted
// projection u = u_nom + W^{-1} a (b - a'u_nom) / (a' W^{-1} a). 1e-12: a few flops.
TEST(CbfQpFilter, SingleActiveConstraintIsWeightedProjection) {
  DiFilter f{DiSys(DI2{})};
  auto cbf = wall_x(1.0);
  ASSERT_EQ(f.add_cbf(cbf), Status::Success);
  const DI2::Input w(2.0, 0.5);
  ASSERT_EQ(f.set_input_weights(w), Status::Success);
  const DI2::State x(0.8, 0.1, 0.9, -0.3);
  const DI2::Input un(5.0, 1.0);
  const auto& info = f.filter(x, un);
  ASSERT_EQ(info.status, Status::Success);
  rtoc::ControlAffine<DI2> sys{DI2{}};
  DI2::State f0;
  DI2::StateJacobian fx;
  DI2::InputJacobian g;
  sys.evaluate(x, f0, fx, g);
  rtoc::CbfRow<double, 2> row;
  rtoc::CbfWorkspace<double, 4> ws;
  rtoc::build_cbf_row(cbf, x, f0, fx, g, row, ws);
  ASSERT_LT(row.a.dot(un), row.b);  // the nominal input violates the constraint
  const DI2::Input winv = w.cwiseInverse();
  const DI2::Input ref = un + winv.cwiseProduct(row.a) * (row.b - row.a.dot(un)) / row.a.dot(winv.cwiseProduct(row.a));
  EXPECT_LT((f.input() - ref).norm(), 1e-12);
  EXPECT_EQ(info.active_cbfs, 1);
}

// Slack: nu = 1 (x-axis only via a 1-D double integrator), constraint u >= b with
// b > u_max. With slack, min 0.5 (u - un)^2 + 0.5 k d^2 s.t. u + d >= b, u <= umax:
// for un < umax the solution is u = umax when k large enough, d = b - umax
// (then dL/du = umax - un - k d < 0 keeps u at its bound): closed form.
TEST(CbfQpFilter, SlackRelaxesAndIsReported) {
  using D1 = rtoc::models::DoubleIntegrator<double, 1>;
  using F = rtoc::CbfQpFilter<rtoc::ControlAffine<D1>, 2>;
  rtoc::CbfQpFilterSettings<double> s;
  s.use_slack = true;
  s.slack_weight = 100;
  F f(rtoc::ControlAffine<D1>(D1{}), s);
  // h = 1 - p, degree 2: row a = -1, b = -(-v*... ) ; pick a state that needs u <= -8.
  ASSERT_EQ(f.add_cbf({rtoc::Barrier<double, 2>::upper_limit(0, 1.0), 2, rtoc::ClassK<double>::linear(2),
                       rtoc::ClassK<double>::linear(2)}),
            Status::Success);
  ASSERT_EQ(f.set_input_bounds(D1::Input(-3), D1::Input(3)), Status::Success);
  const D1::State x(0.9, 2.0);  // psi1 = -2 + 2*0.1 = -1.8: must brake hard
  // Row: -u >= b  with b = -(t1.f0 + a2 psi1); t1 = F' grad + a1 grad = (-2, -1); f0 = (2, 0).
  const double b = -((-2.0) * 2.0 + 2.0 * (-1.8));  // = 7.6, i.e. u <= -7.6
  const auto& info = f.filter(x, D1::Input(1.0));
  ASSERT_EQ(info.status, Status::Success);
  EXPECT_NEAR(f.input()(0), -3.0, 1e-12);
  EXPECT_NEAR(info.slack, b - 3.0, 1e-10);  // -u + d >= b at u = -3
  // Hard mode: infeasible -> relaxed solution with status Infeasible, finite, in bounds.
  s.use_slack = false;
  ASSERT_EQ(f.set_settings(s), Status::Success);
  const auto& hard = f.filter(x, D1::Input(1.0));
  EXPECT_EQ(hard.status, Status::Infeasible);
  EXPECT_TRUE(hard.fallback);
  EXPECT_NEAR(f.input()(0), -3.0, 1e-12);
  EXPECT_NEAR(hard.slack, b - 3.0, 1e-10);
}

struct FilterBadInput : ::testing::Test {
  DiFilter f{DiSys(DI2{})};
  DI2::State x{0.5, 0, 0.2, 0};
  DI2::Input un{0.7, -0.4};
  void SetUp() override {
    ASSERT_EQ(f.add_cbf(wall_x(1.0)), Status::Success);
    ASSERT_EQ(f.set_input_bounds(DI2::Input(-1, -1), DI2::Input(1, 1)), Status::Success);
    ASSERT_EQ(f.filter(x, un).status, Status::Success);
    last = f.input();
  }
  DI2::Input last;
};

TEST_F(FilterBadInput, NanStateGivesFallback) {
  x(2) = kNaN;
  const auto& info = f.filter(x, un);
  EXPECT_EQ(info.status, Status::InvalidInput);
  EXPECT_TRUE(info.fallback);
  EXPECT_EQ(f.input(), last);  // previous input, within the bounds
}
TEST_F(FilterBadInput, NanNominalGivesFallback) {
  un(0) = kNaN;
  EXPECT_EQ(f.filter(x, un).status, Status::InvalidInput);
  EXPECT_TRUE(rtoc::all_finite(f.input()));
  EXPECT_EQ(f.input(), last);
}
TEST_F(FilterBadInput, InfNominalGivesFallback) {
  un(1) = kInf;
  EXPECT_EQ(f.filter(x, un).status, Status::InvalidInput);
  EXPECT_EQ(f.input(), last);
}
TEST_F(FilterBadInput, CrossedBoundsRejectedAndOldKept) {
  EXPECT_EQ(f.set_input_bounds(DI2::Input(1, 0), DI2::Input(-1, 1)), Status::InvalidInput);
  EXPECT_EQ(f.set_input_bounds(DI2::Input(kNaN, 0), DI2::Input(1, 1)), Status::InvalidInput);
  // The old box [-1, 1]^2 still applies: a huge nominal input is clipped to it.
  ASSERT_EQ(f.filter(DI2::State(-5, 0, 0, 0), DI2::Input(50, -50)).status, Status::Success);
  EXPECT_NEAR(f.input()(0), 1.0, 1e-15);
  EXPECT_NEAR(f.input()(1), -1.0, 1e-15);
}
TEST_F(FilterBadInput, FallbackIsClampedToNewBounds) {
  ASSERT_EQ(f.set_input_bounds(DI2::Input(-0.1, -0.1), DI2::Input(0.1, 0.1)), Status::Success);
  x(0) = kNaN;
  EXPECT_EQ(f.filter(x, un).status, Status::InvalidInput);
  EXPECT_LE(f.input().cwiseAbs().maxCoeff(), 0.1);
}
TEST_F(FilterBadInput, InvalidCbfRejected) {
  auto c = wall_x(1.0);
  c.relative_degree = 0;
  EXPECT_EQ(f.add_cbf(c), Status::InvalidInput);
  c = wall_x(1.0);
  c.alpha1.gain = -1;
  EXPECT_EQ(f.add_cbf(c), Status::InvalidInput);
  EXPECT_EQ(f.num_cbfs(), 1);
}
TEST_F(FilterBadInput, CapacityEnforced) {
  for (int i = 0; i < 3; ++i) EXPECT_EQ(f.add_cbf(wall_x(1.0 + i)), Status::Success);
  EXPECT_EQ(f.add_cbf(wall_x(9.0)), Status::InvalidInput);
}
TEST_F(FilterBadInput, InvalidSettingsAndWeightsRejected) {
  rtoc::CbfQpFilterSettings<double> s;
  s.slack_weight = 0;
  EXPECT_EQ(f.set_settings(s), Status::InvalidInput);
  EXPECT_EQ(f.set_input_weights(DI2::Input(1, -1)), Status::InvalidInput);
  EXPECT_EQ(f.filter(x, un).status, Status::Success);
}
TEST_F(FilterBadInput, NonFiniteBarrierRowGivesNumericalFailure) {
  // A user barrier that returns NaN: the row is not finite.
  using B = rtoc::Barrier<double, 4>;
  const B nanb = B::user([](const void*, const B::State&, B::State& g, B::Hessian& h) {
    g.setZero();
    h.setZero();
    return std::numeric_limits<double>::quiet_NaN();
  }, nullptr);
  ASSERT_EQ(f.add_cbf({nanb, 1}), Status::Success);
  EXPECT_EQ(f.filter(x, un).status, Status::NumericalFailure);
  EXPECT_EQ(f.input(), last);
}

TEST(CbfQpFilter, FilterDoesNotAllocateFixedAndDynamic) {
  DiFilter f{DiSys(DI2{})};
  ASSERT_EQ(f.add_cbf(wall_x(1.0)), Status::Success);
  ASSERT_EQ(f.add_cbf({rtoc::Barrier<double, 4>::ball_obstacle(DI2::State(0.5, 0.5, 0, 0),
                                                                DI2::State(1, 1, 0, 0), 0.2),
                       2, rtoc::ClassK<double>::linear(2), rtoc::ClassK<double>::cubic(3)}),
            Status::Success);
  using DD = rtoc::models::DoubleIntegrator<double, rtoc::Dynamic>;
  using DF = rtoc::CbfQpFilter<rtoc::ControlAffine<DD>, rtoc::Dynamic>;
  DF fd(rtoc::ControlAffine<DD>(DD(2)), {}, 3);
  Eigen::VectorXd c4(4), w4(4);
  c4 << 0.5, 0.5, 0, 0;
  w4 << 1, 1, 0, 0;
  ASSERT_EQ(fd.add_cbf({rtoc::Barrier<double, rtoc::Dynamic>::upper_limit(0, 1.0, 4), 2,
                        rtoc::ClassK<double>::linear(2), rtoc::ClassK<double>::linear(3)}),
            Status::Success);
  ASSERT_EQ(fd.add_cbf({rtoc::Barrier<double, rtoc::Dynamic>::ball_obstacle(c4, w4, 0.2), 2,
                        rtoc::ClassK<double>::linear(2), rtoc::ClassK<double>::cubic(3)}),
            Status::Success);
  const DI2::State x(0.7, 0.1, 1.0, 0.4);
  const DI2::Input un(3, 1);
  Eigen::VectorXd xd = x, und = un;
  f.filter(x, un);
  fd.filter(xd, und);
  {
    rtoc::testing::AllocationScope scope;
    for (int k = 0; k < 3; ++k) {
      f.filter(x, un);
      fd.filter(xd, und);
    }
    EXPECT_EQ(scope.allocations(), 0u);
  }
  ASSERT_EQ(f.info().status, Status::Success);
  ASSERT_EQ(fd.info().status, Status::Success);
  // Fixed vs Dynamic: same arithmetic, 1e-12.
  EXPECT_LT((f.input() - fd.input()).norm(), 1e-12);
}

// float vs double on the same state: float round-off ~1e-7 relative on O(1) data
// (rows of magnitude <= 10), 1e-4 absolute leaves margin for the QP's pivoting.
TEST(CbfQpFilter, FloatMatchesDouble) {
  using DIf = rtoc::models::DoubleIntegrator<float, 2>;
  rtoc::CbfQpFilter<rtoc::ControlAffine<DIf>, 2> ff{rtoc::ControlAffine<DIf>(DIf{})};
  DiFilter fd{DiSys(DI2{})};
  ASSERT_EQ(ff.add_cbf({rtoc::Barrier<float, 4>::upper_limit(0, 1.0f), 2, rtoc::ClassK<float>::linear(2),
                        rtoc::ClassK<float>::linear(3)}),
            Status::Success);
  ASSERT_EQ(fd.add_cbf(wall_x(1.0)), Status::Success);
  ff.set_input_bounds(DIf::Input(-4, -4), DIf::Input(4, 4));
  fd.set_input_bounds(DI2::Input(-4, -4), DI2::Input(4, 4));
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> U(-1, 1);
  for (int k = 0; k < 50; ++k) {
    const DI2::State x(0.9 * U(rng), U(rng), 2 * U(rng), U(rng));
    if (-x(2) + 2 * (1 - x(0)) < 0.2) continue;  // keep to the feasible interior (psi_1 > 0)
    const DI2::Input un(5 * U(rng), 5 * U(rng));
    ASSERT_EQ(fd.filter(x, un).status, Status::Success);
    ASSERT_EQ(ff.filter(x.cast<float>(), un.cast<float>()).status, Status::Success);
    EXPECT_LT((ff.input().cast<double>() - fd.input()).norm(), 1e-4);
  }
}

// ---------------------------------------------------------------- closed-loop safety
// Each scenario: random initial states inside the forward-invariant set
// ({h >= 0} and, for HOCBFs, {psi_1 >= 0}), an aggressive nominal policy, the filter
// at rate 1/dt, the RK4 plant integrated with `sub` substeps per control period.
// h(x) is checked at every plant substep; -1e-9 is the tolerance (the
// continuous-time guarantee is exact; what remains is the zero-order-hold error,
// which is O(dt^2) times the distance to the boundary near it).
std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", v);
  return buf;
}

struct SimStats {
  double min_h = kInf;
  long ticks = 0, not_success = 0, active = 0;
};

template <class Model, class Filter, class Nominal, class Hfun>
void simulate(const Model& m, Filter& filter, const typename Model::State& x0, double dt, int sub, int steps,
              Nominal&& nominal, Hfun&& hmin, SimStats& st) {
  rtoc::Rk4<Model> plant(m, dt / sub);
  typename Model::State x = x0, xn = x0;
  for (int k = 0; k < steps; ++k) {
    const typename Model::Input un = nominal(x, k * dt);
    const auto& info = filter.filter(x, un);
    ++st.ticks;
    st.not_success += info.status != Status::Success;
    st.active += info.active_cbfs > 0;
    for (int s = 0; s < sub; ++s) {
      ASSERT_EQ(plant.step(x, filter.input(), xn), Status::Success);
      x = xn;
      st.min_h = std::min(st.min_h, hmin(x));
    }
  }
}

TEST(SafetySimulation, CartPoleTrackLimits) {
  const CartPole cp;
  const double xmax = 1.0, a1 = 2.0, a2 = 4.0;
  using F = rtoc::CbfQpFilter<rtoc::ControlAffine<CartPole>, 2>;
  F f{rtoc::ControlAffine<CartPole>(cp)};
  using B = rtoc::Barrier<double, 4>;
  ASSERT_EQ(f.add_cbf({B::upper_limit(0, xmax), 2, rtoc::ClassK<double>::linear(a1),
                       rtoc::ClassK<double>::linear(a2)}),
            Status::Success);
  ASSERT_EQ(f.add_cbf({B::lower_limit(0, -xmax), 2, rtoc::ClassK<double>::linear(a1),
                       rtoc::ClassK<double>::cubic(a2)}),
            Status::Success);
  ASSERT_EQ(f.set_input_bounds(CartPole::Input(-20), CartPole::Input(20)), Status::Success);
  std::mt19937 rng(2026);
  std::uniform_real_distribution<double> U(-1, 1);
  SimStats st;
  const int n = states_per_scenario();
  for (int i = 0; i < n; ++i) {
    CartPole::State x0;
    do {
      x0 << 0.95 * xmax * U(rng), M_PI * U(rng), 1.5 * U(rng), 2 * U(rng);
    } while (-x0(2) + a1 * (xmax - x0(0)) < 0 || x0(2) + a1 * (x0(0) + xmax) < 0);
    const double target = (U(rng) > 0 ? 3 : -3) * xmax, phase = M_PI * U(rng);
    // Aggressive: drives towards a target three times beyond the limit, plus a shake.
    auto nominal = [&](const CartPole::State& x, double t) {
      return CartPole::Input(25 * (target - x(0)) - 2 * x(2) + 10 * std::sin(6 * t + phase));
    };
    auto h = [&](const CartPole::State& x) { return std::min(xmax - x(0), x(0) + xmax); };
    simulate(cp, f, x0, 2e-3, 2, 1500, nominal, h, st);
  }
  EXPECT_GE(st.min_h, -1e-9);
  EXPECT_EQ(st.not_success, 0);
  EXPECT_GT(st.active, st.ticks / 10);  // the filter does intervene
  RecordProperty("min_h", sci(st.min_h));
  RecordProperty("active_fraction", sci(double(st.active) / double(st.ticks)));
}

TEST(SafetySimulation, DoubleIntegratorPastThreeObstacles) {
  const DI2 di;
  using F = rtoc::CbfQpFilter<DiSys, 3>;
  F f{DiSys(di)};
  using B = rtoc::Barrier<double, 4>;
  const Eigen::Vector4d w(1, 1, 0, 0);
  const Eigen::Vector4d c[3] = {{2.0, 0.0, 0, 0}, {3.5, 1.0, 0, 0}, {3.5, -1.1, 0, 0}};
  const double r[3] = {0.6, 0.5, 0.5};
  for (int i = 0; i < 3; ++i)
    ASSERT_EQ(f.add_cbf({B::ball_obstacle(c[i], w, r[i]), 2, rtoc::ClassK<double>::linear(3),
                         rtoc::ClassK<double>::linear(3)}),
              Status::Success);
  ASSERT_EQ(f.set_input_bounds(DI2::Input(-30, -30), DI2::Input(30, 30)), Status::Success);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1, 1);
  rtoc::CbfWorkspace<double, 4> ws;
  auto h_all = [&](const DI2::State& x) {
    double m = kInf;
    for (int i = 0; i < 3; ++i) m = std::min(m, (x.head<2>() - c[i].head<2>()).squaredNorm() - r[i] * r[i]);
    return m;
  };
  auto psi_ok = [&](const DI2::State& x) {
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector2d d = x.head<2>() - c[i].head<2>();
      if (2 * d.dot(x.tail<2>()) + 3 * (d.squaredNorm() - r[i] * r[i]) < 0) return false;
    }
    return h_all(x) > 0;
  };
  SimStats st;
  const int n = states_per_scenario();
  const Eigen::Vector2d goal(6.0, 0.0);
  for (int i = 0; i < n; ++i) {
    DI2::State x0;
    do {
      x0 << -1.0 + 1.5 * U(rng), 1.5 * U(rng), 1.0 + U(rng), 0.5 * U(rng);
    } while (!psi_ok(x0));
    auto nominal = [&](const DI2::State& x, double) {
      return DI2::Input(6 * (goal - x.head<2>()) - 2 * x.tail<2>());
    };
    simulate(di, f, x0, 2e-3, 2, 2000, nominal, h_all, st);
  }
  EXPECT_GE(st.min_h, -1e-9);
  EXPECT_EQ(st.not_success, 0);
  EXPECT_GT(st.active, 0);
  RecordProperty("min_h", sci(st.min_h));
  RecordProperty("active_fraction", sci(double(st.active) / double(st.ticks)));
}

TEST(SafetySimulation, AdaptiveCruiseKeepsHeadway) {
  const Acc acc;
  using F = rtoc::CbfQpFilter<rtoc::ControlAffine<Acc>, 1>;
  F f{rtoc::ControlAffine<Acc>(acc)};
  // Sampled-data margin (Cbf::margin): with u held over dt = 0.01 s the barrier's
  // second derivative obeys |d2h/dt2| <= |vdot| (1 + |vdot|/(c_d g)) + |vddot| (T + |v0 - v|/(c_d g))
  // <= 3.1 * 2.06 + 0.04 * 7.3 < 6.7 on this state range (|vdot| <= c_d g + F_r/m,
  // |vddot| = |F_r'(v) vdot| / m); sigma = dt M / 2 makes {h >= 0} invariant for the
  // sampled loop. Without it the loop converges to h = 0 from below by O(dt^2)
  // (zero dynamics slower than alpha), which the 10,000-state run exposed.
  const double dt = 1e-2;
  rtoc::Cbf<double, 2> cbf{acc.make_barrier(), 1, rtoc::ClassK<double>::linear(1.0)};
  cbf.margin = 0.5 * dt * 6.7;
  ASSERT_EQ(f.add_cbf(cbf), Status::Success);
  ASSERT_EQ(f.set_input_bounds(acc.u_min(), acc.u_max()), Status::Success);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(0, 1);
  SimStats st;
  double min_headway = kInf;
  const int n = states_per_scenario();
  Acc::State grad;
  Eigen::Matrix2d hess;
  for (int i = 0; i < n; ++i) {
    const double v = 10 + 20 * U(rng);
    const double h0 = 80 * U(rng) * U(rng);
    const double z = h0 + acc.headway * v + 0.5 * (acc.v_lead - v) * (acc.v_lead - v) / (acc.c_d * acc.gravity);
    const Acc::State x0(v, z);
    // Aggressive speed tracking towards vd = 24 m/s (feedback linearising).
    auto nominal = [&](const Acc::State& x, double) {
      return Acc::Input(acc.resistance(x(0)) - acc.mass * 2.0 * (x(0) - acc.v_desired));
    };
    auto h = [&](const Acc::State& x) {
      min_headway = std::min(min_headway, x(1) - acc.headway * x(0));
      return acc.barrier(x, grad, hess);
    };
    simulate(acc, f, x0, dt, 2, 2000, nominal, h, st);
  }
  EXPECT_GE(st.min_h, -1e-9);
  EXPECT_GE(min_headway, -1e-9);  // h >= 0 implies z >= T v
  EXPECT_EQ(st.not_success, 0);
  EXPECT_GT(st.active, st.ticks / 10);
  RecordProperty("min_h", sci(st.min_h));
  RecordProperty("active_fraction", sci(double(st.active) / double(st.ticks)));
}

}  // namespace
