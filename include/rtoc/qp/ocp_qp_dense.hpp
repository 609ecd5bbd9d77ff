#pragma once
/// \file
/// \brief Dense-KKT baseline of the OCP-QP interior-point method: the same iterations as
/// `RiccatiIpm` (qp/ocp_qp_ipm.hpp) with every Newton system assembled as one full KKT
/// matrix and solved by Eigen's pivoted LDLT. O((N (nx + nu))^3) per iteration: a reference
/// for tests and benchmarks at small N, not a production solver.
///
/// KKT system (variables z = [x_0, u_0, x_1, u_1, ..., x_N], multipliers pi_0..pi_{N-1}):
/// ```
///   [ Ht  E' ] [dz ]     [ h  ]     Ht = blkdiag([Qt St'; St Rt])  (barrier-augmented, see riccati_ipm.hpp)
///   [ E   0  ] [dpi] = - [ rb ]     E dz: A_k dx_k + B_k du_k - dx_{k+1}
/// ```
/// With x0 fixed the x_0 block is decoupled (identity Hessian block, no coupling, zero
/// right-hand side) so that dx_0 = 0 while the matrix keeps one size.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cassert>

#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/qp/ocp_qp.hpp"
#include "rtoc/qp/ocp_qp_ipm.hpp"

namespace rtoc {

/// \brief Dense-KKT backend of `OcpQpIpm` (see the file comment). Dynamic-size storage,
/// allocated once in the constructor.
template <typename Scalar, int NX, int NU, int NG, int N>
class DenseKktBackend {
 public:
  using Qp = OcpQp<Scalar, NX, NU, NG, N>;                               ///< the QP type
  using Work = detail::OcpIpmWork<Scalar, NX, NU, NG>;                   ///< per-stage IPM workspace
  using MatX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;    ///< dynamic matrix (KKT)
  using VecX = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;                 ///< dynamic vector (right-hand side)

  /// \param[in] horizon N, \param[in] nx, nu, ng sizes; allocates the (N(2nx+nu)+nx)^2 KKT once.
  DenseKktBackend(Index horizon, Index nx, Index nu, Index ng)
      : n_(horizon), nx_(nx), nu_(nu), nz_(horizon * (nx + nu) + nx), dim_(nz_ + horizon * nx),
        kkt_(MatX::Zero(dim_, dim_)), rhs_(VecX::Zero(dim_)), scale_(VecX::Ones(dim_)), ldlt_(dim_),
        gc_(MatX::Zero(ng, nx)), gd_(MatX::Zero(ng, nu)) {}

  /// \brief Assemble and factorise the KKT matrix (reads wx, wu, wg).
  /// \return Success, or NotPositiveDefinite when LDLT reports a failure / zero pivot
  Status factorize(const Qp& qp, const StageArray<Work, N>& work, bool x0_fixed, Scalar reg) {
    kkt_.setZero();
    for (Index k = 0; k <= n_; ++k) {
      const auto& s = qp[k];
      const Work& w = work[size_t(k)];
      const Index xo = xoff(k), uo = uoff(k);
      auto hxx = kkt_.block(xo, xo, nx_, nx_);
      if (k == 0 && x0_fixed) {
        hxx.setIdentity();
      } else {
        hxx = s.Q;
        hxx.diagonal() += w.wx;
        if constexpr (NG != 0) {
          gc_ = w.wg.asDiagonal() * s.C;
          hxx.noalias() += s.C.transpose() * gc_;
        }
      }
      if (k == n_) break;
      auto huu = kkt_.block(uo, uo, nu_, nu_);
      huu = s.R;
      huu.diagonal() += w.wu;
      huu.diagonal().array() += reg;
      auto hux = kkt_.block(uo, xo, nu_, nx_);
      if (!(k == 0 && x0_fixed)) hux = s.S;
      if constexpr (NG != 0) {
        gd_ = w.wg.asDiagonal() * s.D;
        huu.noalias() += s.D.transpose() * gd_;
        if (!(k == 0 && x0_fixed)) hux.noalias() += gd_.transpose() * s.C;
      }
      kkt_.block(xo, uo, nx_, nu_) = hux.transpose();
      // Dynamics rows: A dx_k + B du_k - dx_{k+1}.
      const Index po = nz_ + k * nx_;
      if (!(k == 0 && x0_fixed)) kkt_.block(po, xo, nx_, nx_) = s.A;
      kkt_.block(po, uo, nx_, nu_) = s.B;
      kkt_.block(po, xoff(k + 1), nx_, nx_) = -MatX::Identity(nx_, nx_);
      kkt_.block(xo, po, nx_, nx_) = kkt_.block(po, xo, nx_, nx_).transpose();
      kkt_.block(uo, po, nu_, nx_) = s.B.transpose();
      kkt_.block(xoff(k + 1), po, nx_, nx_) = -MatX::Identity(nx_, nx_);
    }
    // Symmetric scaling S K S with S_ii = 1 / sqrt(max(1, |K_ii|)): near convergence the
    // barrier terms put diagonal entries of ~1e16 next to ones of ~1, and the diagonal
    // pivoting of LDLT then met zero pivots at tolerance 1e-13; scaled, the primal diagonal
    // is at most 1 (solve() scales the right-hand side and the solution with the same S).
    for (Index i = 0; i < dim_; ++i) scale_(i) = Scalar(1) / std::sqrt(std::max(Scalar(1), Scalar(std::abs(kkt_(i, i)))));
    kkt_.array().colwise() *= scale_.array();
    kkt_.array().rowwise() *= scale_.transpose().array();
    ldlt_.compute(kkt_);
    if (ldlt_.info() != Eigen::Success) return Status::NotPositiveDefinite;
    // Pivots only need to be finite and non-zero: the KKT matrix is indefinite by nature,
    // and near convergence its rows are scaled by barrier terms over many decades.
    const auto d = ldlt_.vectorD();
    for (Index i = 0; i < dim_; ++i)
      if (!(d(i) != Scalar(0)) || !std::isfinite(d(i))) return Status::NotPositiveDefinite;
    return Status::Success;
  }

  /// \brief Solve with the stored factorisation (reads hx, hu, rb; writes dx, du, dpi).
  void solve(const Qp&, StageArray<Work, N>& work, bool x0_fixed) {
    for (Index k = 0; k <= n_; ++k) {
      const Work& w = work[size_t(k)];
      if (k == 0 && x0_fixed) rhs_.segment(xoff(0), nx_).setZero();
      else rhs_.segment(xoff(k), nx_) = -w.hx;
      if (k == n_) break;
      rhs_.segment(uoff(k), nu_) = -w.hu;
      rhs_.segment(nz_ + k * nx_, nx_) = -w.rb;
    }
    rhs_.array() *= scale_.array();
    ldlt_.solveInPlace(rhs_);
    rhs_.array() *= scale_.array();
    for (Index k = 0; k <= n_; ++k) {
      Work& w = work[size_t(k)];
      w.dx = rhs_.segment(xoff(k), nx_);
      if (k == n_) break;
      w.du = rhs_.segment(uoff(k), nu_);
      w.dpi = rhs_.segment(nz_ + k * nx_, nx_);
    }
  }

  /// \brief The last assembled KKT matrix (dim x dim), scaled: S K S (see factorize()).
  const MatX& kkt() const noexcept { return kkt_; }

 private:
  Index xoff(Index k) const { return k * (nx_ + nu_); }
  Index uoff(Index k) const { return k * (nx_ + nu_) + nx_; }

  Index n_, nx_, nu_, nz_, dim_;
  MatX kkt_;
  VecX rhs_;
  VecX scale_;  // S of the symmetric scaling (factorize)
  Eigen::LDLT<MatX, Eigen::Lower> ldlt_;
  MatX gc_, gd_;
};

/// \brief Dense-KKT interior-point baseline for `OcpQp` (same API and iterations as
/// `RiccatiIpm`; small N only).
template <typename Scalar, int NX, int NU, int NG = 0, int N = Dynamic>
using OcpQpDenseIpm = OcpQpIpm<Scalar, NX, NU, NG, N, DenseKktBackend<Scalar, NX, NU, NG, N>>;

}  // namespace rtoc
