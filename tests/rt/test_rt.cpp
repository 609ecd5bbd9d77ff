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

// In a child process without privileges (uid nobody when run as root, RLIMIT_RTPRIO
// and RLIMIT_MEMLOCK at 0), the requests must be refused as PermissionDenied.
TEST(Realtime, UnprivilegedRequestsArePermissionDenied) {
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    rlimit zero{0, 0};
    setrlimit(RLIMIT_RTPRIO, &zero);
    setrlimit(RLIMIT_MEMLOCK, &zero);
    if (geteuid() == 0 && setuid(65534) != 0) _exit(10);
    int code = 0;
    if (rtoc::set_fifo_priority(10) != Status::PermissionDenied) code |= 1;
#if !defined(__SANITIZE_ADDRESS__)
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

}  // namespace
