// Tube module: compute_mrpi against the state size (box W) and against the number of facets
// of a half-space W (every support value an LP), one DenseLp support query, and one
// TubeMpc::step in closed loop for the double integrator (Fixed and Free nominal initial
// state) and the linearised cart-pole. Counters report s, alpha and QP iterations so that a
// time is never quoted without what was computed.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include <rtoc/core/integrator.hpp>
#include <rtoc/lqr/dare.hpp>
#include <rtoc/models/cartpole.hpp>
#include <rtoc/tube/lp.hpp>
#include <rtoc/tube/mrpi.hpp>
#include <rtoc/tube/reference_problems.hpp>
#include <rtoc/tube/sets.hpp>
#include <rtoc/tube/tube_mpc.hpp>

namespace {

using MatX = Eigen::MatrixXd;
using VecX = Eigen::VectorXd;

MatX random_stable(int n, double radius) {
  std::mt19937 gen(unsigned(100 + n));
  std::normal_distribution<double> nd;
  MatX a(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) a(i, j) = nd(gen);
  return a * (radius / rtoc::spectral_radius(a));
}

// Random bounded polytope with p facets around the origin: the 2n box faces plus random unit normals.
rtoc::HPolytopeX<double, rtoc::Dynamic> random_polytope(int n, int p) {
  std::mt19937 gen(unsigned(7 + p));
  std::normal_distribution<double> nd;
  std::uniform_real_distribution<double> ud(0.05, 0.1);
  MatX f(p, n);
  VecX g(p);
  for (int i = 0; i < p; ++i) {
    for (int j = 0; j < n; ++j) f(i, j) = nd(gen);
    f.row(i).normalize();
    g(i) = ud(gen);
  }
  f.topRows(n) = MatX::Identity(n, n);
  f.middleRows(n, n) = -MatX::Identity(n, n);
  g.head(2 * n).setConstant(0.1);
  return rtoc::HPolytopeX<double, rtoc::Dynamic>(f, g);
}

void BM_Mrpi_BoxW_StateSize(benchmark::State& state) {
  const int n = int(state.range(0));
  const MatX ak = random_stable(n, 0.7);
  rtoc::Box<double, rtoc::Dynamic> w(VecX::Zero(n), VecX::Constant(n, 0.1));
  int s = 0;
  double alpha = 0;
  for (auto _ : state) {
    auto r = rtoc::compute_mrpi<double, rtoc::Dynamic>(ak, w, 1e-3);
    benchmark::DoNotOptimize(r.alpha);
    s = r.s;
    alpha = r.alpha;
  }
  state.counters["s"] = s;
  state.counters["alpha"] = alpha;
}
BENCHMARK(BM_Mrpi_BoxW_StateSize)->DenseRange(2, 12, 2)->Unit(benchmark::kMicrosecond);

void BM_Mrpi_HPolytopeW_Facets(benchmark::State& state) {
  const int n = 4, p = int(state.range(0));
  const MatX ak = random_stable(n, 0.7);
  const auto w = random_polytope(n, p);
  int s = 0;
  for (auto _ : state) {
    auto r = rtoc::compute_mrpi<double, rtoc::Dynamic>(ak, w, 1e-3);
    benchmark::DoNotOptimize(r.alpha);
    s = r.s;
  }
  state.counters["s"] = s;
}
BENCHMARK(BM_Mrpi_HPolytopeW_Facets)->Arg(8)->Arg(16)->Arg(32)->Arg(64)->Unit(benchmark::kMillisecond);

// One support value of a 4-state, 16-facet polytope: one DenseLp solve, fixed sizes
// (allocation-free) and Dynamic (the LP inside HPolytope).
template <int NV, int NC>
void BM_DenseLpSupport_4x16(benchmark::State& state) {
  const auto pd = random_polytope(4, 16);
  const Eigen::Matrix<double, NC, NV> f = pd.F;
  const Eigen::Matrix<double, NC, 1> g = pd.g;
  rtoc::DenseLp<double, NV, NC> lp({}, 4, 16);
  Eigen::Matrix<double, NV, 1> a(4);
  a << 0.3, -0.5, 0.7, 0.1;
  int iters = 0, calls = 0;
  for (auto _ : state) {
    a = Eigen::Matrix<double, NV, 1>((Eigen::Vector4d() << a(3), a(0), a(1), a(2)).finished());
    const auto& info = lp.solve(-a, f, g);
    benchmark::DoNotOptimize(info.objective);
    iters += info.iterations;
    ++calls;
  }
  state.counters["iterations"] = double(iters) / calls;
}
BENCHMARK_TEMPLATE(BM_DenseLpSupport_4x16, 4, 16);
BENCHMARK_TEMPLATE(BM_DenseLpSupport_4x16, rtoc::Dynamic, rtoc::Dynamic);

// Closed loop from x0 = (-5, -2) with random-vertex disturbances, restarted every 40 steps
// so that the timing covers transients (constraints active) and the steady state.
void BM_TubeMpcStep_DoubleIntegrator(benchmark::State& state) {
  const rtoc::reference::DoubleIntegratorTube<double> d;
  const auto mrpi = rtoc::compute_mrpi<double, 2>(d.closed_loop(), d.W, 1e-3);
  rtoc::TubeMpcSettings<double> settings;
  settings.initial_state = state.range(0) ? rtoc::TubeInitialState::Free : rtoc::TubeInitialState::Fixed;
  rtoc::TubeMpc<double, 2, 1, 9> mpc(settings);
  mpc.setup(d.A, d.B, d.Q, d.R, d.X, d.U, mrpi.set.to_zonotope(), d.K, d.P);
  std::mt19937 gen(1);
  std::bernoulli_distribution coin(0.5);
  Eigen::Vector2d x(-5, -2);
  int t = 0;
  long iters = 0, steps = 0;
  for (auto _ : state) {
    if (t++ % 40 == 0) {
      x << -5, -2;
      mpc.reset();
    }
    mpc.step(x);
    iters += mpc.info().qp_iterations;
    ++steps;
    x = d.A * x + d.B * mpc.u() + Eigen::Vector2d(coin(gen) ? 0.1 : -0.1, coin(gen) ? 0.1 : -0.1);
  }
  state.counters["qp_iter"] = double(iters) / double(steps);
  state.counters["general_rows"] = double(mpc.general_rows());
  state.SetLabel(state.range(0) ? "Free" : "Fixed");
}
BENCHMARK(BM_TubeMpcStep_DoubleIntegrator)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_TubeMpcStep_CartPole(benchmark::State& state) {
  using CP = rtoc::models::CartPole<double>;
  rtoc::Rk4<CP> rk(CP{}, 0.05);
  Eigen::Vector4d xu(0, M_PI, 0, 0), xn = Eigen::Vector4d::Zero();
  Eigen::Matrix4d a = Eigen::Matrix4d::Zero();
  Eigen::Vector4d b = Eigen::Vector4d::Zero();
  rk.step(xu, Eigen::Matrix<double, 1, 1>::Zero(), xn, a, b);
  const Eigen::Matrix4d q = Eigen::Vector4d(10, 10, 1, 1).asDiagonal();
  const Eigen::Matrix<double, 1, 1> r(0.1);
  const auto dare = rtoc::solve_dare<double, 4, 1>(a, b, q, r);
  const Eigen::RowVector4d k = -dare.K;
  rtoc::Box<double, 4> w(Eigen::Vector4d::Zero(), Eigen::Vector4d(1e-4, 1e-4, 2e-3, 4e-3));
  const auto mrpi = rtoc::compute_mrpi<double, 4>(Eigen::Matrix4d(a + b * k), w, 1e-4);
  rtoc::HPolytope<double, 4, 2> xs(4, 2);
  xs.F << 1, 0, 0, 0, -1, 0, 0, 0;
  xs.g << 0.5, 0.5;
  rtoc::HPolytope<double, 1, 2> us(1, 2);
  us.F << 1, -1;
  us.g << 8, 8;
  rtoc::TubeMpc<double, 4, 1, 20> mpc;
  mpc.setup(a, b, q, r, xs, us, mrpi.set, k, dare.P);
  std::mt19937 gen(2);
  std::bernoulli_distribution coin(0.5);
  std::uniform_real_distribution<double> start(-1, 1);
  Eigen::Vector4d e = Eigen::Vector4d::Zero();
  int t = 0;
  long iters = 0, steps = 0;
  for (auto _ : state) {
    if (t++ % 100 == 0) {
      e << 0.3 * start(gen), 0.1 * start(gen), 0.2 * start(gen), 0.2 * start(gen);
      mpc.reset();
    }
    mpc.step(e);
    iters += mpc.info().qp_iterations;
    ++steps;
    Eigen::Vector4d wv;
    for (int i = 0; i < 4; ++i) wv(i) = coin(gen) ? w.radius(i) : -w.radius(i);
    e = a * e + b * mpc.u() + wv;
  }
  state.counters["qp_iter"] = double(iters) / double(steps);
  state.counters["general_rows"] = double(mpc.general_rows());
  state.counters["mrpi_s"] = mrpi.s;
}
BENCHMARK(BM_TubeMpcStep_CartPole)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
