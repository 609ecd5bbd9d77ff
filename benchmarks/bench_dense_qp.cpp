// DenseQp::solve and CbfQpFilter::filter over smoothly changing sequences of
// 10,000 warm-started instances, for (nu, m) = (1, 1 + box), (2, 3), (4, 8), (12, 20).
//
// Reported per benchmark:
//   time / iteration   = one pass over the 10,000 ticks (divide by 1e4 for a tick);
//   tick_median_ns, tick_p99_ns, tick_max_ns: per-tick steady_clock timings of one
//     extra pass made before the timed loop (they include ~20 ns of clock overhead);
//   tick_worst_ns, worst_over_median: the work-bound worst tick. Five more timed passes
//     replay the same sequence (so each tick sees the same warm start); a tick's cost is
//     its fastest of the five, which removes preemption and interrupts (a shared machine
//     puts 10-25 ms into single ticks), and tick_worst_ns is the largest such cost, divided
//     by their median in worst_over_median (issue target: <= 5).
//   kkt_max: largest KKT residual over the pass (stationarity, primal, dual,
//     complementarity) -- the accuracy certificate of every tick;
//   iters_mean, iters_max: active-set changes per tick; fails: non-Success ticks.
// GCC 12's AVX-512 headers trip -Wuninitialized on _mm512_undefined_*() under
// -march=native (GCC bug 105593, the -Wmaybe-uninitialized one is already off).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <rtoc/core/types.hpp>
#include <rtoc/models/double_integrator.hpp>
#include <rtoc/models/quadrotor.hpp>
#include <rtoc/qp/dense_qp.hpp>
#include <rtoc/safety/cbf_qp_filter.hpp>
#include <rtoc/safety/control_affine.hpp>

namespace {

constexpr int kTicks = 10000;
constexpr double kInf = std::numeric_limits<double>::infinity();

struct TickStats {
  double median = 0, p99 = 0, max = 0, worst = 0, worst_ratio = 0;
};

template <class Step>
TickStats time_ticks(Step&& step) {
  constexpr int kReplays = 5;
  std::vector<double> t(kTicks), best(kTicks, std::numeric_limits<double>::infinity());
  for (int pass = 0; pass <= kReplays; ++pass) {
    for (int k = 0; k < kTicks; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      step(k);
      const auto t1 = std::chrono::steady_clock::now();
      const double ns = std::chrono::duration<double, std::nano>(t1 - t0).count();
      if (pass == 0)
        t[std::size_t(k)] = ns;
      else
        best[std::size_t(k)] = std::min(best[std::size_t(k)], ns);
    }
  }
  std::sort(t.begin(), t.end());
  std::sort(best.begin(), best.end());
  const double worst = best.back(), best_median = best[kTicks / 2];
  return {t[kTicks / 2], t[std::size_t(kTicks * 0.99)], t.back(), worst, worst / best_median};
}

void report(benchmark::State& st, const TickStats& ts, double kkt, double iters, int iters_max, int fails) {
  st.counters["tick_median_ns"] = ts.median;
  st.counters["tick_p99_ns"] = ts.p99;
  st.counters["tick_max_ns"] = ts.max;
  st.counters["tick_worst_ns"] = ts.worst;
  st.counters["worst_over_median"] = ts.worst_ratio;
  st.counters["kkt_max"] = kkt;
  st.counters["iters_mean"] = iters;
  st.counters["iters_max"] = iters_max;
  st.counters["fails"] = fails;
  st.SetItemsProcessed(st.iterations() * kTicks);
}

// ------------------------------------------------------------------ DenseQp
// A fixed SPD Hessian, a linear cost moving on a smooth curve and constraint rows
// rotating slowly: a few constraints enter and leave the active set along the way.
template <int NV, int NC, bool Box>
void BM_DenseQp(benchmark::State& st) {
  using Qp = rtoc::DenseQp<double, NV, NC>;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> U(-1, 1);
  Eigen::Matrix<double, NV, NV> a = Eigen::Matrix<double, NV, NV>::NullaryExpr([&] { return U(rng); });
  const Eigen::Matrix<double, NV, NV> h = a * a.transpose() + Eigen::Matrix<double, NV, NV>::Identity();
  const Eigen::Matrix<double, NC, NV> c0 = Eigen::Matrix<double, NC, NV>::NullaryExpr([&] { return U(rng); });
  const Eigen::Matrix<double, NC, NV> c1 = Eigen::Matrix<double, NC, NV>::NullaryExpr([&] { return U(rng); });
  const Eigen::Matrix<double, NV, 1> g0 = Eigen::Matrix<double, NV, 1>::NullaryExpr([&] { return 2 * U(rng); });
  const Eigen::Matrix<double, NV, 1> g1 = Eigen::Matrix<double, NV, 1>::NullaryExpr([&] { return 2 * U(rng); });
  Eigen::Matrix<double, NC, 1> lb = Eigen::Matrix<double, NC, 1>::Constant(-kInf);
  const Eigen::Matrix<double, NC, 1> ub = Eigen::Matrix<double, NC, 1>::Constant(1.0);
  const Eigen::Matrix<double, NV, 1> zlb = Eigen::Matrix<double, NV, 1>::Constant(Box ? -1.0 : -kInf);
  const Eigen::Matrix<double, NV, 1> zub = Eigen::Matrix<double, NV, 1>::Constant(Box ? 1.0 : kInf);
  // Precomputed sequence (data generation is not timed).
  std::vector<Eigen::Matrix<double, NV, 1>> gs(kTicks);
  std::vector<Eigen::Matrix<double, NC, NV>> cs(kTicks);
  for (int k = 0; k < kTicks; ++k) {
    const double t = 2 * M_PI * k / kTicks;
    gs[std::size_t(k)] = 3 * (std::cos(3 * t) * g0 + std::sin(5 * t) * g1);
    cs[std::size_t(k)] = c0 + 0.3 * std::sin(2 * t) * c1;
  }
  Qp qp;
  qp.set_hessian(h);
  double kkt = 0, iters = 0;
  int iters_max = 0, fails = 0;
  auto step = [&](int k) {
    const auto& info = qp.solve(gs[std::size_t(k)], cs[std::size_t(k)], lb, ub, zlb, zub);
    benchmark::DoNotOptimize(qp.solution().data());
    return &info;
  };
  for (int k = 0; k < kTicks; ++k) {  // warm-up pass, accuracy and iteration statistics
    const auto* info = step(k);
    fails += info->status != rtoc::Status::Success;
    kkt = std::max({kkt, info->stationarity, info->primal_residual, info->dual_residual, info->complementarity});
    iters += info->iterations;
    iters_max = std::max(iters_max, info->iterations);
  }
  const TickStats ts = time_ticks(step);
  for (auto _ : st)
    for (int k = 0; k < kTicks; ++k) step(k);
  report(st, ts, kkt, iters / kTicks, iters_max, fails);
}

BENCHMARK(BM_DenseQp<1, 1, true>)->Name("DenseQp/nu1_m1+box")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DenseQp<2, 3, false>)->Name("DenseQp/nu2_m3")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DenseQp<4, 8, false>)->Name("DenseQp/nu4_m8")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DenseQp<12, 20, false>)->Name("DenseQp/nu12_m20")->Unit(benchmark::kMicrosecond);

// ------------------------------------------------------------------ CbfQpFilter
// Double integrators in D dimensions (nu = D) with nc HOCBFs: one upper wall per
// axis (m = 1 + box for D = 1), ball obstacles otherwise; the state follows a
// smooth orbit that grazes the safe-set boundaries; u_nom is aggressive.
template <int D, int NCBF>
void BM_Filter(benchmark::State& st) {
  using M = rtoc::models::DoubleIntegrator<double, D>;
  using Sys = rtoc::ControlAffine<M>;
  using F = rtoc::CbfQpFilter<Sys, NCBF>;
  using B = rtoc::Barrier<double, 2 * D>;
  using State = typename M::State;
  using Input = typename M::Input;
  F f{Sys(M{})};
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1, 1);
  if (NCBF == 1) {
    f.add_cbf({B::upper_limit(0, 1.0), 2, rtoc::ClassK<double>::linear(2), rtoc::ClassK<double>::linear(3)});
  } else {
    State w = State::Zero();
    w.template head<D>().setOnes();
    for (int i = 0; i < NCBF; ++i) {
      State c = State::Zero();
      for (int j = 0; j < D; ++j) c(j) = 1.5 * U(rng);
      f.add_cbf({B::ball_obstacle(c, w, 0.3 + 0.1 * std::abs(U(rng))), 2, rtoc::ClassK<double>::linear(2),
                 rtoc::ClassK<double>::linear(3)});
    }
  }
  f.set_input_bounds(Input::Constant(-20), Input::Constant(20));
  std::vector<State> xs(kTicks);
  std::vector<Input> us(kTicks);
  const State p0 = State::NullaryExpr([&] { return U(rng); });
  const State p1 = State::NullaryExpr([&] { return U(rng); });
  for (int k = 0; k < kTicks; ++k) {
    const double t = 2 * M_PI * k / kTicks;
    xs[std::size_t(k)] = 1.2 * (std::cos(4 * t) * p0 + std::sin(4 * t) * p1);
    us[std::size_t(k)] = Input::Constant(15 * std::sin(7 * t)) - 5 * xs[std::size_t(k)].head(D);
  }
  double kkt = 0, iters = 0;
  int iters_max = 0, fails = 0;
  auto step = [&](int k) {
    const auto& info = f.filter(xs[std::size_t(k)], us[std::size_t(k)]);
    benchmark::DoNotOptimize(f.input().data());
    return &info;
  };
  for (int k = 0; k < kTicks; ++k) {
    const auto* info = step(k);
    fails += info->status != rtoc::Status::Success;
    const auto& qi = f.qp().info();
    if (qi.status == rtoc::Status::Success)
      kkt = std::max({kkt, qi.stationarity, qi.primal_residual, qi.dual_residual, qi.complementarity});
    iters += info->qp_iterations;
    iters_max = std::max(iters_max, info->qp_iterations);
  }
  const TickStats ts = time_ticks(step);
  for (auto _ : st)
    for (int k = 0; k < kTicks; ++k) step(k);
  report(st, ts, kkt, iters / kTicks, iters_max, fails);
}

BENCHMARK(BM_Filter<1, 1>)->Name("CbfQpFilter/nu1_m1+box")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Filter<2, 3>)->Name("CbfQpFilter/nu2_m3+box")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Filter<4, 8>)->Name("CbfQpFilter/nu4_m8+box")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Filter<12, 20>)->Name("CbfQpFilter/nu12_m20+box")->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
