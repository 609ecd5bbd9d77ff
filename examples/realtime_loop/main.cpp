// A real-time control loop: the 13-state quadrotor RTI NMPC (N = 20, 50 ms prediction
// steps) behind the fallback chain, then a CBF-QP altitude floor, at a fixed rate on
// absolute deadlines (PeriodicLoop), against an RK4 plant stepped at the loop period.
// The reference moves from hover at (0, 0, 1) to (1, 0.5, 1.5), then asks for z = 0.2,
// below the floor z >= 0.5 that the CBF filter enforces.
//
//   example_realtime_loop [--rate HZ] [--seconds S] [--no-rt]     (defaults 200 Hz, 3 s)
//
// Prints the real-time setup statuses (PermissionDenied without the capabilities is
// reported, not fatal), then p50/p99/p99.9/max of the solve (prepare + feedback) and of
// the whole cycle, deadline overruns and fallback activations (docs/deploy.md).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include <rtoc/core/integrator.hpp>
#include <rtoc/lqr/dare.hpp>
#include <rtoc/models/quadrotor.hpp>
#include <rtoc/nmpc/reference_problems.hpp>
#include <rtoc/nmpc/rti_nmpc.hpp>
#include <rtoc/rt/fallback.hpp>
#include <rtoc/rt/latency_histogram.hpp>
#include <rtoc/rt/realtime.hpp>
#include <rtoc/safety/barrier.hpp>
#include <rtoc/safety/cbf_qp_filter.hpp>
#include <rtoc/safety/control_affine.hpp>

namespace {
using Clock = std::chrono::steady_clock;

void print_hist(const char* name, const rtoc::LatencyHistogram& h) {
  std::printf("  %-6s p50 %8.1f us  p99 %8.1f us  p99.9 %8.1f us  max %8.1f us\n", name, h.percentile(50) * 1e-3,
              h.percentile(99) * 1e-3, h.percentile(99.9) * 1e-3, double(h.max()) * 1e-3);
}
}  // namespace

int main(int argc, char** argv) {
  double rate = 200, seconds = 3;
  bool rt = true;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--rate") && i + 1 < argc) rate = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--seconds") && i + 1 < argc) seconds = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--no-rt")) rt = false;
  }
  if (!(rate > 0) || !(seconds > 0)) {
    std::printf("usage: example_realtime_loop [--rate HZ] [--seconds S] [--no-rt]\n");
    return 1;
  }
  const double period = 1.0 / rate;

  using Quad = rtoc::models::Quadrotor<double>;
  using Ocp = rtoc::reference::QuadrotorOcp<double>;
  constexpr int kN = 20;
  const Quad quad;
  const Eigen::Vector3d target(1, 0.5, 1.5), low(1, 0.5, 0.2);
  Ocp ocp = rtoc::reference::quadrotor_ocp<double>(target);
  rtoc::RtiNmpc<Ocp, kN> mpc(ocp);
  rtoc::Rk4<Quad> plant(quad, period);
  Quad::State x = quad.hover_state(Eigen::Vector3d(0, 0, 1)), xn = Quad::State::Zero();
  mpc.initialize(x, quad.hover_input());

  // Fallback chain: LQR about hover at the target, safe stop = hover thrust.
  rtoc::Rk4<Quad> lin(quad, 0.05);
  Eigen::Matrix<double, 12, 12> a;
  Eigen::Matrix<double, 12, 4> b;
  lin.step_tangent(quad.hover_state(target), quad.hover_input(), xn, a, b);
  const Eigen::Matrix<double, 12, 1> qd =
      (Eigen::Matrix<double, 12, 1>() << 100, 100, 100, 10, 10, 10, 1, 1, 1, 0.1, 0.1, 0.1).finished();
  const auto dare = rtoc::solve_dare<double, 12, 4>(a, b, qd.asDiagonal(), 0.01 * Eigen::Matrix4d::Identity());
  using Chain = rtoc::FallbackChain<double, rtoc::RigidBodyManifold<double>, 4>;
  Chain::Settings cs;
  cs.u_min = Eigen::Vector4d::Zero();
  cs.u_max = Eigen::Vector4d::Constant(10);
  cs.u_last_resort = quad.hover_input();
  cs.time_budget_ns = std::int64_t(0.8 * period * 1e9);  // a solve using 80 % of the period falls back
  Chain chain(cs, dare.K, quad.hover_state(target), quad.hover_input());

  // CBF altitude floor z >= 0.5 (relative degree 2 in the thrusts).
  using Affine = rtoc::ControlAffine<Quad>;
  rtoc::CbfQpFilter<Affine, 1> filter{Affine(quad)};
  filter.add_cbf({rtoc::Barrier<double, 13>::lower_limit(2, 0.5), 2, rtoc::ClassK<double>::linear(4),
                  rtoc::ClassK<double>::linear(4)});
  filter.set_input_bounds(Eigen::Vector4d::Zero(), Eigen::Vector4d::Constant(10));

  rtoc::LatencyHistogram solve_hist, cycle_hist;
  auto primary = [&](const Quad::State& xm, Eigen::Vector4d& u) {
    const auto t0 = Clock::now();
    rtoc::Status s = mpc.prepare();
    if (s == rtoc::Status::Success) s = mpc.feedback(xm).status;
    solve_hist.record(Clock::now() - t0);
    u = mpc.u(0);
    return s;
  };
  auto valid = [](const Quad::State& xm) { return xm.head<3>().norm() < 20 && xm.segment<3>(7).norm() < 20; };
  auto safe_stop = [&](const Quad::State&, Eigen::Vector4d& u) { u = quad.hover_input(); };

  // Warm up (first solves touch every buffer), then the real-time setup.
  Eigen::Vector4d u;
  for (int i = 0; i < 3; ++i) chain.step(x, primary, valid, safe_stop, u);
  solve_hist.reset();
  if (rt) {
    rtoc::prefault_stack();
    std::printf("lock_memory: %s, set_cpu_affinity(0): %s, set_fifo_priority(80): %s\n",
                rtoc::to_string(rtoc::lock_memory()), rtoc::to_string(rtoc::set_cpu_affinity(0)),
                rtoc::to_string(rtoc::set_fifo_priority(80)));
  }

  const std::uint64_t ticks = std::uint64_t(seconds * rate);
  const Eigen::Matrix<double, 17, 1> y_low = rtoc::reference::quadrotor_reference(quad, low);
  double min_z = 1e300;
  int cbf_active = 0, cbf_fail = 0;
  rtoc::LoopStats stats;
  rtoc::PeriodicLoop loop(std::int64_t(period * 1e9));
  loop.run(
      ticks,
      [&](std::uint64_t k) {
        const auto t0 = Clock::now();
        if (k == ticks / 2) {
          mpc.ocp().cost.set_reference(0, y_low);  // constant reference: all stages
          mpc.ocp().cost.set_terminal_reference(y_low.head<13>());
        }
        chain.step(x, primary, valid, safe_stop, u);
        const auto& fi = filter.filter(x, u);
        if (fi.status == rtoc::Status::Success) {
          cbf_active += (filter.input() - u).norm() > 1e-9;
          u = filter.input();
        } else {
          ++cbf_fail;  // keep the chain's input
        }
        plant.step(x, u, xn);
        x = xn;
        min_z = std::min(min_z, x(2));
        cycle_hist.record(Clock::now() - t0);
        return true;
      },
      stats);
  if (rt) rtoc::set_normal_priority();

  const auto& fi = chain.info();
  std::printf("%.0f Hz for %.1f s: %llu ticks, %llu overruns (worst %.1f us late), %llu periods skipped\n", rate,
              seconds, (unsigned long long)stats.ticks, (unsigned long long)stats.overruns,
              double(stats.worst_lateness_ns) * 1e-3, (unsigned long long)stats.skipped);
  print_hist("solve", solve_hist);
  print_hist("cycle", cycle_hist);
  std::printf("  fallback chain: primary %llu, lqr %llu, safe stop %llu; CBF modified %d ticks, failed %d\n",
              (unsigned long long)fi.level_count[0], (unsigned long long)fi.level_count[1],
              (unsigned long long)fi.level_count[2], cbf_active, cbf_fail);
  std::printf("  final position (%.3f, %.3f, %.3f), lowest altitude %.3f m (floor 0.5, reference 0.2 after %.1f s)\n",
              x(0), x(1), x(2), min_z, seconds / 2);
  return (min_z >= 0.5 - 1e-3 && x.head<3>().allFinite()) ? 0 : 2;
}
