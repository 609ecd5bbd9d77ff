// RTI NMPC closed loops on the Rk4 plants, each behind the fallback chain, with the
// feedback latency recorded in a histogram:
//  1. quadrotor (N = 20, dt = 0.05): hover at (0,0,1) -> setpoint (1, 0.5, 1.5) for 4 s,
//     then one lap of a figure-eight (x = 1.5 sin(wt), y = 0.75 sin(2wt), z = 1.5,
//     period 8 s) from time-varying references;
//  2. cart-pole (N = 20, dt = 0.05, |u| <= 10 N): a box-DDP swing-up plan (N = 80) tracked
//     by the NMPC, then 4 s holding upright with three velocity kicks (+1 rad/s, at 0.5,
//     1.5 and 2.5 s).
// Prints one summary line per scenario and the latency report. Exit code 0 only when the
// quadrotor reaches its setpoint (< 5 cm), tracks the figure-eight (RMS < 10 cm), and the
// cart-pole ends upright (|theta - pi| < 0.05 after the kicks).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include <rtoc/core/integrator.hpp>
#include <rtoc/ddp/ilqr.hpp>
#include <rtoc/ddp/quadratic_cost.hpp>
#include <rtoc/lqr/dare.hpp>
#include <rtoc/nmpc/reference_problems.hpp>
#include <rtoc/nmpc/rti_nmpc.hpp>
#include <rtoc/rt/fallback.hpp>
#include <rtoc/rt/latency_histogram.hpp>

namespace {

std::int64_t g_budget_ns = 20'000'000;  // fallback chain's primary budget (--budget-ms)

constexpr double kPi = 3.14159265358979323846;
using Clock = std::chrono::steady_clock;

void print_latency(const char* name, const rtoc::LatencyHistogram& h) {
  char buf[256];
  h.report(buf, sizeof buf);
  std::printf("  %s feedback latency: %s\n", name, buf);
}

// The fallback chain's primary: prepare, then the timed feedback (the latency that matters).
template <class Mpc>
auto mpc_primary(Mpc& mpc, rtoc::LatencyHistogram& latency) {
  return [&mpc, &latency](const typename Mpc::State& xm, typename Mpc::Input& u) {
    rtoc::Status s = mpc.prepare();
    if (s != rtoc::Status::Success) return s;
    const auto t0 = Clock::now();
    s = mpc.feedback(xm).status;
    latency.record(Clock::now() - t0);
    u = mpc.u(0);
    return s;
  };
}

template <class Chain>
void print_fallback(const Chain& chain) {
  const auto& fi = chain.info();
  std::printf("  ticks %llu: primary %llu, lqr %llu, safe stop %llu\n", (unsigned long long)fi.ticks,
              (unsigned long long)fi.level_count[0], (unsigned long long)fi.level_count[1],
              (unsigned long long)fi.level_count[2]);
}

bool quadrotor() {
  using Quad = rtoc::models::Quadrotor<double>;
  using Ocp = rtoc::reference::QuadrotorOcp<double>;
  constexpr int kN = 20;
  const double dt = 0.05;
  const Quad quad;
  Ocp ocp = rtoc::reference::quadrotor_ocp<double>(Eigen::Vector3d(1, 0.5, 1.5));
  ocp.cost.make_time_varying(kN);  // per-stage references for the figure-eight
  rtoc::RtiNmpc<Ocp, kN> mpc(ocp);
  rtoc::Rk4<Quad> plant(quad, dt);
  Quad::State x = quad.hover_state(Eigen::Vector3d(0, 0, 1)), xn = Quad::State::Zero();
  mpc.initialize(x, quad.hover_input());

  // LQR about hover at the current target for the fallback chain.
  const auto hover_gain = [&](const Eigen::Vector3d& p) {
    Eigen::Matrix<double, 12, 12> a;
    Eigen::Matrix<double, 12, 4> b;
    plant.step_tangent(quad.hover_state(p), quad.hover_input(), xn, a, b);
    const Eigen::Matrix<double, 12, 1> q = (Eigen::Matrix<double, 12, 1>() << 100, 100, 100, 10, 10, 10, 1, 1, 1,
                                            0.1, 0.1, 0.1).finished();
    return rtoc::solve_dare<double, 12, 4>(a, b, q.asDiagonal(), 0.01 * Eigen::Matrix4d::Identity());
  };
  const auto dare = hover_gain(Eigen::Vector3d(1, 0.5, 1.5));
  using Chain = rtoc::FallbackChain<double, rtoc::RigidBodyManifold<double>, 4>;
  Chain::Settings cs;
  cs.u_min = Eigen::Vector4d::Zero();
  cs.u_max = Eigen::Vector4d::Constant(10);
  cs.u_last_resort = quad.hover_input();
  cs.time_budget_ns = g_budget_ns;  // 20 ms by default: a missed deadline at 50 Hz falls back
  Chain chain(cs, dare.K, quad.hover_state(Eigen::Vector3d(1, 0.5, 1.5)), quad.hover_input());
  rtoc::LatencyHistogram latency;
  auto primary = mpc_primary(mpc, latency);
  auto valid = [](const Quad::State& xm) { return xm.head<3>().norm() < 20 && xm.segment<3>(7).norm() < 20; };
  auto safe_stop = [&](const Quad::State&, Eigen::Vector4d& u) { u = quad.hover_input(); };

  // Phase 1: setpoint.
  Eigen::Vector4d u;
  for (int t = 0; t < 80; ++t) {
    chain.step(x, primary, valid, safe_stop, u);
    plant.step(x, u, xn);
    x = xn;
    mpc.shift();
  }
  const double setpoint_error = (x.head<3>() - Eigen::Vector3d(1, 0.5, 1.5)).norm();
  std::printf("quadrotor setpoint (1, 0.5, 1.5) after 4 s: error %.4f m, |q| - 1 = %.1e\n", setpoint_error,
              x.segment<4>(3).norm() - 1);

  // Phase 2: figure-eight, one lap; stage k of the tick at time t tracks p(t + k dt).
  const double period = 8.0, w8 = 2 * kPi / period;
  const auto eight = [&](double t) {
    return Eigen::Vector3d(1 + 1.5 * std::sin(w8 * t), 0.5 + 0.75 * std::sin(2 * w8 * t), 1.5);
  };
  double sq = 0;
  int ticks = 0;
  for (int t = 0; t < int(period / dt); ++t) {
    for (int k = 0; k <= kN; ++k) {
      const auto y = rtoc::reference::quadrotor_reference(quad, eight((t + k) * dt));
      if (k < kN) mpc.ocp().cost.set_reference(k, y);
      else mpc.ocp().cost.set_terminal_reference(y.head<13>());
    }
    chain.step(x, primary, valid, safe_stop, u);
    plant.step(x, u, xn);
    x = xn;
    mpc.shift();
    sq += (x.head<3>() - eight((t + 1) * dt)).squaredNorm();
    ++ticks;
  }
  const double rms = std::sqrt(sq / ticks);
  std::printf("quadrotor figure-eight (8 s lap): RMS position error %.4f m\n", rms);
  print_fallback(chain);
  print_latency("quadrotor", latency);
  return setpoint_error < 0.05 && rms < 0.1 && chain.info().level_count[0] == chain.info().ticks;
}

bool cartpole() {
  using CartPole = rtoc::models::CartPole<double>;
  using Ocp = rtoc::reference::CartPoleOcp<double>;
  using U1 = Eigen::Matrix<double, 1, 1>;
  constexpr int kN = 20, kPlan = 80;
  const double dt = 0.05;
  const Eigen::Vector4d up(0, kPi, 0, 0);

  // Swing-up plan by box-DDP on the same discretisation.
  rtoc::QuadraticTrackingCost<double, 4, 1> plan_cost(Eigen::Matrix4d::Zero(), U1::Constant(0.01),
                                                      1e3 * Eigen::Matrix4d::Identity(), up, U1::Zero());
  const auto problem = rtoc::make_ddp_problem(rtoc::Rk4<CartPole>(CartPole{}, dt), plan_cost, U1(-10), U1(10));
  rtoc::IlqrSolver<std::decay_t<decltype(problem)>, kPlan> ddp(problem);
  const auto& di = ddp.solve(Eigen::Vector4d::Zero(), std::vector<U1>(kPlan, U1::Zero()));
  std::printf("cart-pole swing-up plan (box-DDP, N = %d): %s, %d iterations, theta_N - pi = %.1e\n", kPlan,
              rtoc::to_string(di.status), di.iterations, ddp.states().back()(1) - kPi);

  Ocp ocp = rtoc::reference::cartpole_ocp<double>(up, 10.0);
  ocp.cost.make_time_varying(kN);
  rtoc::RtiNmpc<Ocp, kN> mpc(ocp);
  rtoc::Rk4<CartPole> plant(CartPole{}, dt);
  Eigen::Vector4d x = Eigen::Vector4d::Zero(), xn = Eigen::Vector4d::Zero();
  // Warm start: the plan's first N stages.
  for (int k = 0; k <= kN; ++k) mpc.set_guess(k, ddp.states()[size_t(k)], ddp.inputs()[size_t(std::min(k, kN - 1))]);

  Eigen::Matrix4d a;
  Eigen::Vector4d b;
  plant.step(up, U1::Zero(), xn, a, b);
  const auto dare = rtoc::solve_dare<double, 4, 1>(a, b, Eigen::Vector4d(10, 10, 1, 1).asDiagonal(), U1(0.01));
  using Chain = rtoc::FallbackChain<double, rtoc::EuclideanManifold<double, 4>, 1>;
  Chain::Settings cs;
  cs.u_min = U1(-10);
  cs.u_max = U1(10);
  cs.u_last_resort = U1(0);
  cs.time_budget_ns = g_budget_ns;
  Chain chain(cs, dare.K, up, U1::Zero());
  rtoc::LatencyHistogram latency;
  auto primary = mpc_primary(mpc, latency);
  auto valid = [](const Eigen::Vector4d& xm) { return std::abs(xm(0)) < 5 && xm.allFinite(); };
  auto brake = [](const Eigen::Vector4d& xm, U1& u) { u(0) = -5 * xm(2); };

  U1 u;
  double err_track = 0;
  const int swing = kPlan, hold = 80;
  for (int t = 0; t < swing + hold; ++t) {
    for (int k = 0; k <= kN; ++k) {  // reference: the plan, then upright
      const int i = t + k;
      Eigen::Matrix<double, 5, 1> y;
      if (i < kPlan) y << ddp.states()[size_t(i)], ddp.inputs()[size_t(i)];
      else y << up, 0;
      if (k < kN) mpc.ocp().cost.set_reference(k, y);
      else mpc.ocp().cost.set_terminal_reference(y.head<4>());
    }
    chain.step(x, primary, valid, brake, u);
    plant.step(x, u, xn);
    x = xn;
    if (t >= swing && t - swing < 60 && (t - swing) % 20 == 10) x(3) += 1.0;  // kicks: +1 rad/s on the pole
    if (t < swing) err_track = std::max(err_track, std::abs(x(1) - ddp.states()[size_t(t + 1)](1)));
    mpc.shift();
  }
  std::printf("cart-pole NMPC tracking of the plan: max |theta - theta_plan| = %.4f rad; after 4 s with kicks: "
              "|theta - pi| = %.4f, p = %.3f\n",
              err_track, std::abs(x(1) - kPi), x(0));
  print_fallback(chain);
  print_latency("cart-pole", latency);
  return di.status == rtoc::Status::Success && std::abs(x(1) - kPi) < 0.05;
}

}  // namespace

int main(int argc, char** argv) {
  // --budget-ms 0 disables the time budget (emulated or instrumented runs, where wall-clock
  // time says nothing about the target).
  for (int i = 1; i + 1 < argc; ++i)
    if (!std::strcmp(argv[i], "--budget-ms")) g_budget_ns = std::int64_t(std::atof(argv[i + 1]) * 1e6);
  const bool q = quadrotor();
  const bool c = cartpole();
  std::printf("%s\n", q && c ? "nmpc example: OK" : "nmpc example: FAILED");
  return q && c ? 0 : 1;
}
