// Real-time layer: latency histogram against exact order statistics, the real-time
// setup calls' statuses, and the periodic loop's deadline/overrun accounting.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <random>
#include <thread>
#include <vector>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/rt/fallback.hpp"
#include "rtoc/rt/latency_histogram.hpp"
#include "rtoc/rt/realtime.hpp"

namespace {

using rtoc::LatencyHistogram;
using rtoc::Status;

TEST(LatencyHistogram, BucketsTileTheRangeWithThreeDigitResolution) {
  // Contiguous: bucket i+1 starts right after bucket i ends; each bucket above the
  // exact range is at most 1/1024 of its lower bound wide.
  const std::size_t last = LatencyHistogram::index_of(LatencyHistogram::kMaxValue);
  for (std::size_t i = 0; i < last; ++i) {
    ASSERT_EQ(LatencyHistogram::highest_equivalent(i) + 1, LatencyHistogram::lowest_equivalent(i + 1)) << i;
    const double lo = double(LatencyHistogram::lowest_equivalent(i));
    const double width = double(LatencyHistogram::highest_equivalent(i)) - lo + 1;
    if (i >= LatencyHistogram::kSubBucketCount) {
      ASSERT_LE(width / lo, 1.0 / 1024) << i;
    }
  }
  std::mt19937_64 g(7);
  for (int t = 0; t < 100000; ++t) {
    const std::uint64_t v = g() % (LatencyHistogram::kMaxValue + 1);
    const std::size_t i = LatencyHistogram::index_of(v);
    ASSERT_LE(LatencyHistogram::lowest_equivalent(i), v);
    ASSERT_GE(LatencyHistogram::highest_equivalent(i), v);
  }
  EXPECT_EQ(LatencyHistogram::index_of(2047), 2047u);  // exact below 2^11 ns
}

TEST(LatencyHistogram, PercentilesMatchExactOrderStatistics) {
  // Log-uniform samples from 100 ns to 1 s; exact percentile by sorting, with the same
  // rank rule (nearest rank). The histogram may exceed it by at most one bucket width.
  std::mt19937_64 g(42);
  std::uniform_real_distribution<double> u(std::log(100.0), std::log(1e9));
  LatencyHistogram h;
  std::vector<std::uint64_t> v;
  for (int i = 0; i < 50000; ++i) {
    const auto x = static_cast<std::uint64_t>(std::exp(u(g)));
    v.push_back(x);
    h.record(x);
  }
  std::sort(v.begin(), v.end());
  for (double p : {1.0, 10.0, 50.0, 90.0, 99.0, 99.9, 100.0}) {
    std::uint64_t rank = static_cast<std::uint64_t>(p / 100.0 * double(v.size()) + 0.5);
    rank = std::max<std::uint64_t>(rank, 1);
    const double exact = double(v[rank - 1]);
    const double got = double(h.percentile(p));
    EXPECT_GE(got, exact) << p;
    EXPECT_LE((got - exact) / exact, 1.0 / 1024) << p;
  }
  EXPECT_EQ(h.min(), v.front());
  EXPECT_EQ(h.max(), v.back());
  EXPECT_EQ(h.percentile(100), v.back());
  double sum = 0;
  for (auto x : v) sum += double(x);
  EXPECT_NEAR(h.mean(), sum / double(v.size()), 1e-9 * h.mean());
}

TEST(LatencyHistogram, OverflowMergeResetAndReport) {
  LatencyHistogram a, b;
  a.record(std::chrono::microseconds(5));
  a.record(std::uint64_t(20'000'000'000ull));  // 20 s: clamped to 10 s
  b.record(std::chrono::nanoseconds(-3));      // negative duration counts as 0
  EXPECT_EQ(a.overflows(), 1u);
  EXPECT_EQ(a.max(), LatencyHistogram::kMaxValue);
  a.add(b);
  EXPECT_EQ(a.count(), 3u);
  EXPECT_EQ(a.min(), 0u);
  char buf[256];
  const int n = a.report(buf, sizeof buf);
  ASSERT_GT(n, 0);
  EXPECT_NE(std::strstr(buf, "n=3"), nullptr);
  EXPECT_NE(std::strstr(buf, "p99.9="), nullptr);
  a.reset();
  EXPECT_EQ(a.count(), 0u);
  EXPECT_EQ(a.percentile(50), 0u);
  const LatencyHistogram c = b;  // deep copy
  EXPECT_EQ(c.count(), 1u);
}

TEST(LatencyHistogram, RecordAllocatesNothing) {
  LatencyHistogram h;
  rtoc::testing::AllocationScope scope;
  for (std::uint64_t v = 1; v < 1'000'000'000ull; v = v * 3 + 1) h.record(v);
  h.record(std::chrono::milliseconds(3));
  EXPECT_EQ(scope.allocations(), 0u);
}

TEST(Realtime, OutOfRangeArgumentsAreInvalidInput) {
  EXPECT_EQ(rtoc::set_fifo_priority(0), Status::InvalidInput);
  EXPECT_EQ(rtoc::set_fifo_priority(100), Status::InvalidInput);
  EXPECT_EQ(rtoc::set_cpu_affinity(-1), Status::InvalidInput);
  EXPECT_EQ(rtoc::set_cpu_affinity(1 << 20), Status::InvalidInput);
  EXPECT_EQ(rtoc::prefault(nullptr, 16), Status::InvalidInput);
  std::vector<unsigned char> buf(100000, 1);
  EXPECT_EQ(rtoc::prefault(buf.data(), buf.size()), Status::Success);
  EXPECT_EQ(buf[4096], 1);
  rtoc::prefault_stack<64 * 1024>();
}

// GCC announces AddressSanitizer with __SANITIZE_ADDRESS__, clang through __has_feature.
#if defined(__SANITIZE_ADDRESS__)
#define RTOC_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define RTOC_TEST_ASAN 1
#endif
#endif

// In a child process without privileges (uid nobody when run as root, RLIMIT_RTPRIO
// and RLIMIT_MEMLOCK at 0), the requests must be refused as PermissionDenied.
TEST(Realtime, UnprivilegedRequestsArePermissionDenied) {
#if defined(RTOC_TEST_EMULATED)
  // fork() inside qemu-user can deadlock in the emulator's own threads (seen as a hang of
  // this test under qemu-aarch64); the helpers' Status mapping is the same code on the host.
  GTEST_SKIP() << "fork() under qemu-user emulation";
#endif
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    rlimit zero{0, 0};
    setrlimit(RLIMIT_RTPRIO, &zero);
    setrlimit(RLIMIT_MEMLOCK, &zero);
    if (geteuid() == 0 && setuid(65534) != 0) _exit(10);
    int code = 0;
    if (rtoc::set_fifo_priority(10) != Status::PermissionDenied) code |= 1;
#if !defined(RTOC_TEST_ASAN)
    // (AddressSanitizer intercepts mlockall as a no-op that reports success.)
    if (rtoc::lock_memory() != Status::PermissionDenied) code |= 2;
#endif
    _exit(code);
  }
  int st = 0;
  ASSERT_EQ(waitpid(pid, &st, 0), pid);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 0) << "bit 1: fifo priority, bit 2: mlockall, 10: setuid failed";
}

TEST(Realtime, AffinityToAnAvailableCpuSucceeds) {
  cpu_set_t set;
  CPU_ZERO(&set);
  ASSERT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  int cpu = 0;
  while (!CPU_ISSET(cpu, &set)) ++cpu;
  EXPECT_EQ(rtoc::set_cpu_affinity(cpu), Status::Success);
  ASSERT_EQ(sched_setaffinity(0, sizeof set, &set), 0);  // restore
}

TEST(PeriodicLoop, CountsOverrunsOfADeliberatelySlowCallback) {
  // Period 20 ms; ticks 2 and 4 take 50 ms, so each ends >= 30 ms after its deadline
  // and must be counted as an overrun that skips >= 2 periods. Other ticks do nothing;
  // only a scheduler stall > 20 ms could add an overrun, so the count is bounded below.
  rtoc::PeriodicLoop loop(20'000'000);
  rtoc::LoopStats stats;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(loop.run(6, [](std::uint64_t k) {
              if (k == 2 || k == 4) std::this_thread::sleep_for(std::chrono::milliseconds(50));
              return true;
            }, stats), Status::Success);
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(stats.ticks, 6u);
  EXPECT_GE(stats.overruns, 2u);
  EXPECT_GE(stats.skipped, 4u);
  EXPECT_GE(stats.worst_lateness_ns, 30'000'000);
  // Absolute deadlines: the loop can never be early. 6 ticks of which 2 overran
  // by >= 1.5 periods: at least 5 periods plus the skipped ones elapse.
  EXPECT_GE(elapsed, 0.1);
}

TEST(PeriodicLoop, StopsEarlyAndRejectsBadPeriod) {
  rtoc::PeriodicLoop loop(1'000'000);
  rtoc::LoopStats stats;
  ASSERT_EQ(loop.run(100, [](std::uint64_t k) { return k < 4; }, stats), Status::Success);
  EXPECT_EQ(stats.ticks, 5u);
  rtoc::PeriodicLoop bad(0);
  EXPECT_EQ(bad.run(3, [](std::uint64_t) { return true; }, stats), Status::InvalidInput);
  EXPECT_EQ(stats.ticks, 0u);
}

// ---------------------------------------------------------------- fallback chain

using Euclid2 = rtoc::EuclideanManifold<double, 2>;
using Chain = rtoc::FallbackChain<double, Euclid2, 1>;
using rtoc::FallbackLevel;
using rtoc::FallbackReason;

Chain make_chain(std::int64_t budget_ns = 0, int recovery = 3) {
  Chain::Settings s;
  s.u_min = Chain::Input(-1.0);
  s.u_max = Chain::Input(1.0);
  s.u_last_resort = Chain::Input(5.0);  // clamped to 1 when applied
  s.time_budget_ns = budget_ns;
  s.recovery_ticks = recovery;
  Chain::Gain k;
  k << 1.0, 2.0;
  return Chain(s, k, Chain::State::Zero(), Chain::Input::Zero());
}

struct Script {
  Status status = Status::Success;
  double u = 0.5;
  int sleep_ms = 0;
  Status operator()(const Chain::State&, Chain::Input& out) const {
    if (sleep_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(sleep_ms));
    out(0) = u;
    return status;
  }
};
const auto kValid = [](const Chain::State&) { return true; };
const auto kBrake = [](const Chain::State&, Chain::Input& u) { u(0) = -0.3; };

TEST(FallbackChain, LevelsFollowTheDocumentedConditions) {
  Chain chain = make_chain(2'000'000, 3);
  ASSERT_EQ(chain.status(), Status::Success);
  const Chain::State x(0.1, 0.2);
  Chain::Input u(0.0);
  // Healthy primary: used, clamped to the box.
  auto info = chain.step(x, Script{Status::Success, 5.0}, kValid, kBrake, u);
  EXPECT_EQ(info.level, FallbackLevel::Primary);
  EXPECT_EQ(u(0), 1.0);
  // Non-Success status -> LQR u = u_ref - K (x - x_ref) = -(0.1 + 2 * 0.2) = -0.5.
  info = chain.step(x, Script{Status::Infeasible}, kValid, kBrake, u);
  EXPECT_EQ(info.level, FallbackLevel::Lqr);
  EXPECT_EQ(info.reason, FallbackReason::PrimaryStatus);
  EXPECT_EQ(info.primary_status, Status::Infeasible);
  EXPECT_DOUBLE_EQ(u(0), -0.5);
  // Hysteresis: two healthy ticks still on LQR (Recovering), the third is Primary.
  for (int k = 0; k < 2; ++k) {
    info = chain.step(x, Script{}, kValid, kBrake, u);
    EXPECT_EQ(info.level, FallbackLevel::Lqr);
    EXPECT_EQ(info.reason, FallbackReason::Recovering);
  }
  info = chain.step(x, Script{}, kValid, kBrake, u);
  EXPECT_EQ(info.level, FallbackLevel::Primary);
  EXPECT_EQ(u(0), 0.5);
  // NaN output.
  info = chain.step(x, Script{Status::Success, std::nan("")}, kValid, kBrake, u);
  EXPECT_EQ(info.reason, FallbackReason::NonFinite);
  EXPECT_EQ(info.level, FallbackLevel::Lqr);
  // A primary that takes 5 ms against a 2 ms budget (sleep never returns early).
  info = chain.step(x, Script{Status::Success, 0.5, 5}, kValid, kBrake, u);
  EXPECT_EQ(info.reason, FallbackReason::TimeBudget);
  EXPECT_GE(info.primary_ns, 5'000'000);
  // Invalid state: safe stop, primary not consulted.
  bool called = false;
  auto spy = [&called](const Chain::State&, Chain::Input& out) { called = true; out(0) = 0.0; return Status::Success; };
  info = chain.step(Chain::State(std::nan(""), 0.0), spy, kValid, kBrake, u);
  EXPECT_FALSE(called);
  EXPECT_EQ(info.level, FallbackLevel::SafeStop);
  EXPECT_EQ(info.reason, FallbackReason::StateInvalid);
  EXPECT_DOUBLE_EQ(u(0), -0.3);
  info = chain.step(x, spy, [](const Chain::State& s) { return std::abs(s(0)) < 0.05; }, kBrake, u);
  EXPECT_EQ(info.level, FallbackLevel::SafeStop);
  // LQR overflow (finite state, infinite K x) -> safe stop; a NaN safe stop -> last resort.
  info = chain.step(Chain::State(1e308, 1e308), Script{Status::Infeasible}, kValid, kBrake, u);
  EXPECT_EQ(info.level, FallbackLevel::SafeStop);
  EXPECT_EQ(info.reason, FallbackReason::LqrFailure);
  info = chain.step(Chain::State(std::nan(""), 0.0), Script{}, kValid,
                    [](const Chain::State&, Chain::Input& o) { o(0) = std::nan(""); }, u);
  EXPECT_EQ(info.level, FallbackLevel::LastResort);
  EXPECT_EQ(u(0), 1.0);  // u_last_resort = 5 clamped into [-1, 1]
  // Counters add up.
  std::uint64_t per_level = 0, per_reason = 0;
  for (auto c : info.level_count) per_level += c;
  for (auto c : info.reason_count) per_reason += c;
  EXPECT_EQ(per_level, info.ticks);
  EXPECT_EQ(per_reason, info.ticks);
  EXPECT_GE(info.transitions, 5u);
}

TEST(FallbackChain, InvalidConfigurationAppliesASafeFiniteInput) {
  Chain::Settings s;
  s.u_min = Chain::Input(1.0);
  s.u_max = Chain::Input(-1.0);  // unordered
  s.u_last_resort = Chain::Input(0.0);
  EXPECT_EQ(s.validate(), Status::InvalidInput);
  Chain chain(s, Chain::Gain::Zero(), Chain::State::Zero(), Chain::Input::Zero());
  EXPECT_EQ(chain.status(), Status::InvalidInput);
  Chain::Input u(7.0);
  const auto& info = chain.step(Chain::State::Zero(), Script{}, kValid, kBrake, u);
  EXPECT_EQ(info.level, FallbackLevel::LastResort);
  EXPECT_EQ(u(0), 0.0);
  Chain good = make_chain();
  Chain::Gain bad;
  bad << std::nan(""), 0.0;
  EXPECT_EQ(good.set_lqr(bad, Chain::State::Zero(), Chain::Input::Zero()), Status::InvalidInput);
}

// Property: whatever the primary and the state do, the applied input is finite and in
// the box, and the chain allocates nothing.
TEST(FallbackChain, RandomAbuseAlwaysYieldsBoundedFiniteInputs) {
  using Quad = rtoc::RigidBodyManifold<double>;
  using QChain = rtoc::FallbackChain<double, Quad, 4>;
  QChain::Settings s;
  s.u_min = QChain::Input::Zero();
  s.u_max = QChain::Input::Constant(10.0);
  s.u_last_resort = QChain::Input::Zero();
  s.recovery_ticks = 2;
  QChain::Gain k = QChain::Gain::Constant(0.5);
  QChain::State xref = QChain::State::Zero();
  xref(3) = 1.0;
  QChain chain(s, k, xref, QChain::Input::Constant(3.68));
  ASSERT_EQ(chain.status(), Status::Success);
  std::mt19937 g(3);
  std::uniform_real_distribution<double> wild(-1e6, 1e6);
  const double specials[] = {std::nan(""), HUGE_VAL, -HUGE_VAL, 1e300, -1e-310};
  QChain::Input u = QChain::Input::Zero();
  rtoc::testing::AllocationScope scope;
  for (int t = 0; t < 10000; ++t) {
    QChain::State x = xref;
    for (int i = 0; i < 13; ++i) x(i) += (g() % 4 == 0) ? wild(g) : 0.01 * wild(g) * 1e-6;
    if (g() % 50 == 0) x(g() % 13) = specials[g() % 5];
    const int mode = int(g() % 6);
    auto primary = [&](const QChain::State&, QChain::Input& out) {
      for (int i = 0; i < 4; ++i) out(i) = mode == 3 ? specials[g() % 5] : wild(g);
      return mode == 1 ? Status::Infeasible : (mode == 2 ? Status::MaxIterations : Status::Success);
    };
    auto valid = [&](const QChain::State& s2) { return mode != 4 && std::abs(s2(3)) <= 1e5; };
    auto stop = [&](const QChain::State&, QChain::Input& out) {
      out.setConstant(mode == 5 ? std::nan("") : 1.0);
    };
    const auto& info = chain.step(x, primary, valid, stop, u);
    ASSERT_TRUE(rtoc::all_finite(u)) << t;
    ASSERT_TRUE((u.array() >= 0.0).all() && (u.array() <= 10.0).all()) << t;
    ASSERT_EQ(info.ticks, std::uint64_t(t + 1));
  }
  EXPECT_EQ(scope.allocations(), 0u);
  const auto& info = chain.info();
  for (int l = 0; l < rtoc::kFallbackLevelCount; ++l)
    EXPECT_GT(info.level_count[l], 0u) << rtoc::to_string(static_cast<FallbackLevel>(l));
}

}  // namespace
