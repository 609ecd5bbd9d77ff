#pragma once
/// \file
/// \brief `rtoc::QuadraticTrackingCost`: the built-in stage and terminal cost of the
/// DDP problems,
/// ```
///   l_k(x, u) = (x - xref_k)' Q (x - xref_k) + (u - uref_k)' R (u - uref_k),  k = 0..N-1
///   l_N(x)    = (x - xref_N)' Qf (x - xref_N)
/// ```
/// (no factor 1/2, as the problem statements of the examples write it), with
/// constant or time-varying references. Derivatives are analytic and in ambient
/// coordinates (`x` has nx entries, quaternion components compared directly):
/// `l_x = 2 Q (x - xref)`, `l_xx = 2 Q`, `l_u = 2 R (u - uref)`, `l_uu = 2 R`, `l_ux = 0`.
///
/// Cost concept used by `rtoc::IlqrSolver` (a user cost provides the same members):
/// \code
///   Scalar stage(Index k, const State& x, const Input& u) const;
///   Scalar stage_derivatives(Index k, const State& x, const Input& u, StateVec& lx, InputVec& lu,
///                            StateMat& lxx, InputMat& luu, Mat<NU,NX>& lux) const;  // returns l_k
///   Scalar terminal(const State& x) const;
///   Scalar terminal_derivatives(const State& x, StateVec& lx, StateMat& lxx) const;
///   Status validate(Index horizon) const;   // InvalidInput for bad data, no allocation for fixed sizes
///   bool nonnegative() const;   // optional: every l_k and l_N >= 0 for all arguments once
///                               // validate() passed (the line search may then stop a trial
///                               // rollout whose partial cost already rejects it)
/// \endcode
/// The Gauss–Newton iLQR requires `[l_xx l_ux'; l_ux l_uu]` positive semi-definite.

#include <Eigen/Core>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <vector>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief Quadratic tracking cost (see file comment).
/// \tparam Scalar_ float or double
/// \tparam NX      ambient state size, fixed or Dynamic
/// \tparam NU      input size, fixed or Dynamic
template <typename Scalar_, int NX, int NU>
class QuadraticTrackingCost {
 public:
  using Scalar = Scalar_;                 ///< float or double
  using State = Vec<Scalar, NX>;          ///< nx
  using Input = Vec<Scalar, NU>;          ///< nu
  using StateMat = SqMat<Scalar, NX>;     ///< nx x nx
  using InputMat = SqMat<Scalar, NU>;     ///< nu x nu
  using CrossMat = Mat<Scalar, NU, NX>;   ///< nu x nx

  /// \brief Constant references.
  /// \param[in] q    running state weight Q (nx x nx), symmetric positive semi-definite
  /// \param[in] r    input weight R (nu x nu), symmetric positive semi-definite
  /// \param[in] qf   terminal weight Qf (nx x nx), symmetric positive semi-definite
  /// \param[in] xref state reference (nx), used for every k = 0..N
  /// \param[in] uref input reference (nu), used for every k = 0..N-1
  /// Allocates (the reference storage); the weights are checked by validate().
  QuadraticTrackingCost(const StateMat& q, const InputMat& r, const StateMat& qf, const State& xref,
                        const Input& uref)
      : q_(q), r_(r), qf_(qf), xref_(1, xref), uref_(1, uref),
        dx_(q.rows()), du_(r.rows()),
        work_x_(q.rows(), q.rows()), work_u_(r.rows(), r.rows()) {
    dx_.setZero();
    du_.setZero();
    work_x_.setZero();
    work_u_.setZero();
    assert(q.rows() == q.cols() && qf.rows() == q.rows() && r.rows() == r.cols() &&
           xref.size() == q.rows() && uref.size() == r.rows() && "QuadraticTrackingCost: sizes");
  }

  /// \brief Make the references time-varying over horizon N (N+1 state, N input
  /// references), each initialised with the current constant reference. Allocates.
  void make_time_varying(Index horizon) {
    const State x = xref_.front();
    const Input u = uref_.front();
    xref_.assign(std::size_t(horizon + 1), x);
    uref_.assign(std::size_t(horizon), u);
  }
  /// \brief Set the state reference of stage k (time-varying) or of all stages (constant).
  void set_state_reference(Index k, const State& x) { xref_[index(k, xref_.size())] = x; }
  /// \brief Set the input reference of stage k (time-varying) or of all stages (constant).
  void set_input_reference(Index k, const Input& u) { uref_[index(k, uref_.size())] = u; }
  /// \brief State reference at stage k (0..N).
  const State& state_reference(Index k) const { return xref_[index(k, xref_.size())]; }
  /// \brief Input reference at stage k (0..N-1).
  const Input& input_reference(Index k) const { return uref_[index(k, uref_.size())]; }
  /// \brief Running state weight Q (mutable; re-validated by every solve).
  StateMat& q() noexcept { return q_; }
  /// \brief Input weight R (mutable; re-validated by every solve).
  InputMat& r() noexcept { return r_; }
  /// \brief Terminal weight Qf (mutable; re-validated by every solve).
  StateMat& qf() noexcept { return qf_; }
  /// \brief Running state weight Q.
  const StateMat& q() const noexcept { return q_; }
  /// \brief Input weight R.
  const InputMat& r() const noexcept { return r_; }
  /// \brief Terminal weight Qf.
  const StateMat& qf() const noexcept { return qf_; }

  /// \brief Success, or InvalidInput when a weight is non-finite, asymmetric or has
  /// an eigenvalue below `-1e3 eps max(1, max|W_ii|)` (tested by a Cholesky of
  /// `W + 1e3 eps max(1, max|W_ii|) I`), a reference holds NaN/Inf, or time-varying
  /// references do not match the horizon. No allocation for fixed NX, NU.
  Status validate(Index horizon) const {
    if (!is_psd(q_, work_x_) || !is_psd(qf_, work_x_) || !is_psd(r_, work_u_)) return Status::InvalidInput;
    if (xref_.size() != 1 && Index(xref_.size()) != horizon + 1) return Status::InvalidInput;
    if (uref_.size() != 1 && Index(uref_.size()) != horizon) return Status::InvalidInput;
    for (const State& x : xref_)
      if (!all_finite(x)) return Status::InvalidInput;
    for (const Input& u : uref_)
      if (!all_finite(u)) return Status::InvalidInput;
    return Status::Success;
  }

  /// \brief True: with weights that pass validate() (PSD up to its rounding tolerance)
  /// every term is >= 0, up to rounding of the order of eps |W| |x - xref|^2.
  constexpr bool nonnegative() const noexcept { return true; }

  /// \brief Running cost l_k(x, u).
  Scalar stage(Index k, const State& x, const Input& u) const {
    dx_ = x - state_reference(k);
    du_ = u - input_reference(k);
    return dx_.dot(q_ * dx_) + du_.dot(r_ * du_);
  }

  /// \brief Running cost and its ambient derivatives (lx: nx, lu: nu, lxx: nx x nx,
  /// luu: nu x nu, lux: nu x nx). Returns l_k(x, u).
  Scalar stage_derivatives(Index k, const State& x, const Input& u, State& lx, Input& lu,
                           StateMat& lxx, InputMat& luu, CrossMat& lux) const {
    dx_ = x - state_reference(k);
    du_ = u - input_reference(k);
    lx.noalias() = Scalar(2) * (q_ * dx_);
    lu.noalias() = Scalar(2) * (r_ * du_);
    lxx = Scalar(2) * q_;
    luu = Scalar(2) * r_;
    lux.setZero();
    return Scalar(0.5) * (dx_.dot(lx) + du_.dot(lu));
  }

  /// \brief Terminal cost l_N(x).
  Scalar terminal(const State& x) const {
    dx_ = x - xref_.back();
    return dx_.dot(qf_ * dx_);
  }

  /// \brief Terminal cost and derivatives (lx: nx, lxx: nx x nx). Returns l_N(x).
  Scalar terminal_derivatives(const State& x, State& lx, StateMat& lxx) const {
    dx_ = x - xref_.back();
    lx.noalias() = Scalar(2) * (qf_ * dx_);
    lxx = Scalar(2) * qf_;
    return Scalar(0.5) * dx_.dot(lx);
  }

 private:
  static std::size_t index(Index k, std::size_t n) { return n == 1 ? 0 : std::size_t(k); }

  StateMat q_;
  InputMat r_;
  StateMat qf_;
  std::vector<State> xref_;
  std::vector<Input> uref_;
  mutable State dx_;
  mutable Input du_;
  mutable StateMat work_x_;
  mutable InputMat work_u_;
};

}  // namespace rtoc
