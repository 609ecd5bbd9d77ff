#pragma once
/// \file
/// \brief `rtoc::CbfQpFilter`: minimally modify a nominal input so that the state
/// stays in the safe set of any number of CBFs / HOCBFs.
///
/// The QP solved at every tick (decision z = [u; delta], Ames et al., IEEE TAC
/// 62(8) 2017, Eq. (31) without the CLF; slack as in their relaxed form):
/// ```
///   minimise   0.5 (u - u_nom)' W (u - u_nom) + 0.5 k delta^2
///   subject to a_i' u + s_i delta >= b_i      i = 1..n_cbf (safety/cbf.hpp rows)
///              u_min <= u <= u_max,  delta >= 0
/// ```
/// `s_i = 1` for soft CBFs when `use_slack` is set, else 0 (hard constraint; delta
/// is then decoupled and stays 0). Solved by `rtoc::DenseQp` (Goldfarb–Idnani),
/// with W and k fixed between calls so the Hessian is factorised once, and warm
/// started from the previous tick's active set.
///
/// Behaviour when the problem cannot be solved (never NaN, always within bounds):
/// - hard problem infeasible (or solver failure): the relaxed problem (every CBF
///   soft, slack weight k) is solved; its u is returned with `Status::Infeasible`.
///   It is the input of least total violation in the k-weighted sense.
/// - relaxed problem fails too, or bad data (NaN/Inf in x, u_nom or in a CBF row):
///   the last returned input, clamped to the current bounds (0 clamped before the
///   first successful tick), with `InvalidInput` / `NumericalFailure` / the solver's status.
/// Safety is certified only with `Status::Success` and `info().slack == 0`.

#include <Eigen/Core>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/qp/dense_qp.hpp"
#include "rtoc/safety/barrier.hpp"
#include "rtoc/safety/cbf.hpp"
#include "rtoc/safety/class_k.hpp"

namespace rtoc {

/// \brief Settings of `CbfQpFilter`.
template <typename Scalar>
struct CbfQpFilterSettings {
  bool use_slack = false;           ///< relax soft CBFs with delta >= 0 (safety no longer certified)
  Scalar slack_weight = Scalar(1e6);  ///< k > 0: cost 0.5 k delta^2 [1/unit(b)^2]
  DenseQpSettings<Scalar> qp{};     ///< settings of the inner QP solver

  /// \brief Success, or InvalidInput (k not finite positive, bad QP settings).
  Status validate() const noexcept {
    if (!(slack_weight > Scalar(0) && std::isfinite(slack_weight))) return Status::InvalidInput;
    return qp.validate();
  }
};

/// \brief Result of one `CbfQpFilter::filter` call.
template <typename Scalar>
struct CbfQpFilterInfo {
  Status status = Status::InvalidInput;   ///< see the file comment
  Status qp_status = Status::InvalidInput; ///< status of the (first) QP solve
  int qp_iterations = 0;                  ///< active-set changes in the QP(s)
  bool fallback = false;                  ///< true when u is not the hard-QP optimum
  Scalar slack = Scalar(0);               ///< delta at the solution (0 when hard)
  Scalar min_h = Scalar(0);               ///< min_i h_i(x) over the CBFs (+inf if none)
  Scalar min_psi1 = Scalar(0);            ///< min_i psi_1,i(x)
  Index active_cbfs = 0;                  ///< CBF rows active at the solution
  Scalar intervention = Scalar(0);        ///< |u_safe - u_nom|_inf
};

/// \brief CBF-QP safety filter (see file comment).
/// \tparam System control-affine system (e.g. `ControlAffine<Model>`): Scalar, nx, nu,
///                State, Input, StateJacobian, InputJacobian, state_dim(), input_dim(),
///                evaluate(x, f0, df0dx, g)
/// \tparam MaxCbf compile-time maximum number of CBFs (or Dynamic, then in the constructor)
template <typename System, int MaxCbf>
class CbfQpFilter {
 public:
  using Scalar = typename System::Scalar;        ///< float or double
  static constexpr int NX = System::nx;          ///< state size (or Dynamic)
  static constexpr int NU = System::nu;          ///< input size (or Dynamic)
  static constexpr int NZ = size_add(NU, 1);     ///< QP variables z = [u; delta]: nu + 1
  using State = typename System::State;          ///< nx
  using Input = typename System::Input;          ///< nu
  using Settings = CbfQpFilterSettings<Scalar>;  ///< filter settings
  using Info = CbfQpFilterInfo<Scalar>;          ///< result summary of a filter() call
  using CbfType = Cbf<Scalar, NX>;               ///< one (HO)CBF
  using Qp = DenseQp<Scalar, NZ, MaxCbf>;        ///< the inner QP solver, one row per CBF

  /// \brief Allocate everything. Bounds start at +-inf, W = I, no CBF.
  /// \param[in] system   control-affine system (copied)
  /// \param[in] settings filter settings
  /// \param[in] max_cbf  capacity (must equal MaxCbf when fixed)
  explicit CbfQpFilter(const System& system, const Settings& settings = {},
                       Index max_cbf = (MaxCbf == Dynamic ? 0 : MaxCbf))
      : sys_(system),
        settings_(settings),
        nx_(system.state_dim()),
        nu_(system.input_dim()),
        cap_(max_cbf),
        qp_(settings.qp, nu_ + 1, max_cbf),
        relaxed_(settings.qp, nu_ + 1, max_cbf),
        f0_(nx_),
        df0_(nx_, nx_),
        g_(nx_, nu_),
        ws_(nx_),
        h_(nu_ + 1, nu_ + 1),
        q_(nu_ + 1),
        c_(max_cbf, nu_ + 1),
        lb_(max_cbf),
        ub_(max_cbf),
        zlb_(nu_ + 1),
        zub_(nu_ + 1),
        weights_(nu_),
        u_(nu_),
        umin_(nu_),
        umax_(nu_) {
    assert((MaxCbf == Dynamic || max_cbf == MaxCbf) && "CbfQpFilter: max_cbf does not match MaxCbf");
    f0_.setZero();
    df0_.setZero();
    g_.setZero();
    row_.a.setZero(nu_);
    c_.setZero();
    lb_.setConstant(-inf());
    ub_.setConstant(inf());
    q_.setZero();
    weights_.setOnes();
    u_.setZero();
    umin_.setConstant(-inf());
    umax_.setConstant(inf());
    update_hessian();
  }

  /// \brief Append a CBF. \return Success; InvalidInput (bad CBF, or capacity reached)
  Status add_cbf(const CbfType& cbf) {
    if (count_ >= cap_ || cbf.validate() != Status::Success) return Status::InvalidInput;
    cbfs_[count_++] = cbf;
    qp_.clear_warm_start();
    return Status::Success;
  }
  /// \brief Remove all CBFs.
  void clear_cbfs() noexcept {
    count_ = 0;
    qp_.clear_warm_start();
  }
  /// \brief Number of CBFs.
  Index num_cbfs() const noexcept { return count_; }
  /// \brief CBF i (0 <= i < num_cbfs()) for in-place parameter changes (e.g. moving obstacles).
  CbfType& cbf(Index i) noexcept {
    assert(i >= 0 && i < count_);
    return cbfs_[i];
  }

  /// \brief Input box (infinite entries allowed). Previous bounds kept on failure.
  /// \return Success; InvalidInput (NaN, u_min > u_max, u_min = +inf, u_max = -inf)
  Status set_input_bounds(const Input& umin, const Input& umax) {
    for (Index i = 0; i < nu_; ++i)
      if (!(umin(i) <= umax(i)) || umin(i) == inf() || umax(i) == -inf()) return Status::InvalidInput;
    umin_ = umin;
    umax_ = umax;
    return Status::Success;
  }
  /// \brief Diagonal input weights W (all finite > 0). The QP Hessian diag(W, slack_weight)
  /// is factorised here, so weights the QP cannot use are refused now rather than by every
  /// later filter() call.
  /// \return Success; InvalidInput (an entry not finite > 0); NotPositiveDefinite (the
  ///         Hessian's smallest entry is below the Cholesky pivot threshold, 8 eps times its
  ///         largest: weights and slack weight spanning more than ~5e14). Old weights kept on
  ///         failure.
  Status set_input_weights(const Input& w) {
    for (Index i = 0; i < nu_; ++i)
      if (!(w(i) > Scalar(0) && std::isfinite(w(i)))) return Status::InvalidInput;
    const Input previous = weights_;
    weights_ = w;
    const Status st = update_hessian();
    if (st != Status::Success) {
      weights_ = previous;
      update_hessian();
    }
    return st;
  }
  /// \brief Replace the settings.
  /// \return Success; InvalidInput (settings invalid); NotPositiveDefinite (slack_weight
  ///         and the input weights span beyond the pivot threshold, as in
  ///         set_input_weights). Old settings kept on failure.
  Status set_settings(const Settings& s) {
    if (s.validate() != Status::Success) return Status::InvalidInput;
    const Settings previous = settings_;
    settings_ = s;
    qp_.settings() = s.qp;
    relaxed_.settings() = s.qp;
    const Status st = update_hessian();
    if (st != Status::Success) {
      settings_ = previous;
      qp_.settings() = previous.qp;
      relaxed_.settings() = previous.qp;
      update_hessian();
    }
    return st;
  }

  /// \brief Filter the nominal input: `u_safe = argmin` of the file-comment QP.
  /// \param[in] x     state (nx)
  /// \param[in] u_nom nominal input (nu)
  /// \return info; `input()` holds u_safe (always finite and within the bounds)
  const Info& filter(const State& x, const Input& u_nom) {
    info_ = Info{};
    if (!all_finite(x) || !all_finite(u_nom)) return fallback(Status::InvalidInput);
    sys_.evaluate(x, f0_, df0_, g_);
    if (!all_finite(f0_) || !all_finite(df0_) || !all_finite(g_)) return fallback(Status::NumericalFailure);

    Scalar min_h = inf(), min_psi = inf();
    for (Index i = 0; i < count_; ++i) {
      if (build_cbf_row(cbfs_[i], x, f0_, df0_, g_, row_, ws_) != Status::Success)
        return fallback(Status::NumericalFailure);
      c_.row(i).head(nu_) = row_.a.transpose();
      c_(i, nu_) = (settings_.use_slack && cbfs_[i].soft) ? Scalar(1) : Scalar(0);
      lb_(i) = row_.b;
      min_h = std::min(min_h, row_.h);
      min_psi = std::min(min_psi, row_.psi1);
    }
    for (Index i = count_; i < cap_; ++i) {
      c_.row(i).setZero();
      lb_(i) = -inf();
    }
    info_.min_h = min_h;
    info_.min_psi1 = min_psi;
    q_.head(nu_) = -weights_.cwiseProduct(u_nom);
    q_(nu_) = Scalar(0);
    zlb_.head(nu_) = umin_;
    zub_.head(nu_) = umax_;
    zlb_(nu_) = settings_.use_slack ? Scalar(0) : -inf();
    zub_(nu_) = inf();

    const auto& qi = qp_.solve(q_, c_, lb_, ub_, zlb_, zub_);
    info_.qp_status = qi.status;
    info_.qp_iterations = qi.iterations;
    if (qi.status == Status::Success) {
      accept(qp_, u_nom);
      info_.status = Status::Success;
      return info_;
    }
    if (qi.status == Status::InvalidInput || qi.status == Status::NotPositiveDefinite)
      return fallback(qi.status);
    // Relaxed problem: every CBF soft with slack delta >= 0 (always feasible when the
    // input box is non-empty, since delta is unbounded above).
    for (Index i = 0; i < count_; ++i) c_(i, nu_) = Scalar(1);
    zlb_(nu_) = Scalar(0);
    const auto& ri = relaxed_.solve(q_, c_, lb_, ub_, zlb_, zub_);
    info_.qp_iterations += ri.iterations;
    if (ri.status != Status::Success) return fallback(qi.status);
    accept(relaxed_, u_nom);
    info_.fallback = true;
    info_.status = Status::Infeasible;
    return info_;
  }

  /// \brief u_safe of the last `filter` call (nu).
  const Input& input() const noexcept { return u_; }
  /// \brief Info of the last `filter` call.
  const Info& info() const noexcept { return info_; }
  /// \brief Current settings (constructor or last successful set_settings()).
  const Settings& settings() const noexcept { return settings_; }
  /// \brief The control-affine system (the constructor's copy).
  const System& system() const noexcept { return sys_; }
  /// \brief The inner QP solver (read-only, e.g. for its Info).
  const Qp& qp() const noexcept { return qp_; }

 private:
  static constexpr Scalar inf() noexcept { return std::numeric_limits<Scalar>::infinity(); }

  Status update_hessian() {
    h_.setZero();
    h_.diagonal().head(nu_) = weights_;
    h_(nu_, nu_) = settings_.slack_weight;
    relaxed_h_ok_ = relaxed_.set_hessian(h_) == Status::Success;
    const Status st = qp_.set_hessian(h_);
    qp_.clear_warm_start();
    return st;
  }

  void accept(const Qp& qp, const Input& u_nom) {
    const auto& z = qp.solution();
    // The QP meets the box to round-off; clamp so the bounds hold exactly.
    for (Index i = 0; i < nu_; ++i) u_(i) = std::min(std::max(z(i), umin_(i)), umax_(i));
    info_.slack = std::max(Scalar(0), z(nu_));
    info_.active_cbfs = 0;
    for (Index i = 0; i < count_; ++i) info_.active_cbfs += qp.multipliers()(i) != Scalar(0);
    info_.intervention = nu_ ? (u_ - u_nom).cwiseAbs().maxCoeff() : Scalar(0);
  }

  const Info& fallback(Status s) {
    for (Index i = 0; i < nu_; ++i) u_(i) = std::min(std::max(u_(i), umin_(i)), umax_(i));
    info_.status = s;
    info_.fallback = true;
    return info_;
  }

  // Fixed-capacity CBF storage: an array for fixed MaxCbf, a one-off heap array otherwise.
  struct CbfStore {
    explicit CbfStore(Index n) : n_(n) {
      if constexpr (MaxCbf == Dynamic) data_ = n > 0 ? new CbfType[std::size_t(n)] : nullptr;
    }
    ~CbfStore() {
      if constexpr (MaxCbf == Dynamic) delete[] data_;
    }
    CbfStore(const CbfStore&) = delete;
    CbfStore& operator=(const CbfStore&) = delete;
    CbfType& operator[](Index i) noexcept {
      if constexpr (MaxCbf == Dynamic) return data_[i];
      else return fixed_[std::size_t(i)];
    }
    Index n_;
    CbfType* data_ = nullptr;
    CbfType fixed_[MaxCbf == Dynamic ? 1 : (MaxCbf > 0 ? MaxCbf : 1)];
  };

  System sys_;
  Settings settings_;
  Index nx_, nu_, cap_, count_ = 0;
  Qp qp_, relaxed_;
  bool relaxed_h_ok_ = false;
  State f0_;
  typename System::StateJacobian df0_;
  typename System::InputJacobian g_;
  CbfWorkspace<Scalar, NX> ws_;
  CbfRow<Scalar, NU> row_;
  SqMat<Scalar, NZ> h_;
  Vec<Scalar, NZ> q_;
  Mat<Scalar, MaxCbf, NZ> c_;
  Vec<Scalar, MaxCbf> lb_, ub_;
  Vec<Scalar, NZ> zlb_, zub_;
  Input weights_, u_, umin_, umax_;
  CbfStore cbfs_{cap_};
  Info info_;
};

}  // namespace rtoc
