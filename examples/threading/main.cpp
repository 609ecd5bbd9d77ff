// The threading model of docs/conventions.md ("Threading"), as a program: solvers, filters,
// chains and integrators are per-thread objects; problem data and models are plain values
// that any number of threads may read at the same time.
//
// One `const Shared` holds the cart-pole reference problem (reference::cartpole_ocp, N = 20,
// dt = 0.05 s, |u| <= 10 N), the model, the LQR gain, the fallback-chain settings and the two
// track-limit CBFs. Each of --threads threads (default 4) builds its own RtiNmpc, FallbackChain,
// CbfQpFilter and Rk4 plant from it -- the constructors copy the shared data while the other
// threads do the same -- and runs its own closed loop for --ticks NMPC ticks (default 200,
// 10 s): the NMPC balances the pole and moves the cart to a per-loop set-point, behind the
// chain (LQR fallback), then the CBF filter keeps |p| <= 1 m at 500 Hz, on an RK4 plant with
// 1 ms sub-steps, a random force on the cart and sensor noise from the loop's own
// std::mt19937_64. Every loop records its trajectory into storage the main thread allocated
// beforehand (one slot per thread, so no two threads write the same memory).
//
// Then the main thread runs the same loops again, one after another. A controller is a
// deterministic function of its inputs, so the two runs must agree bit for bit; the program
// exits with 1 on any mismatch (or a non-finite or fallen loop), else 0.
//
// The ctest example.threading runs it as built; tests/CMakeLists.txt also builds it with
// -fsanitize=thread (ctest example.threading_tsan, TSAN_OPTIONS=halt_on_error=1), where a data
// race -- e.g. two threads sharing one RtiNmpc -- is reported and fails the test.
//
//   example_threading [--threads N] [--ticks T]
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <thread>
#include <vector>

#include <rtoc/core/integrator.hpp>
#include <rtoc/lqr/dare.hpp>
#include <rtoc/models/cartpole.hpp>
#include <rtoc/nmpc/reference_problems.hpp>
#include <rtoc/nmpc/rti_nmpc.hpp>
#include <rtoc/rt/fallback.hpp>
#include <rtoc/safety/barrier.hpp>
#include <rtoc/safety/cbf_qp_filter.hpp>
#include <rtoc/safety/control_affine.hpp>

namespace {

using CartPole = rtoc::models::CartPole<double>;
using State = CartPole::State;
using U1 = CartPole::Input;
using Ocp = rtoc::reference::CartPoleOcp<double>;
using Mpc = rtoc::RtiNmpc<Ocp, 20>;
using Chain = rtoc::FallbackChain<double, rtoc::EuclideanManifold<double, 4>, 1>;
using System = rtoc::ControlAffine<CartPole>;
using Filter = rtoc::CbfQpFilter<System, 2>;
using CbfType = rtoc::Cbf<double, 4>;
constexpr double kPi = 3.14159265358979323846;
constexpr double kUMax = 10.0, kDt = 0.05, kXMax = 1.0;

// Everything the threads share. Built once, then only read (all access is through const&).
struct Shared {
  CartPole model;
  Ocp ocp;
  Chain::Gain k;
  Chain::Settings chain;
  CbfType upper, lower;
  State up;
  rtoc::Status status = rtoc::Status::Success;

  Shared() : ocp(rtoc::reference::cartpole_ocp<double>(State(0, kPi, 0, 0), kUMax, kDt)), up(0, kPi, 0, 0) {
    // The NMPC knows the track: soft |p| <= 0.8 m on the prediction (the CBF enforces 1 m).
    ocp.lbx(0) = ocp.lbx_terminal(0) = -0.8;
    ocp.ubx(0) = ocp.ubx_terminal(0) = 0.8;
    ocp.soft_l1_x(0) = 1e3;
    ocp.soft_l2_x(0) = 1e2;
    // LQR about the upright on the RK4 discretisation at dt, the OCP's stage weights.
    rtoc::Rk4<CartPole> lin(model, kDt);
    Eigen::Matrix4d a;
    Eigen::Vector4d b;
    State xn = State::Zero();
    status = lin.step(up, U1::Zero(), xn, a, b);
    const auto dare = rtoc::solve_dare<double, 4, 1>(a, b, Eigen::Vector4d(10, 10, 1, 1).asDiagonal(), U1(0.01));
    if (status == rtoc::Status::Success) status = dare.status;
    k = dare.K;
    chain.u_min = U1(-kUMax);
    chain.u_max = U1(kUMax);
    chain.u_last_resort = U1(0);
    chain.time_budget_ns = 0;  // no wall-clock budget: the result must not depend on scheduling
    using B = rtoc::Barrier<double, 4>;
    using K = rtoc::ClassK<double>;
    upper = CbfType{B::upper_limit(0, kXMax), 2, K::linear(2), K::linear(4)};
    lower = CbfType{B::lower_limit(0, -kXMax), 2, K::linear(2), K::linear(4)};
    upper.margin = lower.margin = 0.8;  // covers the force and the noise below (tests/soak)
  }
};

// What one loop records per NMPC tick.
struct Sample {
  double x[4];
  double u_chain, u_safe;
  int level;
};

struct LoopResult {
  std::vector<Sample> samples;
  bool finite = true;
  double max_p = 0, max_lean = 0;
  std::uint64_t fallback_ticks = 0;
};

// Bit-for-bit equality of two samples (memcmp per double: -0.0 != 0.0, NaN payloads count).
bool same_bits(const Sample& a, const Sample& b) {
  return std::memcmp(a.x, b.x, sizeof a.x) == 0 && std::memcmp(&a.u_chain, &b.u_chain, sizeof(double)) == 0 &&
         std::memcmp(&a.u_safe, &b.u_safe, sizeof(double)) == 0 && a.level == b.level;
}

// One closed loop. Every mutable object lives in this function; `shared` is only read.
void run_loop(const Shared& shared, int index, int ticks, LoopResult& out) {
  Mpc mpc(shared.ocp);
  Chain chain(shared.chain, shared.k, shared.up, U1::Zero());
  Filter filter{System(shared.model)};
  filter.add_cbf(shared.upper);
  filter.add_cbf(shared.lower);
  filter.set_input_bounds(U1(-kUMax), U1(kUMax));
  rtoc::Rk4<CartPole> plant(shared.model, 1e-3);
  std::mt19937_64 rng(1000 + std::uint64_t(index));
  std::uniform_real_distribution<double> unit(-1.0, 1.0);

  // Per-loop set-point and initial lean, from the loop index.
  const double p_ref = 0.5 * std::sin(1.0 + index);
  State ref = shared.up;
  ref(0) = p_ref;
  Eigen::Matrix<double, 5, 1> y;
  y << ref, 0;
  mpc.ocp().cost.set_reference(0, y);
  mpc.ocp().cost.set_terminal_reference(ref);
  chain.set_lqr(shared.k, ref, U1::Zero());
  State x = shared.up;
  x(1) += 0.1 * std::cos(2.0 + index);
  mpc.initialize(shared.up, U1::Zero());

  const State noise(1e-3, 2e-3, 1e-2, 2e-2);
  auto measure = [&](const State& s) {
    State m = s;
    for (int i = 0; i < 4; ++i) m(i) += noise(i) * unit(rng);
    return m;
  };
  auto primary = [&](const State& xm, U1& u) {
    rtoc::Status s = mpc.prepare();
    if (s == rtoc::Status::Success) s = mpc.feedback(xm).status;
    u = mpc.u(0);
    return s;
  };
  auto valid = [](const State& xm) { return std::abs(xm(0)) < 2 * kXMax && std::abs(xm(1) - kPi) < 1.0; };
  auto brake = [](const State& xm, U1& u) { u(0) = -5 * xm(2); };

  out.samples.clear();  // capacity reserved by the caller
  U1 u = U1::Zero();
  State xn = State::Zero();
  for (int t = 0; t < ticks; ++t) {
    const double d = 0.5 * unit(rng);  // force on the cart [N], held for the tick
    const auto& ci = chain.step(measure(x), primary, valid, brake, u);
    mpc.shift();
    Sample smp{};
    for (int j = 0; j < 25; ++j) {  // the filter at 500 Hz, two 1 ms plant steps each
      filter.filter(measure(x), u);
      const U1 uf = filter.input();
      if (j == 0) smp.u_safe = uf(0);
      for (int s = 0; s < 2; ++s) {
        plant.step(x, U1(uf(0) + d), xn);
        x = xn;
      }
    }
    for (int i = 0; i < 4; ++i) smp.x[i] = x(i);
    smp.u_chain = u(0);
    smp.level = int(ci.level);
    out.samples.push_back(smp);
    out.finite = out.finite && x.allFinite() && u.allFinite();
    out.max_p = std::max(out.max_p, std::abs(x(0)));
    out.max_lean = std::max(out.max_lean, std::abs(x(1) - kPi));
  }
  out.fallback_ticks = chain.info().ticks - chain.info().level_count[0];
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 4, ticks = 200;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--ticks") && i + 1 < argc) ticks = std::atoi(argv[++i]);
  }
  if (threads < 1 || ticks < 1) {
    std::printf("usage: example_threading [--threads N] [--ticks T]\n");
    return 1;
  }
  const Shared shared;
  if (shared.status != rtoc::Status::Success) {
    std::printf("LQR design failed: %s\n", rtoc::to_string(shared.status));
    return 1;
  }

  // Concurrent run: one loop per thread, started together.
  std::vector<LoopResult> concurrent(static_cast<std::size_t>(threads)), sequential(concurrent.size());
  for (auto* set : {&concurrent, &sequential})
    for (auto& r : *set) r.samples.reserve(static_cast<std::size_t>(ticks));
  std::atomic<int> ready{0};
  std::vector<std::thread> pool;
  for (int i = 0; i < threads; ++i)
    pool.emplace_back([&shared, &ready, &concurrent, i, threads, ticks] {
      ready.fetch_add(1);
      while (ready.load() < threads) std::this_thread::yield();  // overlap the loops in time
      run_loop(shared, i, ticks, concurrent[static_cast<std::size_t>(i)]);
    });
  for (auto& th : pool) th.join();

  // Reference run: the same loops, one after another, on this thread.
  for (int i = 0; i < threads; ++i) run_loop(shared, i, ticks, sequential[static_cast<std::size_t>(i)]);

  int failures = 0;
  for (std::size_t i = 0; i < concurrent.size(); ++i) {
    const LoopResult& c = concurrent[i];
    const LoopResult& s = sequential[i];
    std::size_t first_diff = c.samples.size();
    for (std::size_t k = 0; k < c.samples.size() && k < s.samples.size(); ++k)
      if (!same_bits(c.samples[k], s.samples[k])) {
        first_diff = k;
        break;
      }
    const bool same = c.samples.size() == s.samples.size() && first_diff == c.samples.size();
    const bool healthy = c.finite && c.max_lean < 0.5 && c.max_p <= kXMax + 1e-9;
    std::printf("loop %zu: %zu ticks, max |p| = %.4f m, max lean = %.4f rad, %llu fallback ticks: %s%s\n", i,
                c.samples.size(), c.max_p, c.max_lean, static_cast<unsigned long long>(c.fallback_ticks),
                same ? "bit-identical to the single-threaded run" : "DIFFERS from the single-threaded run",
                healthy ? "" : " (UNHEALTHY)");
    if (!same) std::printf("  first difference at tick %zu\n", first_diff);
    failures += !same || !healthy;
  }
  std::printf("%d threads x %d ticks: %s\n", threads, ticks, failures == 0 ? "PASS" : "FAIL");
  return failures == 0 ? 0 : 1;
}
