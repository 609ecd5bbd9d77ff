// Entry point and allocation-counting operators shared by every rtoc test executable.
#include <gtest/gtest.h>

#include "rtoc/core/allocation_counter.hpp"

RTOC_DEFINE_COUNTING_OPERATOR_NEW();

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
