// Core: Status, checks, linear-algebra helpers, allocation counter.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <string>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/core/checks.hpp"
#include "rtoc/core/linalg.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/core/version.hpp"

namespace {

using rtoc::Status;

TEST(Status, EveryValueHasADistinctName) {
  const Status all[] = {Status::Success,        Status::MaxIterations,   Status::MinStepReached,
                        Status::NotPositiveDefinite, Status::Infeasible, Status::InvalidInput,
                        Status::NotStabilizable, Status::NumericalFailure, Status::PermissionDenied,
                        Status::Unbounded};
  for (std::size_t i = 0; i < std::size(all); ++i) {
    EXPECT_STRNE(rtoc::to_string(all[i]), "Unknown");
    for (std::size_t j = 0; j < i; ++j) EXPECT_STRNE(rtoc::to_string(all[i]), rtoc::to_string(all[j]));
  }
  EXPECT_TRUE(rtoc::ok(Status::Success));
  EXPECT_FALSE(rtoc::ok(Status::MaxIterations));
}

TEST(Version, MatchesMacros) {
  const std::string s = std::to_string(RTOC_VERSION_MAJOR) + "." + std::to_string(RTOC_VERSION_MINOR) +
                        "." + std::to_string(RTOC_VERSION_PATCH);
  EXPECT_EQ(s, rtoc::version_string);
}

TEST(SizeArithmetic, DynamicPropagates) {
  static_assert(rtoc::size_add(3, 4) == 7);
  static_assert(rtoc::size_add(3, rtoc::Dynamic) == rtoc::Dynamic);
  static_assert(rtoc::size_mul(2, 6) == 12);
  static_assert(rtoc::size_mul(rtoc::Dynamic, 6) == rtoc::Dynamic);
  EXPECT_EQ(rtoc::size_or(rtoc::Dynamic, 5), 5);
  EXPECT_EQ(rtoc::size_or(3, 5), 3);
}

TEST(Checks, FiniteAndNan) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  EXPECT_TRUE(rtoc::all_finite(m));
  m(1, 2) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(rtoc::all_finite(m));
  EXPECT_TRUE(rtoc::no_nan(m));
  m(0, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(rtoc::no_nan(m));
}

TEST(Checks, SymmetryIsRelative) {
  Eigen::Matrix3d m;
  m << 4, 1, 2, 1, 5, 3, 2, 3, 6;
  EXPECT_TRUE(rtoc::is_symmetric(m));
  m(0, 1) += 1e-6;  // 1e-6 / 6 relative: far above the 1e3 eps default
  EXPECT_FALSE(rtoc::is_symmetric(m));
  EXPECT_TRUE(rtoc::is_symmetric(m, 1e-6));
  Eigen::Matrix3d big = 1e12 * Eigen::Matrix3d::Identity();
  big(0, 1) = 1.0;  // 1e-12 relative to the scale
  big(1, 0) = 1.0 + 1e-3;
  EXPECT_TRUE(rtoc::is_symmetric(big));
  EXPECT_FALSE(rtoc::is_symmetric(Eigen::Matrix<double, 2, 3>::Zero()));
}

TEST(Checks, BoundsOrdered) {
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::Vector3d lb(-1, -inf, 0), ub(1, 2, 0);
  EXPECT_TRUE(rtoc::bounds_ordered(lb, ub));
  ub(2) = -1e-12;
  EXPECT_FALSE(rtoc::bounds_ordered(lb, ub));
  ub(2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(rtoc::bounds_ordered(lb, ub));
}

TEST(Symmetrize, AveragesOffDiagonalInPlace) {
  Eigen::Matrix3d m;
  m << 1, 2, 3, 4, 5, 6, 7, 8, 9;
  const Eigen::Matrix3d expected = 0.5 * (m + m.transpose());
  rtoc::symmetrize(m);
  EXPECT_EQ(m, expected);  // exact: each entry is one rounded average
  Eigen::MatrixXd big = Eigen::MatrixXd::Random(6, 6);
  const Eigen::MatrixXd e2 = 0.5 * (big.topLeftCorner(4, 4) + big.topLeftCorner(4, 4).transpose());
  rtoc::symmetrize(big.topLeftCorner(4, 4));
  EXPECT_EQ(Eigen::MatrixXd(big.topLeftCorner(4, 4)), e2);
}

// Cholesky against Eigen's plain LLT and a direct solve on an SPD matrix.
TEST(Cholesky, SolvesSpdSystemLikeADirectSolve) {
  Eigen::Matrix4d a = Eigen::Matrix4d::Random();
  a = a * a.transpose() + 4 * Eigen::Matrix4d::Identity();
  Eigen::Vector4d b = Eigen::Vector4d::Random();
  rtoc::Cholesky<double, 4> chol;
  ASSERT_EQ(chol.compute(a), Status::Success);
  Eigen::Vector4d x = b;
  chol.solve_in_place(x);
  const Eigen::Vector4d ref = a.partialPivLu().solve(b);
  // cond(a) <= ~10 here; 1e-13 is ~500 eps of headroom.
  EXPECT_LT((x - ref).norm() / ref.norm(), 1e-13);
  EXPECT_GT(chol.rcond(), 0.0);
  EXPECT_LE(chol.rcond(), 1.0);
}

TEST(Cholesky, ShiftFactorsTheShiftedMatrix) {
  Eigen::Matrix3d a;
  a << 2, 1, 0, 1, 2, 1, 0, 1, 2;
  rtoc::Cholesky<double, 3> chol;
  ASSERT_EQ(chol.compute(a, 0.5), Status::Success);
  Eigen::Vector3d x(1, 2, 3);
  chol.solve_in_place(x);
  const Eigen::Matrix3d shifted = a + 0.5 * Eigen::Matrix3d::Identity();
  EXPECT_LT((shifted * x - Eigen::Vector3d(1, 2, 3)).norm(), 1e-14);
}

TEST(Cholesky, ReportsIndefiniteSingularAndNonFinite) {
  rtoc::Cholesky<double, 2> chol;
  Eigen::Matrix2d indef;
  indef << 1, 2, 2, 1;  // eigenvalues 3, -1
  EXPECT_EQ(chol.compute(indef), Status::NotPositiveDefinite);
  Eigen::Matrix2d singular;
  singular << 1, 1, 1, 1;  // eigenvalue 0: pivot exactly 0 (or 1 ulp) in floating point
  EXPECT_EQ(chol.compute(singular), Status::NotPositiveDefinite);
  Eigen::Matrix2d nan = Eigen::Matrix2d::Identity();
  nan(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(chol.compute(nan), Status::InvalidInput);
  EXPECT_EQ(chol.compute(Eigen::Matrix2d::Identity(), std::numeric_limits<double>::infinity()),
            Status::InvalidInput);
  EXPECT_EQ(chol.rcond(), 0.0);
}

TEST(Cholesky, RegularizedRetryFindsTheSmallestWorkingShift) {
  Eigen::Matrix2d a;
  a << 1, 0, 0, -1e-3;  // needs a shift > 1e-3
  rtoc::Cholesky<double, 2> chol;
  rtoc::RegularizationSchedule<double> sched;  // 1e-8, x10 ... 1e8
  ASSERT_EQ(chol.compute_regularized(a, sched), Status::Success);
  EXPECT_NEAR(chol.shift(), 1e-2, 1e-17);  // first of 1e-8 * 10^k above 1e-3
  Eigen::Matrix2d hopeless;
  hopeless << 1, 0, 0, -1e9;
  EXPECT_EQ(chol.compute_regularized(hopeless, sched), Status::NotPositiveDefinite);
}

TEST(Cholesky, FloatAndDynamic) {
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(5, 5);
  a = a * a.transpose() + 5 * Eigen::MatrixXf::Identity(5, 5);
  rtoc::Cholesky<float, rtoc::Dynamic> chol(5);
  ASSERT_EQ(chol.compute(a), Status::Success);
  Eigen::VectorXf x = Eigen::VectorXf::Ones(5);
  chol.solve_in_place(x);
  // float: cond <= ~10, so ~1e-6 relative residual is the float-rounding scale.
  EXPECT_LT((a * x - Eigen::VectorXf::Ones(5)).norm(), 1e-5f);
}

TEST(Ldlt, SolvesIndefiniteAndCountsInertia) {
  Eigen::Matrix3d a;
  a << 4, 1, 0, 1, -3, 1, 0, 1, 2;  // one negative eigenvalue
  rtoc::Ldlt<double, 3> ldlt;
  ASSERT_EQ(ldlt.compute(a), Status::Success);
  EXPECT_EQ(ldlt.positive_pivots(), 2);
  Eigen::Vector3d x(1, 2, 3);
  ldlt.solve_in_place(x);
  const Eigen::Vector3d ref = a.fullPivLu().solve(Eigen::Vector3d(1, 2, 3));
  EXPECT_LT((x - ref).norm(), 1e-13);
  Eigen::Matrix3d singular = Eigen::Matrix3d::Zero();
  singular(0, 0) = 1;
  EXPECT_EQ(ldlt.compute(singular), Status::NumericalFailure);
  singular(2, 2) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ldlt.compute(singular), Status::InvalidInput);
}

TEST(Lu, SolvesGeneralSystemsLikeFullPivotingLu) {
  // Reference: Eigen's FullPivLU (a different pivoting strategy and code path). A
  // random 7x7 matrix with a zero leading entry (forces a row interchange); cond ~ 1e2,
  // so 1e-12 relative is ~50x the expected rounding error. Column- and row-major RHS.
  Eigen::Matrix<double, 7, 7> a = Eigen::Matrix<double, 7, 7>::Random();
  a(0, 0) = 0.0;
  const Eigen::Matrix<double, 7, 3> b = Eigen::Matrix<double, 7, 3>::Random();
  const Eigen::Matrix<double, 7, 3> ref = a.fullPivLu().solve(b);
  rtoc::Lu<double, 7> lu;
  ASSERT_EQ(lu.compute(a), Status::Success);
  Eigen::Matrix<double, 7, 3> x = b;
  lu.solve_in_place(x);
  EXPECT_LT((x - ref).norm(), 1e-12 * ref.norm());
  Eigen::Matrix<double, 7, 3, Eigen::RowMajor> xr = b;
  lu.solve_in_place(xr);
  EXPECT_LT((Eigen::Matrix<double, 7, 3>(xr) - ref).norm(), 1e-12 * ref.norm());
  // pivot ratio: exactly 1 for the identity, <= 1/cond for a graded diagonal
  ASSERT_EQ(lu.compute(Eigen::Matrix<double, 7, 7>::Identity()), Status::Success);
  EXPECT_EQ(lu.pivot_ratio(), 1.0);
  rtoc::Lu<double, rtoc::Dynamic> dyn(3);
  ASSERT_EQ(dyn.compute(Eigen::Vector3d(1, 1e-3, 1e-9).asDiagonal().toDenseMatrix()), Status::Success);
  EXPECT_DOUBLE_EQ(dyn.pivot_ratio(), 1e-9);
}

TEST(Lu, ReportsSingularAndNonFinite) {
  Eigen::Matrix3d a;
  a << 1, 2, 3, 2, 4, 6, 0, 1, 1;  // rows 1 and 2 dependent: exact zero pivot
  rtoc::Lu<double, 3> lu;
  EXPECT_EQ(lu.compute(a), Status::NumericalFailure);
  EXPECT_EQ(lu.pivot_ratio(), 0.0);
  a << 1, 0, 0, 0, std::numeric_limits<double>::quiet_NaN(), 0, 0, 0, 1;
  EXPECT_EQ(lu.compute(a), Status::NumericalFailure);
}

// The counter must see both operator new and Eigen's malloc-based dynamic storage;
// otherwise every zero-allocation test in the suite could not fail.
TEST(AllocationCounter, SeesNewAndEigenMallocs) {
  {
    // A direct call of the replaceable function: unlike a new-expression, the
    // compiler may not elide it.
    rtoc::testing::AllocationScope scope;
    void* volatile p = ::operator new(16);
    ::operator delete(p);
    EXPECT_EQ(scope.allocations(), 1u);
  }
  {
    rtoc::testing::AllocationScope scope;
    Eigen::VectorXd v(10);
    v.setZero();
    EXPECT_GE(scope.allocations(), 1u);
  }
  {
    rtoc::testing::AllocationScope scope;
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m = m * m;
    EXPECT_EQ(scope.allocations(), 0u);
  }
}

TEST(AllocationCounter, FactorisationsDoNotAllocateAfterConstruction) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Random(6, 6);
  a = a * a.transpose() + 6 * Eigen::MatrixXd::Identity(6, 6);
  Eigen::VectorXd b = Eigen::VectorXd::Ones(6);
  rtoc::Cholesky<double, rtoc::Dynamic> chol(6);
  rtoc::Ldlt<double, rtoc::Dynamic> ldlt(6);
  rtoc::Cholesky<double, 6> chol6;
  const Eigen::Matrix<double, 6, 6> a6 = a;
  Eigen::Matrix<double, 6, 1> b6 = b;
  rtoc::testing::AllocationScope scope;
  EXPECT_EQ(chol.compute(a, 1e-3), Status::Success);
  chol.solve_in_place(b);
  EXPECT_EQ(ldlt.compute(a), Status::Success);
  ldlt.solve_in_place(b);
  EXPECT_EQ(chol6.compute_regularized(a6), Status::Success);
  chol6.solve_in_place(b6);
  EXPECT_EQ(scope.allocations(), 0u);
}

}  // namespace
