#pragma once
/// \file
/// \brief `rtoc::compute_mrpi`: the epsilon-outer approximation of the minimal robust
/// positively invariant (mRPI) set of `e+ = A_K e + w`, `w in W`.
///
/// Source: S. V. Raković, E. C. Kerrigan, K. I. Kouramas, D. Q. Mayne, "Invariant
/// approximations of the minimal robust positively invariant set", IEEE TAC 50(3),
/// 2005, 406–410 (Sec. III, Algorithm 1). With `W = {w : f_i'w <= g_i}` (g_i > 0: the
/// origin in its interior) and `F_s = (+)_{k=0}^{s-1} A_K^k W`, math-to-code map:
/// ```
///   alpha(s) = max_i h_W((A_K^s)' f_i) / g_i        (A_K^s W subset alpha W)      alpha, powers A^s
///   M(s)     = max_j max(h_{F_s}(e_j), h_{F_s}(-e_j)),  h_{F_s}(a) = sum_k h_W((A_K^k)'a)
///   stop at the smallest s with  alpha(s) <= epsilon / (epsilon + M(s))
///   F(alpha, s) = (1 - alpha)^{-1} F_s                   is RPI and
///   F_inf  subset  F(alpha, s)  subset  F_inf (+) B_inf(epsilon)                   (Theorem 2)
/// ```
/// `MrpiSet` is F(alpha, s) as a set of tube/sets.hpp: it stores `A_K^k`, k < s, and W,
/// and evaluates `h(a) = (1-alpha)^{-1} sum_k h_W((A_K^k)'a)`; for a box or zonotope W it
/// is a zonotope (`to_zonotope()`), whose exact facets `halfspaces()` enumerates.
///
/// Offline: allocates (one matrix per power), never called in a control loop.

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/tube/sets.hpp"

namespace rtoc {

/// \brief Settings of `compute_mrpi`.
struct MrpiSettings {
  int max_s = 1000;  ///< cap on s (number of Minkowski terms), >= 1; reached -> MaxIterations
  /// A_K counts as Schur stable when its spectral radius is below `1 - stability_margin`.
  double stability_margin = 1e-9;
};

/// \brief `F(alpha, s) = (1-alpha)^{-1} (+)_{k<s} A^k W` (see the file comment).
/// \tparam Scalar_ float or double
/// \tparam NX      state size (fixed or Dynamic)
/// \tparam WSet    type of the disturbance set W (a set of tube/sets.hpp)
template <typename Scalar_, int NX, typename WSet>
class MrpiSet {
 public:
  using Scalar = Scalar_;               ///< float or double
  static constexpr int Dim = NX;        ///< dimension nx (or Dynamic)
  using StateVec = Vec<Scalar, NX>;     ///< nx
  using StateMat = SqMat<Scalar, NX>;   ///< nx x nx

  /// \brief The empty Minkowski sum (no terms, scale 1; its support function is 0) over
  /// `w` in dimension nx; set_terms() fills it.
  MrpiSet(const WSet& w, Index nx) : w_(w), nx_(nx) {}

  Index dim() const noexcept { return nx_; }  ///< nx
  /// \brief Number of Minkowski terms s.
  Index terms() const noexcept { return Index(powers_.size()); }
  /// \brief Scale `(1 - alpha)^{-1}`.
  Scalar scale() const noexcept { return scale_; }
  /// \brief `A_K^k`, k < s.
  const StateMat& power(Index k) const { return powers_[size_t(k)]; }
  const WSet& disturbance_set() const noexcept { return w_; }  ///< W

  /// \brief `h_{F_s}(a)`, the support function before scaling.
  template <typename D>
  Scalar unscaled_support(const Eigen::MatrixBase<D>& a) const {
    Scalar h = 0;
    StateVec at(nx_);
    for (const auto& p : powers_) {
      at.noalias() = p.transpose() * a;
      h += w_.support(at);
    }
    return h;
  }
  /// \brief `h(a) = (1-alpha)^{-1} h_{F_s}(a)`.
  template <typename D>
  Scalar support(const Eigen::MatrixBase<D>& a) const {
    return scale_ * unscaled_support(a);
  }
  /// \brief `(1-alpha)^{-1} sum_k A^k w_k*`, with w_k* the support point of W in
  /// direction `(A^k)'a`.
  template <typename D>
  StateVec support_point(const Eigen::MatrixBase<D>& a) const {
    StateVec s = StateVec::Zero(nx_), at(nx_);
    for (const auto& p : powers_) {
      at.noalias() = p.transpose() * a;
      s.noalias() += p * w_.support_point(at);
    }
    return scale_ * s;
  }

  /// \brief The set as a zonotope, for a box or zonotope W: generators `scale A^k G_W`,
  /// center `scale sum_k A^k c_W`.
  Zonotope<Scalar, NX, Dynamic> to_zonotope() const {
    const auto gw = generators_of(w_);
    const Index ng = gw.second.cols();
    Zonotope<Scalar, NX, Dynamic> z(nx_, ng * terms());
    for (Index k = 0; k < terms(); ++k) {
      z.center.noalias() += scale_ * powers_[size_t(k)] * gw.first;
      z.generators.middleCols(k * ng, ng).noalias() = scale_ * powers_[size_t(k)] * gw.second;
    }
    return z;
  }

 /// \brief Sets the terms: `A^k` for k < s (`powers`, starting with the identity) and the
  /// scale `(1 - alpha)^{-1}`. compute_mrpi calls it; a caller may also form F(alpha, s) for
  /// a chosen s.
  void set_terms(std::vector<StateMat, Eigen::aligned_allocator<StateMat>> powers, Scalar scale) {
    powers_ = std::move(powers);
    scale_ = scale;
  }

 private:
  static std::pair<StateVec, Mat<Scalar, NX, Dynamic>> generators_of(const Box<Scalar, NX>& b) {
    Mat<Scalar, NX, Dynamic> g = b.radius.asDiagonal().toDenseMatrix();
    return {b.center, g};
  }
  template <int NG>
  static std::pair<StateVec, Mat<Scalar, NX, Dynamic>> generators_of(const Zonotope<Scalar, NX, NG>& z) {
    return {z.center, Mat<Scalar, NX, Dynamic>(z.generators)};
  }

  WSet w_;
  std::vector<StateMat, Eigen::aligned_allocator<StateMat>> powers_;
  Scalar scale_ = 1;
  Index nx_;
};

/// \brief Result of `compute_mrpi`.
template <typename Scalar, int NX, typename WSet>
struct MrpiResult {
  Status status = Status::InvalidInput;  ///< Success, MaxIterations (s capped), InvalidInput
  Scalar alpha = 0;                      ///< alpha(s) of the returned s, in [0, 1)
  int s = 0;                             ///< number of Minkowski terms
  Scalar M = 0;                          ///< M(s)
  Scalar epsilon = 0;                    ///< the requested epsilon
  MrpiSet<Scalar, NX, WSet> set;         ///< F(alpha, s) (empty sum unless Success/MaxIterations)

  /// \brief InvalidInput with an empty set over `w` (dimension nx), filled by compute_mrpi.
  MrpiResult(const WSet& w, Index nx) : set(w, nx) {}
};

/// \brief Spectral radius of a square matrix (offline helper, allocates).
template <typename Derived>
typename Derived::Scalar spectral_radius(const Eigen::MatrixBase<Derived>& a) {
  using Scalar = typename Derived::Scalar;
  const Mat<Scalar, Dynamic, Dynamic> ad = a;
  if (ad.rows() == 0) return Scalar(0);
  Eigen::EigenSolver<Mat<Scalar, Dynamic, Dynamic>> es(ad, false);
  if (es.info() != Eigen::Success) return std::numeric_limits<Scalar>::quiet_NaN();
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

/// \brief epsilon-outer approximation of the mRPI set of `e+ = A_K e + w, w in W`
/// (Raković et al. 2005, see the file comment).
/// \param[in] a_k     closed-loop matrix A + B K (nx x nx), Schur stable
/// \param[in] w       disturbance set: Box, Zonotope, VPolytope or HPolytope (bounded), origin in
///                    its interior
/// \param[in] epsilon outer-approximation accuracy in the infinity norm, > 0
/// \param[in] settings iteration cap and Schur-stability margin
/// \return status InvalidInput when a_k or epsilon is not finite, epsilon <= 0, a_k is not Schur
///         stable, W is invalid, unbounded, or does not contain the origin in its interior;
///         MaxIterations when `max_s` terms do not reach the bound (the set of the last s,
///         still RPI when alpha < 1, is returned); Success otherwise.
template <typename Scalar, int NX, typename WSet, typename Derived>
MrpiResult<Scalar, NX, WSet> compute_mrpi(const Eigen::MatrixBase<Derived>& a_k, const WSet& w, Scalar epsilon,
                                          const MrpiSettings& settings = {}) {
  const Index n = a_k.rows();
  MrpiResult<Scalar, NX, WSet> r(w, n);
  r.epsilon = epsilon;
  using StateMat = SqMat<Scalar, NX>;
  using StateVec = Vec<Scalar, NX>;
  if (a_k.rows() != a_k.cols() || w.dim() != n || !all_finite(a_k) || !(epsilon > Scalar(0)) ||
      !std::isfinite(epsilon) || settings.max_s < 1)
    return r;
  const Scalar rho = spectral_radius(a_k);
  if (!(rho < Scalar(1 - settings.stability_margin))) return r;
  HPolytopeX<Scalar, NX> hw;
  if (halfspaces(w, hw) != Status::Success) return r;
  // Origin in the interior: every facet offset strictly positive (relative to the set's size).
  Scalar size = 0;
  StateVec e = StateVec::Zero(n);
  for (Index j = 0; j < n; ++j) {
    e.setZero();
    e(j) = 1;
    const Scalar hp = w.support(e), hm = w.support(-e);
    if (!std::isfinite(hp) || !std::isfinite(hm)) return r;  // unbounded (or empty)
    size = std::max(size, std::max(std::abs(hp), std::abs(hm)));
  }
  const Scalar interior_tol = Scalar(1e3) * std::numeric_limits<Scalar>::epsilon() * std::max(size, Scalar(1));
  for (Index i = 0; i < hw.rows(); ++i)
    if (!(hw.g(i) > interior_tol * hw.F.row(i).norm())) return r;

  // Running sums h_{F_s}(+-e_j).
  StateVec sum_p = StateVec::Zero(n), sum_m = StateVec::Zero(n), at(n);
  StateMat apow = StateMat::Identity(n, n);  // A^{s-1} at the top of the loop
  std::vector<StateMat, Eigen::aligned_allocator<StateMat>> powers;
  for (int s = 1;; ++s) {
    powers.push_back(apow);
    for (Index j = 0; j < n; ++j) {
      sum_p(j) += w.support(apow.row(j).transpose());   // (A^k)' e_j = row j of A^k
      sum_m(j) += w.support(-apow.row(j).transpose());
    }
    apow = (a_k * apow).eval();  // A^s
    Scalar alpha = 0;
    for (Index i = 0; i < hw.rows(); ++i) {
      at.noalias() = apow.transpose() * hw.F.row(i).transpose();
      alpha = std::max(alpha, w.support(at) / hw.g(i));
    }
    const Scalar m = std::max(sum_p.maxCoeff(), sum_m.maxCoeff());
    r.alpha = alpha;
    r.s = s;
    r.M = m;
    const bool done = alpha <= epsilon / (epsilon + m);
    if (done || s >= settings.max_s) {
      if (!(alpha < Scalar(1)) || !std::isfinite(m)) {
        r.status = Status::MaxIterations;
        return r;
      }
      r.set.set_terms(std::move(powers), Scalar(1) / (Scalar(1) - alpha));
      r.status = done ? Status::Success : Status::MaxIterations;
      return r;
    }
  }
}

}  // namespace rtoc
