// RTI NMPC (rtoc::RtiNmpc) on the reference problems (nmpc/reference_problems.hpp):
// prepare(), feedback() and one full RTI step (prepare + feedback) timed separately inside
// a closed loop on the Rk4 plant, so that every measured QP is a real warm-started tick:
//   cart-pole, N = 20 and 50, |u| <= 10: upright, the cart reference jumping between
//     -0.5 and +0.5 m every 40 ticks (the input bound is active after each jump);
//   quadrotor, N = 20, thrust in [0, 10]: hover target jumping between (0,0,1) and
//     (1,0,1) every 60 ticks.
// Plus one full SQP solve of the cart-pole N = 50 problem from rest at the reference.
// Manual time (steady_clock around the timed phase only); counters: p50/p99/p99.9/max
// of the timed phase over the run (us, from rtoc::LatencyHistogram) and mean QP iterations.
#include <benchmark/benchmark.h>

#include <chrono>

#include <rtoc/core/integrator.hpp>
#include <rtoc/nmpc/reference_problems.hpp>
#include <rtoc/nmpc/rti_nmpc.hpp>
#include <rtoc/rt/latency_histogram.hpp>

namespace {

using rtoc::Index;
using Clock = std::chrono::steady_clock;
constexpr double kPi = 3.14159265358979323846;

enum class Phase { Prepare, Feedback, Step };

void report(benchmark::State& st, const rtoc::LatencyHistogram& h, double qp_iters, double ticks) {
  st.counters["p50_us"] = double(h.percentile(50)) * 1e-3;
  st.counters["p99_us"] = double(h.percentile(99)) * 1e-3;
  st.counters["p999_us"] = double(h.percentile(99.9)) * 1e-3;
  st.counters["max_us"] = double(h.max()) * 1e-3;
  st.counters["qp_iters"] = qp_iters / ticks;
}

// One closed-loop tick: optionally re-target, time the requested phase, apply u0, shift.
template <class Mpc, class Plant, class Retarget>
void closed_loop(benchmark::State& st, Mpc& mpc, Plant& plant, typename Mpc::State x, Phase phase,
                 int period, Retarget&& retarget) {
  rtoc::LatencyHistogram hist;
  typename Mpc::State xn = x;
  double qp_iters = 0, ticks = 0;
  long tick = 0;
  for (auto _ : st) {
    if (tick % period == 0) retarget((tick / period) % 2);
    ++tick;
    const auto t0 = Clock::now();
    Clock::time_point t1, t2;
    rtoc::Status s = rtoc::Status::Success;
    if (phase == Phase::Feedback) {
      s = mpc.prepare();
      t1 = Clock::now();
      s = (s == rtoc::Status::Success) ? mpc.feedback(x).status : s;
      t2 = Clock::now();
    } else if (phase == Phase::Prepare) {
      t1 = t0;
      s = mpc.prepare();
      t2 = Clock::now();
      s = (s == rtoc::Status::Success) ? mpc.feedback(x).status : s;
    } else {
      t1 = t0;
      s = mpc.step(x).status;
      t2 = Clock::now();
    }
    if (s != rtoc::Status::Success) {
      st.SkipWithError(rtoc::to_string(s));
      break;
    }
    const auto dt = std::chrono::duration<double>(t2 - t1).count();
    st.SetIterationTime(dt);
    hist.record(t2 - t1);
    qp_iters += mpc.info().qp_iterations;
    ticks += 1;
    plant.step(x, mpc.u(0), xn);
    x = xn;
    mpc.shift();
  }
  report(st, hist, qp_iters, ticks);
}

template <int N>
void BM_CartPole(benchmark::State& st, Phase phase) {
  using Ocp = rtoc::reference::CartPoleOcp<double>;
  const Eigen::Vector4d up(0, kPi, 0, 0);
  const Ocp ocp = rtoc::reference::cartpole_ocp<double>(up, 10.0);
  rtoc::RtiNmpc<Ocp, N> mpc(ocp);
  mpc.initialize(up, Eigen::Matrix<double, 1, 1>::Zero());
  rtoc::Rk4<rtoc::models::CartPole<double>> plant(rtoc::models::CartPole<double>{}, 0.05);
  closed_loop(st, mpc, plant, up, phase, 40, [&](long side) {
    Eigen::Matrix<double, 5, 1> y;
    y << (side ? 0.5 : -0.5), kPi, 0, 0, 0;
    mpc.ocp().cost.set_reference(0, y);
    mpc.ocp().cost.set_terminal_reference(y.head<4>());
  });
}

void BM_CartPole20(benchmark::State& st, Phase phase) { BM_CartPole<20>(st, phase); }
void BM_CartPole50(benchmark::State& st, Phase phase) { BM_CartPole<50>(st, phase); }

void BM_Quadrotor(benchmark::State& st, Phase phase) {
  using Ocp = rtoc::reference::QuadrotorOcp<double>;
  const rtoc::models::Quadrotor<double> quad;
  const Ocp ocp = rtoc::reference::quadrotor_ocp<double>(Eigen::Vector3d(0, 0, 1));
  rtoc::RtiNmpc<Ocp, 20> mpc(ocp);
  const auto x0 = quad.hover_state(Eigen::Vector3d(0, 0, 1));
  mpc.initialize(x0, quad.hover_input());
  rtoc::Rk4<rtoc::models::Quadrotor<double>> plant(quad, 0.05);
  closed_loop(st, mpc, plant, x0, phase, 60, [&](long side) {
    const auto y = rtoc::reference::quadrotor_reference(quad, Eigen::Vector3d(side ? 1.0 : 0.0, 0, 1));
    mpc.ocp().cost.set_reference(0, y);
    mpc.ocp().cost.set_terminal_reference(y.head<13>());
  });
}

void BM_CartPoleSqp50(benchmark::State& st) {
  using Ocp = rtoc::reference::CartPoleOcp<double>;
  const Eigen::Vector4d up(0, kPi, 0, 0);
  const Ocp ocp = rtoc::reference::cartpole_ocp<double>(Eigen::Vector4d(0.5, kPi, 0, 0), 10.0);
  rtoc::RtiNmpc<Ocp, 50> mpc(ocp);
  double iters = 0, qp = 0, n = 0;
  for (auto _ : st) {
    st.PauseTiming();
    mpc.initialize(up, Eigen::Matrix<double, 1, 1>::Zero());
    st.ResumeTiming();
    const auto& info = mpc.solve(up);
    if (info.status != rtoc::Status::Success) {
      st.SkipWithError(rtoc::to_string(info.status));
      break;
    }
    iters += info.sqp_iterations;
    qp += info.qp_iterations_total;
    n += 1;
  }
  st.counters["sqp_iters"] = iters / n;
  st.counters["qp_iters"] = qp / n;
}

}  // namespace

BENCHMARK_CAPTURE(BM_CartPole20, prepare, Phase::Prepare)->UseManualTime()->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CartPole20, feedback, Phase::Feedback)->UseManualTime()->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CartPole20, rti_step, Phase::Step)->UseManualTime()->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CartPole50, prepare, Phase::Prepare)->UseManualTime()->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CartPole50, feedback, Phase::Feedback)->UseManualTime()->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CartPole50, rti_step, Phase::Step)->UseManualTime()->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Quadrotor, prepare, Phase::Prepare)->UseManualTime()->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Quadrotor, feedback, Phase::Feedback)->UseManualTime()->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Quadrotor, rti_step, Phase::Step)->UseManualTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CartPoleSqp50)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
