// iLQR / box-DDP: time to convergence and per iteration on the canonical cart-pole
// swing-up (N = 200, dt = 0.02, RK4) and the 13-state quadrotor point-to-point
// problem (N = 40, dt = 0.05), fixed vs Dynamic horizon, with and without bounds,
// Gauss-Newton and second-order (finite-difference dynamics curvature) backward passes.
// Counters: iterations (accepted steps), us_per_iter = time / iterations, cost.
#include <benchmark/benchmark.h>

#include <cmath>
#include <limits>
#include <vector>

#include <rtoc/core/integrator.hpp>
#include <rtoc/ddp/ilqr.hpp>
#include <rtoc/ddp/quadratic_cost.hpp>
#include <rtoc/models/cartpole.hpp>
#include <rtoc/models/quadrotor.hpp>

namespace {

using CartPole = rtoc::models::CartPole<double>;
using CartPoleCost = rtoc::QuadraticTrackingCost<double, 4, 1>;
using CartPoleProblem = rtoc::DdpProblem<rtoc::Rk4<CartPole>, CartPoleCost>;
using Quad = rtoc::models::Quadrotor<double>;
using QuadCost = rtoc::QuadraticTrackingCost<double, 13, 4>;
using QuadProblem = rtoc::DdpProblem<rtoc::Rk4<Quad>, QuadCost>;
using U1 = Eigen::Matrix<double, 1, 1>;

CartPoleProblem cartpole_problem(double bound) {
  CartPoleCost cost(Eigen::Matrix4d::Zero(), U1::Constant(0.01), 10 * Eigen::Matrix4d::Identity(),
                    Eigen::Vector4d(0, M_PI, 0, 0), U1::Zero());
  return rtoc::make_ddp_problem(rtoc::Rk4<CartPole>(CartPole{}, 0.02), cost, U1(-bound), U1(bound));
}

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

template <typename Solver, typename X, typename U>
void run(benchmark::State& st, Solver& solver, const X& x0, const U& u0) {
  int iterations = 0;
  double cost = 0;
  for (auto _ : st) {
    const auto& info = solver.solve(x0, u0);
    iterations = info.iterations;
    cost = info.cost;
    if (info.status != rtoc::Status::Success) st.SkipWithError(rtoc::to_string(info.status));
    benchmark::DoNotOptimize(&info);
    benchmark::ClobberMemory();
  }
  st.counters["iterations"] = iterations;
  st.counters["cost"] = cost;
  st.counters["us_per_iter"] = benchmark::Counter(double(st.iterations()) * iterations * 1e-6,
                                                  benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

using rtoc::DynamicsHessian;

rtoc::IlqrSettings<double> settings(DynamicsHessian mode) {
  rtoc::IlqrSettings<double> s;
  s.dynamics_hessian = mode;
  return s;
}

template <int N>
void BM_CartPole(benchmark::State& st, double bound, DynamicsHessian mode = DynamicsHessian::GaussNewton) {
  const CartPoleProblem p = cartpole_problem(bound);
  rtoc::IlqrSolver<CartPoleProblem, N> solver(p, settings(mode), 200);
  run(st, solver, Eigen::Vector4d::Zero(), std::vector<U1>(200, U1::Zero()));
}

void BM_CartPoleUnbounded(benchmark::State& st) {
  // No input box at all (plain iLQR; the |u| <= 10 bound is inactive at this optimum).
  CartPoleProblem p = cartpole_problem(10);
  p.lower = U1(-std::numeric_limits<double>::infinity());
  p.upper = U1(std::numeric_limits<double>::infinity());
  rtoc::IlqrSolver<CartPoleProblem, 200> solver(p);
  run(st, solver, Eigen::Vector4d::Zero(), std::vector<U1>(200, U1::Zero()));
}

void BM_CartPoleFddpStraightLine(benchmark::State& st) {
  const CartPoleProblem p = cartpole_problem(10);
  rtoc::IlqrSolver<CartPoleProblem, 200> solver(p);
  std::vector<Eigen::Vector4d> xs(201);
  for (int k = 0; k <= 200; ++k) xs[std::size_t(k)] = (k / 200.0) * Eigen::Vector4d(0, M_PI, 0, 0);
  const std::vector<U1> u0(200, U1::Zero());
  int iterations = 0;
  for (auto _ : st) {
    const auto& info = solver.solve(Eigen::Vector4d::Zero(), xs, u0);
    iterations = info.iterations;
    if (info.status != rtoc::Status::Success) st.SkipWithError(rtoc::to_string(info.status));
    benchmark::DoNotOptimize(&info);
  }
  st.counters["iterations"] = iterations;
  st.counters["us_per_iter"] = benchmark::Counter(double(st.iterations()) * iterations * 1e-6,
                                                  benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

template <int N>
void BM_Quadrotor(benchmark::State& st, DynamicsHessian mode = DynamicsHessian::GaussNewton) {
  const QuadProblem p = quad_problem();
  rtoc::IlqrSolver<QuadProblem, N> solver(p, settings(mode), 40);
  const Quad quad;
  run(st, solver, quad.hover_state(Quad::V3(0, 0, 1)), std::vector<Eigen::Vector4d>(40, quad.hover_input()));
}

}  // namespace

void BM_CartPoleBox10_Fixed(benchmark::State& st) { BM_CartPole<200>(st, 10.0); }
void BM_CartPoleBox10_Dynamic(benchmark::State& st) { BM_CartPole<rtoc::Dynamic>(st, 10.0); }
void BM_CartPoleBox3_Fixed(benchmark::State& st) { BM_CartPole<200>(st, 3.0); }
void BM_CartPoleBox3_Dynamic(benchmark::State& st) { BM_CartPole<rtoc::Dynamic>(st, 3.0); }
void BM_Quadrotor_Fixed(benchmark::State& st) { BM_Quadrotor<40>(st); }
void BM_Quadrotor_Dynamic(benchmark::State& st) { BM_Quadrotor<rtoc::Dynamic>(st); }
// Second-order backward pass: exact (DynamicsHessian::Exact, models with the hook) and
// from differences of the Jacobians (FiniteDifference).
void BM_CartPoleBox10_SecondOrderExact(benchmark::State& st) {
  BM_CartPole<200>(st, 10.0, DynamicsHessian::Exact);
}
void BM_CartPoleBox10_SecondOrderExact_Dynamic(benchmark::State& st) {
  BM_CartPole<rtoc::Dynamic>(st, 10.0, DynamicsHessian::Exact);
}
void BM_CartPoleBox3_SecondOrderExact(benchmark::State& st) { BM_CartPole<200>(st, 3.0, DynamicsHessian::Exact); }
void BM_CartPoleBox10_SecondOrder(benchmark::State& st) {
  BM_CartPole<200>(st, 10.0, DynamicsHessian::FiniteDifference);
}
void BM_CartPoleBox3_SecondOrder(benchmark::State& st) {
  BM_CartPole<200>(st, 3.0, DynamicsHessian::FiniteDifference);
}
void BM_Quadrotor_SecondOrder(benchmark::State& st) { BM_Quadrotor<40>(st, DynamicsHessian::FiniteDifference); }

BENCHMARK(BM_CartPoleBox10_Fixed)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CartPoleBox10_Dynamic)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CartPoleBox3_Fixed)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CartPoleBox3_Dynamic)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CartPoleUnbounded)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CartPoleFddpStraightLine)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Quadrotor_Fixed)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Quadrotor_Dynamic)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CartPoleBox10_SecondOrderExact)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CartPoleBox10_SecondOrderExact_Dynamic)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CartPoleBox3_SecondOrderExact)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CartPoleBox10_SecondOrder)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CartPoleBox3_SecondOrder)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Quadrotor_SecondOrder)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
