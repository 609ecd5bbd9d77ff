#pragma once
// Force-included (-include) into every rtoc test translation unit, before Eigen.
// Makes Eigen's dynamic-size heap allocations visible to rtoc::testing::AllocationScope:
// EIGEN_RUNTIME_NO_MALLOC lets the scope forbid them, and eigen_assert is routed to a
// handler that counts a forbidden allocation instead of aborting. All other Eigen
// assertions stay active (also in Release test builds) and abort with a message.
#define EIGEN_RUNTIME_NO_MALLOC
#include "rtoc/core/allocation_counter.hpp"
#define eigen_assert(x) \
  ((x) ? static_cast<void>(0) : ::rtoc::testing::eigen_assert_handler(#x, __FILE__, __LINE__))
#include <Eigen/Core>

inline void rtoc::testing::AllocationScope::set_eigen_malloc_allowed(bool allowed) {
  Eigen::internal::set_is_malloc_allowed(allowed);
}
