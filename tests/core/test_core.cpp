// Core: Status, checks, linear-algebra helpers, allocation counter.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/core/checks.hpp"
#include "rtoc/core/linalg.hpp"
#include "rtoc/core/small_kernels.hpp"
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
  // The reduction form (sum of x * 0): every non-finite kind in every position of a
  // vectorised and a remainder lane, the largest finite values, an empty matrix.
  const double bad[] = {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                        std::numeric_limits<double>::quiet_NaN()};
  for (const double b : bad) {
    for (int i = 0; i < 7; ++i) {
      Eigen::Matrix<double, 7, 1> v = Eigen::Matrix<double, 7, 1>::Constant(std::numeric_limits<double>::max());
      v(i) = b;
      EXPECT_FALSE(rtoc::all_finite(v)) << b << " at " << i;
      v(i) = -std::numeric_limits<double>::max();
      EXPECT_TRUE(rtoc::all_finite(v));
    }
  }
  EXPECT_TRUE(rtoc::all_finite(Eigen::MatrixXd(0, 3)));
  EXPECT_TRUE(rtoc::all_finite(Eigen::Matrix<float, 2, 2>::Constant(std::numeric_limits<float>::max())));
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
  // A NaN is never symmetric, on or off the diagonal (the vector maxima may drop it).
  for (int i = 0; i < 3; ++i) {
    Eigen::Matrix3d n = Eigen::Matrix3d::Identity();
    n(i, i) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(rtoc::is_symmetric(n));
    n = Eigen::Matrix3d::Identity();
    n(i, (i + 1) % 3) = n((i + 1) % 3, i) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(rtoc::is_symmetric(n));
  }
  EXPECT_TRUE(rtoc::is_symmetric(Eigen::MatrixXd(0, 0)));
}

// same_bits: byte equality (the shortcut for repeated stage data must give what the
// data itself gives): equal values, one entry differing in its last bit, -0 against +0
// (equal as numbers, different bits), the same NaN (equal bits), other shapes, and a
// Dynamic matrix against a fixed one of the same size.
TEST(Checks, SameBits) {
  Eigen::Matrix3d a;
  a << 4, 1, 2, 1, 5, 3, 2, 3, 6;
  Eigen::Matrix3d b = a;
  EXPECT_TRUE(rtoc::same_bits(a, b));
  b(2, 1) = std::nextafter(b(2, 1), 10.0);
  EXPECT_FALSE(rtoc::same_bits(a, b));
  b = a;
  a(0, 2) = 0.0;
  b(0, 2) = -0.0;
  EXPECT_FALSE(rtoc::same_bits(a, b));
  a(0, 2) = b(0, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(rtoc::same_bits(a, b));
  const Eigen::MatrixXd d = a;
  EXPECT_TRUE(rtoc::same_bits(d, a));
  EXPECT_FALSE(rtoc::same_bits(Eigen::MatrixXd(a.transpose().eval().topRows(2)), a));
  EXPECT_TRUE(rtoc::same_bits(Eigen::MatrixXd(0, 3), Eigen::MatrixXd(0, 3)));
  EXPECT_FALSE(rtoc::same_bits(Eigen::MatrixXd(0, 3), Eigen::MatrixXd(3, 0)));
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

// Register-blocked kernels against the product evaluated in long double, for every shape
// class they handle: multiples of the panel width and not, one row or column, the
// 16 x 16 limit, and shapes that fall back to Eigen's product (Dynamic, 17 rows); for
// each tuning target, whatever this build's vector unit: the column split into head and
// tail rows and the panel widths are plain index arithmetic, run by any compiler.
// Tolerance: K multiply-adds in double differ from the long-double sum by at most
// ~K eps sum_p |L_ip R_pj| (standard dot-product bound); 2 K eps of that bound is used.
using Avx512Target = rtoc::kernels::Target<8, true>;  // 12 rows: 8 + 4, wide panels
using Avx2Target = rtoc::kernels::Target<4, false>;   // 12 rows: one 12-row vector
using WideOdd = rtoc::kernels::Target<16, true>;      // 12 rows: 8 + 4, 13: 8 + 5
template <int M, int K, int C, class T>
void check_product_kernels_on() {
  using LM = Eigen::Matrix<double, M, K>;
  using RM = Eigen::Matrix<double, K, C>;
  using DM = Eigen::Matrix<double, M, C>;
  const LM l = LM::Random();
  const RM r = RM::Random();
  const DM d0 = DM::Random();
  using LD = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  const LD exact = l.template cast<long double>() * r.template cast<long double>();
  const DM bound = l.cwiseAbs() * r.cwiseAbs();
  const double tol_scale = 2.0 * K * std::numeric_limits<double>::epsilon();
  DM d = d0;
  rtoc::kernels::product<false, T>(d, l, r);
  DM d_add = d0;
  rtoc::kernels::product<true, T>(d_add, l, r);
  for (int j = 0; j < C; ++j)
    for (int i = 0; i < M; ++i) {
      const double tol = tol_scale * (bound(i, j) + 1e-300);
      EXPECT_NEAR(d(i, j), double(exact(i, j)), tol) << M << "x" << K << "x" << C << " (" << i << "," << j << ")";
      EXPECT_NEAR(d_add(i, j), double(exact(i, j) + d0(i, j)), tol + 2 * std::numeric_limits<double>::epsilon() *
                                                                               std::abs(d0(i, j)))
          << "add " << M << "x" << K << "x" << C;
    }
  if constexpr (C == 1 && std::is_void<T>::value) {
    DM y = d0, y_add = d0;
    rtoc::kernels::matvec<false>(y, l, r);
    rtoc::kernels::matvec<true>(y_add, l, r);
    for (int i = 0; i < M; ++i) {
      const double tol = tol_scale * (bound(i, 0) + 1e-300);
      EXPECT_NEAR(y(i), double(exact(i, 0)), tol) << "matvec " << M << "x" << K;
      EXPECT_NEAR(y_add(i), double(exact(i, 0) + d0(i)), tol + 2 * std::numeric_limits<double>::epsilon() * std::abs(d0(i)))
          << "matvec add " << M << "x" << K;
    }
  }
}

template <int M, int K, int C>
void check_product_kernels() {
  check_product_kernels_on<M, K, C, void>();
  check_product_kernels_on<M, K, C, Avx512Target>();
  check_product_kernels_on<M, K, C, Avx2Target>();
  check_product_kernels_on<M, K, C, WideOdd>();
}

TEST(SmallKernels, HeadRowsSplitAColumnIntoWholePackets) {
  using rtoc::kernels::detail::head_rows;
  EXPECT_EQ(head_rows(12, 8), 8);   // 8 + 4
  EXPECT_EQ(head_rows(12, 4), 12);  // three 4-packets, no tail
  EXPECT_EQ(head_rows(16, 8), 16);
  EXPECT_EQ(head_rows(13, 8), 8);   // 8 + 5
  EXPECT_EQ(head_rows(4, 8), 4);    // a half packet, no tail
  EXPECT_EQ(head_rows(6, 8), 4);    // 4 + 2
  EXPECT_EQ(head_rows(1, 8), 1);
  EXPECT_EQ(head_rows(5, 1), 5);    // no vector unit: one scalar column
}

TEST(SmallKernels, ProductsAgreeWithTheLongDoubleProduct) {
  check_product_kernels<12, 12, 12>();
  check_product_kernels<12, 12, 4>();
  check_product_kernels<4, 12, 12>();
  check_product_kernels<12, 4, 12>();
  check_product_kernels<4, 4, 1>();
  check_product_kernels<5, 7, 3>();
  check_product_kernels<13, 9, 11>();
  check_product_kernels<16, 16, 16>();
  check_product_kernels<12, 12, 16>();  // wide panels: 12 columns, then 4
  check_product_kernels<6, 5, 7>();     // 4 + 2 rows on 8-packets
  check_product_kernels<8, 8, 8>();
  check_product_kernels<17, 6, 5>();   // above the kernels' limit: Eigen's product
  check_product_kernels<12, 12, 1>();  // matvec, K a multiple of 4
  check_product_kernels<16, 9, 1>();   // matvec, remainder loop
  check_product_kernels<3, 8, 1>();
}

// product_lower writes the lower triangle of D + L R (above the diagonal at fixed sizes only
// inside the panels' diagonal blocks, with the product's values); mirror_lower then gives
// the symmetric matrix. Reference: A'PA for a random symmetric P in long double, same
// tolerance rule as above; every tuning target.
template <int NX, class T>
void check_lower_kernel_on() {
  using SM = Eigen::Matrix<double, NX, NX>;
  const SM a = SM::Random();
  SM p = SM::Random();
  p = (p + p.transpose()).eval();
  const SM pa = p * a;
  const SM at = a.transpose();
  SM d = SM::Random();
  d = (d + d.transpose()).eval();
  const SM d0 = d;
  rtoc::kernels::product_lower<T>(d, at, pa);
  using LD = Eigen::Matrix<long double, NX, NX>;
  const LD exact = d0.template cast<long double>() + at.template cast<long double>() * pa.template cast<long double>();
  const SM bound = at.cwiseAbs() * pa.cwiseAbs() + d0.cwiseAbs();
  const double tol_scale = 2.0 * (NX + 1) * std::numeric_limits<double>::epsilon();
  for (int j = 0; j < NX; ++j)
    for (int i = j; i < NX; ++i) EXPECT_NEAR(d(i, j), double(exact(i, j)), tol_scale * bound(i, j)) << NX;
  using Tt = rtoc::kernels::ResolvedTarget<T, double>;
  if (NX > rtoc::kernels::detail::lower_width<Tt>(NX)) {
    // above the first panel's columns, row 0 is outside every diagonal block: not written
    EXPECT_EQ(d(0, NX - 1), d0(0, NX - 1)) << NX;
  }
  rtoc::kernels::mirror_lower(d);
  EXPECT_EQ(d, d.transpose().eval()) << NX;  // exact copies
}
template <int NX>
void check_lower_kernel() {
  check_lower_kernel_on<NX, void>();
  check_lower_kernel_on<NX, Avx512Target>();
  check_lower_kernel_on<NX, Avx2Target>();
}

TEST(SmallKernels, LowerTriangleOfASymmetricProduct) {
  check_lower_kernel<4>();
  check_lower_kernel<7>();
  check_lower_kernel<8>();
  check_lower_kernel<12>();
  check_lower_kernel<16>();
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
