// Riccati OCP-QP interior point (rtoc::RiccatiIpm) vs the dense-KKT baseline on the
// issue's problems: cart-pole at upright (nx=4, nu=1, N=50), hover quadrotor (nx=12 tangent,
// nu=4, N=20), their unconstrained versions, one Riccati factorisation + solve, and the
// scaling series nx in {4..32}, nu = nx/2, N = 20 (Dynamic sizes). Counters: IPM iterations, p99 of the
// per-solve wall time (us), analytic flops of one Riccati factorisation + solve. With
// rtoc::suitesparse (CHOLMOD found), the CHOLMOD sparse-KKT backend on the same problems.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include <Eigen/Eigenvalues>
#include <rtoc/core/integrator.hpp>
#include <rtoc/models/cartpole.hpp>
#include <rtoc/models/quadrotor.hpp>
#include <rtoc/qp/ocp_qp_dense.hpp>
#include <rtoc/qp/riccati_ipm.hpp>
#ifdef RTOC_HAVE_SUITESPARSE
#include <rtoc/ext/suitesparse.hpp>
#endif

namespace {

using rtoc::Index;

/// Flops of one Riccati factorisation + one solve (leading terms, see riccati_ipm.hpp).
double riccati_flops(double nx, double nu, double n) {
  const double fact = 2 * nx * nx * nx + 2 * nx * nx * nu + 2 * nx * nu * nu + 2 * nx * nx * nu +
                      nu * nu * nu / 3 + 2 * nx * nu * nu + 2 * nx * nx * nx + 2 * nx * nx * nu;
  const double solve = 8 * nx * nx + 8 * nx * nu + 2 * nu * nu;
  return n * (fact + solve);
}

template <int NX, int NU, int N>
using Qp = rtoc::OcpQp<double, NX, NU, 0, N>;

template <int NX, int NU, int N>
void set_weights(Qp<NX, NU, N>& qp, const rtoc::SqMat<double, NX>& A, const rtoc::Mat<double, NX, NU>& B,
                 const rtoc::Vec<double, NX>& qdiag, double r, double umax) {
  for (Index k = 0; k <= N; ++k) {
    auto& s = qp[k];
    s.A = A;
    s.B = B;
    s.Q = qdiag.asDiagonal();
    s.R = r * rtoc::SqMat<double, NU>::Identity();
    s.lbu.setConstant(-umax);
    s.ubu.setConstant(umax);
  }
}

Qp<4, 1, 50> cartpole_qp(bool boxed) {
  using CP = rtoc::models::CartPole<double>;
  rtoc::Rk4<CP> rk4(CP{}, 0.02);
  CP::State x(0, M_PI, 0, 0), xn;
  CP::Input u = CP::Input::Zero();
  CP::StateJacobian A = CP::StateJacobian::Zero();
  CP::InputJacobian B = CP::InputJacobian::Zero();
  rk4.step(x, u, xn, A, B);
  Qp<4, 1, 50> qp;
  set_weights<4, 1, 50>(qp, A, B, rtoc::Vec<double, 4>(10, 10, 1, 1), 0.1,
                        boxed ? 10.0 : std::numeric_limits<double>::infinity());
  qp.x0 << 0, 0.3, 0, 0;
  return qp;
}

Qp<12, 4, 20> quadrotor_qp(bool boxed) {
  using Quad = rtoc::models::Quadrotor<double>;
  Quad model;
  rtoc::Rk4<Quad> rk4(model, 0.05);
  Quad::State x = model.hover_state(), xn;
  Quad::Input u = model.hover_input();
  rtoc::Rk4<Quad>::TangentJacobian A = rtoc::Rk4<Quad>::TangentJacobian::Zero();
  rtoc::Rk4<Quad>::TangentInputJacobian B = rtoc::Rk4<Quad>::TangentInputJacobian::Zero();
  rk4.step_tangent(x, u, xn, A, B);
  Qp<12, 4, 20> qp;
  set_weights<12, 4, 20>(qp, A, B, rtoc::Vec<double, 12>::Ones(), 0.1,
                         boxed ? 3.68 : std::numeric_limits<double>::infinity());
  qp.x0.setZero();
  qp.x0.head<3>().setConstant(5.0);
  return qp;
}

using DynQp = rtoc::OcpQp<double, rtoc::Dynamic, rtoc::Dynamic, rtoc::Dynamic, rtoc::Dynamic>;

/// Scaling series problem (Dynamic sizes: one instantiation for the whole series).
/// Random A scaled to spectral radius 1, random B, Q = I, R = 0.1 I, N = 20.
DynQp scaling_qp(int nx, bool boxed) {
  const int nu = nx / 2, n = 20;
  std::mt19937 gen(unsigned(42 + nx));
  std::normal_distribution<double> nd(0, 1);
  Eigen::MatrixXd a(nx, nx), b(nx, nu);
  for (Index i = 0; i < nx; ++i)
    for (Index j = 0; j < nx; ++j) a(i, j) = nd(gen);
  for (Index i = 0; i < nx; ++i)
    for (Index j = 0; j < nu; ++j) b(i, j) = nd(gen);
  a /= a.eigenvalues().cwiseAbs().maxCoeff();
  DynQp qp(n, nx, nu, 0);
  const double umax = boxed ? 0.5 : std::numeric_limits<double>::infinity();
  for (Index k = 0; k <= n; ++k) {
    auto& st = qp[k];
    st.A = a;
    st.B = b;
    st.Q.setIdentity();
    st.R = 0.1 * Eigen::MatrixXd::Identity(nu, nu);
    st.lbu.setConstant(-umax);
    st.ubu.setConstant(umax);
  }
  for (Index i = 0; i < nx; ++i) qp.x0(i) = 2 * nd(gen);
  return qp;
}

/// Times each solve individually (for p99) inside the Google Benchmark loop.
template <class Solver, class Problem>
void run_solver(benchmark::State& st, Solver& solver, const Problem& qp, double flops) {
  std::vector<double> times;
  times.reserve(1 << 16);
  int iterations = 0, residual_passes = 0;
  bool ok = true;
  for (auto _ : st) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto& info = solver.solve(qp);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(&info);
    benchmark::ClobberMemory();
    iterations = info.iterations;
    residual_passes = info.residual_passes;
    ok = ok && info.status == rtoc::Status::Success;
    if (times.size() < times.capacity()) times.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  if (!ok) st.SkipWithError("solve did not succeed");
  std::sort(times.begin(), times.end());
  st.counters["ipm_iter"] = iterations;
  st.counters["res_passes"] = residual_passes;
  st.counters["p99_us"] = times.empty() ? 0.0 : times[std::min(times.size() - 1, size_t(0.99 * double(times.size())))];
  st.counters["riccati_flops"] = flops;
}

void BM_CartPoleBoxed_Riccati(benchmark::State& st) {
  static const auto qp = cartpole_qp(true);
  static rtoc::RiccatiIpm<double, 4, 1, 0, 50> solver;
  run_solver(st, solver, qp, riccati_flops(4, 1, 50));
}
void BM_CartPoleUnconstrained_Riccati(benchmark::State& st) {
  static const auto qp = cartpole_qp(false);
  static rtoc::RiccatiIpm<double, 4, 1, 0, 50> solver;
  run_solver(st, solver, qp, riccati_flops(4, 1, 50));
}
void BM_CartPoleBoxed_Dense(benchmark::State& st) {
  static const auto qp = cartpole_qp(true);
  static rtoc::OcpQpDenseIpm<double, 4, 1, 0, 50> solver;
  run_solver(st, solver, qp, riccati_flops(4, 1, 50));
}
void BM_QuadrotorBoxed_Riccati(benchmark::State& st) {
  static const auto qp = quadrotor_qp(true);
  static rtoc::RiccatiIpm<double, 12, 4, 0, 20> solver;
  run_solver(st, solver, qp, riccati_flops(12, 4, 20));
}
void BM_QuadrotorUnconstrained_Riccati(benchmark::State& st) {
  static const auto qp = quadrotor_qp(false);
  static rtoc::RiccatiIpm<double, 12, 4, 0, 20> solver;
  run_solver(st, solver, qp, riccati_flops(12, 4, 20));
}
void BM_QuadrotorBoxed_Dense(benchmark::State& st) {
  static const auto qp = quadrotor_qp(true);
  static rtoc::OcpQpDenseIpm<double, 12, 4, 0, 20> solver;
  run_solver(st, solver, qp, riccati_flops(12, 4, 20));
}
/// resolve() of the unconstrained QPs with x0 alternating between two values: the kept
/// factorisation, one backend solve per call.
template <class Solver, class Problem>
void run_resolve(benchmark::State& st, Solver& solver, Problem qp, double flops) {
  solver.solve(qp);
  const auto x0 = qp.x0;
  int flip = 0, factorizations = 0;
  bool ok = true;
  for (auto _ : st) {
    qp.x0 = (++flip & 1) ? x0 : (0.5 * x0).eval();
    const auto& info = solver.resolve(qp);
    benchmark::DoNotOptimize(&info);
    ok = ok && info.status == rtoc::Status::Success;
    factorizations += info.factorizations;
  }
  if (!ok) st.SkipWithError("resolve did not succeed");
  st.counters["factorizations"] = factorizations;
  st.counters["riccati_flops"] = flops;
}
void BM_CartPoleUnconstrained_Resolve(benchmark::State& st) {
  static rtoc::RiccatiIpm<double, 4, 1, 0, 50> solver;
  run_resolve(st, solver, cartpole_qp(false), riccati_flops(4, 1, 50));
}
void BM_QuadrotorUnconstrained_Resolve(benchmark::State& st) {
  static rtoc::RiccatiIpm<double, 12, 4, 0, 20> solver;
  run_resolve(st, solver, quadrotor_qp(false), riccati_flops(12, 4, 20));
}

/// Dynamic sizes, same cart-pole problem (cost of the run-time-size path).
void BM_CartPoleBoxed_RiccatiDynamic(benchmark::State& st) {
  constexpr int D = rtoc::Dynamic;
  static const auto fq = cartpole_qp(true);
  static rtoc::OcpQp<double, D, D, D, D> qp = [] {
    rtoc::OcpQp<double, D, D, D, D> q(50, 4, 1, 0);
    for (Index k = 0; k <= 50; ++k) {
      q[k].A = fq[k].A; q[k].B = fq[k].B; q[k].Q = fq[k].Q; q[k].R = fq[k].R;
      q[k].lbu = fq[k].lbu; q[k].ubu = fq[k].ubu;
    }
    q.x0 = fq.x0;
    return q;
  }();
  static rtoc::RiccatiIpm<double, D, D, D, D> solver({}, 50, 4, 1, 0);
  run_solver(st, solver, qp, riccati_flops(4, 1, 50));
}

/// One Riccati factorisation + solve (the unit of work per IPM iteration), through the backend.
template <int NX, int NU, int N>
void riccati_pass(benchmark::State& st, const Qp<NX, NU, N>& qp) {
  using Backend = rtoc::RiccatiBackend<double, NX, NU, 0, N>;
  using Work = typename Backend::Work;
  Backend backend(N, NX, NU, 0);
  rtoc::StageArray<Work, N> work;
  for (rtoc::Index k = 0; k < N; ++k) {  // A', B': set by the IPM's setup() once per solve
    work[size_t(k)].at = qp[k].A.transpose();
    work[size_t(k)].bt = qp[k].B.transpose();
  }
  for (auto& w : work) {
    w.wu.setConstant(1.0);
    w.hx.setOnes();
    w.hu.setOnes();
    w.rb.setConstant(0.1);
  }
  for (auto _ : st) {
    benchmark::DoNotOptimize(backend.factorize(qp, work, true, 0.0));
    backend.solve(qp, work, true);
    benchmark::DoNotOptimize(work[N].dx.data());
    benchmark::ClobberMemory();
  }
  st.counters["riccati_flops"] = riccati_flops(NX, NU, N);
  st.counters["GFlops"] = benchmark::Counter(riccati_flops(NX, NU, N) * 1e-9,
                                             benchmark::Counter::kIsIterationInvariantRate);
}
void BM_CartPole_RiccatiPass(benchmark::State& st) { riccati_pass<4, 1, 50>(st, cartpole_qp(true)); }
void BM_Quadrotor_RiccatiPass(benchmark::State& st) { riccati_pass<12, 4, 20>(st, quadrotor_qp(true)); }

void BM_Scaling(benchmark::State& st) {
  const int nx = int(st.range(0));
  const bool boxed = st.range(1) != 0;
  const DynQp qp = scaling_qp(nx, boxed);
  rtoc::RiccatiIpm<double, rtoc::Dynamic, rtoc::Dynamic, rtoc::Dynamic, rtoc::Dynamic> solver({}, 20, nx, nx / 2, 0);
  run_solver(st, solver, qp, riccati_flops(nx, nx / 2, 20));
}

/// The scaling series with fixed sizes (one instantiation per nx; same data as BM_Scaling).
template <int NX>
void BM_ScalingFixed(benchmark::State& st) {
  constexpr int NU = NX / 2, NH = 20;
  const bool boxed = st.range(0) != 0;
  const DynQp dq = scaling_qp(NX, boxed);
  rtoc::OcpQp<double, NX, NU, 0, NH> qp;
  for (Index k = 0; k <= NH; ++k) {
    qp[k].A = dq[k].A; qp[k].B = dq[k].B; qp[k].Q = dq[k].Q; qp[k].R = dq[k].R;
    qp[k].lbu = dq[k].lbu; qp[k].ubu = dq[k].ubu;
  }
  qp.x0 = dq.x0;
  auto solver = std::make_unique<rtoc::RiccatiIpm<double, NX, NU, 0, NH>>();
  run_solver(st, *solver, qp, riccati_flops(NX, NU, NH));
}

#ifdef RTOC_HAVE_SUITESPARSE
void BM_CartPoleBoxed_Cholmod(benchmark::State& st) {
  static const auto qp = cartpole_qp(true);
  static rtoc::OcpQpCholmodIpm<4, 1, 0, 50> solver;
  run_solver(st, solver, qp, riccati_flops(4, 1, 50));
}
void BM_QuadrotorBoxed_Cholmod(benchmark::State& st) {
  static const auto qp = quadrotor_qp(true);
  static rtoc::OcpQpCholmodIpm<12, 4, 0, 20> solver;
  run_solver(st, solver, qp, riccati_flops(12, 4, 20));
}
void BM_Scaling_Cholmod(benchmark::State& st) {
  const int nx = int(st.range(0));
  const bool boxed = st.range(1) != 0;
  const DynQp qp = scaling_qp(nx, boxed);
  rtoc::OcpQpCholmodIpm<rtoc::Dynamic, rtoc::Dynamic, rtoc::Dynamic, rtoc::Dynamic> solver({}, 20, nx, nx / 2, 0);
  run_solver(st, solver, qp, riccati_flops(nx, nx / 2, 20));
}
BENCHMARK(BM_CartPoleBoxed_Cholmod);
BENCHMARK(BM_QuadrotorBoxed_Cholmod);
BENCHMARK(BM_Scaling_Cholmod)->ArgsProduct({{4, 8, 12, 16, 24, 32}, {0, 1}})->ArgNames({"nx", "boxed"});
#endif

BENCHMARK(BM_CartPoleBoxed_Riccati);
BENCHMARK(BM_CartPoleBoxed_RiccatiDynamic);
BENCHMARK(BM_CartPoleBoxed_Dense);
BENCHMARK(BM_CartPoleUnconstrained_Riccati);
BENCHMARK(BM_CartPoleUnconstrained_Resolve);
BENCHMARK(BM_CartPole_RiccatiPass);
BENCHMARK(BM_QuadrotorBoxed_Riccati);
BENCHMARK(BM_QuadrotorBoxed_Dense);
BENCHMARK(BM_QuadrotorUnconstrained_Riccati);
BENCHMARK(BM_QuadrotorUnconstrained_Resolve);
BENCHMARK(BM_Quadrotor_RiccatiPass);
BENCHMARK(BM_Scaling)->ArgsProduct({{4, 8, 12, 16, 24, 32}, {0, 1}})->ArgNames({"nx", "boxed"});
BENCHMARK_TEMPLATE(BM_ScalingFixed, 4)->ArgName("boxed")->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_ScalingFixed, 8)->ArgName("boxed")->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_ScalingFixed, 12)->ArgName("boxed")->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_ScalingFixed, 16)->ArgName("boxed")->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_ScalingFixed, 24)->ArgName("boxed")->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_ScalingFixed, 32)->ArgName("boxed")->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
