#pragma once
/// \file
/// \brief `rtoc::CholmodKktBackend`, `rtoc::OcpQpCholmodIpm`: the OCP-QP interior-point
/// method of qp/ocp_qp_ipm.hpp with every Newton system solved as one sparse KKT system by
/// CHOLMOD's simplicial LDL' (SuiteSparse). For large and Dynamic-size problems, and as a
/// third, independent Newton solver next to the Riccati recursion and the dense LDLT.
///
/// Enabled by the optional CMake target `rtoc::suitesparse` (Debian `libsuitesparse-dev`:
/// `cholmod.h` and `libcholmod`). Double precision only (CHOLMOD's real double type).
///
/// ## Method
/// Variables are ordered stage by stage, `[x_0, u_0, pi_0, x_1, u_1, pi_1, ..., x_N]`;
/// the Newton system of `OcpQpIpm` is
/// ```
///   K = [ Ht  E' ]   Ht = blkdiag([Qt St'; St Rt]) (barrier-augmented, riccati_ipm.hpp),
///       [ E   0  ]   E dz = A_k dx_k + B_k du_k - dx_{k+1},   K [dz; dpi] = -[h; rb].
/// ```
/// K is indefinite and LDL' without pivoting can break down on it (a zero pivot wherever
/// the fill-reducing ordering puts a multiplier before the primal variables it couples).
/// CHOLMOD factorises instead the quasi-definite
/// ```
///   K_d = K + blkdiag(+delta I on dz, -delta I on dpi),      delta = 1e-8 + eps^2 max(1, |diag Ht|)
/// ```
/// which has an LDL' factorisation for every symmetric permutation (Vanderbei 1995,
/// "Symmetric quasidefinite matrices", SIAM J. Optim. 5(1)), so AMD may order it freely;
/// the step of the unmodified K is then recovered by iterative refinement,
/// `z <- z + K_d^{-1} (b - K z)`, until `|b - K z|_inf <= 16 eps (|b|_inf + |K|_inf |z|_inf)`
/// or `max_refinement` steps (the same regularise-and-refine scheme as OSQP's and
/// Clarabel's QDLDL solvers). With x0 fixed the x_0 block is decoupled (identity, zero
/// right-hand side), as in the dense backend, so the pattern never changes.
///
/// ## Math-to-code map
/// ```
///   natural pattern         upper triangle of K, variables in stage order (setup):
///     column x_k,j          rows pi_{k-1},j (-1);  x_k,0..j (Qt)
///     column u_k,j          rows x_k,* (St'), u_k,0..j (Rt)
///     column pi_k,j         rows x_k,* (A_k'), u_k,* (B_k'), pi_k,j (-delta)
///   P (constructor)         cholmod_amd of the natural pattern; CHOLMOD factorises
///                           P K_d P' in its natural order (map_: entry -> CSC slot,
///                           pinv_: variable -> position), cholmod_analyze once
///   factorize()             fill_values (K_d, |K|_inf), cholmod_factorize (simplicial
///                           LDL'); every pivot D_jj finite and non-zero, else NotPositiveDefinite
///   solve()                 rhs = -P [h; rb]; z = K_d^{-1} rhs by the factor's triangular
///                           solves (ldl_solve); refinement with r = rhs - K z (residual)
/// ```
///
/// ## Real time
/// The constructor allocates everything: the pattern and its ordering, the symbolic
/// factor, and a first numeric factorisation of a quasi-definite matrix with the same
/// pattern (so that CHOLMOD's numeric storage exists). `factorize()` then calls
/// `cholmod_factorize` on a matrix that is already in factor order (CHOLMOD would
/// otherwise allocate a permuted copy on every call), and `solve()` runs its own
/// triangular solves on the factor (`cholmod_solve2` allocates even with reused
/// workspaces): no `operator new` and no SuiteSparse allocation (both counted in
/// tests/ext/test_suitesparse.cpp). A backend is neither copyable nor movable (it owns a
/// `cholmod_common`), so neither is an `OcpQpCholmodIpm`.

#include <cholmod.h>

#include <Eigen/Core>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <type_traits>
#include <vector>

#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/qp/ocp_qp.hpp"
#include "rtoc/qp/ocp_qp_ipm.hpp"

namespace rtoc {

/// \brief CHOLMOD sparse-KKT backend of `OcpQpIpm` (see the file comment).
/// \tparam Scalar must be double; \tparam NX, NU, NG, N as in `OcpQp`
template <typename Scalar, int NX, int NU, int NG, int N>
class CholmodKktBackend {
  static_assert(std::is_same<Scalar, double>::value, "CholmodKktBackend: CHOLMOD factorises double only");

 public:
  using Qp = OcpQp<Scalar, NX, NU, NG, N>;              ///< the QP type
  using Work = detail::OcpIpmWork<Scalar, NX, NU, NG>;  ///< per-stage IPM workspace

  /// Refinement steps at most per solve (each: one K product and one pair of triangular solves).
  static constexpr int max_refinement = 10;

  /// \param[in] horizon N, \param[in] nx, nu, ng sizes. Builds the pattern, orders and
  /// analyses it and allocates every CHOLMOD object (the only allocating call).
  CholmodKktBackend(Index horizon, Index nx, Index nu, Index ng)
      : n_(horizon), nx_(nx), nu_(nu), stage_(2 * nx + nu), dim_(horizon * (2 * nx + nu) + nx),
        gc_(Eigen::MatrixXd::Zero(ng, nx)), gd_(Eigen::MatrixXd::Zero(ng, nu)),
        z_(Eigen::VectorXd::Zero(dim_)), r_(Eigen::VectorXd::Zero(dim_)), rhs_(Eigen::VectorXd::Zero(dim_)),
        sign_(Eigen::VectorXd::Zero(dim_)) {
    cholmod_start(&cm_);
    cm_.print = 0;
    cm_.supernodal = CHOLMOD_SIMPLICIAL;
    cm_.final_ll = false;  // keep LDL'
    ok_ = setup();
  }
  ~CholmodKktBackend() {
    cholmod_free_factor(&lfac_, &cm_);
    cholmod_free_sparse(&a_, &cm_);
    cholmod_finish(&cm_);
  }
  CholmodKktBackend(const CholmodKktBackend&) = delete;
  CholmodKktBackend& operator=(const CholmodKktBackend&) = delete;

  /// \brief Write the regularised KKT values and factorise (reads wx, wu, wg).
  /// \return Success, or NotPositiveDefinite when CHOLMOD failed or a pivot is zero or not finite
  Status factorize(const Qp& qp, const StageArray<Work, N>& work, bool x0_fixed, Scalar reg) {
    if (!ok_) return Status::NotPositiveDefinite;
    fill_values(qp, work, x0_fixed, reg);
    if (!cholmod_factorize(a_, lfac_, &cm_) || cm_.status != CHOLMOD_OK || lfac_->minor < size_t(dim_))
      return Status::NotPositiveDefinite;
    // Simplicial LDL': D_jj is the first entry of column j of L.
    const double* lx = static_cast<const double*>(lfac_->x);
    const int* lp = static_cast<const int*>(lfac_->p);
    for (Index j = 0; j < dim_; ++j) {
      const double d = lx[lp[j]];
      if (!(d != 0.0) || !std::isfinite(d)) return Status::NotPositiveDefinite;
    }
    return Status::Success;
  }

  /// \brief Solve with the stored factorisation and refine against the unregularised K
  /// (reads hx, hu, rb; writes dx, du, dpi).
  void solve(const Qp&, StageArray<Work, N>& work, bool x0_fixed) {
    // rhs in the factor's (permuted) order: entry pinv[v] holds variable v.
    for (Index k = 0; k <= n_; ++k) {
      const Work& w = work[size_t(k)];
      const Index o = k * stage_;
      for (Index i = 0; i < nx_; ++i) rhs_(pinv_[size_t(o + i)]) = (k == 0 && x0_fixed) ? 0.0 : -w.hx(i);
      if (k == n_) break;
      for (Index i = 0; i < nu_; ++i) rhs_(pinv_[size_t(o + nx_ + i)]) = -w.hu(i);
      for (Index i = 0; i < nx_; ++i) rhs_(pinv_[size_t(o + nx_ + nu_ + i)]) = -w.rb(i);
    }
    const double bnorm = rhs_.lpNorm<Eigen::Infinity>();
    z_ = rhs_;
    ldl_solve(z_);
    refinements_ = 0;
    for (int it = 0; it < max_refinement; ++it) {
      residual();  // r = rhs - K z
      const double lim = 16 * std::numeric_limits<double>::epsilon() *
                         (bnorm + knorm_ * z_.lpNorm<Eigen::Infinity>());
      const double rn = r_.lpNorm<Eigen::Infinity>();
      if (!(rn > lim)) break;  // converged (or NaN: nothing to gain)
      ldl_solve(r_);
      z_ += r_;
      ++refinements_;
    }
    for (Index k = 0; k <= n_; ++k) {
      Work& w = work[size_t(k)];
      const Index o = k * stage_;
      for (Index i = 0; i < nx_; ++i) w.dx(i) = z_(pinv_[size_t(o + i)]);
      if (k == n_) break;
      for (Index i = 0; i < nu_; ++i) w.du(i) = z_(pinv_[size_t(o + nx_ + i)]);
      for (Index i = 0; i < nx_; ++i) w.dpi(i) = z_(pinv_[size_t(o + nx_ + nu_ + i)]);
    }
  }

  /// \brief Refinement steps taken by the last solve() (0 when the regularised solve was already exact).
  int refinements() const noexcept { return refinements_; }
  /// \brief The static regularisation delta of the last factorisation.
  double delta() const noexcept { return delta_; }
  /// \brief Non-zeros of the factor L (D included) after the fill-reducing ordering.
  std::size_t factor_nonzeros() const noexcept {
    if (lfac_ == nullptr || lfac_->nz == nullptr) return 0;
    const int* nz = static_cast<const int*>(lfac_->nz);
    std::size_t t = 0;
    for (Index j = 0; j < dim_; ++j) t += std::size_t(nz[j]);
    return t;
  }
  /// \brief False when CHOLMOD could not be set up (then every factorize() fails).
  bool valid() const noexcept { return ok_; }

 private:
  bool is_pi(Index v) const { return v < n_ * stage_ && v % stage_ >= nx_ + nu_; }

  // Constructor work: the natural pattern (upper triangle of K, variables in stage order,
  // see the file comment's map), its AMD ordering, the permuted pattern that CHOLMOD
  // factorises in its natural order (so that cholmod_factorize neither permutes nor
  // allocates), the map from natural entries to permuted positions, and one numeric
  // factorisation of a quasi-definite matrix with that pattern.
  bool setup() {
    std::vector<int> cols, rows;  // natural entries (row <= col), in fill_values' order
    rows.reserve(size_t(dim_) * size_t(stage_));
    cols.reserve(rows.capacity());
    auto add = [&](Index r, Index c) { rows.push_back(int(r)), cols.push_back(int(c)); };
    for (Index k = 0; k <= n_; ++k) {
      const Index o = k * stage_, po = o - stage_ + nx_ + nu_;  // pi_{k-1}
      for (Index j = 0; j < nx_; ++j) {  // column x_k,j
        if (k > 0) add(po + j, o + j);
        for (Index i = 0; i <= j; ++i) add(o + i, o + j);
      }
      if (k == n_) break;
      for (Index j = 0; j < nu_; ++j) {  // column u_k,j
        for (Index i = 0; i < nx_; ++i) add(o + i, o + nx_ + j);
        for (Index i = 0; i <= j; ++i) add(o + nx_ + i, o + nx_ + j);
      }
      for (Index j = 0; j < nx_; ++j) {  // column pi_k,j
        for (Index i = 0; i < nx_ + nu_; ++i) add(o + i, o + nx_ + nu_ + j);
        add(o + nx_ + nu_ + j, o + nx_ + nu_ + j);
      }
    }
    const std::size_t nnz = rows.size();
    // AMD on the natural pattern (cholmod_amd orders A + A' given the upper triangle).
    cholmod_sparse* nat = cholmod_allocate_sparse(size_t(dim_), size_t(dim_), nnz, false, true, 1, CHOLMOD_PATTERN, &cm_);
    if (nat == nullptr) return false;
    {
      int* np = static_cast<int*>(nat->p);
      int* ni = static_cast<int*>(nat->i);
      std::vector<int> cnt(size_t(dim_) + 1, 0);
      for (std::size_t q = 0; q < nnz; ++q) ++cnt[size_t(cols[q]) + 1];
      for (Index c = 0; c < dim_; ++c) cnt[size_t(c) + 1] += cnt[size_t(c)];
      std::copy(cnt.begin(), cnt.end(), np);
      for (std::size_t q = 0; q < nnz; ++q) ni[cnt[size_t(cols[q])]++] = rows[q];
    }
    std::vector<int> perm(static_cast<std::size_t>(dim_), 0);
    const bool ordered = cholmod_amd(nat, nullptr, 0, perm.data(), &cm_);
    cholmod_free_sparse(&nat, &cm_);
    if (!ordered) return false;
    pinv_.assign(size_t(dim_), 0);
    for (Index i = 0; i < dim_; ++i) pinv_[size_t(perm[size_t(i)])] = int(i);
    for (Index i = 0; i < dim_; ++i) sign_(i) = is_pi(perm[size_t(i)]) ? -1.0 : 1.0;
    // Permuted upper triangle, rows sorted within each column; map_[q] = position of entry q.
    std::vector<std::size_t> order(nnz);
    std::vector<int> pr(nnz), pc(nnz);
    for (std::size_t q = 0; q < nnz; ++q) {
      const int a = pinv_[size_t(rows[q])], b = pinv_[size_t(cols[q])];
      pr[q] = std::min(a, b);
      pc[q] = std::max(a, b);
      order[q] = q;
    }
    std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
      return pc[x] != pc[y] ? pc[x] < pc[y] : pr[x] < pr[y];
    });
    a_ = cholmod_allocate_sparse(size_t(dim_), size_t(dim_), nnz, true, true, 1, CHOLMOD_REAL, &cm_);
    if (a_ == nullptr) return false;
    int* ap = static_cast<int*>(a_->p);
    int* ai = static_cast<int*>(a_->i);
    map_.assign(nnz, 0);
    std::fill(ap, ap + dim_ + 1, 0);
    for (std::size_t t = 0; t < nnz; ++t) {
      const std::size_t q = order[t];
      ai[t] = pr[q];
      ++ap[pc[q] + 1];
      map_[q] = int(t);
    }
    for (Index c = 0; c < dim_; ++c) ap[c + 1] += ap[c];
    // Symbolic analysis in the given (already fill-reducing) order.
    cm_.nmethods = 1;
    cm_.method[0].ordering = CHOLMOD_NATURAL;
    cm_.postorder = false;
    lfac_ = cholmod_analyze(a_, &cm_);
    if (lfac_ == nullptr) return false;
    double* ax = static_cast<double*>(a_->x);
    for (Index c = 0; c < dim_; ++c)
      for (int t = ap[c]; t < ap[c + 1]; ++t) ax[t] = ai[t] == c ? sign_(c) : 0.0;
    return cholmod_factorize(a_, lfac_, &cm_) && cm_.status == CHOLMOD_OK && !lfac_->is_super && !lfac_->is_ll;
  }

  // Values of K_d: natural entry q goes to ax[map_[q]]; also |K|_inf (for the refinement test).
  void fill_values(const Qp& qp, const StageArray<Work, N>& work, bool x0_fixed, double reg) {
    double* ax = static_cast<double*>(a_->x);
    double dmax = 1;
    for (Index k = 0; k <= n_; ++k) {  // delta from the largest Hessian diagonal
      const auto& s = qp[k];
      const Work& w = work[size_t(k)];
      for (Index i = 0; i < nx_; ++i) dmax = std::max(dmax, std::fabs(s.Q(i, i)) + std::fabs(w.wx(i)));
      if (k == n_) break;
      for (Index i = 0; i < nu_; ++i) dmax = std::max(dmax, std::fabs(s.R(i, i)) + std::fabs(w.wu(i)) + reg);
    }
    // Static part for O(1)-scaled data, proportional part eps^2 |diag| for barrier terms
    // that grow to 1e12 and beyond near convergence (Clarabel's defaults).
    constexpr double eps = std::numeric_limits<double>::epsilon();
    delta_ = 1e-8 + eps * eps * dmax;
    std::size_t q = 0;
    auto put = [&](double v) { ax[map_[q++]] = v; };
    for (Index k = 0; k <= n_; ++k) {
      const auto& s = qp[k];
      const Work& w = work[size_t(k)];
      const bool fixed = (k == 0 && x0_fixed);
      // Stage Hessian blocks with the barrier terms (as DenseKktBackend::factorize).
      hxx_ = s.Q;
      hxx_.diagonal() += w.wx;
      if (k < n_) {
        huu_ = s.R;
        huu_.diagonal() += w.wu;
        huu_.diagonal().array() += reg;
        hux_ = s.S;
      }
      if constexpr (NG != 0) {
        gc_ = w.wg.asDiagonal() * s.C;
        hxx_.noalias() += s.C.transpose() * gc_;
        if (k < n_) {
          gd_ = w.wg.asDiagonal() * s.D;
          huu_.noalias() += s.D.transpose() * gd_;
          hux_.noalias() += gd_.transpose() * s.C;
        }
      }
      if (fixed) {
        hxx_.setIdentity();
        hux_.setZero();
      }
      for (Index j = 0; j < nx_; ++j) {  // column x_k,j
        if (k > 0) put(-1.0);
        for (Index i = 0; i <= j; ++i) put(hxx_(i, j) + (i == j ? delta_ : 0.0));
      }
      if (k == n_) break;
      for (Index j = 0; j < nu_; ++j) {  // column u_k,j: St' (rows x), Rt (rows u)
        for (Index i = 0; i < nx_; ++i) put(hux_(j, i));
        for (Index i = 0; i <= j; ++i) put(huu_(i, j) + (i == j ? delta_ : 0.0));
      }
      for (Index j = 0; j < nx_; ++j) {  // column pi_k,j: A_k' (rows x), B_k' (rows u)
        for (Index i = 0; i < nx_; ++i) put(fixed ? 0.0 : s.A(j, i));
        for (Index i = 0; i < nu_; ++i) put(s.B(j, i));
        put(-delta_);
      }
    }
    // |K|_inf from the stored upper triangle (off-diagonal entries count for both rows).
    r_.setZero();
    const int* ap = static_cast<const int*>(a_->p);
    const int* ai = static_cast<const int*>(a_->i);
    for (Index c = 0; c < dim_; ++c)
      for (int t = ap[c]; t < ap[c + 1]; ++t) {
        const Index r = ai[t];
        const double v = r == c ? std::fabs(ax[t] - sign_(c) * delta_) : std::fabs(ax[t]);
        r_(r) += v;
        if (r != c) r_(c) += v;
      }
    knorm_ = r_.maxCoeff();
  }

  // v <- K_d^{-1} v with the simplicial LDL' factor (natural order, unit L below D).
  void ldl_solve(Eigen::VectorXd& v) const {
    const double* lx = static_cast<const double*>(lfac_->x);
    const int* lp = static_cast<const int*>(lfac_->p);
    const int* li = static_cast<const int*>(lfac_->i);
    const int* lnz = static_cast<const int*>(lfac_->nz);
    for (Index j = 0; j < dim_; ++j) {
      const double vj = v(j);
      for (int t = lp[j] + 1; t < lp[j] + lnz[j]; ++t) v(li[t]) -= lx[t] * vj;
    }
    for (Index j = 0; j < dim_; ++j) v(j) /= lx[lp[j]];
    for (Index j = dim_ - 1; j >= 0; --j) {
      double vj = v(j);
      for (int t = lp[j] + 1; t < lp[j] + lnz[j]; ++t) vj -= lx[t] * v(li[t]);
      v(j) = vj;
    }
  }

  // r = rhs - K z, K = K_d without the regularisation (symmetric product over the upper triangle).
  void residual() {
    r_ = rhs_;
    const double* ax = static_cast<const double*>(a_->x);
    const int* ap = static_cast<const int*>(a_->p);
    const int* ai = static_cast<const int*>(a_->i);
    for (Index c = 0; c < dim_; ++c) {
      double acc = 0;
      for (int t = ap[c]; t < ap[c + 1]; ++t) {
        const Index r = ai[t];
        if (r == c) {
          acc += (ax[t] - sign_(c) * delta_) * z_(c);
        } else {
          acc += ax[t] * z_(r);
          r_(r) -= ax[t] * z_(c);
        }
      }
      r_(c) -= acc;
    }
  }

  Index n_, nx_, nu_, stage_, dim_;
  cholmod_common cm_{};
  cholmod_sparse* a_ = nullptr;
  cholmod_factor* lfac_ = nullptr;
  bool ok_ = false;
  double delta_ = 0, knorm_ = 0;
  int refinements_ = 0;
  Eigen::MatrixXd hxx_{Eigen::MatrixXd::Zero(nx_, nx_)}, huu_{Eigen::MatrixXd::Zero(nu_, nu_)},
      hux_{Eigen::MatrixXd::Zero(nu_, nx_)};
  Eigen::MatrixXd gc_, gd_;
  Eigen::VectorXd z_, r_, rhs_, sign_;  // sign_: +1 primal, -1 multiplier (permuted order)
  std::vector<int> pinv_, map_;         // pinv_[variable] = factor position; map_[entry] = CSC slot
};

/// \brief The OCP-QP interior-point method with the CHOLMOD sparse-KKT backend (same API
/// and iterations as `RiccatiIpm`; double only).
template <int NX, int NU, int NG = 0, int N = Dynamic>
using OcpQpCholmodIpm = OcpQpIpm<double, NX, NU, NG, N, CholmodKktBackend<double, NX, NU, NG, N>>;

}  // namespace rtoc
