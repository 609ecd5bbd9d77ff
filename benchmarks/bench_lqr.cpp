// DARE solvers: each method on the cart-pole (4x1) and the hover quadrotor (12x4),
// an n-scaling series with m = n/2 (fixed and Dynamic sizes), and the finite-horizon
// Riccati recursion. Every benchmark reports the relative residual of its solution
// as a counter, so that speed is never quoted without accuracy.
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <random>

#include <rtoc/core/integrator.hpp>
#include <rtoc/lqr/dare.hpp>
#include <rtoc/lqr/riccati_recursion.hpp>
#include <rtoc/models/cartpole.hpp>
#include <rtoc/models/quadrotor.hpp>

namespace {

using rtoc::DareMethod;

template <int NX, int NU>
struct Problem {
  rtoc::SqMat<double, NX> A, Q;
  rtoc::Mat<double, NX, NU> B;
  rtoc::SqMat<double, NU> R;
};

Problem<4, 1> cartpole() {
  using CP = rtoc::models::CartPole<double>;
  rtoc::Rk4<CP> rk(CP{}, 0.02);
  CP::State x0(0, M_PI, 0, 0), xn;
  Problem<4, 1> p;
  rk.step(x0, CP::Input::Zero(), xn, p.A, p.B);
  p.Q = Eigen::Vector4d(10, 10, 1, 1).asDiagonal();
  p.R(0, 0) = 0.1;
  return p;
}

Problem<12, 4> quadrotor() {
  using Quad = rtoc::models::Quadrotor<double>;
  Quad quad;
  rtoc::Rk4<Quad> rk(quad, 0.05);
  Quad::State xn = Quad::State::Zero();
  Problem<12, 4> p;
  rk.step_tangent(quad.hover_state(), quad.hover_input(), xn, p.A, p.B);
  p.Q.setIdentity();
  p.R = 0.1 * Eigen::Matrix4d::Identity();
  return p;
}

// Random stabilisable system of the scaling series (same generator for fixed and Dynamic).
template <int NX, int NU>
Problem<NX, NU> random_problem(int n, int m) {
  std::mt19937 gen(unsigned(1000 + n));
  std::normal_distribution<double> nd;
  Problem<NX, NU> p;
  p.A.resize(n, n);
  p.B.resize(n, m);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) p.A(i, j) = 1.1 * nd(gen) / std::sqrt(double(n));
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) p.B(i, j) = nd(gen);
  p.Q = rtoc::SqMat<double, NX>::Identity(n, n);
  p.R = rtoc::SqMat<double, NU>::Identity(m, m);
  return p;
}

template <int NX, int NU>
void run(benchmark::State& st, const Problem<NX, NU>& p, DareMethod method, bool verify = true) {
  rtoc::DareSettings<double> s;
  s.method = method;
  s.verify_stability = verify;
  auto solver = std::make_unique<rtoc::DareSolver<double, NX, NU>>(s, p.A.rows(), p.B.cols());
  for (auto _ : st) {
    const auto& res = solver->solve(p.A, p.B, p.Q, p.R);
    benchmark::DoNotOptimize(res.P.data());
    benchmark::ClobberMemory();
  }
  const auto& res = solver->result();
  if (res.status != rtoc::Status::Success) st.SkipWithError(rtoc::to_string(res.status));
  st.counters["residual"] = double(res.residual);
  st.counters["iters"] = res.iterations;
}

#define RTOC_DARE_BENCH(name, problem, method, verify)                                   \
  void name(benchmark::State& st) {                                                      \
    static const auto p = problem;                                                       \
    run(st, p, method, verify);                                                          \
  }                                                                                      \
  BENCHMARK(name)

RTOC_DARE_BENCH(CartPole_Doubling, cartpole(), DareMethod::Doubling, true);
RTOC_DARE_BENCH(CartPole_Doubling_NoVerify, cartpole(), DareMethod::Doubling, false);
RTOC_DARE_BENCH(CartPole_Schur, cartpole(), DareMethod::Schur, true);
RTOC_DARE_BENCH(CartPole_Automatic, cartpole(), DareMethod::Automatic, true);
RTOC_DARE_BENCH(CartPole_Iterative, cartpole(), DareMethod::Iterative, true);
RTOC_DARE_BENCH(Quadrotor_Doubling, quadrotor(), DareMethod::Doubling, true);
RTOC_DARE_BENCH(Quadrotor_Doubling_NoVerify, quadrotor(), DareMethod::Doubling, false);
RTOC_DARE_BENCH(Quadrotor_Schur, quadrotor(), DareMethod::Schur, true);
RTOC_DARE_BENCH(Quadrotor_Automatic, quadrotor(), DareMethod::Automatic, true);
RTOC_DARE_BENCH(Quadrotor_Iterative, quadrotor(), DareMethod::Iterative, true);

// Quadrotor with Dynamic sizes (same data).
void Quadrotor_Doubling_Dynamic(benchmark::State& st) {
  static const auto q = quadrotor();
  Problem<rtoc::Dynamic, rtoc::Dynamic> p{q.A, q.Q, q.B, q.R};
  run(st, p, DareMethod::Doubling);
}
BENCHMARK(Quadrotor_Doubling_Dynamic);
void Quadrotor_Schur_Dynamic(benchmark::State& st) {
  static const auto q = quadrotor();
  Problem<rtoc::Dynamic, rtoc::Dynamic> p{q.A, q.Q, q.B, q.R};
  run(st, p, DareMethod::Schur);
}
BENCHMARK(Quadrotor_Schur_Dynamic);

// Scaling series: Dynamic for all n, fixed sizes for n = 8 and 16 (each fixed size is
// a separate instantiation of the solver's hot path; the Schur part is run-time sized
// in every case).
template <int N>
void Scaling_Fixed_Doubling(benchmark::State& st) {
  static const auto p = random_problem<N, N / 2>(N, N / 2);
  run(st, p, DareMethod::Doubling);
}
template <int N>
void Scaling_Fixed_Schur(benchmark::State& st) {
  static const auto p = random_problem<N, N / 2>(N, N / 2);
  run(st, p, DareMethod::Schur);
}
// (a subset of the n values keeps the compile time of this binary moderate)
BENCHMARK_TEMPLATE(Scaling_Fixed_Doubling, 8);
BENCHMARK_TEMPLATE(Scaling_Fixed_Doubling, 16);
BENCHMARK_TEMPLATE(Scaling_Fixed_Schur, 8);
BENCHMARK_TEMPLATE(Scaling_Fixed_Schur, 16);

void Scaling_Dynamic(benchmark::State& st) {
  const int n = int(st.range(0));
  const auto p = random_problem<rtoc::Dynamic, rtoc::Dynamic>(n, std::max(1, n / 2));
  run(st, p, DareMethod(st.range(1)));
}
BENCHMARK(Scaling_Dynamic)
    ->ArgsProduct({{2, 4, 8, 12, 16, 24, 32, 48, 64},
                   {int(DareMethod::Doubling), int(DareMethod::Schur)}})
    ->ArgNames({"n", "method"});

// Finite-horizon recursion, quadrotor, N = 50 (time-invariant data, stage-by-stage API).
void Quadrotor_FiniteHorizon50(benchmark::State& st) {
  static const auto q = quadrotor();
  std::vector<rtoc::LqrStage<double, 12, 4>> stages(50);
  for (auto& s : stages) {
    s.A = q.A;
    s.B = q.B;
    s.Q = q.Q;
    s.R = q.R;
  }
  auto lqr = std::make_unique<rtoc::FiniteHorizonLqr<double, 12, 4>>(50);
  for (auto _ : st) {
    benchmark::DoNotOptimize(lqr->solve(stages, q.Q));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(Quadrotor_FiniteHorizon50);

}  // namespace

BENCHMARK_MAIN();
