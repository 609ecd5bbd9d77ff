#pragma once
/// \file
/// \brief Register-blocked products of small fixed-size column-major matrices, for the
/// inner loops of the Riccati recursion (qp/riccati_ipm.hpp) and the IPM residuals.
///
/// Eigen's coefficient-based (lazy) product computes each packet of the result as one
/// chain of K dependent multiply-adds through a single register: at 12 x 12 that is
/// latency-bound (4 cycles per multiply-add, two of the core's FMA units idle). These
/// kernels keep a block of the result in independent accumulators instead:
///
/// - `product<Add>(D, L, R)`: `D (+)= L R` by column panels of W columns; per inner index
///   p, W broadcasts of `R(p, j)` and W multiply-adds with the contiguous column p of L
///   into W accumulator vectors of M rows (12 x 12 x 12: 12 registers of 4 doubles).
/// - `product_lower(D, L, R)`: the lower triangle (diagonal included) of `D += L R` for a
///   symmetric product, panels of 4 columns over the rows from the panel's first column
///   (12 x 12: 96 of 144 entries); the strict upper triangle of D is not written.
/// - `mirror_lower(D)`: strict upper triangle <- strict lower triangle.
/// - `matvec<Add>(y, A, x)`: `y (+)= A x` with the inner index split over four
///   accumulators (dependent chains of K / 4 instead of K), for K >= 8 (below, Eigen's
///   product was as fast: 4 x 4 measured slower with the split).
///
/// Summation order over p: ascending in `product`/`product_lower` (as in Eigen's lazy
/// product); `matvec` sums four interleaved partial sums, so it rounds differently from
/// `A * x` by a few ulps of `|A| |x|`. Shapes outside the kernels (a Dynamic size, a
/// dimension above 16, expressions rather than plain matrices) use `mul`/`mul_add` of
/// core/linalg.hpp.

#include <Eigen/Core>
#include <type_traits>

#include "rtoc/core/linalg.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {
namespace kernels {

namespace detail {
/// A plain column-major Eigen matrix or vector (leading dimension = rows).
template <typename T>
constexpr bool plain_col_major() noexcept {
  return std::is_base_of<Eigen::PlainObjectBase<T>, T>::value && !(int(T::Flags) & Eigen::RowMajorBit);
}
/// True for plain column-major fixed-size operands of matching shapes, each dimension in [1, 16].
template <typename DM, typename LM, typename RM>
constexpr bool fixed_shapes() noexcept {
  constexpr int n = DM::RowsAtCompileTime, m = LM::ColsAtCompileTime, c = RM::ColsAtCompileTime;
  if constexpr (!plain_col_major<DM>() || !plain_col_major<LM>() || !plain_col_major<RM>()) {
    return false;
  } else {
    return n != Eigen::Dynamic && m != Eigen::Dynamic && c != Eigen::Dynamic && n >= 1 && m >= 1 && c >= 1 &&
           n <= 16 && m <= 16 && c <= 16 && LM::RowsAtCompileTime == n && RM::RowsAtCompileTime == m &&
           DM::ColsAtCompileTime == c;
  }
}

/// Block D(r0 : r0 + M, c0 : c0 + W) (+)= L(r0 : r0 + M, 0 : K) R(0 : K, c0 : c0 + W).
template <int M, int K, int W, bool Add, typename DM, typename LM, typename RM>
RTOC_FLATTEN void block_product(DM& d, Index r0, Index c0, const LM& l, const RM& r) {
  using Scalar = typename DM::Scalar;
  using V = Vec<Scalar, M>;
  constexpr int ldl = LM::RowsAtCompileTime, ldr = RM::RowsAtCompileTime, ldd = DM::RowsAtCompileTime;
  V acc[W];
  for (int j = 0; j < W; ++j) acc[j].setZero();
  const Scalar* lp = l.data() + r0;
  const Scalar* rp = r.data() + c0 * ldr;
  for (int p = 0; p < K; ++p, lp += ldl, ++rp) {
    const Eigen::Map<const V> lc(lp);
    for (int j = 0; j < W; ++j) acc[j] += lc * rp[j * ldr];
  }
  Scalar* dp = d.data() + r0 + c0 * ldd;
  for (int j = 0; j < W; ++j) {
    Eigen::Map<V> dc(dp + j * ldd);
    if constexpr (Add) dc += acc[j]; else dc = acc[j];
  }
}

/// Panel width: the M x W accumulators in at most 12 registers of 4 doubles.
constexpr int panel_width(int m) noexcept { return m <= 4 ? 8 : m <= 12 ? 4 : 2; }

template <bool Add, int J0, typename DM, typename LM, typename RM>
void product_panels(DM& d, const LM& l, const RM& r) {
  constexpr int n = DM::RowsAtCompileTime, m = LM::ColsAtCompileTime, c = DM::ColsAtCompileTime;
  if constexpr (J0 < c) {
    constexpr int w = (c - J0 < panel_width(n)) ? c - J0 : panel_width(n);
    block_product<n, m, w, Add>(d, 0, J0, l, r);
    product_panels<Add, J0 + w>(d, l, r);
  }
}

template <int J0, typename DM, typename LM, typename RM>
void lower_panels(DM& d, const LM& l, const RM& r) {
  constexpr int n = DM::RowsAtCompileTime, m = LM::ColsAtCompileTime;
  if constexpr (J0 < n) {
    constexpr int w = (n - J0 < 4) ? n - J0 : 4;
    block_product<n - J0, m, w, true>(d, J0, J0, l, r);
    lower_panels<J0 + 4>(d, l, r);
  }
}
}  // namespace detail

/// \brief `d = l r` (Add = false) or `d += l r` (Add = true); d must not alias l or r.
template <bool Add, typename DM, typename LM, typename RM>
void product(DM& d, const LM& l, const RM& r) {
  if constexpr (detail::fixed_shapes<DM, LM, RM>()) {
    detail::product_panels<Add, 0>(d, l, r);
  } else if constexpr (Add) {
    mul_add(d, l, r);
  } else {
    mul(d, l, r);
  }
}

/// \brief Lower triangle (diagonal included) of `d += l r`, where `l r` is symmetric; at
/// fixed sizes the strict upper triangle of d is left as it was (other shapes: the whole
/// product is added). Follow with `mirror_lower(d)`.
template <typename DM, typename LM, typename RM>
void product_lower(DM& d, const LM& l, const RM& r) {
  if constexpr (detail::fixed_shapes<DM, LM, RM>()) {
    detail::lower_panels<0>(d, l, r);
  } else {
    mul_add(d, l, r);
  }
}

/// \brief Strict upper triangle of the square matrix `a` <- its strict lower triangle.
template <typename M>
void mirror_lower(M& a) noexcept {
  for (Index j = 1; j < a.cols(); ++j)
    for (Index i = 0; i < j; ++i) a.coeffRef(i, j) = a.coeff(j, i);
}

/// \brief `y = a x` (Add = false) or `y += a x` (Add = true); y must not alias x.
template <bool Add, typename YV, typename AM, typename XV>
RTOC_FLATTEN void matvec(YV& y, const AM& a, const XV& x) {
  if constexpr (detail::fixed_shapes<YV, AM, XV>() && AM::ColsAtCompileTime >= 8) {
    using Scalar = typename YV::Scalar;
    constexpr int m = AM::RowsAtCompileTime, k = AM::ColsAtCompileTime;
    using V = Vec<Scalar, m>;
    const Scalar* ap = a.data();
    const Scalar* xp = x.data();
    V s0 = Eigen::Map<const V>(ap) * xp[0];
    V s1 = Eigen::Map<const V>(ap + m) * xp[1];
    V s2 = Eigen::Map<const V>(ap + 2 * m) * xp[2];
    V s3 = Eigen::Map<const V>(ap + 3 * m) * xp[3];
    constexpr int k4 = k - k % 4;  // columns k4..k-1: the remainder, one per accumulator
    for (int p = 4; p < k4; p += 4) {
      s0 += Eigen::Map<const V>(ap + p * m) * xp[p];
      s1 += Eigen::Map<const V>(ap + (p + 1) * m) * xp[p + 1];
      s2 += Eigen::Map<const V>(ap + (p + 2) * m) * xp[p + 2];
      s3 += Eigen::Map<const V>(ap + (p + 3) * m) * xp[p + 3];
    }
    if constexpr (k % 4 > 0) s0 += Eigen::Map<const V>(ap + k4 * m) * xp[k4];
    if constexpr (k % 4 > 1) s1 += Eigen::Map<const V>(ap + (k4 + 1) * m) * xp[k4 + 1];
    if constexpr (k % 4 > 2) s2 += Eigen::Map<const V>(ap + (k4 + 2) * m) * xp[k4 + 2];
    if constexpr (Add) y += (s0 + s1) + (s2 + s3); else y = (s0 + s1) + (s2 + s3);
  } else if constexpr (Add) {
    mul_add(y, a, x);
  } else {
    mul(y, a, x);
  }
}

}  // namespace kernels
}  // namespace rtoc
