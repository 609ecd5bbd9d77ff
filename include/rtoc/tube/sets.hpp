#pragma once
/// \file
/// \brief Convex sets described by their support functions, for tube MPC.
///
/// The support function of a compact convex set S is `h_S(a) = max_{s in S} a's`; a
/// maximiser is its *support point*. Every set type here provides
/// ```
///   using Scalar;  static constexpr int Dim;  Index dim() const;
///   Scalar support(a) const;          // h_S(a)
///   Vec    support_point(a) const;    // some s in S with a's = h_S(a)
/// ```
/// and the rules used throughout (Kolmanovsky & Gilbert 1998; Raković et al. 2005):
/// ```
///   box       {c + diag(r) v : |v|_inf <= 1}   h = a'c + |r .* a|_1            Box
///   zonotope  {c + G v : |v|_inf <= 1}         h = a'c + |G'a|_1               Zonotope
///   V-polytope conv{v_1..v_p}                   h = max_j a'v_j                 VPolytope
///   H-polytope {x : F x <= g}                   h = max a'x s.t. Fx <= g (LP)  HPolytope
///   linear image  M S                           h_{MS}(a) = h_S(M'a)           LinearImage
///   Minkowski sum S1 (+) S2                     h = h_S1 + h_S2                MinkowskiSum
///   scaling   t S (t >= 0)                      h_{tS}(a) = t h_S(a)           ScaledSet
///   containment  S1 in S2 (S2 = {Fx <= g})      iff  h_S1(f_i) <= g_i for all rows
///   Pontryagin  {Fx <= g} (-) S                 = {x : F x <= g - h_S(F')}     (tightening.hpp)
/// ```
/// Half-space descriptions (`halfspaces(set, out)`) are exact: a box has its 2n faces, a
/// zonotope's facets are normal to every (n-1)-subset of generators (McMullen 1971), a
/// V-polytope's facets are the vertex n-subsets whose hyperplane leaves all vertices on one
/// side. These enumerations are offline tools (they allocate); `support()` of the fixed-size
/// closed-form sets never allocates. `HPolytope::support` solves an LP in a member
/// workspace (dynamic-size `DenseLp`, sized when the set is built; not thread-safe: copy
/// the set per thread).

#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/tube/lp.hpp"

namespace rtoc {

/// \brief Axis-aligned box `{x : |x - c| <= r}` (componentwise), r >= 0.
template <typename Scalar_, int N>
struct Box {
  using Scalar = Scalar_;            ///< float or double
  static constexpr int Dim = N;      ///< dimension n (or Dynamic)
  ///@{
  /// Centre c and componentwise half-widths r (n each).
  Vec<Scalar, N> center, radius;
  ///@}

  /// \brief The point box at the origin (c = r = 0) of dimension n.
  explicit Box(Index n = (N == Dynamic ? 0 : N)) : center(Vec<Scalar, N>::Zero(n)), radius(Vec<Scalar, N>::Zero(n)) {}
  /// \brief Box with centre `c` and half-widths `r`.
  Box(const Vec<Scalar, N>& c, const Vec<Scalar, N>& r) : center(c), radius(r) {}
  /// \brief The box `[lb, ub]`.
  static Box from_bounds(const Vec<Scalar, N>& lb, const Vec<Scalar, N>& ub) {
    return Box((lb + ub) / Scalar(2), (ub - lb) / Scalar(2));
  }
  Index dim() const noexcept { return center.size(); }  ///< n
  /// \brief `h(a) = a'c + |r .* a|_1`.
  template <typename D>
  Scalar support(const Eigen::MatrixBase<D>& a) const {
    return a.dot(center) + a.cwiseAbs().dot(radius);
  }
  /// \brief The vertex `c + r .* sign(a)` (sign(0) = +1).
  template <typename D>
  Vec<Scalar, N> support_point(const Eigen::MatrixBase<D>& a) const {
    Vec<Scalar, N> s = center;
    for (Index i = 0; i < s.size(); ++i) s(i) += a(i) >= Scalar(0) ? radius(i) : -radius(i);
    return s;
  }
  /// \brief Success, or InvalidInput for non-finite data or a negative radius.
  Status validate() const {
    return all_finite(center) && all_finite(radius) && (radius.array() >= Scalar(0)).all() ? Status::Success
                                                                                           : Status::InvalidInput;
  }
};

/// \brief Zonotope `{c + G v : |v|_inf <= 1}` with NGEN generators (columns of G).
template <typename Scalar_, int N, int NGEN>
struct Zonotope {
  using Scalar = Scalar_;              ///< float or double
  static constexpr int Dim = N;        ///< dimension n (or Dynamic)
  Vec<Scalar, N> center;               ///< centre c (n)
  Mat<Scalar, N, NGEN> generators;     ///< generator matrix G (n x ngen)

  /// \brief Zero centre and `ngen` zero generators in dimension n.
  explicit Zonotope(Index n = (N == Dynamic ? 0 : N), Index ngen = (NGEN == Dynamic ? 0 : NGEN))
      : center(Vec<Scalar, N>::Zero(n)), generators(Mat<Scalar, N, NGEN>::Zero(n, ngen)) {}
  /// \brief Zonotope with centre `c` and generators `g` (columns).
  Zonotope(const Vec<Scalar, N>& c, const Mat<Scalar, N, NGEN>& g) : center(c), generators(g) {}
  Index dim() const noexcept { return center.size(); }  ///< n
  /// \brief `h(a) = a'c + |G'a|_1`.
  template <typename D>
  Scalar support(const Eigen::MatrixBase<D>& a) const {
    Scalar h = a.dot(center);
    for (Index j = 0; j < generators.cols(); ++j) h += std::abs(generators.col(j).dot(a));
    return h;
  }
  /// \brief The vertex `c + G sign(G'a)` (sign(0) = +1).
  template <typename D>
  Vec<Scalar, N> support_point(const Eigen::MatrixBase<D>& a) const {
    Vec<Scalar, N> s = center;
    for (Index j = 0; j < generators.cols(); ++j)
      s += generators.col(j).dot(a) >= Scalar(0) ? generators.col(j) : Vec<Scalar, N>(-generators.col(j));
    return s;
  }
  /// \brief Success, or InvalidInput for non-finite data.
  Status validate() const {
    return all_finite(center) && all_finite(generators) ? Status::Success : Status::InvalidInput;
  }
};

/// \brief Polytope in vertex form `conv{columns of V}` (NVERT vertices).
template <typename Scalar_, int N, int NVERT>
struct VPolytope {
  using Scalar = Scalar_;              ///< float or double
  static constexpr int Dim = N;        ///< dimension n (or Dynamic)
  Mat<Scalar, N, NVERT> vertices;      ///< vertices v_j as columns (n x nvert)

  /// \brief `nv` zero vertices in dimension n.
  explicit VPolytope(Index n = (N == Dynamic ? 0 : N), Index nv = (NVERT == Dynamic ? 0 : NVERT))
      : vertices(Mat<Scalar, N, NVERT>::Zero(n, nv)) {}
  /// \brief The convex hull of the columns of `v`.
  explicit VPolytope(const Mat<Scalar, N, NVERT>& v) : vertices(v) {}
  Index dim() const noexcept { return vertices.rows(); }  ///< n
  /// \brief `h(a) = max_j a'v_j` (-inf without vertices).
  template <typename D>
  Scalar support(const Eigen::MatrixBase<D>& a) const {
    Scalar h = -std::numeric_limits<Scalar>::infinity();
    for (Index j = 0; j < vertices.cols(); ++j) h = std::max(h, vertices.col(j).dot(a));
    return h;
  }
  /// \brief The first vertex attaining `max_j a'v_j` (requires at least one vertex).
  template <typename D>
  Vec<Scalar, N> support_point(const Eigen::MatrixBase<D>& a) const {
    Index best = 0;
    Scalar h = -std::numeric_limits<Scalar>::infinity();
    for (Index j = 0; j < vertices.cols(); ++j) {
      const Scalar v = vertices.col(j).dot(a);
      if (v > h) {
        h = v;
        best = j;
      }
    }
    return vertices.col(best);
  }
  /// \brief Success, or InvalidInput for no vertex or non-finite data.
  Status validate() const {
    return vertices.cols() > 0 && all_finite(vertices) ? Status::Success : Status::InvalidInput;
  }
};

/// \brief Polytope in half-space form `{x : F x <= g}` (NF rows). `support()` solves an LP.
template <typename Scalar_, int N, int NF>
struct HPolytope {
  using Scalar = Scalar_;              ///< float or double
  static constexpr int Dim = N;        ///< dimension n (or Dynamic)
  Mat<Scalar, NF, N> F;                ///< facet normals as rows (nf x n)
  Vec<Scalar, NF> g;                   ///< facet offsets (nf); +inf = row absent

  /// \brief `nf` zero rows in dimension n (`0 x <= 0`: all of R^n); sizes the LP workspace.
  explicit HPolytope(Index n = (N == Dynamic ? 0 : N), Index nf = (NF == Dynamic ? 0 : NF))
      : F(Mat<Scalar, NF, N>::Zero(nf, n)), g(Vec<Scalar, NF>::Zero(nf)), lp_(DenseLpSettings<Scalar>{}, n, nf) {}
  /// \brief The set `{x : f x <= gg}`; sizes the LP workspace (allocates).
  HPolytope(const Mat<Scalar, NF, N>& f, const Vec<Scalar, NF>& gg)
      : F(f), g(gg), lp_(DenseLpSettings<Scalar>{}, f.cols(), f.rows()) {}
  /// \brief Copies F and g; the copy gets its own LP workspace (allocates).
  HPolytope(const HPolytope& o) : F(o.F), g(o.g), lp_(DenseLpSettings<Scalar>{}, o.F.cols(), o.F.rows()) {}
  /// \brief Copies F and g and re-sizes the LP workspace (allocates).
  HPolytope& operator=(const HPolytope& o) {
    if (this != &o) {
      F = o.F;
      g = o.g;
      lp_ = Lp(DenseLpSettings<Scalar>{}, o.F.cols(), o.F.rows());
    }
    return *this;
  }

  Index dim() const noexcept { return F.cols(); }   ///< n
  Index rows() const noexcept { return F.rows(); }  ///< number of rows nf

  /// \brief `h(a)`: +inf when the set is unbounded along a, -inf when it is empty
  /// (`last_status()` then says Unbounded / Infeasible), NaN for any other failure.
  template <typename D>
  Scalar support(const Eigen::MatrixBase<D>& a) const {
    const auto& info = lp_.solve(-a, F, g);
    status_ = info.status;
    if (info.status == Status::Success) return -info.objective;
    if (info.status == Status::Unbounded) return std::numeric_limits<Scalar>::infinity();
    if (info.status == Status::Infeasible) return -std::numeric_limits<Scalar>::infinity();
    return std::numeric_limits<Scalar>::quiet_NaN();
  }
  /// \brief A maximiser of a'x (a vertex), after support(a) succeeds (NaN otherwise).
  template <typename D>
  Vec<Scalar, N> support_point(const Eigen::MatrixBase<D>& a) const {
    const Scalar h = support(a);
    if (!std::isfinite(h)) return Vec<Scalar, N>::Constant(dim(), std::numeric_limits<Scalar>::quiet_NaN());
    return lp_.x();
  }
  /// \brief Status of the last LP (support / is_empty).
  Status last_status() const noexcept { return status_; }
  /// \brief True when `F x <= g` has no solution (phase 1 of the LP).
  bool is_empty() const {
    status_ = lp_.find_feasible(F, g).status;
    return status_ == Status::Infeasible;
  }
  /// \brief A point of the set (the deepest the unit-capped phase 1 finds), after !is_empty().
  Vec<Scalar, N> interior_point() const { return lp_.x(); }
  /// \brief `F x <= g + tol max(1, |g|)` row by row.
  template <typename D>
  bool contains(const Eigen::MatrixBase<D>& x, Scalar tol = Scalar(1e3) * std::numeric_limits<Scalar>::epsilon()) const {
    for (Index i = 0; i < F.rows(); ++i)
      if (F.row(i).dot(x) - g(i) > tol * std::max(Scalar(1), std::abs(g(i)))) return false;
    return true;
  }
  /// \brief Success, or InvalidInput for a non-finite F or a NaN in g (infinite g allowed).
  Status validate() const { return all_finite(F) && no_nan(g) ? Status::Success : Status::InvalidInput; }

 private:
  // One LP type per scalar for every polytope size: support() is an offline query, and a
  // single instantiation keeps compile times down (DenseLp itself has fixed-size variants).
  using Lp = DenseLp<Scalar, Dynamic, Dynamic>;
  mutable Lp lp_;
  mutable Status status_ = Status::Success;
};

/// \brief Linear image `M S` of a set S (M: m x n).
template <typename Set, int M>
struct LinearImage {
  using Scalar = typename Set::Scalar;   ///< scalar of the underlying set
  static constexpr int Dim = M;          ///< dimension m of the image (or Dynamic)
  Mat<Scalar, M, Set::Dim> map;          ///< M (m x n)
  Set set;                               ///< S (a copy)

  /// \brief The image `m s` (copies both).
  LinearImage(const Mat<Scalar, M, Set::Dim>& m, const Set& s) : map(m), set(s) {}
  Index dim() const noexcept { return map.rows(); }  ///< m
  /// \brief `h_{MS}(a) = h_S(M'a)`.
  template <typename D>
  Scalar support(const Eigen::MatrixBase<D>& a) const {
    const Vec<Scalar, Set::Dim> at = map.transpose() * a;
    return set.support(at);
  }
  /// \brief `M s*` with s* the support point of S in direction `M'a`.
  template <typename D>
  Vec<Scalar, M> support_point(const Eigen::MatrixBase<D>& a) const {
    const Vec<Scalar, Set::Dim> at = map.transpose() * a;
    return map * set.support_point(at);
  }
};

/// \brief Minkowski sum `S1 (+) S2`.
template <typename S1, typename S2>
struct MinkowskiSum {
  using Scalar = typename S1::Scalar;    ///< scalar of the first set
  static constexpr int Dim = S1::Dim;    ///< dimension of the first set (both must agree)
  S1 first;                              ///< S1 (a copy)
  S2 second;                             ///< S2 (a copy)

  /// \brief `a (+) b` (copies both; the dimensions must agree, asserted).
  MinkowskiSum(const S1& a, const S2& b) : first(a), second(b) { assert(a.dim() == b.dim()); }
  Index dim() const noexcept { return first.dim(); }  ///< n
  /// \brief `h_S1(a) + h_S2(a)`.
  template <typename D>
  Scalar support(const Eigen::MatrixBase<D>& a) const {
    return first.support(a) + second.support(a);
  }
  /// \brief Sum of the two sets' support points in direction `a`.
  template <typename D>
  Vec<Scalar, Dim> support_point(const Eigen::MatrixBase<D>& a) const {
    return first.support_point(a) + second.support_point(a);
  }
};

/// \brief Scaled set `t S`, t >= 0.
template <typename Set>
struct ScaledSet {
  using Scalar = typename Set::Scalar;   ///< scalar of the underlying set
  static constexpr int Dim = Set::Dim;   ///< dimension of the underlying set
  Scalar factor;                         ///< t >= 0
  Set set;                               ///< S (a copy)

  /// \brief `t s` (copies `s`; t >= 0, asserted).
  ScaledSet(Scalar t, const Set& s) : factor(t), set(s) { assert(t >= Scalar(0)); }
  Index dim() const noexcept { return set.dim(); }  ///< n
  /// \brief `t h_S(a)`.
  template <typename D>
  Scalar support(const Eigen::MatrixBase<D>& a) const {
    return factor * set.support(a);
  }
  /// \brief `t` times the support point of S in direction `a`.
  template <typename D>
  Vec<Scalar, Dim> support_point(const Eigen::MatrixBase<D>& a) const {
    return factor * set.support_point(a);
  }
};

/// \brief `M S`.
template <typename Set, typename Derived>
LinearImage<Set, Derived::RowsAtCompileTime> linear_image(const Eigen::MatrixBase<Derived>& m, const Set& s) {
  return LinearImage<Set, Derived::RowsAtCompileTime>(m, s);
}
/// \brief `S1 (+) S2`.
template <typename S1, typename S2>
MinkowskiSum<S1, S2> minkowski_sum(const S1& a, const S2& b) {
  return MinkowskiSum<S1, S2>(a, b);
}
/// \brief `t S`.
template <typename Set>
ScaledSet<Set> scale(typename Set::Scalar t, const Set& s) {
  return ScaledSet<Set>(t, s);
}

/// \brief Half-space form of any set, dynamic row count (an offline helper).
template <typename Scalar, int N>
using HPolytopeX = HPolytope<Scalar, N, Dynamic>;

namespace detail {

// Appends (normal, support) when the normal is not parallel (same direction) to one kept.
template <typename Scalar, int N>
void push_facet(std::vector<Vec<Scalar, N>>& normals, std::vector<Scalar>& offsets, const Vec<Scalar, N>& n,
                Scalar h) {
  const Scalar tol = Scalar(1e3) * std::numeric_limits<Scalar>::epsilon();
  for (size_t i = 0; i < normals.size(); ++i)
    if ((normals[i] - n).norm() <= tol) return;
  normals.push_back(n);
  offsets.push_back(h);
}

template <typename Scalar, int N>
Status pack_facets(const std::vector<Vec<Scalar, N>>& normals, const std::vector<Scalar>& offsets, Index n,
                   HPolytopeX<Scalar, N>& out) {
  Mat<Scalar, Dynamic, N> f(Index(normals.size()), n);
  Vec<Scalar, Dynamic> g(Index(normals.size()));
  for (size_t i = 0; i < normals.size(); ++i) {
    f.row(Index(i)) = normals[i].transpose();
    g(Index(i)) = offsets[i];
  }
  out = HPolytopeX<Scalar, N>(f, g);
  return normals.empty() ? Status::InvalidInput : Status::Success;
}

// Unit normal of the hyperplane spanned by the columns of `v` (n x (n-1)): the null
// vector of v', by full-pivot LU; false when the columns are rank deficient.
template <typename Scalar, int N>
bool hyperplane_normal(const Mat<Scalar, Dynamic, Dynamic>& vt, Index n, Vec<Scalar, N>& normal) {
  normal.setZero(n);
  if (n == 1) {
    normal(0) = Scalar(1);
    return true;
  }
  Eigen::FullPivLU<Mat<Scalar, Dynamic, Dynamic>> lu(vt);
  lu.setThreshold(Scalar(1e4) * std::numeric_limits<Scalar>::epsilon());
  if (lu.rank() != n - 1) return false;
  const Mat<Scalar, Dynamic, Dynamic> k = lu.kernel();
  normal = k.col(0);
  normal.normalize();
  return true;
}

// Calls f(indices) for every k-subset of {0..p-1}.
template <typename F>
void for_each_subset(Index p, Index k, F&& f) {
  if (k > p || k < 0) return;
  std::vector<Index> idx(static_cast<size_t>(k), Index(0));
  for (Index i = 0; i < k; ++i) idx[size_t(i)] = i;
  for (;;) {
    f(idx);
    Index i = k - 1;
    while (i >= 0 && idx[size_t(i)] == p - k + i) --i;
    if (i < 0) return;
    ++idx[size_t(i)];
    for (Index j = i + 1; j < k; ++j) idx[size_t(j)] = idx[size_t(j - 1)] + 1;
  }
}

}  // namespace detail

/// \brief Exact half-space form of a box (2n rows; rows of zero radius included).
template <typename Scalar, int N>
Status halfspaces(const Box<Scalar, N>& b, HPolytopeX<Scalar, N>& out) {
  if (b.validate() != Status::Success) return Status::InvalidInput;
  const Index n = b.dim();
  Mat<Scalar, Dynamic, N> f = Mat<Scalar, Dynamic, N>::Zero(2 * n, n);
  Vec<Scalar, Dynamic> g(2 * n);
  for (Index i = 0; i < n; ++i) {
    f(2 * i, i) = Scalar(1);
    g(2 * i) = b.center(i) + b.radius(i);
    f(2 * i + 1, i) = Scalar(-1);
    g(2 * i + 1) = -b.center(i) + b.radius(i);
  }
  out = HPolytopeX<Scalar, N>(f, g);
  return Status::Success;
}

/// \brief The set itself, rows copied.
template <typename Scalar, int N, int NF>
Status halfspaces(const HPolytope<Scalar, N, NF>& p, HPolytopeX<Scalar, N>& out) {
  if (p.validate() != Status::Success) return Status::InvalidInput;
  out = HPolytopeX<Scalar, N>(p.F, p.g);
  return Status::Success;
}

/// \brief Exact facets of a full-dimensional zonotope: for every (n-1)-subset of its
/// (pairwise non-parallel, non-zero) generators with rank n-1, the normal `c` of their span
/// gives the two facets `+-c' x <= h(+-c)`. InvalidInput when the zonotope is not full-dimensional.
template <typename Scalar, int N, int NGEN>
Status halfspaces(const Zonotope<Scalar, N, NGEN>& z, HPolytopeX<Scalar, N>& out) {
  if (z.validate() != Status::Success) return Status::InvalidInput;
  const Index n = z.dim();
  // Merge parallel generators (their sum spans the same segment directions).
  std::vector<Vec<Scalar, N>> gens;
  const Scalar gscale = z.generators.cwiseAbs().maxCoeff();
  for (Index j = 0; j < z.generators.cols(); ++j) {
    const Vec<Scalar, N> gj = z.generators.col(j);
    if (gj.norm() <= Scalar(1e3) * std::numeric_limits<Scalar>::epsilon() * gscale) continue;
    const Vec<Scalar, N> u = gj.normalized();
    bool dup = false;
    for (const auto& h : gens)
      if (std::abs(std::abs(h.normalized().dot(u)) - Scalar(1)) <= Scalar(1e4) * std::numeric_limits<Scalar>::epsilon())
        dup = true;
    if (!dup) gens.push_back(gj);
  }
  std::vector<Vec<Scalar, N>> normals;
  std::vector<Scalar> offsets;
  Mat<Scalar, Dynamic, Dynamic> vt(n - 1, n);
  Vec<Scalar, N> c(n);
  detail::for_each_subset(Index(gens.size()), n - 1, [&](const std::vector<Index>& idx) {
    for (Index i = 0; i < n - 1; ++i) vt.row(i) = gens[size_t(idx[size_t(i)])].transpose();
    if (!detail::hyperplane_normal<Scalar, N>(vt, n, c)) return;
    detail::push_facet<Scalar, N>(normals, offsets, c, z.support(c));
    const Vec<Scalar, N> mc = -c;
    detail::push_facet<Scalar, N>(normals, offsets, mc, z.support(mc));
  });
  // Full dimension: the generators must span R^n.
  Mat<Scalar, Dynamic, Dynamic> all(n, Index(gens.size()));
  for (size_t j = 0; j < gens.size(); ++j) all.col(Index(j)) = gens[j];
  if (gens.empty() || Eigen::FullPivLU<Mat<Scalar, Dynamic, Dynamic>>(all).rank() < n) return Status::InvalidInput;
  return detail::pack_facets<Scalar, N>(normals, offsets, n, out);
}

/// \brief Exact facets of a full-dimensional V-polytope (brute force over vertex n-subsets:
/// an offline tool for tens of vertices). InvalidInput when not full-dimensional.
template <typename Scalar, int N, int NVERT>
Status halfspaces(const VPolytope<Scalar, N, NVERT>& p, HPolytopeX<Scalar, N>& out) {
  if (p.validate() != Status::Success) return Status::InvalidInput;
  const Index n = p.dim(), nv = p.vertices.cols();
  const Scalar scale = std::max(Scalar(1), p.vertices.cwiseAbs().maxCoeff());
  const Scalar tol = Scalar(1e4) * std::numeric_limits<Scalar>::epsilon() * scale;
  std::vector<Vec<Scalar, N>> normals;
  std::vector<Scalar> offsets;
  Mat<Scalar, Dynamic, Dynamic> vt(n - 1, n);
  Vec<Scalar, N> c(n);
  detail::for_each_subset(nv, n, [&](const std::vector<Index>& idx) {
    const Vec<Scalar, N> v0 = p.vertices.col(idx[0]);
    for (Index i = 1; i < n; ++i) vt.row(i - 1) = (p.vertices.col(idx[size_t(i)]) - v0).transpose();
    if (n == 1) {
      // 1-D: the extreme points are the facets.
    } else if (!detail::hyperplane_normal<Scalar, N>(vt, n, c)) {
      return;
    }
    for (int sign = 0; sign < 2; ++sign) {
      Vec<Scalar, N> cn = (n == 1) ? Vec<Scalar, N>::Ones(n) : c;
      if (sign) cn = -cn;
      const Scalar h = cn.dot(v0);
      bool all_below = true;
      for (Index j = 0; j < nv && all_below; ++j) all_below = p.vertices.col(j).dot(cn) <= h + tol;
      if (all_below) detail::push_facet<Scalar, N>(normals, offsets, cn, h);
    }
  });
  // Full dimension: the edge vectors from vertex 0 must span R^n.
  Mat<Scalar, Dynamic, Dynamic> diffs(n, nv);
  for (Index j = 0; j < nv; ++j) diffs.col(j) = p.vertices.col(j) - p.vertices.col(0);
  Eigen::FullPivLU<Mat<Scalar, Dynamic, Dynamic>> lu(diffs);
  lu.setThreshold(Scalar(1e4) * std::numeric_limits<Scalar>::epsilon());
  if (lu.rank() < n) return Status::InvalidInput;
  return detail::pack_facets<Scalar, N>(normals, offsets, n, out);
}

namespace detail {
template <typename S, typename = void>
struct has_halfspaces : std::false_type {};
template <typename S>
struct has_halfspaces<S, std::void_t<decltype(halfspaces(std::declval<const S&>(),
                                                        std::declval<HPolytopeX<typename S::Scalar, S::Dim>&>()))>>
    : std::true_type {};
}  // namespace detail

/// \brief True when `halfspaces(S, out)` exists for the set type S.
template <typename S>
inline constexpr bool has_halfspaces_v = detail::has_halfspaces<S>::value;

/// \brief Vertices (counter-clockwise) of a compact convex 2-D set from its support points:
/// each edge candidate between two consecutive support points is split by a new support
/// query along its outward normal until the query returns no point beyond the edge.
/// Exact for polygons (every vertex is a support point); `max_vertices` caps the output.
template <typename Set>
std::vector<Vec<typename Set::Scalar, 2>> polygon_vertices(const Set& s, int max_vertices = 4096) {
  using Scalar = typename Set::Scalar;
  using V2 = Vec<Scalar, 2>;
  assert(s.dim() == 2);
  std::vector<V2> out;
  const V2 dirs[4] = {V2(1, 0), V2(0, 1), V2(-1, 0), V2(0, -1)};
  std::vector<V2> seed;
  for (const auto& d : dirs) {
    const V2 p = s.support_point(d);
    if (seed.empty() || (p - seed.back()).norm() > Scalar(0)) seed.push_back(p);
  }
  if (seed.size() > 1 && (seed.front() - seed.back()).norm() == Scalar(0)) seed.pop_back();
  Scalar scale = 1;
  for (const auto& p : seed) scale = std::max(scale, p.cwiseAbs().maxCoeff());
  const Scalar tol = Scalar(1e4) * std::numeric_limits<Scalar>::epsilon() * scale;
  // Refine each arc [p, q] (counter-clockwise) recursively with an explicit stack.
  for (size_t i = 0; i < seed.size(); ++i) {
    std::vector<V2> stack{seed[(i + 1) % seed.size()]};
    V2 p = seed[i];
    out.push_back(p);
    while (!stack.empty() && int(out.size()) < max_vertices) {
      const V2 q = stack.back();
      const V2 e = q - p;
      if (e.norm() <= tol) {
        stack.pop_back();
        continue;
      }
      const V2 normal(e(1), -e(0));  // outward for a counter-clockwise traversal
      const V2 r = s.support_point(normal);
      if (normal.dot(r) - normal.dot(p) > tol * normal.norm()) {
        stack.push_back(r);
      } else {
        stack.pop_back();
        if (stack.empty()) break;
        p = q;
        out.push_back(p);
      }
    }
  }
  // Drop repeated, then collinear points.
  std::vector<V2> u;
  for (const V2& p : out)
    if (u.empty() || (p - u.back()).norm() > tol) u.push_back(p);
  while (u.size() > 1 && (u.front() - u.back()).norm() <= tol) u.pop_back();
  std::vector<V2> v;
  for (size_t i = 0; i < u.size(); ++i) {
    const V2& a = u[(i + u.size() - 1) % u.size()];
    const V2& b = u[i];
    const V2& c = u[(i + 1) % u.size()];
    const Scalar cross = (b - a)(0) * (c - b)(1) - (b - a)(1) * (c - b)(0);
    if (u.size() < 3 || std::abs(cross) > tol * ((b - a).norm() + (c - b).norm())) v.push_back(b);
  }
  return v;
}

}  // namespace rtoc
