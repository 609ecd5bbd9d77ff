#pragma once
/// \file
/// \brief Real-time process setup (Linux/POSIX) and a periodic loop with absolute deadlines.
///
/// Each setup call returns a Status instead of failing silently:
/// | call                              | OS mechanism                                 | failure statuses |
/// |-----------------------------------|----------------------------------------------|------------------|
/// | `lock_memory()`                   | `mlockall(MCL_CURRENT | MCL_FUTURE)`         | PermissionDenied (EPERM/ENOMEM: no CAP_IPC_LOCK or RLIMIT_MEMLOCK too small), NumericalFailure otherwise |
/// | `set_fifo_priority(p)`            | `pthread_setschedparam(SCHED_FIFO, p)`       | InvalidInput (p outside [min, max]), PermissionDenied (no CAP_SYS_NICE / RLIMIT_RTPRIO) |
/// | `set_cpu_affinity(cpu)`           | `pthread_setaffinity_np` to one CPU          | InvalidInput (cpu < 0 or not available), PermissionDenied |
/// | `prefault_stack<Bytes>()`         | touches `Bytes` of stack so later use does not page-fault | — |
/// | `prefault(ptr, bytes)`            | touches every page of a buffer (solver workspace) | InvalidInput (null) |
///
/// `PeriodicLoop` sleeps with `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` to
/// absolute deadlines `t0 + k T`, so jitter does not accumulate; a tick whose work
/// ends after its deadline is an overrun, and the next deadline is skipped forward
/// (no burst of catch-up ticks). See docs/deploy.md for the system side
/// (PREEMPT_RT, isolcpus, governor).

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <ctime>

#include "rtoc/core/status.hpp"

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace rtoc {

/// \brief Lock all current and future pages of the process in RAM.
inline Status lock_memory() noexcept {
#if defined(__linux__)
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return Status::Success;
  return (errno == EPERM || errno == ENOMEM) ? Status::PermissionDenied : Status::NumericalFailure;
#else
  return Status::PermissionDenied;
#endif
}

/// \brief Undo lock_memory().
inline Status unlock_memory() noexcept {
#if defined(__linux__)
  return munlockall() == 0 ? Status::Success : Status::PermissionDenied;
#else
  return Status::PermissionDenied;
#endif
}

/// \brief Give the calling thread SCHED_FIFO priority `priority` (1..99 on Linux).
inline Status set_fifo_priority(int priority) noexcept {
#if defined(__linux__)
  if (priority < sched_get_priority_min(SCHED_FIFO) || priority > sched_get_priority_max(SCHED_FIFO))
    return Status::InvalidInput;
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (rc == 0) return Status::Success;
  return rc == EINVAL ? Status::InvalidInput : Status::PermissionDenied;
#else
  (void)priority;
  return Status::PermissionDenied;
#endif
}

/// \brief Return the calling thread to the default time-sharing policy.
inline Status set_normal_priority() noexcept {
#if defined(__linux__)
  sched_param sp{};
  sp.sched_priority = 0;
  return pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp) == 0 ? Status::Success
                                                                       : Status::PermissionDenied;
#else
  return Status::PermissionDenied;
#endif
}

/// \brief Pin the calling thread to CPU `cpu`.
inline Status set_cpu_affinity(int cpu) noexcept {
#if defined(__linux__)
  if (cpu < 0 || cpu >= CPU_SETSIZE) return Status::InvalidInput;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  if (rc == 0) return Status::Success;
  return rc == EINVAL ? Status::InvalidInput : Status::PermissionDenied;
#else
  (void)cpu;
  return Status::PermissionDenied;
#endif
}

/// \brief Touch every page of `[ptr, ptr + bytes)` (writes the bytes it reads back).
inline Status prefault(void* ptr, std::size_t bytes) noexcept {
  if (ptr == nullptr && bytes != 0) return Status::InvalidInput;
  volatile unsigned char* p = static_cast<volatile unsigned char*>(ptr);
  constexpr std::size_t kPage = 4096;
  for (std::size_t i = 0; i < bytes; i += kPage) p[i] = p[i];
  if (bytes != 0) p[bytes - 1] = p[bytes - 1];
  return Status::Success;
}

/// \brief Touch `Bytes` of stack below the caller so that later deep calls do not fault.
template <std::size_t Bytes = 256 * 1024>
inline void prefault_stack() noexcept {
  volatile unsigned char buf[Bytes];
  for (std::size_t i = 0; i < Bytes; i += 4096) buf[i] = 0;
  buf[Bytes - 1] = 0;
  [[maybe_unused]] const unsigned char last = buf[Bytes - 1];  // keeps the writes observable
}

/// \brief Statistics of a PeriodicLoop run.
struct LoopStats {
  std::uint64_t ticks = 0;      ///< callbacks executed
  std::uint64_t overruns = 0;   ///< ticks whose work ended after their deadline
  std::uint64_t skipped = 0;    ///< periods skipped to re-synchronise after overruns
  std::int64_t worst_lateness_ns = 0;  ///< max(end of work - deadline), 0 if never late
};

/// \brief Fixed-rate loop on absolute CLOCK_MONOTONIC deadlines.
class PeriodicLoop {
 public:
  /// \param[in] period_ns period in nanoseconds (> 0)
  explicit PeriodicLoop(std::int64_t period_ns) noexcept : period_ns_(period_ns) {}

  std::int64_t period_ns() const noexcept { return period_ns_; }  ///< period T [ns]

  /// \brief Run `ticks` periods; `fn(k)` is called at the start of tick k and returns
  /// false to stop early. Deadline of tick k: start + (k + 1) T.
  /// \return InvalidInput for a non-positive period, else Success
  template <class Fn>
  Status run(std::uint64_t ticks, Fn&& fn, LoopStats& stats) noexcept(noexcept(fn(std::uint64_t{}))) {
    stats = LoopStats{};
    if (period_ns_ <= 0) return Status::InvalidInput;
    timespec next{};
    clock_gettime(CLOCK_MONOTONIC, &next);
    for (std::uint64_t k = 0; k < ticks; ++k) {
      const bool go_on = fn(k);
      ++stats.ticks;
      advance(next, period_ns_);
      timespec now{};
      clock_gettime(CLOCK_MONOTONIC, &now);
      const std::int64_t late = diff_ns(now, next);
      if (late > 0) {
        ++stats.overruns;
        if (late > stats.worst_lateness_ns) stats.worst_lateness_ns = late;
        // Re-synchronise to the next future deadline instead of bursting.
        const std::int64_t skip = late / period_ns_ + 1;
        advance(next, skip * period_ns_);
        stats.skipped += std::uint64_t(skip);
      }
      if (!go_on) break;
      sleep_until(next);
    }
    return Status::Success;
  }

 private:
  static void advance(timespec& t, std::int64_t ns) noexcept {
    const std::int64_t total = std::int64_t(t.tv_nsec) + ns;
    t.tv_sec += static_cast<time_t>(total / 1'000'000'000);
    t.tv_nsec = static_cast<long>(total % 1'000'000'000);
  }
  static std::int64_t diff_ns(const timespec& a, const timespec& b) noexcept {
    return (std::int64_t(a.tv_sec) - std::int64_t(b.tv_sec)) * 1'000'000'000 +
           (std::int64_t(a.tv_nsec) - std::int64_t(b.tv_nsec));
  }
  static void sleep_until(const timespec& t) noexcept {
#if defined(__linux__)
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr) == EINTR) {
    }
#else
    timespec now{};
    clock_gettime(CLOCK_MONOTONIC, &now);
    const std::int64_t d = diff_ns(t, now);
    if (d > 0) {
      timespec rel{static_cast<time_t>(d / 1'000'000'000), static_cast<long>(d % 1'000'000'000)};
      nanosleep(&rel, nullptr);
    }
#endif
  }

  std::int64_t period_ns_;
};

}  // namespace rtoc
