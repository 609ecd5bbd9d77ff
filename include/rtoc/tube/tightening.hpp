#pragma once
/// \file
/// \brief Constraint tightening for tube MPC: Pontryagin differences by support functions,
/// redundant-row removal and the maximal positively invariant set (terminal set).
///
/// ```
///   X (-) Z = {x : x + z in X for all z in Z} = {x : F x <= g - h_Z(F')}     (Kolmanovsky & Gilbert 1998, Thm 2.3)
///   U (-) K Z = {u : D u <= d - h_Z(K' D')}                                   (h_{KZ}(a) = h_Z(K'a))
///   O_inf = {x : G A^k x <= h, k = 0, 1, ...}  of  x+ = A x                  (Gilbert & Tan 1991, Alg. 3.1)
///     rows of step k+1 are appended unless redundant (LP: max (G A^{k+1})_i x over the rows so far <= h_i);
///     the first step with all new rows redundant proves O_inf = the rows so far (finite determination).
/// ```
/// Offline tools (they allocate, they run LPs); the result is data for `TubeMpc`.

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <vector>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/tube/lp.hpp"
#include "rtoc/tube/sets.hpp"

namespace rtoc {

/// \brief `out = X (-) S = {x : F x <= g - h_S(F_i')}`.
/// \return InvalidInput when X holds NaN/Inf or a support value is not finite (S unbounded or
///         empty); Infeasible when the difference is empty (out is still filled); Success otherwise.
template <typename Scalar, int N, int NF, typename Set>
Status pontryagin_difference(const HPolytope<Scalar, N, NF>& x, const Set& s, HPolytope<Scalar, N, NF>& out) {
  if (!all_finite(x.F) || !all_finite(x.g) || s.dim() != x.dim()) return Status::InvalidInput;
  Vec<Scalar, NF> g = x.g;
  for (Index i = 0; i < x.rows(); ++i) {
    const Scalar h = s.support(x.F.row(i).transpose());
    if (!std::isfinite(h)) return Status::InvalidInput;
    g(i) -= h;
  }
  out = HPolytope<Scalar, N, NF>(x.F, g);
  return out.is_empty() ? Status::Infeasible : Status::Success;
}

/// \brief The rows `idx` of p, in that order (an offline helper: allocates).
template <typename Scalar, int N, int NF>
HPolytopeX<Scalar, N> select_rows(const HPolytope<Scalar, N, NF>& p, const std::vector<Index>& idx) {
  Mat<Scalar, Dynamic, N> f(Index(idx.size()), p.dim());
  Vec<Scalar, Dynamic> g(Index(idx.size()));
  for (size_t j = 0; j < idx.size(); ++j) {
    f.row(Index(j)) = p.F.row(idx[j]);
    g(Index(j)) = p.g(idx[j]);
  }
  return HPolytopeX<Scalar, N>(f, g);
}

/// \brief Removes the rows of `p` implied by the others (an LP per row: row i is redundant
/// when `max f_i'x` over the other kept rows is `<= g_i + tol max(1, |g_i|)`), and exact duplicates.
/// \return InvalidInput for NaN/Inf, Infeasible when p is empty, Success otherwise.
template <typename Scalar, int N>
Status remove_redundant_rows(HPolytopeX<Scalar, N>& p, Scalar tol = Scalar(1e-9)) {
  if (!all_finite(p.F) || !all_finite(p.g)) return Status::InvalidInput;
  if (p.is_empty()) return Status::Infeasible;
  std::vector<Index> keep;
  for (Index i = 0; i < p.rows(); ++i) keep.push_back(i);
  for (Index i = p.rows() - 1; i >= 0; --i) {
    std::vector<Index> others;
    for (Index j : keep)
      if (j != i) others.push_back(j);
    const HPolytopeX<Scalar, N> rest = select_rows(p, others);
    DenseLp<Scalar, Dynamic, Dynamic> lp(DenseLpSettings<Scalar>{}, p.dim(), rest.rows());
    const auto& info = lp.solve(-p.F.row(i).transpose(), rest.F, rest.g);
    if (info.status == Status::Success && -info.objective <= p.g(i) + tol * std::max(Scalar(1), std::abs(p.g(i))))
      keep.swap(others);
  }
  p = select_rows(p, keep);
  return Status::Success;
}

/// \brief Result of `maximal_invariant_set`.
template <typename Scalar, int N>
struct InvariantSetResult {
  Status status = Status::InvalidInput;  ///< Success, MaxIterations, Infeasible, InvalidInput
  int steps = 0;                         ///< k* of the finite determination
  HPolytopeX<Scalar, N> set;             ///< O_inf (non-redundant rows)
  /// \brief InvalidInput with a row-less set (all of R^n) in dimension n.
  explicit InvariantSetResult(Index n) : set(n, 0) {}
};

/// \brief Maximal positively invariant set of `x+ = A x` inside `{x : G x <= h}` (see the file
/// comment). A must be Schur stable and the constraint set bounded with the origin in its
/// interior for finite determination (Gilbert & Tan 1991, Thm 4.1).
/// \param[in] a         system matrix A (n x n), finite
/// \param[in] c         constraint set `{x : G x <= h}` (dimension n, finite data)
/// \param[in] max_steps cap on k (>= 1); reached -> MaxIterations (the rows so far are an outer bound)
/// \param[in] tol       relative redundancy tolerance: a new row is redundant when its LP
///                      maximum is `<= h_i + tol max(1, |h_i|)` (also passed to remove_redundant_rows)
/// \return status Success; MaxIterations; Infeasible (the set is empty); InvalidInput
///         (non-finite data, max_steps < 1, size mismatch); NumericalFailure (an LP failed)
template <typename Scalar, int N, typename DA, int NF>
InvariantSetResult<Scalar, N> maximal_invariant_set(const Eigen::MatrixBase<DA>& a, const HPolytope<Scalar, N, NF>& c,
                                                    int max_steps = 200, Scalar tol = Scalar(1e-9)) {
  const Index n = a.rows();
  InvariantSetResult<Scalar, N> r(n);
  if (!all_finite(a) || !all_finite(c.F) || !all_finite(c.g) || max_steps < 1 || c.dim() != n) return r;
  Mat<Scalar, Dynamic, N> f = c.F;
  Vec<Scalar, Dynamic> g = c.g;
  HPolytopeX<Scalar, N> cur(f, g);
  if (remove_redundant_rows(cur, tol) == Status::Infeasible) {
    r.status = Status::Infeasible;
    return r;
  }
  Mat<Scalar, Dynamic, N> gk = cur.F;  // G A^k for the rows of the constraint set
  const Vec<Scalar, Dynamic> h = cur.g;
  for (int k = 1; k <= max_steps; ++k) {
    gk = (gk * a).eval();
    std::vector<Index> add;
    DenseLp<Scalar, Dynamic, Dynamic> lp(DenseLpSettings<Scalar>{}, n, cur.rows());
    for (Index i = 0; i < gk.rows(); ++i) {
      const auto& info = lp.solve(-gk.row(i).transpose(), cur.F, cur.g);
      if (info.status == Status::Unbounded) {
        add.push_back(i);
        continue;
      }
      if (info.status != Status::Success) {
        r.status = info.status == Status::Infeasible ? Status::Infeasible : Status::NumericalFailure;
        return r;
      }
      if (-info.objective > h(i) + tol * std::max(Scalar(1), std::abs(h(i)))) add.push_back(i);
    }
    r.steps = k;
    if (add.empty()) {
      remove_redundant_rows(cur, tol);
      r.set = cur;
      r.status = Status::Success;
      return r;
    }
    Mat<Scalar, Dynamic, N> f2(cur.rows() + Index(add.size()), n);
    Vec<Scalar, Dynamic> g2(f2.rows());
    f2.topRows(cur.rows()) = cur.F;
    g2.head(cur.rows()) = cur.g;
    for (size_t j = 0; j < add.size(); ++j) {
      f2.row(cur.rows() + Index(j)) = gk.row(add[j]);
      g2(cur.rows() + Index(j)) = h(add[j]);
    }
    cur = HPolytopeX<Scalar, N>(f2, g2);
    if (cur.is_empty()) {
      r.status = Status::Infeasible;
      return r;
    }
  }
  r.set = cur;
  r.status = Status::MaxIterations;
  return r;
}

}  // namespace rtoc
