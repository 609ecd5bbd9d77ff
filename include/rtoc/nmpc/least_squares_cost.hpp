#pragma once
/// \file
/// \brief Least-squares costs of the NMPC problem, with their Gauss–Newton derivatives:
/// ```
///   l_k(x, u) = ||y_k(x, u) - yref_k||^2_{W_k}  (k = 0..N-1),     l_N(x) = ||y_N(x) - yref_N||^2_{W_N}
///   r = y - yref,  J = [Jx Ju] = dy/d[x u]
///   l_x = 2 Jx' W r,  l_u = 2 Ju' W r,  l_xx ~ 2 Jx' W Jx,  l_uu ~ 2 Ju' W Ju,  l_ux ~ 2 Ju' W Jx
/// ```
/// (no factor 1/2, as the problem statements write it; the Gauss–Newton Hessian `2 J'WJ`
/// drops the term `2 sum_i (W r)_i d^2 y_i`, exact when y is linear or r = 0).
///
/// - `LinearLeastSquaresCost`: `y = Vx x + Vu u`, `y_N = Vx_N x`. The Hessian blocks
///   are constant and computed once when the weights are set (the cheap special case:
///   only the gradient is evaluated per stage).
/// - `NonlinearLeastSquaresCost<Output>`: a user output map with analytic Jacobians,
///   ```
///   struct Output {
///     using Scalar = double;  static constexpr int nx, nu, ny, nyn;  // ny: stage, nyn: terminal outputs
///     void stage(const Vec<nx>& x, const Vec<nu>& u, Vec<ny>& y, Mat<ny,nx>& jx, Mat<ny,nu>& ju) const;
///     void terminal(const Vec<nx>& x, Vec<nyn>& y, Mat<nyn,nx>& jx) const;
///   };
///   ```
/// Both satisfy the cost concept of ddp/quadratic_cost.hpp (`stage`, `stage_derivatives`,
/// `terminal`, `terminal_derivatives`, `validate`), so either, or `QuadraticTrackingCost`,
/// or a user cost with an exact Hessian can drive `rtoc::RtiNmpc` (and `IlqrSolver`).
/// References and weights are constant or, after `make_time_varying(N)`, per stage.
/// All derivatives are in ambient coordinates; the solver maps them to the tangent space.

#include <Eigen/Core>
#include <cassert>
#include <vector>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

namespace detail {

/// References and weights of a least-squares cost, constant or per stage (allocated once).
template <typename Scalar, int NY, int NYN>
class LsReferences {
 public:
  using Output = Vec<Scalar, NY>;
  using TerminalOutput = Vec<Scalar, NYN>;
  using Weight = SqMat<Scalar, NY>;
  using TerminalWeight = SqMat<Scalar, NYN>;

  LsReferences(const Weight& w, const TerminalWeight& wn)
      : w_(1, w), yref_(1, Output::Zero(w.rows())), wn_(wn), yrefn_(TerminalOutput::Zero(wn.rows())),
        work_(w.rows(), w.rows()), workn_(wn.rows(), wn.rows()) {
    work_.setZero();
    workn_.setZero();
  }

  /// Per-stage references and weights for horizon N, each initialised with stage 0's. Allocates.
  void make_time_varying(Index horizon) {
    const Weight w = w_.front();
    const Output y = yref_.front();
    w_.assign(size_t(horizon), w);
    yref_.assign(size_t(horizon), y);
  }
  bool time_varying() const noexcept { return w_.size() > 1; }
  Index stages() const noexcept { return Index(w_.size()); }

  const Output& reference(Index k) const { return yref_[idx(k)]; }
  const Weight& weight(Index k) const { return w_[idx(k)]; }
  const TerminalOutput& terminal_reference() const noexcept { return yrefn_; }
  const TerminalWeight& terminal_weight() const noexcept { return wn_; }
  void set_reference(Index k, const Output& y) { yref_[idx(k)] = y; }
  void set_weight(Index k, const Weight& w) { w_[idx(k)] = w; }
  void set_terminal_reference(const TerminalOutput& y) { yrefn_ = y; }
  void set_terminal_weight(const TerminalWeight& w) { wn_ = w; }

  /// InvalidInput for non-finite references or weights that are not symmetric PSD, or
  /// per-stage data whose length differs from the horizon. Allocation-free.
  Status validate(Index horizon) const {
    if (w_.size() != 1 && Index(w_.size()) != horizon) return Status::InvalidInput;
    for (size_t k = 0; k < w_.size(); ++k)
      if (!is_psd(w_[k], work_) || !all_finite(yref_[k])) return Status::InvalidInput;
    if (!is_psd(wn_, workn_) || !all_finite(yrefn_)) return Status::InvalidInput;
    return Status::Success;
  }

 private:
  size_t idx(Index k) const {
    assert(k >= 0);
    return w_.size() == 1 ? 0 : size_t(k);
  }
  std::vector<Weight> w_;
  std::vector<Output> yref_;
  TerminalWeight wn_;
  TerminalOutput yrefn_;
  mutable Weight work_;
  mutable TerminalWeight workn_;
};

}  // namespace detail

/// \brief `l_k = ||Vx x + Vu u - yref_k||^2_{W_k}`, `l_N = ||Vx_N x - yref_N||^2_{W_N}`.
/// \tparam Scalar_ float or double; \tparam NX, NU model sizes; \tparam NY, NYN output sizes
/// (each fixed or Dynamic)
template <typename Scalar_, int NX, int NU, int NY, int NYN = NX>
class LinearLeastSquaresCost {
 public:
  using Scalar = Scalar_;                       ///< float or double
  using State = Vec<Scalar, NX>;                ///< nx
  using Input = Vec<Scalar, NU>;                ///< nu
  using StateMat = SqMat<Scalar, NX>;           ///< nx x nx
  using InputMat = SqMat<Scalar, NU>;           ///< nu x nu
  using CrossMat = Mat<Scalar, NU, NX>;         ///< nu x nx
  using Output = Vec<Scalar, NY>;               ///< stage output / reference (ny)
  using TerminalOutput = Vec<Scalar, NYN>;      ///< terminal output / reference (nyn)
  using Weight = SqMat<Scalar, NY>;             ///< stage weight W_k (ny x ny)
  using TerminalWeight = SqMat<Scalar, NYN>;    ///< terminal weight W_N (nyn x nyn)

  /// \param[in] vx (ny x nx), \param[in] vu (ny x nu), \param[in] w (ny x ny, symmetric PSD),
  /// \param[in] vxn (nyn x nx), \param[in] wn (nyn x nyn). References start at zero. Allocates.
  LinearLeastSquaresCost(const Mat<Scalar, NY, NX>& vx, const Mat<Scalar, NY, NU>& vu, const Weight& w,
                         const Mat<Scalar, NYN, NX>& vxn, const TerminalWeight& wn)
      : vx_(vx), vu_(vu), vxn_(vxn), ref_(w, wn), hxx_(1, StateMat::Zero(vx.cols(), vx.cols())),
        huu_(1, InputMat::Zero(vu.cols(), vu.cols())), hux_(1, CrossMat::Zero(vu.cols(), vx.cols())),
        hn_(StateMat::Zero(vx.cols(), vx.cols())), r_(vx.rows()), wr_(vx.rows()), rn_(vxn.rows()), wrn_(vxn.rows()) {
    assert(vx.rows() == vu.rows() && w.rows() == vx.rows() && vxn.cols() == vx.cols() &&
           wn.rows() == vxn.rows() && "LinearLeastSquaresCost: sizes");
    r_.setZero();
    wr_.setZero();
    rn_.setZero();
    wrn_.setZero();
    update_hessians(0);
    update_terminal_hessian();
  }

  /// \brief Per-stage references and weights over horizon N (initialised with the current
  /// constant ones). Allocates.
  void make_time_varying(Index horizon) {
    ref_.make_time_varying(horizon);
    hxx_.assign(size_t(horizon), hxx_.front());
    huu_.assign(size_t(horizon), huu_.front());
    hux_.assign(size_t(horizon), hux_.front());
  }
  /// \brief Output reference of stage k (all stages while constant).
  void set_reference(Index k, const Output& y) { ref_.set_reference(k, y); }
  /// \brief Weight of stage k (all stages while constant); recomputes its Hessian blocks.
  void set_weight(Index k, const Weight& w) {
    ref_.set_weight(k, w);
    update_hessians(k);
  }
  /// \brief Terminal output reference yref_N.
  void set_terminal_reference(const TerminalOutput& y) { ref_.set_terminal_reference(y); }
  /// \brief Terminal weight W_N; recomputes the terminal Hessian.
  void set_terminal_weight(const TerminalWeight& w) {
    ref_.set_terminal_weight(w);
    update_terminal_hessian();
  }
  /// \brief Output reference of stage k (the shared one while constant).
  const Output& reference(Index k) const { return ref_.reference(k); }
  /// \brief Terminal output reference yref_N.
  const TerminalOutput& terminal_reference() const noexcept { return ref_.terminal_reference(); }

  /// \brief Success, or InvalidInput (see LsReferences::validate). Allocation-free.
  Status validate(Index horizon) const {
    if (!all_finite(vx_) || !all_finite(vu_) || !all_finite(vxn_)) return Status::InvalidInput;
    return ref_.validate(horizon);
  }
  /// \brief True: `r' W r >= 0` with the PSD weights validate() requires (up to rounding).
  constexpr bool nonnegative() const noexcept { return true; }

  /// \brief Running cost l_k(x, u).
  Scalar stage(Index k, const State& x, const Input& u) const {
    residual(k, x, u);
    wr_.noalias() = ref_.weight(k) * r_;
    return r_.dot(wr_);
  }
  /// \brief Cost and derivatives (exact: the output is linear).
  Scalar stage_derivatives(Index k, const State& x, const Input& u, State& lx, Input& lu, StateMat& lxx,
                           InputMat& luu, CrossMat& lux) const {
    residual(k, x, u);
    wr_.noalias() = Scalar(2) * (ref_.weight(k) * r_);
    lx.noalias() = vx_.transpose() * wr_;
    lu.noalias() = vu_.transpose() * wr_;
    const size_t h = ref_.time_varying() ? size_t(k) : 0;
    lxx = hxx_[h];
    luu = huu_[h];
    lux = hux_[h];
    return Scalar(0.5) * r_.dot(wr_);
  }
  /// \brief Terminal cost l_N(x).
  Scalar terminal(const State& x) const {
    rn_.noalias() = vxn_ * x;
    rn_ -= ref_.terminal_reference();
    wrn_.noalias() = ref_.terminal_weight() * rn_;
    return rn_.dot(wrn_);
  }
  /// \brief Terminal cost and derivatives (lx: nx, lxx: nx x nx, exact). Returns l_N(x).
  Scalar terminal_derivatives(const State& x, State& lx, StateMat& lxx) const {
    rn_.noalias() = vxn_ * x;
    rn_ -= ref_.terminal_reference();
    wrn_.noalias() = Scalar(2) * (ref_.terminal_weight() * rn_);
    lx.noalias() = vxn_.transpose() * wrn_;
    lxx = hn_;
    return Scalar(0.5) * rn_.dot(wrn_);
  }

 private:
  void residual(Index k, const State& x, const Input& u) const {
    r_.noalias() = vx_ * x;
    r_.noalias() += vu_ * u;
    r_ -= ref_.reference(k);
  }
  void update_hessians(Index k) {
    const size_t h = ref_.time_varying() ? size_t(k) : 0;
    const Weight& w = ref_.weight(k);
    const Mat<Scalar, NY, NX> wvx = Scalar(2) * (w * vx_);
    const Mat<Scalar, NY, NU> wvu = Scalar(2) * (w * vu_);
    hxx_[h].noalias() = vx_.transpose() * wvx;
    huu_[h].noalias() = vu_.transpose() * wvu;
    hux_[h].noalias() = vu_.transpose() * wvx;
    if (!ref_.time_varying()) {  // a constant weight set through any k applies to all
      for (size_t i = 1; i < hxx_.size(); ++i) {
        hxx_[i] = hxx_[0];
        huu_[i] = huu_[0];
        hux_[i] = hux_[0];
      }
    }
  }
  void update_terminal_hessian() {
    const Mat<Scalar, NYN, NX> wv = Scalar(2) * (ref_.terminal_weight() * vxn_);
    hn_.noalias() = vxn_.transpose() * wv;
  }

  Mat<Scalar, NY, NX> vx_;
  Mat<Scalar, NY, NU> vu_;
  Mat<Scalar, NYN, NX> vxn_;
  detail::LsReferences<Scalar, NY, NYN> ref_;
  std::vector<StateMat> hxx_;
  std::vector<InputMat> huu_;
  std::vector<CrossMat> hux_;
  StateMat hn_;
  mutable Output r_, wr_;
  mutable TerminalOutput rn_, wrn_;
};

/// \brief `l_k = ||y(x, u) - yref_k||^2_{W_k}` with a user output map (see file comment),
/// Gauss–Newton Hessians `2 J'WJ`.
/// \tparam OutputMap the user output map (interface in the file comment)
template <typename OutputMap>
class NonlinearLeastSquaresCost {
 public:
  using Scalar = typename OutputMap::Scalar;    ///< float or double
  ///@{
  /// Sizes from the output map: state, input, stage output and terminal output.
  static constexpr int NX = OutputMap::nx, NU = OutputMap::nu, NY = OutputMap::ny, NYN = OutputMap::nyn;
  ///@}
  using State = Vec<Scalar, NX>;                ///< nx
  using Input = Vec<Scalar, NU>;                ///< nu
  using StateMat = SqMat<Scalar, NX>;           ///< nx x nx
  using InputMat = SqMat<Scalar, NU>;           ///< nu x nu
  using CrossMat = Mat<Scalar, NU, NX>;         ///< nu x nx
  using Output = Vec<Scalar, NY>;               ///< stage output / reference (ny)
  using TerminalOutput = Vec<Scalar, NYN>;      ///< terminal output / reference (nyn)
  using Weight = SqMat<Scalar, NY>;             ///< stage weight W_k (ny x ny)
  using TerminalWeight = SqMat<Scalar, NYN>;    ///< terminal weight W_N (nyn x nyn)

  /// \param[in] map output map (copied), \param[in] w stage weight (ny x ny),
  /// \param[in] wn terminal weight (nyn x nyn); the output sizes come from the weights.
  /// \param[in] nx, nu state and input sizes of the Jacobian workspaces (default NX, NU:
  ///            pass them when those are Dynamic). References start at zero. Allocates.
  NonlinearLeastSquaresCost(const OutputMap& map, const Weight& w, const TerminalWeight& wn, Index nx = NX,
                            Index nu = NU)
      : map_(map), ref_(w, wn), y_(w.rows()), wr_(w.rows()), yn_(wn.rows()), wrn_(wn.rows()),
        jx_(w.rows(), nx), ju_(w.rows(), nu), jxn_(wn.rows(), nx), wjx_(w.rows(), nx), wju_(w.rows(), nu),
        wjxn_(wn.rows(), nx) {
    y_.setZero();
    wr_.setZero();
    yn_.setZero();
    wrn_.setZero();
    jx_.setZero();
    ju_.setZero();
    jxn_.setZero();
    wjx_.setZero();
    wju_.setZero();
    wjxn_.setZero();
  }

  /// \brief Per-stage references and weights over horizon N (initialised with the current
  /// constant ones). Allocates.
  void make_time_varying(Index horizon) { ref_.make_time_varying(horizon); }
  /// \brief Output reference of stage k (all stages while constant).
  void set_reference(Index k, const Output& y) { ref_.set_reference(k, y); }
  /// \brief Weight of stage k (all stages while constant).
  void set_weight(Index k, const Weight& w) { ref_.set_weight(k, w); }
  /// \brief Terminal output reference yref_N.
  void set_terminal_reference(const TerminalOutput& y) { ref_.set_terminal_reference(y); }
  /// \brief Terminal weight W_N.
  void set_terminal_weight(const TerminalWeight& w) { ref_.set_terminal_weight(w); }
  /// \brief Output reference of stage k (the shared one while constant).
  const Output& reference(Index k) const { return ref_.reference(k); }
  /// \brief The output map.
  const OutputMap& output_map() const noexcept { return map_; }
  /// \brief The output map (mutable, e.g. to change its parameters between solves).
  OutputMap& output_map() noexcept { return map_; }

  /// \brief Success, or InvalidInput for non-finite references, weights that are not
  /// symmetric PSD, or per-stage data whose length differs from the horizon. Allocation-free.
  Status validate(Index horizon) const { return ref_.validate(horizon); }
  /// \brief True: `r' W r >= 0` with the PSD weights validate() requires (up to rounding).
  constexpr bool nonnegative() const noexcept { return true; }

  /// \brief Running cost l_k(x, u) (evaluates the output map with its Jacobians).
  Scalar stage(Index k, const State& x, const Input& u) const {
    map_.stage(x, u, y_, jx_, ju_);
    y_ -= ref_.reference(k);
    wr_.noalias() = ref_.weight(k) * y_;
    return y_.dot(wr_);
  }
  /// \brief Cost, gradient and Gauss–Newton Hessian blocks (lx: nx, lu: nu, lxx: nx x nx,
  /// luu: nu x nu, lux: nu x nx). Returns l_k(x, u).
  Scalar stage_derivatives(Index k, const State& x, const Input& u, State& lx, Input& lu, StateMat& lxx,
                           InputMat& luu, CrossMat& lux) const {
    map_.stage(x, u, y_, jx_, ju_);
    y_ -= ref_.reference(k);
    const Weight& w = ref_.weight(k);
    wr_.noalias() = Scalar(2) * (w * y_);
    wjx_.noalias() = Scalar(2) * (w * jx_);
    wju_.noalias() = Scalar(2) * (w * ju_);
    lx.noalias() = jx_.transpose() * wr_;
    lu.noalias() = ju_.transpose() * wr_;
    lxx.noalias() = jx_.transpose() * wjx_;
    luu.noalias() = ju_.transpose() * wju_;
    lux.noalias() = ju_.transpose() * wjx_;
    return Scalar(0.5) * y_.dot(wr_);
  }
  /// \brief Terminal cost l_N(x).
  Scalar terminal(const State& x) const {
    map_.terminal(x, yn_, jxn_);
    yn_ -= ref_.terminal_reference();
    wrn_.noalias() = ref_.terminal_weight() * yn_;
    return yn_.dot(wrn_);
  }
  /// \brief Terminal cost, gradient (nx) and Gauss–Newton Hessian (nx x nx). Returns l_N(x).
  Scalar terminal_derivatives(const State& x, State& lx, StateMat& lxx) const {
    map_.terminal(x, yn_, jxn_);
    yn_ -= ref_.terminal_reference();
    wrn_.noalias() = Scalar(2) * (ref_.terminal_weight() * yn_);
    wjxn_.noalias() = Scalar(2) * (ref_.terminal_weight() * jxn_);
    lx.noalias() = jxn_.transpose() * wrn_;
    lxx.noalias() = jxn_.transpose() * wjxn_;
    return Scalar(0.5) * yn_.dot(wrn_);
  }

 private:
  OutputMap map_;
  detail::LsReferences<Scalar, NY, NYN> ref_;
  mutable Output y_, wr_;
  mutable TerminalOutput yn_, wrn_;
  mutable Mat<Scalar, NY, NX> jx_;
  mutable Mat<Scalar, NY, NU> ju_;
  mutable Mat<Scalar, NYN, NX> jxn_;
  mutable Mat<Scalar, NY, NX> wjx_;
  mutable Mat<Scalar, NY, NU> wju_;
  mutable Mat<Scalar, NYN, NX> wjxn_;
};

}  // namespace rtoc
