#pragma once
/// \file
/// \brief Test support: count heap allocations to prove that a hot path allocates nothing.
///
/// Two sources of heap traffic are counted:
/// 1. every global `operator new` (all standard forms), through replacement
///    operators that one translation unit of the test executable defines with
///    `RTOC_DEFINE_COUNTING_OPERATOR_NEW()`;
/// 2. Eigen's own dynamic-size storage, which calls `std::malloc` directly. When the
///    build defines `EIGEN_RUNTIME_NO_MALLOC` and routes `eigen_assert` to
///    `rtoc::testing::eigen_assert_handler` (rtoc's test targets force-include
///    `tests/support/eigen_config.hpp` for that), an `AllocationScope` forbids
///    Eigen allocations while it lives, and each one Eigen attempts is counted
///    instead of aborting.
///
/// \code
///   RTOC_DEFINE_COUNTING_OPERATOR_NEW();    // once, at namespace scope in one .cpp
///   {
///     rtoc::testing::AllocationScope scope;
///     solver.solve(...);
///     EXPECT_EQ(scope.allocations(), 0u);
///   }
/// \endcode
/// This header must not include Eigen: it is included before Eigen's configuration.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>

namespace rtoc::testing {

/// \brief Process-wide number of counted allocations since program start.
inline std::atomic<std::uint64_t>& allocation_counter() noexcept {
  static std::atomic<std::uint64_t> count{0};
  return count;
}

/// \brief Record one allocation.
inline void note_allocation() noexcept {
  allocation_counter().fetch_add(1, std::memory_order_relaxed);
}

/// \brief Target of `eigen_assert` in test builds: counts Eigen's forbidden heap
/// allocations, and behaves like `assert` (message, abort) for every other check.
inline void eigen_assert_handler(const char* expr, const char* file, int line) noexcept {
  if (std::strstr(expr, "heap allocation is forbidden") != nullptr) {
    note_allocation();
    return;
  }
  std::fprintf(stderr, "%s:%d: Eigen assertion failed: %s\n", file, line, expr);
  std::abort();
}

/// \brief RAII scope; `allocations()` counts allocations since construction.
class AllocationScope {
 public:
  AllocationScope() noexcept : start_(allocation_counter().load(std::memory_order_relaxed)) {
#ifdef EIGEN_RUNTIME_NO_MALLOC
    set_eigen_malloc_allowed(false);
#endif
  }
  ~AllocationScope() {
#ifdef EIGEN_RUNTIME_NO_MALLOC
    set_eigen_malloc_allowed(true);
#endif
  }
  AllocationScope(const AllocationScope&) = delete;
  AllocationScope& operator=(const AllocationScope&) = delete;

  /// Allocations (operator new and, where enabled, Eigen mallocs) since construction.
  std::uint64_t allocations() const noexcept {
    return allocation_counter().load(std::memory_order_relaxed) - start_;
  }

 private:
#ifdef EIGEN_RUNTIME_NO_MALLOC
  static void set_eigen_malloc_allowed(bool allowed);  // defined in eigen_config.hpp
#endif
  std::uint64_t start_;
};

}  // namespace rtoc::testing

/// Defines replacement global `operator new`/`delete` (all standard forms) that
/// count into `rtoc::testing::allocation_counter()`. Use in exactly one TU.
#define RTOC_DEFINE_COUNTING_OPERATOR_NEW()                                                 \
  namespace rtoc::testing::detail {                                                         \
  inline void* counted_alloc(std::size_t n) noexcept {                                      \
    ::rtoc::testing::note_allocation();                                                     \
    return std::malloc(n == 0 ? 1 : n);                                                     \
  }                                                                                         \
  inline void* counted_aligned_alloc(std::size_t n, std::size_t al) noexcept {              \
    ::rtoc::testing::note_allocation();                                                     \
    if (al < sizeof(void*)) al = sizeof(void*);                                             \
    void* p = nullptr;                                                                      \
    if (posix_memalign(&p, al, n == 0 ? al : n) != 0) return nullptr;                       \
    return p;                                                                               \
  }                                                                                         \
  }                                                                                         \
  void* operator new(std::size_t n) {                                                       \
    void* p = ::rtoc::testing::detail::counted_alloc(n);                                    \
    if (!p) std::abort();                                                                   \
    return p;                                                                               \
  }                                                                                         \
  void* operator new[](std::size_t n) { return ::operator new(n); }                         \
  void* operator new(std::size_t n, const std::nothrow_t&) noexcept {                       \
    return ::rtoc::testing::detail::counted_alloc(n);                                       \
  }                                                                                         \
  void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {                     \
    return ::rtoc::testing::detail::counted_alloc(n);                                       \
  }                                                                                         \
  void* operator new(std::size_t n, std::align_val_t al) {                                  \
    void* p = ::rtoc::testing::detail::counted_aligned_alloc(n, std::size_t(al));           \
    if (!p) std::abort();                                                                   \
    return p;                                                                               \
  }                                                                                         \
  void* operator new[](std::size_t n, std::align_val_t al) { return ::operator new(n, al); } \
  void operator delete(void* p) noexcept { std::free(p); }                                  \
  void operator delete[](void* p) noexcept { std::free(p); }                                \
  void operator delete(void* p, std::size_t) noexcept { std::free(p); }                     \
  void operator delete[](void* p, std::size_t) noexcept { std::free(p); }                   \
  void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }                \
  void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }              \
  void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }   \
  void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); } \
  static_assert(true, "")
