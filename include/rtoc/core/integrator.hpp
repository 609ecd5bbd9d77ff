#pragma once
/// \file
/// \brief Explicit integrators `x+ = F(x, u)` with exact sensitivities `F_x`, `F_u`.
///
/// `Rk4<Model>` (classical 4th order) and `Euler<Model>` (1st order) turn a
/// continuous model (see core/dynamics.hpp) into a discrete step over `dt` with a
/// zero-order hold on `u`. The Jacobians are obtained by the chain rule through the
/// stages — the exact derivative of the computed map, not finite differences.
///
/// RK4 math-to-code map (h = dt, stage Jacobians A_i = df/dx, B_i = df/du at stage i):
/// ```
///   k1 = f(x, u)                   dk1/dx = A1                    dk1/du = B1
///   k2 = f(x + h/2 k1, u)          dk2/dx = A2 (I + h/2 dk1/dx)   dk2/du = A2 h/2 dk1/du + B2
///   k3 = f(x + h/2 k2, u)          dk3/dx = A3 (I + h/2 dk2/dx)   dk3/du = A3 h/2 dk2/du + B3
///   k4 = f(x + h   k3, u)          dk4/dx = A4 (I + h   dk3/dx)   dk4/du = A4 h   dk3/du + B4
///   x+ = x + h/6 (k1 + 2 k2 + 2 k3 + k4)
///   F_x = I + h/6 (dk1/dx + 2 dk2/dx + 2 dk3/dx + dk4/dx),  F_u likewise without I
/// ```
/// Second order (`hessian`, models with `hessian_contraction`, Euclidean state): the
/// Hessian of `v' F(x, u)` in z = (x, u) for a fixed weight v, by a reverse sweep over the
/// recorded stages (second-order adjoint; the stage inputs y_i = x + c_i k_{i-1} are
/// affine in z and the k's, so only the four evaluations of f carry curvature):
/// ```
///   w4 = h/6 v                 w3 = h/3 v + h A4' w4      (w_i = d(v'F)/dk_i)
///   w2 = h/3 v + h/2 A3' w3    w1 = h/6 v + h/2 A2' w2
///   Z_i = d(y_i, u)/dz = [I + c_i dk_{i-1}/dx, c_i dk_{i-1}/du; 0, I]  (Z_1 = I)
///   H = sum_i Z_i' (sum_j w_ij d^2 f_j(y_i, u)) Z_i
/// ```
/// with `A_i = df/dx(y_i, u)` and the inner sum the model's `hessian_contraction`.
///
/// On a non-Euclidean manifold (the quadrotor's quaternion) the ambient result is
/// then projected, `x+ <- N(x+)` (q / |q|), and `F_x, F_u <- dN/dx F_x, dN/dx F_u`.
/// `step_tangent` further maps the Jacobians to tangent coordinates:
/// `A = Ti(x+) F_x T(x)` and `B = Ti(x+) F_u`, with `T`, `Ti` the manifold's
/// tangent map and its inverse (identity on R^n).
///
/// Every step returns `Success`, or `NumericalFailure` when the result is not finite
/// (or the quaternion degenerates); outputs are written only on `Success`.
/// The integrator owns its workspace: steps never allocate, also for Dynamic models.
/// It is not thread-safe; use one integrator per thread.

#include <Eigen/Core>
#include <cassert>
#include <type_traits>
#include <utility>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/dynamics.hpp"
#include "rtoc/core/linalg.hpp"
#include "rtoc/core/manifold.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

namespace detail {

template <typename M, typename A, typename X, typename = void>
struct has_jacobian_product : std::false_type {};
template <typename M, typename A, typename X>
struct has_jacobian_product<M, A, X,
                            std::void_t<decltype(M::jacobian_product(std::declval<const A&>(),
                                                                     std::declval<const X&>(),
                                                                     std::declval<X&>()))>>
    : std::true_type {};

/// `out = fx * m`. A model whose state Jacobian has a fixed sparsity pattern may
/// provide `static void jacobian_product(const StateJacobian& fx, const Mat& m, Mat& out)`
/// to skip the structural zeros (the quadrotor does); otherwise a dense product.
template <typename Model, typename A, typename X>
void jacobian_product(const Model&, const A& fx, const X& m, X& out) {
  if constexpr (has_jacobian_product<Model, A, X>::value) {
    Model::jacobian_product(fx, m, out);
  } else {
    mul(out, fx, m);  // coefficient-based below 16 x 16 (Eigen's blocked GEMM costs more there)
  }
}

template <typename M, typename = void>
struct has_f_and_jacobians : std::false_type {};
template <typename M>
struct has_f_and_jacobians<
    M, std::void_t<decltype(std::declval<const M&>().f_and_jacobians(
           std::declval<const typename M::State&>(), std::declval<const typename M::Input&>(),
           std::declval<typename M::State&>(), std::declval<typename M::StateJacobian&>(),
           std::declval<typename M::InputJacobian&>()))>> : std::true_type {};

/// `xdot = f(x, u)` with `fx, fu`. A model may provide `f_and_jacobians(x, u, xdot, fx,
/// fu)` to share work between the two (the cart-pole shares sin and cos: a libm call is
/// not merged across two functions, as it may set errno); otherwise `f` then `jacobians`.
template <typename Model, typename X, typename U, typename A, typename B>
void f_and_jacobians(const Model& m, const X& x, const U& u, X& xdot, A& fx, B& fu) {
  if constexpr (has_f_and_jacobians<Model>::value) {
    m.f_and_jacobians(x, u, xdot, fx, fu);
  } else {
    m.f(x, u, xdot);
    m.jacobians(x, u, fx, fu);
  }
}

template <typename M, typename = void>
struct has_hessian_contraction : std::false_type {};
template <typename M>
struct has_hessian_contraction<
    M, std::void_t<decltype(std::declval<const M&>().hessian_contraction(
           std::declval<const typename M::State&>(), std::declval<const typename M::Input&>(),
           std::declval<const typename M::State&>(),
           std::declval<SqMat<typename M::Scalar, size_add(M::nx, M::nu)>&>()))>> : std::true_type {};

template <typename M, typename = void>
struct has_curvature : std::false_type {};
template <typename M>
struct has_curvature<
    M, std::void_t<typename M::Curvature,
                   decltype(std::declval<const M&>().f_and_jacobians(
                       std::declval<const typename M::State&>(), std::declval<const typename M::Input&>(),
                       std::declval<typename M::State&>(), std::declval<typename M::StateJacobian&>(),
                       std::declval<typename M::InputJacobian&>(), std::declval<typename M::Curvature&>())),
                   decltype(std::declval<const M&>().hessian_contraction(
                       std::declval<const typename M::Curvature&>(), std::declval<const typename M::State&>(),
                       std::declval<SqMat<typename M::Scalar, size_add(M::nx, M::nu)>&>()))>>
    : std::bool_constant<has_hessian_contraction<M>::value> {};

/// The model's recorded curvature (`Model::Curvature`), or nothing.
struct NoCurvature {};
template <typename M, bool = has_curvature<M>::value>
struct CurvatureOf {
  using type = NoCurvature;
};
template <typename M>
struct CurvatureOf<M, true> {
  using type = typename M::Curvature;
};

/// f and its Jacobians at a stage recorded on a tape: with the model's curvature when it
/// records one (`f_and_jacobians(x, u, xdot, fx, fu, curvature)`, the same values of xdot,
/// fx, fu), else as `f_and_jacobians` above.
template <typename Model, typename X, typename U, typename A, typename B, typename C>
void f_and_jacobians(const Model& m, const X& x, const U& u, X& xdot, A& fx, B& fu, C* curvature) {
  if constexpr (has_curvature<Model>::value) {
    if (curvature != nullptr) {
      m.f_and_jacobians(x, u, xdot, fx, fu, *curvature);
      return;
    }
  }
  (void)curvature;
  f_and_jacobians(m, x, u, xdot, fx, fu);
}

/// `h = sum_i a_i d^2 f_i / dz^2` at a recorded stage: from its curvature when the model
/// records one, else from the point (x, u).
template <typename Model, typename X, typename U, typename C, typename H>
void hessian_contraction(const Model& m, const X& x, const U& u, const C& curvature, const X& a, H& h) {
  if constexpr (has_curvature<Model>::value) {
    (void)x;
    (void)u;
    m.hessian_contraction(curvature, a, h);
  } else {
    (void)curvature;
    m.hessian_contraction(x, u, a, h);
  }
}

/// Shared state, public step interface and tangent-space mapping of the explicit
/// integrators. `Derived::compute(x, u, with_jacobians, tape)` fills `xn_` (and `fx_`,
/// `fu_` when asked, and the derived class's `Tape` when `tape` is not null) and returns
/// `finish(with_jacobians)`.
template <typename Model, typename Derived>
class IntegratorBase {
  static_assert(is_model_v<Model>, "rtoc integrators need a type satisfying the model concept");

 public:
  using Scalar = typename Model::Scalar;
  using Manifold = ManifoldOf<Model>;
  static constexpr int NX = Model::nx;
  static constexpr int NU = Model::nu;
  static constexpr int NDX = Manifold::ndx;
  using State = typename Model::State;
  using Input = typename Model::Input;
  using StateJacobian = typename Model::StateJacobian;  // NX x NX
  using InputJacobian = typename Model::InputJacobian;  // NX x NU
  using TangentJacobian = Mat<Scalar, NDX, NDX>;
  using TangentInputJacobian = Mat<Scalar, NDX, NU>;
  static constexpr int NZ = size_add(NX, NU);
  /// Second derivatives in z = (x, u), (nx + nu) x (nx + nu).
  using Hessian = SqMat<Scalar, NZ>;
  /// True when `hessian()` is available: the model provides `hessian_contraction` and
  /// the state space is Euclidean (on a manifold the retraction adds curvature terms
  /// that this pass does not model).
  static constexpr bool has_exact_hessian =
      has_hessian_contraction<Model>::value && Manifold::is_euclidean;

  /// \param[in] model continuous model (copied)
  /// \param[in] dt    step length in seconds (> 0, finite)
  IntegratorBase(const Model& model, Scalar dt)
      : model_(model),
        dt_(dt),
        nx_(model.state_dim()),
        nu_(model.input_dim()),
        ndx_(Manifold::is_euclidean ? nx_ : Index(NDX)),
        xn_(nx_),
        fx_(nx_, nx_),
        fu_(nx_, nu_) {
    assert(dt > Scalar(0) && "integrator: dt must be positive");
    // Zero the workspace so that copying an integrator never reads indeterminate values.
    xn_.setZero();
    fx_.setZero();
    fu_.setZero();
  }

  Scalar dt() const noexcept { return dt_; }
  /// \param[in] dt new step length (> 0)
  void set_dt(Scalar dt) noexcept {
    assert(dt > Scalar(0));
    dt_ = dt;
  }
  const Model& model() const noexcept { return model_; }
  /// Mutable access, e.g. to change parameters between steps.
  Model& model() noexcept { return model_; }
  Index state_dim() const noexcept { return nx_; }
  Index tangent_dim() const noexcept { return ndx_; }
  Index input_dim() const noexcept { return nu_; }

  /// \brief `x_next = F(x, u)`.
  /// \param[in]  x      state (nx), finite, on the manifold
  /// \param[in]  u      input (nu), finite
  /// \param[out] x_next next state (nx); written only on Success
  /// \return Success or NumericalFailure
  Status step(const State& x, const Input& u, State& x_next) {
    const Status s = derived().compute(x, u, false);
    if (s == Status::Success) x_next = xn_;
    return s;
  }

  /// \brief `x_next = F(x, u)` with ambient Jacobians `fx = dF/dx` (nx x nx), `fu = dF/du` (nx x nu).
  Status step(const State& x, const Input& u, State& x_next, StateJacobian& fx, InputJacobian& fu) {
    const Status s = derived().compute(x, u, true);
    if (s == Status::Success) {
      x_next = xn_;
      fx = fx_;
      fu = fu_;
    }
    return s;
  }

  /// \brief `x_next = F(x, u)` with tangent-space Jacobians `a` (ndx x ndx), `b` (ndx x nu):
  /// `F(x ⊕ dx, u + du) ⊖ F(x, u) = a dx + b du + O(|dx|^2 + |du|^2)`.
  Status step_tangent(const State& x, const Input& u, State& x_next, TangentJacobian& a,
                      TangentInputJacobian& b) {
    return tangent_step(x, u, x_next, a, b, static_cast<typename Derived::Tape*>(nullptr));
  }

  /// \brief `step_tangent`, also recording in `tape` (from `make_tape()`) what
  /// `hessian(tape, v, h)` needs later: the stage inputs and their sensitivities. The tape
  /// is written also when the step fails (then it must not be used).
  template <typename Tape>
  Status step_tangent(const State& x, const Input& u, State& x_next, TangentJacobian& a,
                      TangentInputJacobian& b, Tape& tape) {
    return tangent_step(x, u, x_next, a, b, &tape);
  }

 protected:
  Derived& derived() noexcept { return static_cast<Derived&>(*this); }

  template <typename Tape>
  Status tangent_step(const State& x, const Input& u, State& x_next, TangentJacobian& a,
                      TangentInputJacobian& b, Tape* tape) {
    const Status s = derived().compute(x, u, true, tape);
    if (s == Status::Success) {
      Manifold::template tangent_jacobians<NU>(x, xn_, fx_, fu_, a, b);
      x_next = xn_;
    }
    return s;
  }

  /// Project the ambient result onto the manifold and chain dN/dx into fx_, fu_.
  Status finish(bool with_jacobians) {
    if (!all_finite(xn_)) return Status::NumericalFailure;
    if constexpr (!Manifold::is_euclidean) {
      if (with_jacobians) {
        Manifold::normalize_jacobian_apply(xn_, fx_);
        Manifold::normalize_jacobian_apply(xn_, fu_);
      }
      if (Manifold::normalize(xn_) != Status::Success) return Status::NumericalFailure;
    }
    if (with_jacobians && (!all_finite(fx_) || !all_finite(fu_))) return Status::NumericalFailure;
    return Status::Success;
  }

  Model model_;
  Scalar dt_;
  Index nx_, nu_, ndx_;
  State xn_;
  StateJacobian fx_;
  InputJacobian fu_;
};

}  // namespace detail

/// \brief Classical Runge–Kutta 4 step with exact sensitivities (see file comment).
///
/// Interface (shared with Euler through the integrator base class of this header):
/// - `Status step(x, u, x_next)`;
/// - `Status step(x, u, x_next, fx, fu)` with the ambient Jacobians `fx = dF/dx` (nx x nx)
///   and `fu = dF/du` (nx x nu);
/// - `Status step_tangent(x, u, x_next, a, b)` with the tangent-space Jacobians `a`
///   (ndx x ndx) and `b` (ndx x nu);
/// - `Status step_tangent(x, u, x_next, a, b, tape)`, the same recording a `Tape` (from
///   `make_tape()`) for `void hessian(tape, v, h)`, `h = d^2 (v'F) / d(x, u)^2`
///   (when `has_exact_hessian`);
///
/// each returning Success or NumericalFailure and writing its outputs only on Success;
/// accessors `dt()`, `set_dt(dt)`, `model()` (const and mutable), `state_dim()`,
/// `tangent_dim()`, `input_dim()`; the types `Scalar`, `Manifold`, `State`, `Input`,
/// `StateJacobian`, `InputJacobian`, `TangentJacobian`, `TangentInputJacobian`, `Hessian`,
/// `Tape` and the sizes `NX`, `NU`, `NDX`, `NZ`.
/// \tparam Model a type satisfying the model concept (core/dynamics.hpp)
template <typename Model>
class Rk4 : public detail::IntegratorBase<Model, Rk4<Model>> {
  using Base = detail::IntegratorBase<Model, Rk4<Model>>;
  friend Base;

 public:
  using typename Base::InputJacobian;
  using typename Base::Scalar;
  using typename Base::State;
  using typename Base::Input;
  using typename Base::StateJacobian;
  using typename Base::TangentInputJacobian;
  using typename Base::TangentJacobian;
  using typename Base::Hessian;

  /// What `hessian()` needs from a step: the stage inputs y_1..y_4 and u, the state
  /// Jacobians A_2..A_4 of f at stages 2..4, and the blocks Yx = I + c_i dk_{i-1}/dx,
  /// Yu = c_i dk_{i-1}/du of Z_2..Z_4 (see the file comment). A_i and Yx are stored
  /// transposed: hessian() multiplies by A_i' and Yx' from the left, and a column-major
  /// left operand is what a vectorised product reads (a transposed view makes it a dot
  /// product per coefficient, 2.5x slower at 4 x 4).
  struct Tape {
    State y[4];           ///< stage inputs y_1 = x, y_2, y_3, y_4
    Input u;              ///< input of the step
    StateJacobian at[3];  ///< (df/dx)' at stages 2, 3, 4
    StateJacobian yxt[3]; ///< (dy_i/dx)' = I + c_i (dk_{i-1}/dx)', stages 2, 3, 4
    InputJacobian yu[3];  ///< dy_i/du = c_i dk_{i-1}/du, stages 2, 3, 4
    /// The model's curvature at the four stages, when it records one (`Model::Curvature`,
    /// e.g. the cart-pole's): hessian() then contracts it without evaluating f's second
    /// derivatives again in every backward pass.
    typename detail::CurvatureOf<Model>::type curvature[4];
  };

  /// \brief A tape sized for this integrator (allocates for Dynamic sizes).
  Tape make_tape() const {
    const Index nx = this->nx_, nu = this->nu_;
    Tape t;
    for (int i = 0; i < 4; ++i) t.y[i] = State::Zero(nx);
    t.u = Input::Zero(nu);
    for (int i = 0; i < 3; ++i) {
      t.at[i] = StateJacobian::Zero(nx, nx);
      t.yxt[i] = StateJacobian::Zero(nx, nx);
      t.yu[i] = InputJacobian::Zero(nx, nu);
    }
    return t;
  }

  /// \brief `h = d^2 (v' F) / dz^2` at the step recorded in `rec`, z = (x, u); symmetric up
  /// to rounding. Needs `has_exact_hessian`.
  /// \param[in]  rec  tape of a successful step_tangent call with a tape
  /// \param[in]  v    weight of the next state (nx)
  /// \param[out] h    (nx + nu) x (nx + nu)
  void hessian(const Tape& rec, const State& v, Hessian& h) {
    static_assert(Base::has_exact_hessian,
                  "Rk4::hessian needs a Euclidean model with hessian_contraction");
    constexpr int NX = Base::NX, NU = Base::NU;
    const Index nx = this->nx_, nu = this->nu_;
    const Scalar dt = this->dt_;
    const Model& m = this->model_;
    const Scalar wv[3] = {dt / 3, dt / 3, dt / 6};  // weights of v in w3, w2, w1
    const Scalar wy[3] = {dt, dt / 2, dt / 2};       // weights of A_{i+1}' w_{i+1} in them
    // Three phases, so that the model's scalar writes into m_[i] have left the store
    // buffer before the products below read them back as vectors (store-forwarding
    // stalls otherwise): weights w_4..w_1, the four contractions, then Z' M Z by blocks,
    // Z = [Yx Yu; 0 I] (xx, xu and uu blocks; ux = xu' at the end).
    w_[3] = (dt / 6) * v;
    for (int i = 2; i >= 0; --i) {  // w_{i+1} from w_{i+2}
      yb_.noalias() = rec.at[i] * w_[i + 1];
      w_[i] = wv[2 - i] * v + wy[2 - i] * yb_;
    }
    for (int i = 0; i < 4; ++i) detail::hessian_contraction(m, rec.y[i], rec.u, rec.curvature[i], w_[i], m_[i]);
    auto hxx = h.template block<NX, NX>(0, 0, nx, nx);
    auto hxu = h.template block<NX, NU>(0, nx, nx, nu);
    auto huu = h.template block<NU, NU>(nx, nx, nu, nu);
    hxx = m_[0].template block<NX, NX>(0, 0, nx, nx);  // stage 1: Z_1 = I
    hxu = m_[0].template block<NX, NU>(0, nx, nx, nu);
    huu = m_[0].template block<NU, NU>(nx, nx, nu, nu);
    for (int i = 2; i >= 0; --i) {  // stages 4, 3, 2 (tape index i + 1)
      const auto mxx = m_[i + 1].template block<NX, NX>(0, 0, nx, nx);
      const auto mxu = m_[i + 1].template block<NX, NU>(0, nx, nx, nu);
      const auto muu = m_[i + 1].template block<NU, NU>(nx, nx, nu, nu);
      const StateJacobian& yxt = rec.yxt[i];
      const InputJacobian& yu = rec.yu[i];
      mul(p_, yxt, mxx);  // Yx' Mxx
      r_ = mxu;
      r_.noalias() += mxx * yu;
      mul_add(hxx, p_, yxt.transpose());  // Yx' Mxx Yx (the right operand is read by coefficient)
      mul_add(hxu, yxt, r_);
      huu += muu;
      huu.noalias() += yu.transpose() * r_;
      huu.noalias() += mxu.transpose() * yu;
    }
    h.template block<NU, NX>(nx, 0, nu, nx) = hxu.transpose();
  }

  /// \param[in] model continuous model (copied); Dynamic sizes taken from it
  /// \param[in] dt    step length (> 0)
  Rk4(const Model& model, Scalar dt)
      : Base(model, dt),
        xs_(this->nx_),
        k1_(this->nx_), k2_(this->nx_), k3_(this->nx_), k4_(this->nx_),
        a_(this->nx_, this->nx_),
        b_(this->nx_, this->nu_),
        dkx_{StateJacobian(this->nx_, this->nx_), StateJacobian(this->nx_, this->nx_)},
        dku_{InputJacobian(this->nx_, this->nu_), InputJacobian(this->nx_, this->nu_)},
        yb_(State::Zero(this->nx_)),
        p_(StateJacobian::Zero(this->nx_, this->nx_)),
        r_(InputJacobian::Zero(this->nx_, this->nu_)) {
    xs_.setZero();
    k1_.setZero();
    k2_.setZero();
    k3_.setZero();
    k4_.setZero();
    a_.setZero();
    b_.setZero();
    for (int i = 0; i < 2; ++i) {
      dkx_[i].setZero();
      dku_[i].setZero();
    }
    for (int i = 0; i < 4; ++i) {
      w_[i] = State::Zero(this->nx_);
      m_[i] = Hessian::Zero(this->nx_ + this->nu_, this->nx_ + this->nu_);
    }
  }

 private:
  Status compute(const State& x, const Input& u, bool with_jacobians, Tape* tape = nullptr) {
    const Scalar h = this->dt_;
    const Model& m = this->model_;
    if (!with_jacobians) {
      m.f(x, u, k1_);
      xs_ = x + (h / 2) * k1_;
      m.f(xs_, u, k2_);
      xs_ = x + (h / 2) * k2_;
      m.f(xs_, u, k3_);
      xs_ = x + h * k3_;
      m.f(xs_, u, k4_);
      this->xn_ = x + (h / 6) * (k1_ + Scalar(2) * k2_ + Scalar(2) * k3_ + k4_);
      return this->finish(false);
    }
    auto& fx = this->fx_;
    auto& fu = this->fu_;
    using Curvature = typename detail::CurvatureOf<Model>::type;
    // Stage 1
    detail::f_and_jacobians(m, x, u, k1_, dkx_[0], dku_[0],
                            tape != nullptr ? &tape->curvature[0] : static_cast<Curvature*>(nullptr));
    fx.setIdentity();
    fx += (h / 6) * dkx_[0];
    fu = (h / 6) * dku_[0];
    if (tape != nullptr) {
      tape->y[0] = x;
      tape->u = u;
    }
    // Stages 2..4: dk_i = A_i (I + c dk_{i-1}) and A_i c dk_{i-1}^u + B_i
    const Scalar c[3] = {h / 2, h / 2, h};
    const Scalar w[3] = {h / 3, h / 3, h / 6};
    State* k[3] = {&k2_, &k3_, &k4_};
    const State* kprev[3] = {&k1_, &k2_, &k3_};
    for (int i = 0; i < 3; ++i) {
      const int prev = i & 1, cur = prev ^ 1;
      xs_ = x + c[i] * (*kprev[i]);
      detail::f_and_jacobians(m, xs_, u, *k[i], a_, b_,
                              tape != nullptr ? &tape->curvature[i + 1] : static_cast<Curvature*>(nullptr));
      if (tape != nullptr) {
        tape->y[i + 1] = xs_;
        tape->at[i] = a_.transpose();
        tape->yxt[i] = c[i] * dkx_[prev].transpose();
        tape->yxt[i].diagonal().array() += Scalar(1);
        tape->yu[i] = c[i] * dku_[prev];
      }
      // dk_cur = A_i + c A_i dk_prev (and B_i + c A_i dk_prev^u)
      // (one pass per matrix for the scaling, the addition and the accumulation into F)
      detail::jacobian_product(m, a_, dkx_[prev], dkx_[cur]);
      dkx_[cur] = a_ + c[i] * dkx_[cur];
      fx += w[i] * dkx_[cur];
      detail::jacobian_product(m, a_, dku_[prev], dku_[cur]);
      dku_[cur] = b_ + c[i] * dku_[cur];
      fu += w[i] * dku_[cur];
    }
    this->xn_ = x + (h / 6) * (k1_ + Scalar(2) * k2_ + Scalar(2) * k3_ + k4_);
    return this->finish(true);
  }

  State xs_, k1_, k2_, k3_, k4_;
  StateJacobian a_;
  InputJacobian b_;
  StateJacobian dkx_[2];
  InputJacobian dku_[2];
  // hessian(): stage weights w_1..w_4, adjoint of a stage input, contracted model
  // Hessians M_1..M_4, M_xx Yx and M_xu + M_xx Yu
  State w_[4], yb_;
  Hessian m_[4];
  StateJacobian p_;
  InputJacobian r_;
};

/// \brief Explicit Euler step `x+ = x + dt f(x, u)`, `F_x = I + dt A`, `F_u = dt B`
/// (same interface as Rk4; a first-order reference and a cheap option).
template <typename Model>
class Euler : public detail::IntegratorBase<Model, Euler<Model>> {
  using Base = detail::IntegratorBase<Model, Euler<Model>>;
  friend Base;

 public:
  using typename Base::InputJacobian;
  using typename Base::Scalar;
  using typename Base::State;
  using typename Base::Input;
  using typename Base::StateJacobian;
  using typename Base::TangentInputJacobian;
  using typename Base::TangentJacobian;

  using typename Base::Hessian;

  /// What `hessian()` needs from a step: the point (x, u).
  struct Tape {
    State x;  ///< state of the step
    Input u;  ///< input of the step
    typename detail::CurvatureOf<Model>::type curvature;  ///< the model's, when it records one
  };

  /// \brief A tape sized for this integrator (allocates for Dynamic sizes).
  Tape make_tape() const { return Tape{State::Zero(this->nx_), Input::Zero(this->nu_), {}}; }

  /// \brief `h = d^2 (v' F) / dz^2 = dt sum_j v_j d^2 f_j(x, u) / dz^2` at the recorded step,
  /// z = (x, u). Needs `has_exact_hessian`.
  /// \param[in]  rec  tape of a successful step_tangent call with a tape
  /// \param[in]  v    weight of the next state (nx)
  /// \param[out] h    (nx + nu) x (nx + nu)
  void hessian(const Tape& rec, const State& v, Hessian& h) {
    static_assert(Base::has_exact_hessian,
                  "Euler::hessian needs a Euclidean model with hessian_contraction");
    k_ = this->dt_ * v;
    detail::hessian_contraction(this->model_, rec.x, rec.u, rec.curvature, k_, h);
  }

  /// \param[in] model continuous model (copied); Dynamic sizes taken from it
  /// \param[in] dt    step length (> 0)
  Euler(const Model& model, Scalar dt) : Base(model, dt), k_(this->nx_) { k_.setZero(); }

 private:
  Status compute(const State& x, const Input& u, bool with_jacobians, Tape* tape = nullptr) {
    if (tape != nullptr) {
      tape->x = x;
      tape->u = u;
    }
    if (!with_jacobians) {
      this->model_.f(x, u, k_);
    } else {
      detail::f_and_jacobians(this->model_, x, u, k_, this->fx_, this->fu_,
                              tape != nullptr ? &tape->curvature
                                              : static_cast<typename detail::CurvatureOf<Model>::type*>(nullptr));
      this->fx_ *= this->dt_;
      this->fx_.diagonal().array() += Scalar(1);
      this->fu_ *= this->dt_;
    }
    this->xn_ = x + this->dt_ * k_;
    return this->finish(with_jacobians);
  }

  State k_;
};

}  // namespace rtoc
