// Soak tests: the closed loops of the examples run for many control ticks under random
// disturbances and sensor noise (fixed seeds, std::mt19937_64), counting constraint
// violations, fallback activations and non-Success statuses, with one AllocationScope
// around each whole loop: after start-up nothing is allocated, so memory stays flat (the
// change of anonymous resident memory over the loop is printed too, for information).
//
// Ticks per loop: RTOC_SOAK_TICKS (the long mode is RTOC_SOAK_TICKS=1000000); without it
// each loop runs its short default: 20,000 ticks (5,000 for the quadrotor, whose tick costs
// several cart-pole ticks; 300,000 filter ticks for (a')) in an optimised build, 1/8 of that
// under a sanitizer or without NDEBUG, so that the executable stays under 20 s in Release
// and 60 s under ASan. Each test prints one summary line ("[soak] ...") with the ticks,
// violations, fallback ticks per level, non-Success statuses by Status and the p50 / p99 / max
// latency of its controller calls (rtoc::LatencyHistogram). Latencies are reported, never
// asserted, and no loop has a wall-clock budget, so the outcome does not depend on the load.
//
// (a) Cart-pole: RTI-NMPC -> fallback chain -> CBF track-limit filter (examples/cartpole
//     stages 3-4). NMPC: the reference problem (reference::cartpole_ocp, N = 20, dt = 0.05 s,
//     |u| <= 10 N) balancing the pole while the cart tracks a set-point p_ref drawn uniformly
//     in [-0.6, 0.6] m every 4 s, with a soft bound |p| <= 0.8 m on its prediction (without
//     it the NMPC drives into the filter's limit, the filter brakes the cart while the pole
//     leans towards the wall, and the pole falls: seen with set-points up to 0.8 m). Behind
//     it rtoc::FallbackChain: LQR about the upright at p_ref (DARE on the RK4 discretisation
//     at dt, the OCP's stage weights Q = diag(10, 10, 1, 1), R = 0.01), braking safe stop.
//     Below, at 500 Hz on the NMPC's held input: the HOCBF filter of stage 4 (h = x_max -+ p,
//     alpha_1 = 2, alpha_2 = 4, x_max = 1 m, |u| <= 10 N). Plant: the model's RK4, 1 ms steps.
//     Disturbance: a force d on the cart, uniform in [-0.5, 0.5] N (5 % of the actuator
//     range), redrawn every 50 ms. Sensor noise, uniform, on every measurement (NMPC and each
//     filter tick): 1 mm, 2 mrad, 1 cm/s, 0.02 rad/s on (p, theta, pdot, thetadot).
//     Why the track limit holds exactly. With psi_2 = psi_1' + a2 psi_1 = -pdd - (a1 + a2) pdot
//     + a1 a2 h (upper limit; the lower one mirrors it), the filter enforces
//     psi_2(x_meas, u) >= sigma at each sample. The true psi_2 differs from that by at most
//       E_d = d_max / m_c                  (d changes pdd by d / (m_c + m_p sin^2 theta))
//       E_n = L_th n_th + L_w n_w + (a1 + a2) n_v + a1 a2 n_p   (noise; L = |dpdd / d.|)
//       E_s = T (J + (a1 + a2) A + a1 a2 V)   (zero-order hold over T = 2 ms: psi_2 drifts by
//                                              at most |dpsi_2/dt| T; A, J bound |pdd|, |pddd|)
//     with the bounds evaluated in cartpole_margin() from the model's parameters, |u| <= 10 N,
//     |pdot| <= V = 2 m/s and |thetadot| <= 3 rad/s (both asserted along the run). With the
//     CBF margin sigma = E_d + E_n + E_s (Cbf::margin, 0.81 m/s^2) the true psi_2 >= 0 at all
//     times, so {h >= 0, psi_1 >= 0} is forward invariant for the true plant (the comparison
//     lemma twice: psi_1' >= -a2 psi_1, then h' >= -a1 h) -- provided the filter's QP is
//     feasible. It is on the asserted region |theta - pi| <= 0.4 rad: with psi_1 >= 0
//     (pdot <= a1 h) the upper row asks u <= D(theta) (a1 a2 h - (a1 + a2) pdot - sigma) -
//     m_p sin(theta) (l thd^2 + g cos) >= -1.015 (4 h + sigma) - 0.56 >= -9.5 N for
//     h <= 2 x_max, inside |u| <= 10 N, and the two rows together leave
//     D (a1 a2 (h_up + h_lo) - 2 sigma) > 0 room. Asserted: |p| <= x_max after every 1 ms plant
//     step to 1e-9 m (the argument is for the exact flow; RK4's local error, ~1e-15 per step,
//     passes through the two stable first-order comparisons, so its effect on h stays below
//     1e-11 m), filter Success with zero slack on every tick, the region above, the chain
//     never at SafeStop/LastResort, no non-finite input, and that the filter does act. In this
//     loop the NMPC keeps the cart within ~0.7 m by itself (the filter binds on ~1 % of its
//     ticks, as a speed limit near the ends), so (a') stresses the filter alone:
//
// (a') Cart-pole CBF filter against examples/cartpole stage 4's aggressive nominal policy
//     (driving the cart at +-3 m, |u| <= 20 N) with the same force d and noise, from random
//     states of the safe set with the pole free; the margin is recomputed for that region.
//     Unfiltered, run 0 leaves the track (asserted); filtered, |p| <= x_max is asserted as in (a).
//
// (b) Quadrotor: RTI-NMPC set-points under wind (examples/quadrotor stage 1). NMPC: the
//     reference problem (reference::quadrotor_ocp, N = 20, dt = 0.05 s, 0 <= T_i <= 10 N)
//     behind the fallback chain (hover LQR, DARE on the RK4 linearisation at dt, the
//     example's weights), a new hover target every 6 s drawn in [-1, 1]^2 x [0.5, 1.5] m.
//     Plant: the model with the wind as its external_force, rtoc::Rk4 with 5 ms sub-steps; each
//     wind component uniform in [-0.5, 0.5] N, held for 0.1-1 s (tick-aligned). Sensor noise,
//     uniform per component: 2 mm, 2 mrad (applied as a rotation on the manifold), 1 cm/s,
//     0.01 rad/s. Asserted: every Success plan's thrusts inside [0, 10] N to 1e-6 N (the IPM
//     stops at relative residuals of 1e-8 on a problem scaled by 10 N), no non-finite command,
//     the chain never at SafeStop/LastResort, and in the last 3 s of every hold
//     |p_i - target_i| <= the worst-case (l1) deviation of the linearised NMPC law under the
//     wind and the noise, widened by the measured size of the dropped second-order force
//     (see quadrotor_hover_bound() and the bound in the test).
//
// (c) Tube MPC: the double integrator of Mayne, Seron & Rakovic (2005)
//     (reference::DoubleIntegratorTube, examples/tube, tests/tube) with w drawn inside its
//     W = {|w|_inf <= 0.1}: vertices at random, uniform, and an adversary pushing x2 towards
//     its bound, restarting from x0 = (-5, -2) every 250 steps; both nominal initial-state
//     variants. No sensor noise: the theorem assumes the state is measured (noise outside W
//     would void it). Zero violations of x2 <= 2 and |u| <= 1 is the theorem (Mayne et al.
//     2005, Prop. 1 and Thm 1), asserted to 1e-7 (the nominal plan meets its tightened rows to
//     the IPM's 1e-8 relative tolerance), with every QP solved and x - xb_0 in Z on every step.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/core/manifold.hpp"
#include "rtoc/lqr/dare.hpp"
#include "rtoc/lqr/riccati_recursion.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/models/quadrotor.hpp"
#include "rtoc/nmpc/reference_problems.hpp"
#include "rtoc/nmpc/rti_nmpc.hpp"
#include "rtoc/rt/fallback.hpp"
#include "rtoc/rt/latency_histogram.hpp"
#include "rtoc/safety/barrier.hpp"
#include "rtoc/safety/cbf_qp_filter.hpp"
#include "rtoc/safety/control_affine.hpp"
#include "rtoc/tube/mrpi.hpp"
#include "rtoc/tube/reference_problems.hpp"
#include "rtoc/tube/sets.hpp"
#include "rtoc/tube/tube_mpc.hpp"
#include "tube/tube_disturbance.hpp"

namespace {

using rtoc::Status;
using Clock = std::chrono::steady_clock;
constexpr double kPi = 3.14159265358979323846;
constexpr int kStatusCount = 10;  // values of rtoc::Status

// Builds that run several times slower than an optimised one: sanitizers, or no NDEBUG
// (Eigen's own assertions on every access). Their short mode runs 1/8 of the ticks.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__) || !defined(NDEBUG)
constexpr std::uint64_t kSlowBuildDivisor = 8;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
constexpr std::uint64_t kSlowBuildDivisor = 8;
#else
constexpr std::uint64_t kSlowBuildDivisor = 1;
#endif
#else
constexpr std::uint64_t kSlowBuildDivisor = 1;
#endif

// Ticks of one loop: RTOC_SOAK_TICKS when set to a positive integer, else the loop's short
// default `fallback` (divided by kSlowBuildDivisor).
std::uint64_t soak_ticks(std::uint64_t fallback) {
  const char* s = std::getenv("RTOC_SOAK_TICKS");
  if (s != nullptr && *s != '\0') {
    char* end = nullptr;
    const unsigned long long v = std::strtoull(s, &end, 10);
    if (end != nullptr && *end == '\0' && v > 0) return std::uint64_t(v);
  }
  return fallback / kSlowBuildDivisor;
}

std::uint64_t ns_since(Clock::time_point t0) {
  return std::uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count());
}

// Anonymous resident memory [KiB] (heap, stacks; resident minus file-backed pages, which
// grow as code runs for the first time) from /proc/self/statm, 0 where unavailable.
// Reported, not asserted: the allocation counter is the proof.
long rss_kib() {
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (f == nullptr) return 0;
  long pages = 0, resident = 0, file_backed = 0;
  const int n = std::fscanf(f, "%ld %ld %ld", &pages, &resident, &file_backed);
  std::fclose(f);
  return n == 3 ? (resident - file_backed) * (sysconf(_SC_PAGESIZE) / 1024) : 0;
}

struct StatusCounts {
  std::array<std::uint64_t, kStatusCount> n{};
  void add(Status s) { ++n[std::size_t(s)]; }
  std::uint64_t not_success() const {
    std::uint64_t k = 0;
    for (int i = 1; i < kStatusCount; ++i) k += n[std::size_t(i)];
    return k;
  }
  std::string str() const {
    std::string out;
    for (int i = 1; i < kStatusCount; ++i)
      if (n[std::size_t(i)] != 0)
        out += std::string(out.empty() ? "" : ",") + rtoc::to_string(Status(i)) + "=" +
               std::to_string(n[std::size_t(i)]);
    return out.empty() ? "none" : out;
  }
};

// One RTI tick as the loops run it (prepare, then feedback on the measurement), timed into
// `lat` and counted by status.
template <typename Mpc, typename X>
Status timed_rti_tick(Mpc& mpc, const X& xm, rtoc::LatencyHistogram& lat, StatusCounts& counts) {
  const auto t0 = Clock::now();
  Status s = mpc.prepare();
  if (s == Status::Success) s = mpc.feedback(xm).status;
  lat.record(ns_since(t0));
  counts.add(s);
  return s;
}

std::string latency(const char* name, const rtoc::LatencyHistogram& h) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s p50/p99/max=%.1f/%.1f/%.1f us", name, double(h.percentile(50)) * 1e-3,
                double(h.percentile(99)) * 1e-3, double(h.max()) * 1e-3);
  return buf;
}

template <typename Info>
std::string levels(const Info& ci) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "fallback ticks Primary/Lqr/SafeStop/LastResort=%llu/%llu/%llu/%llu",
                static_cast<unsigned long long>(ci.level_count[0]), static_cast<unsigned long long>(ci.level_count[1]),
                static_cast<unsigned long long>(ci.level_count[2]), static_cast<unsigned long long>(ci.level_count[3]));
  return buf;
}

// ====================================================================== (a) cart-pole
using CartPole = rtoc::models::CartPole<double>;
using CpState = CartPole::State;
using U1 = CartPole::Input;

// Robust margin sigma of the HOCBF rows (file comment): bounds of the psi_2 error from the
// disturbance, the noise and the zero-order hold, on the region |theta - pi| <= 0.3 rad,
// |pdot| <= v_max, |thetadot| <= w_max, |u| <= u_max, |d| <= d_max.
struct CartPoleMargin {
  double e_d, e_n, e_s, sigma;
};
CartPoleMargin cartpole_margin(const CartPole& m, double u_max, double d_max, double v_max, double w_max,
                               double a1, double a2, double period, const CpState& noise) {
  const double mc = m.cart_mass, mp = m.pole_mass, l = m.pole_length, g = m.gravity;
  // D(theta) = m_c + m_p sin^2 >= m_c; |sin|, |cos| <= 1 (coarse but safe).
  const double acc = (u_max + d_max + mp * (l * w_max * w_max + g)) / mc;                  // |pdd|
  const double l_th = mp * (l * w_max * w_max + 2 * g) / mc + 2 * mp * acc / mc;           // |dpdd/dtheta|
  const double l_w = 2 * mp * l * w_max / mc;                                              // |dpdd/dthetadot|
  const double thdd = (u_max + d_max + mp * l * w_max * w_max + (mc + mp) * g) / (l * mc);  // |thetadd|
  const double jerk = l_th * w_max + l_w * thdd;                                           // |pddd| (u, d held)
  CartPoleMargin r{};
  r.e_d = d_max / mc;
  r.e_n = l_th * noise(1) + l_w * noise(3) + (a1 + a2) * noise(2) + a1 * a2 * noise(0);
  r.e_s = period * (jerk + (a1 + a2) * acc + a1 * a2 * v_max);
  r.sigma = r.e_d + r.e_n + r.e_s;
  return r;
}

// Lowest value of the upper bound u <= D(theta) (a1 a2 h - (a1 + a2) pdot - sigma) - m_p s (l thd^2
// + g c) that the upper-limit HOCBF row puts on u (the lower row mirrors it), over the set
// {psi_1 >= 0} (pdot <= a1 h, so a1 a2 h - (a1 + a2) pdot >= -a1^2 h), h <= h_max,
// |thetadot| <= w_max, |sin theta| <= sin_max. Above -u_max, the row always admits an input
// inside the box, so the filter's QP stays feasible.
double cbf_row_floor(const CartPole& m, double a1, double h_max, double sigma, double w_max, double sin_max) {
  const double d_max = m.cart_mass + m.pole_mass * sin_max * sin_max;
  return -d_max * (a1 * a1 * h_max + sigma) - m.pole_mass * sin_max * (m.pole_length * w_max * w_max + m.gravity);
}

using TrackFilter = rtoc::CbfQpFilter<rtoc::ControlAffine<CartPole>, 2>;

// examples/cartpole stage 4's track limit |p| <= x_max: two relative-degree-2 CBFs
// h = x_max -+ p with linear class-K gains a1, a2 and the robustness margin sigma, and the
// input box |u| <= u_max. \return the first failing status, else Success
Status add_track_limits(TrackFilter& f, double x_max, double a1, double a2, double sigma, double u_max) {
  using B = rtoc::Barrier<double, 4>;
  using K = rtoc::ClassK<double>;
  rtoc::Cbf<double, 4> upper{B::upper_limit(0, x_max), 2, K::linear(a1), K::linear(a2)};
  rtoc::Cbf<double, 4> lower{B::lower_limit(0, -x_max), 2, K::linear(a1), K::linear(a2)};
  upper.margin = lower.margin = sigma;
  for (const Status st : {f.add_cbf(upper), f.add_cbf(lower), f.set_input_bounds(U1(-u_max), U1(u_max))})
    if (st != Status::Success) return st;
  return Status::Success;
}

TEST(Soak, CartPoleNmpcFallbackCbfTrackLimit) {
  const std::uint64_t ticks = soak_ticks(20000);  // NMPC ticks (20 Hz): 1000 s simulated
  using Ocp = rtoc::reference::CartPoleOcp<double>;
  using Mpc = rtoc::RtiNmpc<Ocp, 20>;
  using Chain = rtoc::FallbackChain<double, rtoc::EuclideanManifold<double, 4>, 1>;
  constexpr double kUMax = 10, kDt = 0.05, kXMax = 1.0, kA1 = 2, kA2 = 4;
  constexpr double kFilterDt = 2e-3, kPlantDt = 1e-3, kDMax = 0.5;
  constexpr double kVMax = 2.0, kWMax = 3.0, kLean = 0.4, kRefMax = 0.6, kSoftTrack = 0.8;
  constexpr int kFilterTicks = 25, kPlantSteps = 2, kHold = 80;  // 25 x 2 ms = 50 ms; 4 s per set-point
  const CpState noise(1e-3, 2e-3, 1e-2, 2e-2);
  const CartPole cp;
  const CpState up(0, kPi, 0, 0);

  const CartPoleMargin mg = cartpole_margin(cp, kUMax, kDMax, kVMax, kWMax, kA1, kA2, kFilterDt, noise);
  ASSERT_GT(cbf_row_floor(cp, kA1, 2 * kXMax, mg.sigma, kWMax, std::sin(kLean)), -kUMax);  // QP feasible

  // LQR fallback about the upright, at the NMPC's period.
  rtoc::Rk4<CartPole> lin(cp, kDt);
  Eigen::Matrix4d a;
  Eigen::Vector4d b;
  CpState xn = CpState::Zero();
  ASSERT_EQ(lin.step(up, U1::Zero(), xn, a, b), Status::Success);
  const auto dare = rtoc::solve_dare<double, 4, 1>(a, b, Eigen::Vector4d(10, 10, 1, 1).asDiagonal(), U1(0.01));
  ASSERT_EQ(dare.status, Status::Success);

  // The reference problem, told about the track: a soft bound |p| <= 0.8 m on the predicted
  // cart (L1 weight 1e3, exact while feasible; L2 1e2), so that the NMPC keeps clear of the
  // filter's limit instead of being braked there with the pole leaning towards the wall.
  Ocp ocp = rtoc::reference::cartpole_ocp<double>(up, kUMax, kDt);
  ocp.lbx(0) = ocp.lbx_terminal(0) = -kSoftTrack;
  ocp.ubx(0) = ocp.ubx_terminal(0) = kSoftTrack;
  ocp.soft_l1_x(0) = 1e3;
  ocp.soft_l2_x(0) = 1e2;
  auto mpc = std::make_unique<Mpc>(ocp);
  ASSERT_EQ(mpc->initialize(up, U1::Zero()), Status::Success);
  Chain::Settings cs;
  cs.u_min = U1(-kUMax);
  cs.u_max = U1(kUMax);
  cs.u_last_resort = U1(0);
  cs.time_budget_ns = 0;  // no wall-clock budget: the run must not depend on the machine's load
  Chain chain(cs, dare.K, up, U1::Zero());
  ASSERT_EQ(chain.status(), Status::Success);

  TrackFilter filter{rtoc::ControlAffine<CartPole>(cp)};
  ASSERT_EQ(add_track_limits(filter, kXMax, kA1, kA2, mg.sigma, kUMax), Status::Success);

  rtoc::Rk4<CartPole> plant(cp, kPlantDt);
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  auto measure = [&](const CpState& x) {
    CpState m = x;
    for (int i = 0; i < 4; ++i) m(i) += noise(i) * unit(rng);
    return m;
  };

  rtoc::LatencyHistogram lat_mpc, lat_filter;
  StatusCounts mpc_status, filter_status;
  std::uint64_t violations = 0, nonfinite = 0, region_exits = 0, intervened = 0, plant_failures = 0;
  double max_p = 0, max_lean = 0, max_v = 0, max_w = 0, max_slack = 0;
  auto primary = [&](const CpState& xm, U1& u) {
    const Status s = timed_rti_tick(*mpc, xm, lat_mpc, mpc_status);
    u = mpc->u(0);
    return s;
  };
  auto valid = [&](const CpState& xm) { return std::abs(xm(0)) < 2 * kXMax && std::abs(xm(1) - kPi) < 1.0; };
  auto brake = [](const CpState& xm, U1& u) { u(0) = -5 * xm(2); };

  CpState x = up;
  U1 u = U1::Zero();
  double d = 0;
  const long rss0 = rss_kib();
  std::uint64_t allocations = 0;
  {
    rtoc::testing::AllocationScope scope;
    for (std::uint64_t t = 0; t < ticks; ++t) {
      if (t % kHold == 0) {  // new set-point for the NMPC and the LQR
        const CpState ref(kRefMax * unit(rng), kPi, 0, 0);
        Eigen::Matrix<double, 5, 1> y;
        y << ref, 0;
        mpc->ocp().cost.set_reference(0, y);
        mpc->ocp().cost.set_terminal_reference(ref);
        chain.set_lqr(dare.K, ref, U1::Zero());
      }
      d = kDMax * unit(rng);
      chain.step(measure(x), primary, valid, brake, u);
      mpc->shift();
      if (!u.allFinite()) ++nonfinite;
      for (int j = 0; j < kFilterTicks; ++j) {
        const auto t0 = Clock::now();
        const auto& fi = filter.filter(measure(x), u);
        lat_filter.record(ns_since(t0));
        filter_status.add(fi.status);
        intervened += fi.active_cbfs > 0;
        max_slack = std::max(max_slack, fi.slack);
        const U1 uf = filter.input();
        if (!uf.allFinite()) ++nonfinite;
        const U1 ud(uf(0) + d);
        for (int s = 0; s < kPlantSteps; ++s) {
          if (plant.step(x, ud, xn) != Status::Success) ++plant_failures;
          else x = xn;
          max_p = std::max(max_p, std::abs(x(0)));
          violations += std::abs(x(0)) > kXMax + 1e-9;
          const double lean = std::abs(x(1) - kPi);
          max_lean = std::max(max_lean, lean);
          max_v = std::max(max_v, std::abs(x(2)));
          max_w = std::max(max_w, std::abs(x(3)));
          region_exits += lean > kLean || std::abs(x(2)) > kVMax || std::abs(x(3)) > kWMax;
        }
      }
    }
    allocations = scope.allocations();
  }
  const auto& ci = chain.info();
  std::printf("[soak] cartpole NMPC+chain+CBF: ticks=%llu (filter %llu) violations=%llu |p|max=%.4f m (x_max %.1f, "
              "sigma %.3f) lean max=%.4f rad |pdot|max=%.3f |thd|max=%.3f CBF active=%llu; %s; NMPC non-Success: %s; "
              "filter non-Success: %s; %s; %s; allocations=%llu anon rss %+ld KiB\n",
              static_cast<unsigned long long>(ticks), static_cast<unsigned long long>(ticks * kFilterTicks),
              static_cast<unsigned long long>(violations), max_p, kXMax, mg.sigma, max_lean, max_v, max_w,
              static_cast<unsigned long long>(intervened), levels(ci).c_str(), mpc_status.str().c_str(),
              filter_status.str().c_str(), latency("NMPC", lat_mpc).c_str(), latency("filter", lat_filter).c_str(),
              static_cast<unsigned long long>(allocations), rss_kib() - rss0);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(nonfinite, 0u);
  EXPECT_EQ(plant_failures, 0u);
  EXPECT_EQ(violations, 0u) << "max |p| = " << max_p;
  EXPECT_EQ(filter_status.not_success(), 0u) << filter_status.str();
  EXPECT_EQ(max_slack, 0.0);  // hard rows: the certified case
  EXPECT_EQ(region_exits, 0u) << "lean " << max_lean << ", |pdot| " << max_v << ", |thd| " << max_w;
  EXPECT_EQ(ci.level_count[2] + ci.level_count[3], 0u);
  EXPECT_EQ(ci.ticks, ticks);
  // The filter is exercised, not idle: the set-points near the ends make it act.
  EXPECT_GT(intervened, 0u);
}

// (a') The filter's guarantee under stress: examples/cartpole stage 4's aggressive nominal
// policy u = 25 (target - p) - 2 pdot + 10 sin(6 t + phase), aimed at +-3 x_max, through the
// same HOCBF filter (inputs |u| <= 20 N as in the example), with the same cart force d and
// sensor noise; runs of 3 s from random states in the safe set (any pole angle, pdot and
// thetadot as in the example). Here the track is what the filter alone defends (its rows bind
// on every tick): run 0 is also flown unfiltered, and leaves the track (asserted, so that the
// test can fail). The margin sigma is recomputed for this region (the free pole:
// |thetadot| <= 14 rad/s, |pdot| <= 3 m/s, both asserted). With the pole free, the a-priori
// feasibility bound of cbf_row_floor() is too coarse to prove anything (the centrifugal term
// alone reaches 10 N), so the premise "the QP is solved" is asserted instead: Success with
// zero slack on every tick. Ticks are filter ticks (500 Hz) here.
TEST(Soak, CartPoleCbfFilterAgainstAggressiveNominal) {
  const std::uint64_t ticks = soak_ticks(300000);  // 200 runs of 1500 filter ticks
  constexpr double kXMax = 1.0, kA1 = 2, kA2 = 4, kUMax = 20, kDMax = 0.5, kDt = 2e-3;
  constexpr double kVMax = 3.0, kWMax = 14.0;
  constexpr int kRun = 1500, kHoldD = 25;  // 3 s per run; d redrawn every 50 ms
  const CpState noise(1e-3, 2e-3, 1e-2, 2e-2);
  const CartPole cp;
  const CartPoleMargin mg = cartpole_margin(cp, kUMax, kDMax, kVMax, kWMax, kA1, kA2, kDt, noise);  // ~1.8 m/s^2

  TrackFilter filter{rtoc::ControlAffine<CartPole>(cp)};
  ASSERT_EQ(add_track_limits(filter, kXMax, kA1, kA2, mg.sigma, kUMax), Status::Success);
  rtoc::Rk4<CartPole> plant(cp, kDt / 2);
  std::mt19937_64 rng(5151);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);

  rtoc::LatencyHistogram lat;
  StatusCounts status;
  std::uint64_t violations = 0, nonfinite = 0, region_exits = 0, intervened = 0, plant_failures = 0, runs = 0;
  double max_p = 0, max_v = 0, max_w = 0, max_slack = 0, max_p_unfiltered = 0;
  CpState x = CpState::Zero(), xn = CpState::Zero(), x0 = CpState::Zero();
  double target = 0, phase = 0, d = 0;
  const long rss0 = rss_kib();
  std::uint64_t allocations = 0;
  {
    rtoc::testing::AllocationScope scope;
    for (std::uint64_t t = 0; t < ticks; ++t) {
      const int k = int(t % kRun);
      if (k == 0) {  // a new run from a random state with h >= 0 and psi_1 >= 0 for both limits
        do {
          x0 << 0.95 * kXMax * unit(rng), kPi * unit(rng), 1.5 * unit(rng), 2 * unit(rng);
        } while (-x0(2) + kA1 * (kXMax - x0(0)) < 0 || x0(2) + kA1 * (x0(0) + kXMax) < 0);
        target = (unit(rng) > 0 ? 3 : -3) * kXMax;
        phase = kPi * unit(rng);
        x = x0;
        ++runs;
        if (t == 0) {  // contrast: run 0 without the filter (same d and noise-free inputs)
          std::mt19937_64 rng_d(99);
          CpState xu = x0;
          for (int j = 0; j < kRun; ++j) {
            if (j % kHoldD == 0) d = kDMax * unit(rng_d);
            const double un = 25 * (target - xu(0)) - 2 * xu(2) + 10 * std::sin(6 * j * kDt + phase);
            const U1 uu(std::clamp(un, -kUMax, kUMax) + d);
            for (int s = 0; s < 2; ++s) {
              plant.step(xu, uu, xn);
              xu = xn;
              max_p_unfiltered = std::max(max_p_unfiltered, std::abs(xu(0)));
            }
          }
        }
      }
      if (k % kHoldD == 0) d = kDMax * unit(rng);
      CpState xm = x;
      for (int i = 0; i < 4; ++i) xm(i) += noise(i) * unit(rng);
      const U1 un(25 * (target - xm(0)) - 2 * xm(2) + 10 * std::sin(6 * k * kDt + phase));
      const auto t0 = Clock::now();
      const auto& fi = filter.filter(xm, un);
      lat.record(ns_since(t0));
      status.add(fi.status);
      intervened += fi.active_cbfs > 0;
      max_slack = std::max(max_slack, fi.slack);
      const U1 uf = filter.input();
      if (!uf.allFinite()) ++nonfinite;
      const U1 ud(uf(0) + d);
      for (int s = 0; s < 2; ++s) {
        if (plant.step(x, ud, xn) != Status::Success) ++plant_failures;
        else x = xn;
        max_p = std::max(max_p, std::abs(x(0)));
        violations += std::abs(x(0)) > kXMax + 1e-9;
        max_v = std::max(max_v, std::abs(x(2)));
        max_w = std::max(max_w, std::abs(x(3)));
        region_exits += std::abs(x(2)) > kVMax || std::abs(x(3)) > kWMax;
      }
    }
    allocations = scope.allocations();
  }
  std::printf("[soak] cartpole CBF vs aggressive nominal: ticks=%llu (%llu runs) violations=%llu |p|max=%.4f m "
              "(x_max %.1f, sigma %.3f; unfiltered run 0: %.3f m) |pdot|max=%.3f |thd|max=%.3f CBF active=%llu; "
              "filter non-Success: %s; %s; allocations=%llu anon rss %+ld KiB\n",
              static_cast<unsigned long long>(ticks), static_cast<unsigned long long>(runs),
              static_cast<unsigned long long>(violations), max_p, kXMax, mg.sigma, max_p_unfiltered, max_v, max_w,
              static_cast<unsigned long long>(intervened), status.str().c_str(), latency("filter", lat).c_str(),
              static_cast<unsigned long long>(allocations), rss_kib() - rss0);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(nonfinite, 0u);
  EXPECT_EQ(plant_failures, 0u);
  EXPECT_EQ(violations, 0u) << "max |p| = " << max_p;
  EXPECT_EQ(status.not_success(), 0u) << status.str();
  EXPECT_EQ(max_slack, 0.0);
  EXPECT_EQ(region_exits, 0u) << "|pdot| " << max_v << ", |thd| " << max_w;
  EXPECT_GT(max_p_unfiltered, kXMax);  // without the filter the same policy leaves the track
  EXPECT_GT(intervened, 0u);
}

// ====================================================================== (b) quadrotor
using Quad = rtoc::models::Quadrotor<double>;
using QState = Quad::State;
using U4 = Quad::Input;
using V3 = Eigen::Vector3d;
using RigidBody = rtoc::RigidBodyManifold<double>;
using Tangent12 = Eigen::Matrix<double, 12, 1>;

// Worst-case hover deviation per position axis of the *linear* MPC law under bounded wind
// and noise: the l1 norm of the closed loop's impulse responses (for x+ = Acl x + E w,
// sup |y| over all |w_i| <= wmax_i is sum_k sum_i |(C Acl^k E)_i| wmax_i, attained by the
// sign-aligned sequence; e.g. Dahleh & Diaz-Bobillo, Control of Uncertain Systems, 1995).
// The law: the reference OCP at hover, linearised (A, B: RK4 at dt in tangent coordinates,
// as the NMPC's QP sees it), its unconstrained first-stage gain K0 from the finite-horizon
// Riccati recursion (lqr/riccati_recursion.hpp) with the OCP's weights mapped to the tangent
// space (T' W T, T = d(x ⊕ dx)/d dx) -- what the RTI-NMPC computes near hover when no
// thrust bound is active. Wind F (world, held over a tick) enters as E = [dt^2/(2m) I; 0;
// dt/m I; 0]; the measurement noise n as -B K0 n. The linearised hover dynamics are a chain
// of four integrators (torque -> rate -> attitude -> velocity -> position), on which RK4 is
// exact, so the RK4 plant with sub-steps and the 50 ms RK4 model agree to first order.
struct QuadrotorHoverBound {
  V3 wind = V3::Zero(), noise = V3::Zero();
  Status status = Status::InvalidInput;
};
QuadrotorHoverBound quadrotor_hover_bound(const Quad& quad, double dt, int horizon, double wind_max,
                                          const Tangent12& noise_max) {
  QuadrotorHoverBound r;
  rtoc::Rk4<Quad> rk(quad, dt);
  Eigen::Matrix<double, 12, 12> a;
  Eigen::Matrix<double, 12, 4> b;
  QState xn = QState::Zero();
  r.status = rk.step_tangent(quad.hover_state(), quad.hover_input(), xn, a, b);
  if (r.status != Status::Success) return r;
  Eigen::Matrix<double, 13, 12> t;
  RigidBody::jacobian_integrate_dx(quad.hover_state(), Tangent12::Zero(), t);
  const Eigen::Matrix<double, 17, 1> w = rtoc::reference::quadrotor_weights<double>();
  const Eigen::Matrix<double, 12, 12> q = t.transpose() * w.head<13>().asDiagonal() * t;  // W_N = W_x too
  const Eigen::Matrix4d rw = w.tail<4>().asDiagonal();
  rtoc::FiniteHorizonLqr<double, 12, 4, rtoc::Dynamic> fh(horizon);
  r.status = fh.solve_time_invariant(a, b, q, rw, Eigen::Matrix<double, 12, 4>::Zero(), q);
  if (r.status != Status::Success) return r;
  const Eigen::Matrix<double, 4, 12> k0 = fh.K(0);
  const Eigen::Matrix<double, 12, 12> acl = a - b * k0, bk = b * k0;
  Eigen::Matrix<double, 12, 3> e = Eigen::Matrix<double, 12, 3>::Zero();
  e.block<3, 3>(0, 0).diagonal().setConstant(dt * dt / (2 * quad.mass));
  e.block<3, 3>(6, 0).diagonal().setConstant(dt / quad.mass);
  Eigen::Matrix<double, 12, 12> m = Eigen::Matrix<double, 12, 12>::Identity();
  for (int k = 0; k < 5000 && m.cwiseAbs().maxCoeff() > 1e-16; ++k) {  // rho(Acl) ~ 0.92: 5000 terms are plenty
    const Eigen::Matrix<double, 12, 3> me = m * e;
    const Eigen::Matrix<double, 12, 12> mn = m * bk;
    for (int i = 0; i < 3; ++i) {
      r.wind(i) += me.row(i).cwiseAbs().sum() * wind_max;
      r.noise(i) += mn.row(i).cwiseAbs().dot(noise_max);
    }
    m = acl * m;
  }
  return r;
}

// Angle between the body z axis and the world z axis (cos = R33 = 1 - 2 (qx^2 + qy^2)).
double tilt(const QState& x) { return std::acos(std::clamp(1 - 2 * (x(4) * x(4) + x(5) * x(5)), -1.0, 1.0)); }

TEST(Soak, QuadrotorNmpcSetpointsUnderWind) {
  const std::uint64_t ticks = soak_ticks(5000);  // NMPC ticks (20 Hz): 250 s simulated
  using Ocp = rtoc::reference::QuadrotorOcp<double>;
  using Mpc = rtoc::RtiNmpc<Ocp, 20>;
  using Chain = rtoc::FallbackChain<double, RigidBody, 4>;
  constexpr double kDt = 0.05, kTMax = 10.0, kSub = 0.005, kWind = 0.5;
  constexpr int kHold = 120, kWindow = 60, kSubSteps = 10;  // 6 s per target, the last 3 s checked
  const Quad quad;
  Tangent12 noise;
  noise << V3::Constant(2e-3), V3::Constant(2e-3), V3::Constant(1e-2), V3::Constant(1e-2);

  const QuadrotorHoverBound hb = quadrotor_hover_bound(quad, kDt, 20, kWind, noise);
  ASSERT_EQ(hb.status, Status::Success);

  // Hover LQR as the chain's fallback (examples/quadrotor: DARE on the RK4 linearisation at dt).
  rtoc::Rk4<Quad> lin(quad, kDt);
  Eigen::Matrix<double, 12, 12> a;
  Eigen::Matrix<double, 12, 4> b;
  QState xn = QState::Zero();
  ASSERT_EQ(lin.step_tangent(quad.hover_state(), quad.hover_input(), xn, a, b), Status::Success);
  Tangent12 qd;
  qd << 100, 100, 100, 10, 10, 10, 1, 1, 1, 0.1, 0.1, 0.1;
  const auto dare = rtoc::solve_dare<double, 12, 4>(a, b, qd.asDiagonal(), 0.01 * Eigen::Matrix4d::Identity());
  ASSERT_EQ(dare.status, Status::Success);

  V3 target(0, 0, 1);
  auto mpc = std::make_unique<Mpc>(rtoc::reference::quadrotor_ocp<double>(target, kDt));
  QState x = quad.hover_state(target);
  ASSERT_EQ(mpc->initialize(x, quad.hover_input()), Status::Success);
  Chain::Settings cs;
  cs.u_min = U4::Zero();
  cs.u_max = U4::Constant(kTMax);
  cs.u_last_resort = quad.hover_input();
  cs.time_budget_ns = 0;  // no wall-clock budget (see the cart-pole loop)
  Chain chain(cs, dare.K, x, quad.hover_input());
  ASSERT_EQ(chain.status(), Status::Success);

  std::mt19937_64 rng(77031);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> hold_ticks(2, 20);  // wind held 0.1 .. 1 s
  rtoc::LatencyHistogram lat;
  StatusCounts mpc_status;
  std::uint64_t thrust_violations = 0, nonfinite = 0, plant_failures = 0;
  // Plant: the model with the wind as its external force, RK4 in kSub sub-steps.
  rtoc::Rk4<Quad> plant(quad, kSub);
  double max_tilt = 0, max_hold_tilt = 0, max_hold_df = 0, min_z = 1e300, worst_thrust = 0;
  V3 max_err = V3::Zero();
  auto primary = [&](const QState& xm, U4& u) {
    const Status s = timed_rti_tick(*mpc, xm, lat, mpc_status);
    u = mpc->u(0);
    if (s == Status::Success) {  // the plan's thrusts must lie in [0, 10] N (to the IPM tolerance)
      const double out = std::max(-u.minCoeff(), u.maxCoeff() - kTMax);
      worst_thrust = std::max(worst_thrust, out);
      thrust_violations += out > 1e-6;
    }
    return s;
  };
  auto valid = [](const QState& xm) { return xm.head<3>().norm() < 20 && xm.segment<3>(7).norm() < 20; };
  auto hover = [&](const QState&, U4& u) { u = quad.hover_input(); };

  V3 wind = V3::Zero();
  int wind_left = 0;
  U4 u = quad.hover_input();
  Tangent12 dn;
  QState xm = x;
  const long rss0 = rss_kib();
  std::uint64_t allocations = 0;
  {
    rtoc::testing::AllocationScope scope;
    for (std::uint64_t t = 0; t < ticks; ++t) {
      if (t % kHold == 0) {
        target = V3(unit(rng), unit(rng), 1 + 0.5 * unit(rng));
        const Eigen::Matrix<double, 17, 1> y = rtoc::reference::quadrotor_reference(quad, target);
        mpc->ocp().cost.set_reference(0, y);
        mpc->ocp().cost.set_terminal_reference(y.head<13>());
        chain.set_lqr(dare.K, quad.hover_state(target), quad.hover_input());
      }
      if (--wind_left <= 0) {
        wind = kWind * V3(unit(rng), unit(rng), unit(rng));
        wind_left = hold_ticks(rng);
      }
      for (int i = 0; i < 12; ++i) dn(i) = noise(i) * unit(rng);
      RigidBody::integrate(x, dn, xm);  // noise on p, v, w; a small rotation on q
      chain.step(xm, primary, valid, hover, u);
      mpc->shift();
      if (!u.allFinite()) ++nonfinite;
      plant.model().external_force = wind;
      for (int s = 0; s < kSubSteps; ++s) {
        if (plant.step(x, u, xn) != Status::Success) ++plant_failures;
        x = xn;
      }
      const double tl = tilt(x);
      max_tilt = std::max(max_tilt, tl);
      min_z = std::min(min_z, x(2));
      if (int(t % kHold) >= kHold - kWindow) {
        const V3 err = (x.head<3>() - target).cwiseAbs();
        max_err = max_err.cwiseMax(err);
        max_hold_tilt = std::max(max_hold_tilt, tl);
        max_hold_df = std::max(max_hold_df, std::abs(u.sum() - quad.mass * quad.gravity));
      }
    }
    allocations = scope.allocations();
  }
  // The bound. The linear model's force on the centre of mass is m g tilt (horizontal) and dF
  // (vertical, dF = sum T - m g); the true one is (m g + dF) R e3. What the linearisation drops
  // is at most F2 = max(m g th^3 / 6 + |dF| th, (m g + |dF|) th^2 / 2) per axis (sin t >= t - t^3/6,
  // 1 - cos t <= t^2/2 for all t), with th, |dF| their maxima in the checked windows: a force
  // on the centre of mass like the wind, so it widens the wind's l1 term by F2 / kWind. Plus
  // 1 mm for what is left of the set-point step after 3 s (the large-angle transient, outside
  // the linear analysis; measured without wind and noise: below 0.05 mm).
  const double mg = quad.mass * quad.gravity, th = max_hold_tilt;
  const double f2 = std::max(mg * th * th * th / 6 + max_hold_df * th, (mg + max_hold_df) * th * th / 2);
  const V3 bound = hb.wind * (1 + f2 / kWind) + hb.noise + V3::Constant(1e-3);
  const auto& ci = chain.info();
  std::printf("[soak] quadrotor NMPC+chain under wind: ticks=%llu thrust violations=%llu (worst %.1e N) hold error "
              "max=(%.4f, %.4f, %.4f) m of bound (%.4f, %.4f, %.4f) (linear wind (%.4f, %.4f, %.4f), "
              "noise (%.4f, %.4f, %.4f), F2 %.3f N), tilt max=%.3f rad (hold %.4f), min z=%.3f m; %s; "
              "NMPC non-Success: %s; %s; allocations=%llu anon rss %+ld KiB\n",
              static_cast<unsigned long long>(ticks), static_cast<unsigned long long>(thrust_violations), worst_thrust,
              max_err(0), max_err(1), max_err(2), bound(0), bound(1), bound(2), hb.wind(0), hb.wind(1), hb.wind(2),
              hb.noise(0), hb.noise(1), hb.noise(2), f2, max_tilt, max_hold_tilt, min_z, levels(ci).c_str(),
              mpc_status.str().c_str(), latency("NMPC", lat).c_str(), static_cast<unsigned long long>(allocations),
              rss_kib() - rss0);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(nonfinite, 0u);
  EXPECT_EQ(plant_failures, 0u);
  EXPECT_EQ(thrust_violations, 0u) << worst_thrust;
  for (int i = 0; i < 3; ++i) EXPECT_LE(max_err(i), bound(i)) << "axis " << i;
  EXPECT_EQ(ci.level_count[2] + ci.level_count[3], 0u);
  EXPECT_EQ(ci.ticks, ticks);
  // The bound is not vacuous: the wind moves the vehicle by a good fraction of it.
  EXPECT_GT(max_err(0), 0.3 * bound(0));
}

// ====================================================================== (c) tube MPC
using V2 = Eigen::Vector2d;

void tube_soak(rtoc::TubeInitialState init, const char* name) {
  const std::uint64_t ticks = soak_ticks(20000);
  const rtoc::reference::DoubleIntegratorTube<double> d;
  const auto mrpi = rtoc::compute_mrpi<double, 2>(d.closed_loop(), d.W, 1e-3);
  ASSERT_EQ(mrpi.status, Status::Success);
  const auto zono = mrpi.set.to_zonotope();
  rtoc::HPolytopeX<double, 2> z(2, 0);
  ASSERT_EQ(rtoc::halfspaces(zono, z), Status::Success);
  rtoc::TubeMpcSettings<double> settings;
  settings.initial_state = init;
  rtoc::TubeMpc<double, 2, 1, 9> mpc(settings);
  ASSERT_EQ(mpc.setup(d.A, d.B, d.Q, d.R, d.X, d.U, zono, d.K, d.P), Status::Success);

  std::mt19937_64 rng(init == rtoc::TubeInitialState::Fixed ? 11 : 12);
  rtoc::LatencyHistogram lat;
  StatusCounts status;
  std::uint64_t violations = 0, outside_tube = 0, fallbacks = 0, retries = 0;
  double max_x2 = -1e300, max_u = 0;
  V2 x = d.x0;
  const long rss0 = rss_kib();
  std::uint64_t allocations = 0;
  {
    rtoc::testing::AllocationScope scope;
    for (std::uint64_t t = 0; t < ticks; ++t) {
      if (t % 250 == 0) {  // the constrained transient from the paper's x0, again and again
        x = d.x0;
        mpc.reset();
      }
      const auto t0 = Clock::now();
      const Status s = mpc.step(x);
      lat.record(ns_since(t0));
      status.add(s);
      fallbacks += mpc.info().fallback;
      retries += mpc.info().retried;
      // The tube: x - xb_0 in Z (Fixed: by induction, Z being RPI; Free: a row of the QP).
      // Tolerance 1e-7 on the facets (normalised rows of size ~0.1-1): the QP meets its rows to 1e-8.
      outside_tube += !z.contains(V2(x - mpc.nominal_state()), 1e-7);
      const double u = mpc.u()(0);
      max_u = std::max(max_u, std::abs(u));
      x = d.A * x + d.B * u + rtoc_test::tube_disturbance(int((t / 250) % 3), t, x, rng);
      max_x2 = std::max(max_x2, x(1));
      violations += (x(1) > 2.0 + 1e-7) || (std::abs(u) > 1.0 + 1e-7);
    }
    allocations = scope.allocations();
  }
  std::printf("[soak] tube MPC (%s): ticks=%llu violations=%llu (max x2=%.6f of 2, max |u|=%.6f of 1), outside Z=%llu, "
              "plan fallbacks=%llu, Free retries=%llu; non-Success: %s; %s; allocations=%llu anon rss %+ld KiB\n",
              name, static_cast<unsigned long long>(ticks), static_cast<unsigned long long>(violations), max_x2, max_u,
              static_cast<unsigned long long>(outside_tube), static_cast<unsigned long long>(fallbacks),
              static_cast<unsigned long long>(retries), status.str().c_str(), latency("step", lat).c_str(),
              static_cast<unsigned long long>(allocations), rss_kib() - rss0);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(violations, 0u);
  EXPECT_EQ(status.not_success(), 0u) << status.str();  // recursive feasibility (Mayne et al. 2005, Thm 1)
  EXPECT_EQ(fallbacks, 0u);
  EXPECT_EQ(outside_tube, 0u);
  EXPECT_GT(max_x2, 1.0);  // the constraint is approached, not avoided by accident
}

TEST(Soak, TubeMpcFixedInitialStateNeverViolates) { tube_soak(rtoc::TubeInitialState::Fixed, "Fixed"); }
TEST(Soak, TubeMpcFreeInitialStateNeverViolates) { tube_soak(rtoc::TubeInitialState::Free, "Free"); }

}  // namespace
