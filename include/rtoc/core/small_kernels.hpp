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
///   into W accumulator vectors of M rows (12 x 12 x 12 with AVX2: panels of 4, 12
///   registers of 4 doubles; with AVX-512: one panel of 12, 24 registers).
/// - `product_lower(D, L, R)`: the lower triangle (diagonal included) of `D += L R` for a
///   symmetric product, panels of 4 columns (8 on AVX-512 when 8 divides the size) over the
///   rows from the panel's first column (12 x 12: 96 of 144 entries); entries of the strict
///   upper triangle inside a panel's diagonal block get the product's value, the others are
///   not written.
/// - `mirror_lower(D)`: strict upper triangle <- strict lower triangle.
/// - `matvec<Add>(y, A, x)`: `y (+)= A x` with the inner index split over four
///   accumulators (dependent chains of K / 4 instead of K), for K >= 8 (below, Eigen's
///   product was as fast: 4 x 4 measured slower with the split).
///
/// Column split and panel widths (`Target`): Eigen vectorises a fixed 12-vector of doubles
/// with the largest packet that divides 12, on AVX-512 (8 doubles per register) three
/// 4-double packets per column. The products keep a column as a head of whole widest
/// packets and a tail (12 = 8 + 4: two instructions per column) and, with the 32 registers
/// of AVX-512, wider panels. Measured on Zen 4 (AVX-512), each product alone, medians of one
/// run: 12 x 12 x 12 83 -> 46 ns (W 4 -> 12, 75 GFlop/s), 12 x 12 x 4 27 -> 18 ns, lower
/// triangle of 12 x 12 x 12 49 -> 40 ns, 4 x 12 x 12 24 -> 22 ns (W 8 -> 4), lower triangle
/// of 16 x 16 x 16 80 -> 55 ns (panels of 8 columns). `matvec` keeps one vector per column:
/// split, the Riccati solve's dependent chain of 12 x 12 products slowed (1.16 -> 1.50 us
/// for the quadrotor's backward and forward sweeps). Other targets (SSE, AVX2, NEON: the
/// widest packet divides 12) keep one vector per column and the 16-register widths.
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

/// Rows of an m-row column held in whole packets of the widest size that fits, `packet`
/// scalars or a power-of-two fraction of it (12 rows with 8-scalar packets: 8); the rest is
/// the column's tail (12 - 8 = 4, one 4-scalar packet).
constexpr int head_rows(int m, int packet) noexcept {
  int h = packet > 0 ? packet : 1;
  while (h > m && h > 1) h /= 2;
  return m - m % h;
}

/// Block D(r0 : r0 + M, c0 : c0 + W) (+)= L(r0 : r0 + M, 0 : K) R(0 : K, c0 : c0 + W); each
/// accumulator column split into head and tail (head_rows).
template <int M, int K, int W, bool Add, class T, typename DM, typename LM, typename RM>
RTOC_FLATTEN void block_product(DM& d, Index r0, Index c0, const LM& l, const RM& r) {
  using Scalar = typename DM::Scalar;
  constexpr int mh = head_rows(M, T::packet), mt = M - mh;
  using VH = Vec<Scalar, mh>;
  using VT = Vec<Scalar, (mt > 0 ? mt : 1)>;
  constexpr int ldl = LM::RowsAtCompileTime, ldr = RM::RowsAtCompileTime, ldd = DM::RowsAtCompileTime;
  VH acc[W];
  [[maybe_unused]] VT tail[W];
  for (int j = 0; j < W; ++j) {
    acc[j].setZero();
    if constexpr (mt > 0) tail[j].setZero();
  }
  const Scalar* lp = l.data() + r0;
  const Scalar* rp = r.data() + c0 * ldr;
  for (int p = 0; p < K; ++p, lp += ldl, ++rp) {
    const Eigen::Map<const VH> lc(lp);
    [[maybe_unused]] const Eigen::Map<const VT> lt(lp + (mt > 0 ? mh : 0));  // read only with a tail
    for (int j = 0; j < W; ++j) {
      const Scalar b = rp[j * ldr];
      acc[j] += lc * b;
      if constexpr (mt > 0) tail[j] += lt * b;
    }
  }
  Scalar* dp = d.data() + r0 + c0 * ldd;
  for (int j = 0; j < W; ++j) {
    Eigen::Map<VH> dc(dp + j * ldd);
    if constexpr (Add) dc += acc[j]; else dc = acc[j];
    if constexpr (mt > 0) {
      Eigen::Map<VT> dt(dp + j * ldd + mh);
      if constexpr (Add) dt += tail[j]; else dt = tail[j];
    }
  }
}

/// Panel width for m rows. 16 registers: the m x W accumulators in at most 12 registers of
/// 4 doubles. AVX-512 (32 registers, 8 doubles): widths measured fastest on Zen 4 (file
/// comment), 24 accumulator registers at 12 rows (8 + 4; 9 to 11 rows keep 4: their tail
/// of 1 to 3 rows is scalar code).
template <class T>
constexpr int panel_width(int m) noexcept {
  if constexpr (T::wide) {
    return m == 12 ? 12 : m < 12 ? 4 : 2;
  } else {
    return m <= 4 ? 8 : m <= 12 ? 4 : 2;
  }
}
/// Column panel width of product_lower for an n x n result.
template <class T>
constexpr int lower_width(int n) noexcept {
  return (T::wide && n % 8 == 0) ? 8 : 4;
}

template <bool Add, int J0, class T, typename DM, typename LM, typename RM>
void product_panels(DM& d, const LM& l, const RM& r) {
  constexpr int n = DM::RowsAtCompileTime, m = LM::ColsAtCompileTime, c = DM::ColsAtCompileTime;
  if constexpr (J0 < c) {
    constexpr int pw = panel_width<T>(n);
    constexpr int w = (c - J0 < pw) ? c - J0 : pw;
    block_product<n, m, w, Add, T>(d, 0, J0, l, r);
    product_panels<Add, J0 + w, T>(d, l, r);
  }
}

template <int J0, class T, typename DM, typename LM, typename RM>
void lower_panels(DM& d, const LM& l, const RM& r) {
  constexpr int n = DM::RowsAtCompileTime, m = LM::ColsAtCompileTime;
  if constexpr (J0 < n) {
    constexpr int lw = lower_width<T>(n);
    constexpr int w = (n - J0 < lw) ? n - J0 : lw;
    block_product<n - J0, m, w, true, T>(d, J0, J0, l, r);
    lower_panels<J0 + lw, T>(d, l, r);
  }
}

}  // namespace detail

/// \brief Vector registers the kernels are tuned for: `packet` scalars in the widest
/// register; `wide` selects the AVX-512 panel widths (32 registers of 8 doubles).
template <int Packet, bool Wide>
struct Target {
  static constexpr int packet = Packet;  ///< scalars per widest packet
  static constexpr bool wide = Wide;     ///< AVX-512 panel widths
};
/// \brief The target this translation unit is compiled for (Eigen's packet of Scalar).
template <typename Scalar>
using NativeTarget = Target<Eigen::internal::packet_traits<Scalar>::Vectorizable
                                ? int(Eigen::internal::packet_traits<Scalar>::size)
                                : 1,
#ifdef EIGEN_VECTORIZE_AVX512
                            true
#else
                            false
#endif
                            >;
/// \brief `T`, or `NativeTarget<Scalar>` for `T = void` (the kernels' default).
template <class T, typename Scalar>
using ResolvedTarget = std::conditional_t<std::is_void<T>::value, NativeTarget<Scalar>, T>;

/// \brief `d = l r` (Add = false) or `d += l r` (Add = true); d must not alias l or r.
/// `T`: the tuning target (tests instantiate the AVX-512 one on any machine).
template <bool Add, class T = void, typename DM, typename LM, typename RM>
void product(DM& d, const LM& l, const RM& r) {
  using Tt = ResolvedTarget<T, typename DM::Scalar>;
  if constexpr (detail::fixed_shapes<DM, LM, RM>()) {
    detail::product_panels<Add, 0, Tt>(d, l, r);
  } else if constexpr (Add) {
    mul_add(d, l, r);
  } else {
    mul(d, l, r);
  }
}

/// \brief Lower triangle (diagonal included) of `d += l r`, where `l r` is symmetric; at
/// fixed sizes the strict upper triangle of d keeps its values outside the panels' diagonal
/// blocks and gets the product's inside them (other shapes: the whole product is added).
/// Follow with `mirror_lower(d)`.
template <class T = void, typename DM, typename LM, typename RM>
void product_lower(DM& d, const LM& l, const RM& r) {
  using Tt = ResolvedTarget<T, typename DM::Scalar>;
  if constexpr (detail::fixed_shapes<DM, LM, RM>()) {
    detail::lower_panels<0, Tt>(d, l, r);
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
