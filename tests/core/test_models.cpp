// Models, integrators and state manifolds, each checked against an independent
// reference: central finite differences, Eigen's own quaternion code, conservation
// laws, the linearised small-oscillation frequency, and convergence orders.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/core/manifold.hpp"
#include "rtoc/core/quaternion.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/models/double_integrator.hpp"
#include "rtoc/models/quadrotor.hpp"

namespace {

using rtoc::Status;
using CartPole = rtoc::models::CartPole<double>;
using Quad = rtoc::models::Quadrotor<double>;
using RB = rtoc::RigidBodyManifold<double>;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// Central differences with step h have truncation error O(h^2 |f'''|) and rounding
// error O(eps |f| / h). With h = 1e-6 and O(1..100) data both are <= ~1e-8, so
// Jacobian comparisons use 1e-6 on entries scaled by max(1, |J|).
constexpr double kFdStep = 1e-6;
constexpr double kFdTol = 1e-6;

template <class A, class B>
double rel_err(const A& a, const B& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

std::mt19937& rng() {
  static std::mt19937 g(12345);
  return g;
}
double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng()); }

Eigen::Vector4d random_unit_quat() {
  Eigen::Vector4d q;
  for (int i = 0; i < 4; ++i) q(i) = uniform(-1, 1);
  return q.normalized();
}

CartPole::State random_cartpole_state() {
  return CartPole::State(uniform(-2, 2), uniform(-4, 4), uniform(-3, 3), uniform(-6, 6));
}

Quad::State random_quad_state() {
  Quad::State x;
  for (int i = 0; i < 13; ++i) x(i) = uniform(-2, 2);
  x.segment<4>(3) = random_unit_quat();
  return x;
}

// Central-difference Jacobian of a vector map g: R^n -> R^m given as g(x, out).
template <int M, int N, class G>
Eigen::Matrix<double, M, N> fd_jacobian(const Eigen::Matrix<double, N, 1>& x, G&& g, int m) {
  const int n = static_cast<int>(x.size());
  Eigen::Matrix<double, M, N> j(m, n);
  Eigen::Matrix<double, M, 1> fp = Eigen::Matrix<double, M, 1>::Zero(m), fm = fp;
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix<double, N, 1> xp = x, xm = x;
    xp(i) += kFdStep;
    xm(i) -= kFdStep;
    g(xp, fp);
    g(xm, fm);
    j.col(i) = (fp - fm) / (2 * kFdStep);
  }
  return j;
}

// ---------------------------------------------------------------- quaternions

TEST(Quaternion, ProductAndRotationMatchEigen) {
  for (int t = 0; t < 100; ++t) {
    const Eigen::Vector4d a = random_unit_quat(), b = random_unit_quat();
    const Eigen::Quaterniond qa(a(0), a(1), a(2), a(3)), qb(b(0), b(1), b(2), b(3));
    const Eigen::Quaterniond qab = qa * qb;
    const Eigen::Vector4d ab = rtoc::quat_multiply<double>(a, b);
    EXPECT_LT((ab - Eigen::Vector4d(qab.w(), qab.x(), qab.y(), qab.z())).norm(), 1e-15);
    EXPECT_LT((rtoc::quat_left<double>(a) * b - ab).norm(), 1e-15);
    EXPECT_LT((rtoc::quat_right<double>(b) * a - ab).norm(), 1e-15);
    EXPECT_LT((rtoc::quat_to_rotation<double>(a) - qa.toRotationMatrix()).norm(), 1e-14);
    const Eigen::Vector3d v(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
    EXPECT_LT((rtoc::skew<double>(v) * a.tail<3>() - v.cross(a.tail<3>())).norm(), 1e-15);
  }
}

TEST(Quaternion, ExpMatchesAngleAxisAndLogInvertsIt) {
  for (double angle : {1e-9, 1e-6, 9e-5, 1.1e-4, 1e-2, 0.5, 2.0, 3.1}) {
    Eigen::Vector3d axis(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
    axis.normalize();
    const Eigen::Vector3d phi = angle * axis;
    const Eigen::Quaterniond ref(Eigen::AngleAxisd(angle, axis));
    const Eigen::Vector4d q = rtoc::quat_exp<double>(phi);
    // The Taylor branch below |phi| = 1e-4 is exact to O(|phi|^4 / 3840) ~ 1e-19.
    EXPECT_LT((q - Eigen::Vector4d(ref.w(), ref.x(), ref.y(), ref.z())).norm(), 1e-15) << angle;
    EXPECT_LT((rtoc::quat_log<double>(q) - phi).norm(), 1e-14 * std::max(1.0, angle)) << angle;
    // Log is scale invariant and picks the shortest arc for -q.
    EXPECT_LT((rtoc::quat_log<double>(Eigen::Vector4d(3.0 * q)) - phi).norm(), 1e-14);
    EXPECT_LT((rtoc::quat_log<double>(Eigen::Vector4d(-q)) - phi).norm(), 1e-14);
  }
}

TEST(Quaternion, ExpAndLogJacobiansMatchFiniteDifferences) {
  for (double angle : {0.0, 3e-5, 2e-4, 0.3, 1.5, 3.0}) {
    Eigen::Vector3d axis(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
    const Eigen::Vector3d phi = angle * axis.normalized();
    const auto jexp = fd_jacobian<4, 3>(
        phi, [](const Eigen::Vector3d& p, Eigen::Vector4d& out) { out = rtoc::quat_exp<double>(p); }, 4);
    EXPECT_LT(rel_err(rtoc::quat_exp_jacobian<double>(phi), jexp), kFdTol) << angle;
    const Eigen::Vector4d q = 1.7 * rtoc::quat_exp<double>(phi);  // off the unit sphere on purpose
    const auto jlog = fd_jacobian<3, 4>(
        q, [](const Eigen::Vector4d& x, Eigen::Vector3d& out) { out = rtoc::quat_log<double>(x); }, 3);
    EXPECT_LT(rel_err(rtoc::quat_log_jacobian<double>(q), jlog), kFdTol) << angle;
  }
}

// ---------------------------------------------------------------- manifold

TEST(RigidBodyManifold, DifferenceInvertsIntegrateAndKeepsUnitNorm) {
  for (int t = 0; t < 200; ++t) {
    const Quad::State x = random_quad_state();
    RB::Tangent dx;
    for (int i = 0; i < 12; ++i) dx(i) = uniform(-1, 1);  // |dtheta| <= sqrt(3) < pi
    RB::State y = RB::State::Zero();
    RB::integrate(x, dx, y);
    EXPECT_NEAR(y.segment<4>(3).norm(), 1.0, 1e-15);
    RB::Tangent back = RB::Tangent::Zero();
    RB::difference(x, y, back);
    EXPECT_LT((back - dx).norm(), 1e-14);
  }
}

TEST(RigidBodyManifold, JacobiansMatchFiniteDifferences) {
  for (int t = 0; t < 50; ++t) {
    const Quad::State x0 = random_quad_state();
    RB::Tangent dx;
    for (int i = 0; i < 12; ++i) dx(i) = uniform(-1, 1);
    if (t == 0) dx.setZero();
    Eigen::Matrix<double, 13, 12> jint;
    RB::jacobian_integrate_dx(x0, dx, jint);
    const auto fd_int = fd_jacobian<13, 12>(
        dx, [&](const RB::Tangent& d, RB::State& out) { RB::integrate(x0, d, out); }, 13);
    EXPECT_LT(rel_err(jint, fd_int), kFdTol);

    RB::State x1 = RB::State::Zero();
    RB::integrate(x0, dx, x1);
    Eigen::Matrix<double, 12, 13> j0, j1;
    RB::jacobian_difference(x0, x1, j0, j1);
    const auto fd0 = fd_jacobian<12, 13>(
        x0, [&](const RB::State& a, RB::Tangent& out) { RB::difference(a, x1, out); }, 12);
    const auto fd1 = fd_jacobian<12, 13>(
        x1, [&](const RB::State& b, RB::Tangent& out) { RB::difference(x0, b, out); }, 12);
    EXPECT_LT(rel_err(j0, fd0), kFdTol);
    EXPECT_LT(rel_err(j1, fd1), kFdTol);

    Eigen::Matrix<double, 13, 12> tm;
    Eigen::Matrix<double, 12, 13> ti;
    RB::tangent_map(x0, tm);
    RB::tangent_map_inverse(x0, ti);
    Eigen::Matrix<double, 13, 12> jint0;
    RB::jacobian_integrate_dx(x0, RB::Tangent::Zero(), jint0);
    EXPECT_LT((tm - jint0).norm(), 1e-15);
    EXPECT_LT((ti * tm - Eigen::Matrix<double, 12, 12>::Identity()).norm(), 1e-14);
  }
}

TEST(RigidBodyManifold, BlockwiseTangentMapsEqualTheDenseProducts) {
  // tangent_columns / tangent_hessian exploit the structure of T (identity but on the
  // quaternion rows); reference: the dense products with tangent_map(x). 1e-13 relative:
  // the same sums in another order.
  for (int t = 0; t < 20; ++t) {
    const Quad::State x = random_quad_state();
    Eigen::Matrix<double, 13, 13> h = Eigen::Matrix<double, 13, 13>::Random();
    h = (h + h.transpose()).eval();
    const Eigen::Matrix<double, 13, 1> g = Eigen::Matrix<double, 13, 1>::Random();
    const Eigen::Matrix<double, 5, 13> m = Eigen::Matrix<double, 5, 13>::Random();
    Eigen::Matrix<double, 13, 12> tm;
    RB::tangent_map(x, tm);
    Eigen::Matrix<double, 12, 12> q;
    Eigen::Matrix<double, 12, 1> qv;
    Eigen::Matrix<double, 5, 12> mc;
    RB::tangent_hessian(x, h, g, q, qv);
    RB::tangent_columns(x, m, mc);
    EXPECT_LT(rel_err(q, Eigen::Matrix<double, 12, 12>(tm.transpose() * h * tm)), 1e-13);
    EXPECT_LT(rel_err(qv, Eigen::Matrix<double, 12, 1>(tm.transpose() * g)), 1e-13);
    EXPECT_LT(rel_err(mc, Eigen::Matrix<double, 5, 12>(m * tm)), 1e-13);
  }
}

TEST(RigidBodyManifold, NormalizeRejectsDegenerateQuaternions) {
  Quad::State x = random_quad_state();
  x.segment<4>(3) *= 3.0;
  ASSERT_EQ(RB::normalize(x), Status::Success);
  EXPECT_NEAR(x.segment<4>(3).norm(), 1.0, 1e-15);
  Quad::State zero = x;
  zero.segment<4>(3).setZero();
  const Quad::State kept = zero;
  EXPECT_EQ(RB::normalize(zero), Status::InvalidInput);
  EXPECT_TRUE(zero.cwiseEqual(kept).all());  // untouched, no NaN produced
  Quad::State nan = x;
  nan(0) = kNan;
  EXPECT_EQ(RB::normalize(nan), Status::InvalidInput);
  CartPole::State c(1, 2, 3, kNan);
  using E4 = rtoc::EuclideanManifold<double, 4>;
  EXPECT_EQ(E4::normalize(c), Status::InvalidInput);
}

// ---------------------------------------------------------------- models

TEST(CartPole, JacobiansMatchFiniteDifferences) {
  const CartPole m;
  for (int t = 0; t < 200; ++t) {
    const CartPole::State x = random_cartpole_state();
    const CartPole::Input u(uniform(-10, 10));
    CartPole::StateJacobian fx;
    CartPole::InputJacobian fu;
    m.jacobians(x, u, fx, fu);
    const auto fdx = fd_jacobian<4, 4>(x, [&](const CartPole::State& a, CartPole::State& o) { m.f(a, u, o); }, 4);
    const auto fdu = fd_jacobian<4, 1>(u, [&](const CartPole::Input& b, CartPole::State& o) { m.f(x, b, o); }, 4);
    EXPECT_LT(rel_err(fx, fdx), kFdTol);
    EXPECT_LT(rel_err(fu, fdu), kFdTol);
  }
}

// The cart-pole's combined f_and_jacobians (used by the integrators) must be f and
// jacobians exactly; a model without the hook (same f and jacobians by delegation) must
// give Rk4 and Euler steps with the same bits.
struct CartPoleWithoutHook {
  using Scalar = double;
  static constexpr int nx = 4;
  static constexpr int nu = 1;
  using State = CartPole::State;
  using Input = CartPole::Input;
  using StateJacobian = CartPole::StateJacobian;
  using InputJacobian = CartPole::InputJacobian;
  using Manifold = CartPole::Manifold;
  CartPole m;
  constexpr rtoc::Index state_dim() const noexcept { return nx; }
  constexpr rtoc::Index input_dim() const noexcept { return nu; }
  void f(const State& x, const Input& u, State& xdot) const noexcept { m.f(x, u, xdot); }
  void jacobians(const State& x, const Input& u, StateJacobian& fx, InputJacobian& fu) const noexcept {
    m.jacobians(x, u, fx, fu);
  }
};

TEST(CartPole, CombinedEvaluationIsFAndJacobiansBitForBit) {
  static_assert(rtoc::detail::has_f_and_jacobians<CartPole>::value, "the cart-pole has the hook");
  static_assert(!rtoc::detail::has_f_and_jacobians<CartPoleWithoutHook>::value, "the wrapper has not");
  const CartPole m;
  rtoc::Rk4<CartPole> rk(m, 0.05);
  rtoc::Rk4<CartPoleWithoutHook> rk_plain(CartPoleWithoutHook{m}, 0.05);
  rtoc::Euler<CartPole> eu(m, 0.05);
  rtoc::Euler<CartPoleWithoutHook> eu_plain(CartPoleWithoutHook{m}, 0.05);
  for (int t = 0; t < 200; ++t) {
    const CartPole::State x = random_cartpole_state();
    const CartPole::Input u(uniform(-10, 10));
    CartPole::State xd1, xd2;
    CartPole::StateJacobian fx1, fx2;
    CartPole::InputJacobian fu1, fu2;
    m.f(x, u, xd1);
    m.jacobians(x, u, fx1, fu1);
    m.f_and_jacobians(x, u, xd2, fx2, fu2);
    EXPECT_EQ(xd1, xd2);
    EXPECT_EQ(fx1, fx2);
    EXPECT_EQ(fu1, fu2);
    CartPole::State n1, n2;
    ASSERT_EQ(rk.step(x, u, n1, fx1, fu1), Status::Success);
    ASSERT_EQ(rk_plain.step(x, u, n2, fx2, fu2), Status::Success);
    EXPECT_EQ(n1, n2);
    EXPECT_EQ(fx1, fx2);
    EXPECT_EQ(fu1, fu2);
    ASSERT_EQ(eu.step(x, u, n1, fx1, fu1), Status::Success);
    ASSERT_EQ(eu_plain.step(x, u, n2, fx2, fu2), Status::Success);
    EXPECT_EQ(n1, n2);
    EXPECT_EQ(fx1, fx2);
    EXPECT_EQ(fu1, fu2);
  }
}

// The curvature-recording evaluation gives the bits of the plain one for xdot, fx, fu, and
// its contraction those of the point form (which is computed through it); the point form
// itself is checked against differences of the Jacobians below. The taped steps record
// the curvature and give the untaped steps' bits.
TEST(CartPole, CurvatureRecordingEvaluationGivesTheSameBits) {
  static_assert(rtoc::detail::has_curvature<CartPole>::value, "the cart-pole records its curvature");
  const CartPole m;
  rtoc::Rk4<CartPole> rk(m, 0.05);
  for (int t = 0; t < 200; ++t) {
    const CartPole::State x = random_cartpole_state();
    const CartPole::Input u(uniform(-10, 10));
    const CartPole::State a = CartPole::State::Random();
    CartPole::State xd1, xd2;
    CartPole::StateJacobian fx1, fx2;
    CartPole::InputJacobian fu1, fu2;
    CartPole::Curvature k;
    m.f_and_jacobians(x, u, xd1, fx1, fu1);
    m.f_and_jacobians(x, u, xd2, fx2, fu2, k);
    EXPECT_EQ(xd1, xd2);
    EXPECT_EQ(fx1, fx2);
    EXPECT_EQ(fu1, fu2);
    rtoc::Mat<double, 5, 5> h1, h2;
    m.hessian_contraction(x, u, a, h1);
    m.hessian_contraction(k, a, h2);
    EXPECT_EQ(h1, h2);
    CartPole::State n1, n2;
    Eigen::Matrix4d a1, a2;
    Eigen::Vector4d b1, b2;
    auto tape = rk.make_tape();
    ASSERT_EQ(rk.step_tangent(x, u, n1, a1, b1), Status::Success);
    ASSERT_EQ(rk.step_tangent(x, u, n2, a2, b2, tape), Status::Success);
    EXPECT_EQ(n1, n2);
    EXPECT_EQ(a1, a2);
    EXPECT_EQ(b1, b2);
    for (int i = 0; i < 4; ++i) {  // stage i's curvature is the one at the recorded stage input
      m.hessian_contraction(tape.y[i], u, a, h1);
      m.hessian_contraction(tape.curvature[i], a, h2);
      EXPECT_EQ(h1, h2) << "stage " << i;
    }
  }
}

// Independent check of f: the Euler–Lagrange equations of the cart-pole Lagrangian
// (point mass m_p on a massless rod) must hold at every state.
TEST(CartPole, SatisfiesLagrangeEquations) {
  CartPole m;
  m.cart_mass = 1.3;
  m.pole_mass = 0.4;
  m.pole_length = 0.7;
  for (int t = 0; t < 100; ++t) {
    const CartPole::State x = random_cartpole_state();
    const double u = uniform(-10, 10);
    CartPole::State xd = CartPole::State::Zero();
    m.f(x, CartPole::Input(u), xd);
    const double s = std::sin(x(1)), c = std::cos(x(1)), thd = x(3), pdd = xd(2), thdd = xd(3);
    const double l = m.pole_length, mp = m.pole_mass, mc = m.cart_mass, g = m.gravity;
    EXPECT_NEAR((mc + mp) * pdd + mp * l * c * thdd - mp * l * s * thd * thd, u, 1e-12);
    EXPECT_NEAR(mp * l * c * pdd + mp * l * l * thdd + mp * g * l * s, 0.0, 1e-12);
  }
}

TEST(CartPole, EquilibriaAndSmallOscillationFrequency) {
  const CartPole m;
  CartPole::State xd = CartPole::State::Zero();
  m.f(CartPole::State(0.3, 0, 0, 0), CartPole::Input(0), xd);
  EXPECT_EQ(xd.norm(), 0.0);
  m.f(CartPole::State(-0.7, M_PI, 0, 0), CartPole::Input(0), xd);
  EXPECT_LT(xd.norm(), 1e-14);  // sin(pi) = 1.2e-16 in double
  // Linearised about hanging: eigenvalues 0, 0, +-i w with w^2 = g (m_c + m_p) / (m_c l).
  CartPole::StateJacobian fx;
  CartPole::InputJacobian fu;
  m.jacobians(CartPole::State::Zero(), CartPole::Input(0), fx, fu);
  const Eigen::EigenSolver<Eigen::Matrix4d> es(fx);
  const double w = std::sqrt(m.gravity * (m.cart_mass + m.pole_mass) / (m.cart_mass * m.pole_length));
  double max_imag = 0;
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(es.eigenvalues()(i).real(), 0.0, 1e-12);
    max_imag = std::max(max_imag, std::abs(es.eigenvalues()(i).imag()));
  }
  EXPECT_NEAR(max_imag, w, 1e-12);
  // Upright: one unstable real eigenvalue +w (same w).
  m.jacobians(CartPole::State(0, M_PI, 0, 0), CartPole::Input(0), fx, fu);
  const Eigen::EigenSolver<Eigen::Matrix4d> up(fx);
  double max_real = 0;
  for (int i = 0; i < 4; ++i) max_real = std::max(max_real, up.eigenvalues()(i).real());
  EXPECT_NEAR(max_real, w, 1e-7);  // sqrt of a 1e-16-perturbed zero eigenvalue pair: ~1e-8
}

TEST(Quadrotor, JacobiansMatchFiniteDifferences) {
  const Quad m;
  for (int t = 0; t < 100; ++t) {
    const Quad::State x = random_quad_state();
    Quad::Input u;
    for (int i = 0; i < 4; ++i) u(i) = uniform(0, 10);
    Quad::StateJacobian fx;
    Quad::InputJacobian fu;
    m.jacobians(x, u, fx, fu);
    const auto fdx = fd_jacobian<13, 13>(x, [&](const Quad::State& a, Quad::State& o) { m.f(a, u, o); }, 13);
    const auto fdu = fd_jacobian<13, 4>(u, [&](const Quad::Input& b, Quad::State& o) { m.f(x, b, o); }, 13);
    EXPECT_LT(rel_err(fx, fdx), kFdTol);
    EXPECT_LT(rel_err(fu, fdu), kFdTol);
  }
}

// The structured product used by Rk4 must equal the dense product for any Jacobian
// the model produces (its sparsity pattern is fixed).
TEST(Quadrotor, StructuredJacobianProductEqualsDenseProduct) {
  const Quad m;
  for (int t = 0; t < 50; ++t) {
    Quad::Input u;
    for (int i = 0; i < 4; ++i) u(i) = uniform(0, 10);
    Quad::StateJacobian fx;
    Quad::InputJacobian fu;
    m.jacobians(random_quad_state(), u, fx, fu);
    const Quad::StateJacobian mx = Quad::StateJacobian::Random();
    const Quad::InputJacobian mu = Quad::InputJacobian::Random();
    Quad::StateJacobian ox;
    Quad::InputJacobian ou;
    Quad::jacobian_product<13>(fx, mx, ox);
    Quad::jacobian_product<4>(fx, mu, ou);
    // Same sums in a different order: rounding-level differences only.
    EXPECT_LT(rel_err(ox, Quad::StateJacobian(fx * mx)), 1e-14);
    EXPECT_LT(rel_err(ou, Quad::InputJacobian(fx * mu)), 1e-14);
  }
}

TEST(Quadrotor, HoverIsAnEquilibriumAndThrustActsAlongBodyZ) {
  const Quad m;
  Quad::State xd = Quad::State::Zero();
  m.f(m.hover_state(Quad::V3(1, 2, 3)), m.hover_input(), xd);
  EXPECT_LT(xd.norm(), 1e-15);
  // Tilted attitude: acceleration = R(q) e3 * 4T/m - g e3, with R from Eigen.
  for (int t = 0; t < 20; ++t) {
    Quad::State x = m.hover_state();
    x.segment<4>(3) = random_unit_quat();
    const double thrust = uniform(0, 5);
    m.f(x, Quad::Input::Constant(thrust), xd);
    const Eigen::Quaterniond q(x(3), x(4), x(5), x(6));
    const Eigen::Vector3d expected = q.toRotationMatrix().col(2) * 4 * thrust / m.mass - Eigen::Vector3d(0, 0, m.gravity);
    EXPECT_LT((xd.segment<3>(7) - expected).norm(), 1e-13);
    // Equal thrusts: no torque, no rate. Zero exactly without FMA contraction; with it (GCC's
    // default -ffp-contract=fast on aarch64) the rounding error of one product remains,
    // ~eps |T L / J| ~ 1e-15, hence 1e-13.
    EXPECT_LT(xd.tail<3>().norm(), 1e-13);
  }
  // Mixer: rotor 4 alone gives +L roll torque and +c yaw torque.
  m.f(m.hover_state(), Quad::Input(0, 0, 0, 1), xd);
  EXPECT_NEAR(xd(10), m.arm_length / m.inertia(0), 1e-15);
  EXPECT_NEAR(xd(12), m.yaw_coefficient / m.inertia(2), 1e-15);
}

// External force (wind): Newton's second law adds F/m to vdot and nothing else; a constant
// force leaves the Jacobians unchanged (bit for bit: they do not read it); the force-free
// model is bit-identical to the default (F = 0); a non-finite force makes valid() false.
TEST(Quadrotor, ExternalForceAddsFOverMToTheAccelerationOnly) {
  Quad m;
  const Quad free_model;
  for (int t = 0; t < 20; ++t) {
    const Quad::State x = random_quad_state();
    Quad::Input u;
    for (int i = 0; i < 4; ++i) u(i) = uniform(0, 10);
    const Quad::V3 force(uniform(-3, 3), uniform(-3, 3), uniform(-3, 3));
    m.external_force = Quad::V3::Zero();
    Quad::State x0d, xfd, xd;
    m.f(x, u, x0d);
    free_model.f(x, u, xd);
    EXPECT_EQ(x0d, xd);
    m.external_force = force;
    m.f(x, u, xfd);
    const Quad::State diff = xfd - x0d;
    // One rounding of vdot (|vdot| <= ~30 m/s^2): 1e-14 absolute.
    EXPECT_LT((diff.segment<3>(7) - force / m.mass).norm(), 1e-14);
    EXPECT_EQ(diff.head<7>().norm() + diff.tail<3>().norm(), 0.0);
    Quad::StateJacobian fx, fx0;
    Quad::InputJacobian fu, fu0;
    m.jacobians(x, u, fx, fu);
    free_model.jacobians(x, u, fx0, fu0);
    EXPECT_EQ(fx, fx0);
    EXPECT_EQ(fu, fu0);
  }
  EXPECT_TRUE(m.valid());
  m.external_force(1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(m.valid());
}

// Torque-free rigid body: angular momentum in the world frame R(q) J w and the
// rotational energy 0.5 w' J w are invariants (Euler's equations); RK4 keeps them
// to O(dt^4).
TEST(Quadrotor, TorqueFreeSpinConservesMomentumAndEnergy) {
  Quad m;
  rtoc::Rk4<Quad> rk4(m, 1e-3);
  Quad::State x = m.hover_state();
  x.tail<3>() << 2.0, -1.0, 3.0;  // intermediate-axis content: non-trivial tumbling
  const auto momentum = [&](const Quad::State& s) {
    const Eigen::Quaterniond q(s(3), s(4), s(5), s(6));
    return Eigen::Vector3d(q.toRotationMatrix() * m.inertia.cwiseProduct(s.tail<3>()));
  };
  const auto energy = [&](const Quad::State& s) { return 0.5 * s.tail<3>().dot(m.inertia.cwiseProduct(s.tail<3>())); };
  const Eigen::Vector3d h0 = momentum(x);
  const double e0 = energy(x);
  Quad::State xn = Quad::State::Zero();
  for (int k = 0; k < 2000; ++k) {
    ASSERT_EQ(rk4.step(x, Quad::Input::Zero(), xn), Status::Success);
    x = xn;
  }
  // RK4 global error ~ C dt^4 T with C = O(|w|^5) ~ 1e2..1e3: ~1e-9 at dt = 1e-3, T = 2.
  EXPECT_LT((momentum(x) - h0).norm() / h0.norm(), 1e-8);
  EXPECT_LT(std::abs(energy(x) - e0) / e0, 1e-8);
  EXPECT_NEAR(x.segment<4>(3).norm(), 1.0, 1e-15);
}

TEST(DoubleIntegrator, FixedAndDynamicAgreeExactly) {
  using Fixed = rtoc::models::DoubleIntegrator<double, 3>;
  using Dyn = rtoc::models::DoubleIntegrator<double, rtoc::Dynamic>;
  Fixed mf;
  Dyn md(3);
  rtoc::Rk4<Fixed> rf(mf, 0.1);
  rtoc::Rk4<Dyn> rd(md, 0.1);
  Fixed::State xf;
  xf << 1, -2, 3, 0.5, 0.25, -1;
  Dyn::State xd = xf;
  const Fixed::Input uf(0.3, -0.1, 2.0);
  const Dyn::Input ud = uf;
  Fixed::State xfn;
  Dyn::State xdn(6);
  Fixed::StateJacobian af;
  Fixed::InputJacobian bf;
  Dyn::StateJacobian ad(6, 6);
  Dyn::InputJacobian bd(6, 3);
  ASSERT_EQ(rf.step(xf, uf, xfn, af, bf), Status::Success);
  ASSERT_EQ(rd.step(xd, ud, xdn, ad, bd), Status::Success);
  EXPECT_EQ((xfn - xdn).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((af - ad).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((bf - bd).cwiseAbs().maxCoeff(), 0.0);
  // RK4 is exact on the double integrator: x+ = [p + h v + h^2/2 u; v + h u].
  const double h = 0.1;
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(xfn(i), xf(i) + h * xf(3 + i) + 0.5 * h * h * uf(i), 1e-15);
    EXPECT_NEAR(xfn(3 + i), xf(3 + i) + h * uf(i), 1e-15);
    EXPECT_NEAR(bf(i, i), 0.5 * h * h, 1e-16);
    EXPECT_NEAR(af(i, 3 + i), h, 1e-16);
  }
}

// ---------------------------------------------------------------- integrators

template <class Integrator, class Model>
void check_step_jacobians(const Model& m, double dt, const typename Model::State& x,
                          const typename Model::Input& u, double tol) {
  constexpr int NX = Model::nx, NU = Model::nu;
  Integrator integ(m, dt);
  typename Model::State xn = Model::State::Zero();
  typename Model::StateJacobian fx;
  typename Model::InputJacobian fu;
  ASSERT_EQ(integ.step(x, u, xn, fx, fu), Status::Success);
  typename Model::State xn2 = Model::State::Zero();
  ASSERT_EQ(integ.step(x, u, xn2), Status::Success);
  EXPECT_LT((xn - xn2).norm(), 1e-15);  // both paths compute the same map
  const auto fdx = fd_jacobian<NX, NX>(
      x, [&](const typename Model::State& a, typename Model::State& o) { ASSERT_EQ(integ.step(a, u, o), Status::Success); }, NX);
  const auto fdu = fd_jacobian<NX, NU>(
      u, [&](const typename Model::Input& b, typename Model::State& o) { ASSERT_EQ(integ.step(x, b, o), Status::Success); }, NX);
  EXPECT_LT(rel_err(fx, fdx), tol);
  EXPECT_LT(rel_err(fu, fdu), tol);
}

TEST(Rk4, AmbientJacobiansMatchFiniteDifferencesOfTheStep) {
  const CartPole cp;
  const Quad quad;
  for (int t = 0; t < 50; ++t) {
    check_step_jacobians<rtoc::Rk4<CartPole>>(cp, 0.05, random_cartpole_state(), CartPole::Input(uniform(-10, 10)), kFdTol);
    check_step_jacobians<rtoc::Euler<CartPole>>(cp, 0.05, random_cartpole_state(), CartPole::Input(uniform(-10, 10)), kFdTol);
    Quad::Input u;
    for (int i = 0; i < 4; ++i) u(i) = uniform(0, 10);
    // Includes the chain rule through q <- q / |q| after the step.
    check_step_jacobians<rtoc::Rk4<Quad>>(quad, 0.05, random_quad_state(), u, kFdTol);
    check_step_jacobians<rtoc::Euler<Quad>>(quad, 0.05, random_quad_state(), u, kFdTol);
  }
}

// Tangent Jacobians: F(x ⊕ dx, u) ⊖ F(x, u) ≈ A dx, differentiated numerically in dx.
template <class Integrator>
void check_tangent_jacobians(Integrator& integ, const Quad::State& x, const Quad::Input& u) {
  Quad::State xn = Quad::State::Zero();
  typename Integrator::TangentJacobian a;
  typename Integrator::TangentInputJacobian b;
  ASSERT_EQ(integ.step_tangent(x, u, xn, a, b), Status::Success);
  const auto fda = fd_jacobian<12, 12>(
      RB::Tangent::Zero().eval(),
      [&](const RB::Tangent& dx, RB::Tangent& o) {
        Quad::State xp = Quad::State::Zero(), xpn = Quad::State::Zero();
        RB::integrate(x, dx, xp);
        ASSERT_EQ(integ.step(xp, u, xpn), Status::Success);
        RB::difference(xn, xpn, o);
      },
      12);
  const auto fdb = fd_jacobian<12, 4>(
      u,
      [&](const Quad::Input& v, RB::Tangent& o) {
        Quad::State xpn = Quad::State::Zero();
        ASSERT_EQ(integ.step(x, v, xpn), Status::Success);
        RB::difference(xn, xpn, o);
      },
      12);
  EXPECT_LT(rel_err(a, fda), kFdTol);
  EXPECT_LT(rel_err(b, fdb), kFdTol);
}

TEST(Rk4, TangentJacobiansMatchFiniteDifferencesOnTheManifold) {
  const Quad quad;
  rtoc::Rk4<Quad> rk4(quad, 0.05);
  rtoc::Euler<Quad> euler(quad, 0.05);
  for (int t = 0; t < 30; ++t) {
    Quad::Input u;
    for (int i = 0; i < 4; ++i) u(i) = uniform(0, 10);
    check_tangent_jacobians(rk4, random_quad_state(), u);
    check_tangent_jacobians(euler, random_quad_state(), u);
  }
  // Euclidean models: tangent Jacobians are the ambient ones.
  const CartPole cp;
  rtoc::Rk4<CartPole> r(cp, 0.02);
  const CartPole::State x = random_cartpole_state();
  CartPole::State xn = CartPole::State::Zero();
  CartPole::StateJacobian fx, a;
  CartPole::InputJacobian fu, b;
  ASSERT_EQ(r.step(x, CartPole::Input(1), xn, fx, fu), Status::Success);
  ASSERT_EQ(r.step_tangent(x, CartPole::Input(1), xn, a, b), Status::Success);
  EXPECT_EQ(fx, a);
  EXPECT_EQ(fu, b);
}

// Convergence orders against a fine-step reference (RK4 at dt/64).
//   one step (local error):  RK4 O(h^5) -> ratio 32 when h halves; Euler O(h^2) -> 4
//   fixed horizon (global):  RK4 O(h^4) -> 16;                        Euler O(h)   -> 2
template <template <class> class I>
double error_after(const CartPole& m, double h, int steps, const CartPole::State& x0) {
  I<CartPole> integ(m, h);
  rtoc::Rk4<CartPole> fine(m, h / 64);
  CartPole::State x = x0, xr = x0, tmp = CartPole::State::Zero();
  const CartPole::Input u(0.7);
  for (int k = 0; k < steps; ++k) {
    EXPECT_EQ(integ.step(x, u, tmp), Status::Success);
    x = tmp;
    for (int j = 0; j < 64; ++j) {
      EXPECT_EQ(fine.step(xr, u, tmp), Status::Success);
      xr = tmp;
    }
  }
  return (x - xr).norm();
}

TEST(Integrators, ConvergenceOrders) {
  const CartPole m;
  const CartPole::State x0(0.1, 2.0, 0.5, -1.0);
  // Asymptotic ratios hold within ~20 % at these step sizes (next-order terms).
  const double rk_local = error_after<rtoc::Rk4>(m, 0.04, 1, x0) / error_after<rtoc::Rk4>(m, 0.02, 1, x0);
  EXPECT_NEAR(rk_local, 32.0, 6.4);
  const double eu_local = error_after<rtoc::Euler>(m, 0.02, 1, x0) / error_after<rtoc::Euler>(m, 0.01, 1, x0);
  EXPECT_NEAR(eu_local, 4.0, 0.8);
  // The global ratio approaches 16 from below (8, 11, 14, 15 for h = 0.04 .. 0.005 over
  // 1 s on this trajectory), so it is measured at h = 5 ms vs 2.5 ms.
  const double rk_global = error_after<rtoc::Rk4>(m, 0.005, 200, x0) / error_after<rtoc::Rk4>(m, 0.0025, 400, x0);
  EXPECT_NEAR(rk_global, 16.0, 3.2);
  const double eu_global = error_after<rtoc::Euler>(m, 0.002, 500, x0) / error_after<rtoc::Euler>(m, 0.001, 1000, x0);
  EXPECT_NEAR(eu_global, 2.0, 0.4);
}

// Energy of the unforced cart-pole: the drift over a fixed time is RK4's global
// error, O(dt^4): halving dt divides it by ~16.
TEST(CartPole, Rk4EnergyDriftIsFourthOrder) {
  const CartPole m;
  auto drift = [&](double dt) {
    rtoc::Rk4<CartPole> rk4(m, dt);
    CartPole::State x(0, 2.5, 0, 0), xn = CartPole::State::Zero();
    const double e0 = m.energy(x);
    double worst = 0;
    for (int k = 0; k < static_cast<int>(std::lround(4.0 / dt)); ++k) {
      EXPECT_EQ(rk4.step(x, CartPole::Input::Zero(), xn), Status::Success);
      x = xn;
      worst = std::max(worst, std::abs(m.energy(x) - e0));
    }
    return worst;
  };
  const double d1 = drift(0.01), d2 = drift(0.005);
  EXPECT_LT(d1, 1e-6);  // |E0| = 0.4 J: better than 3e-6 relative at dt = 10 ms
  EXPECT_NEAR(d1 / d2, 16.0, 4.0);
}

TEST(Integrators, NonFiniteResultIsReportedAndOutputsKept) {
  const CartPole cp;
  rtoc::Rk4<CartPole> rk4(cp, 0.02);
  CartPole::State xn = CartPole::State::Constant(7.0);
  CartPole::StateJacobian fx = CartPole::StateJacobian::Constant(7.0);
  CartPole::InputJacobian fu = CartPole::InputJacobian::Constant(7.0);
  EXPECT_EQ(rk4.step(CartPole::State(0, kNan, 0, 0), CartPole::Input(0), xn), Status::NumericalFailure);
  EXPECT_EQ(rk4.step(CartPole::State::Zero(), CartPole::Input(kNan), xn, fx, fu), Status::NumericalFailure);
  EXPECT_TRUE((xn.array() == 7.0).all());
  EXPECT_TRUE((fx.array() == 7.0).all());
  EXPECT_TRUE((fu.array() == 7.0).all());
  const Quad quad;
  rtoc::Rk4<Quad> rq(quad, 0.02);
  Quad::State zero_q = quad.hover_state();
  zero_q.segment<4>(3).setZero();  // qdot = 0 too: the step keeps q = 0, normalisation fails
  Quad::State qn = Quad::State::Constant(7.0);
  EXPECT_EQ(rq.step(zero_q, quad.hover_input(), qn), Status::NumericalFailure);
  EXPECT_TRUE((qn.array() == 7.0).all());
}

TEST(Integrators, FloatAgreesWithDoubleToFloatPrecision) {
  rtoc::models::Quadrotor<float> qf;
  const Quad qd;
  rtoc::Rk4<rtoc::models::Quadrotor<float>> rf(qf, 0.01f);
  rtoc::Rk4<Quad> rd(qd, 0.01);
  Quad::State xd = random_quad_state();
  xd.tail<6>() *= 0.5;
  Eigen::Matrix<float, 13, 1> xf = xd.cast<float>(), xfn = Eigen::Matrix<float, 13, 1>::Zero();
  Quad::State xdn = Quad::State::Zero();
  const Quad::Input u(3.0, 4.0, 3.5, 4.2);
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(rf.step(xf, u.cast<float>(), xfn), Status::Success);
    ASSERT_EQ(rd.step(xd, u, xdn), Status::Success);
    xf = xfn;
    xd = xdn;
  }
  // 100 steps, each rounding at ~6e-8 relative on O(1..10) values: 1e-4 relative bound.
  EXPECT_LT(rel_err(xf.cast<double>().eval(), xd), 1e-4);
  rtoc::Rk4<rtoc::models::Quadrotor<float>>::TangentJacobian af;
  rtoc::Rk4<rtoc::models::Quadrotor<float>>::TangentInputJacobian bf;
  rtoc::Rk4<Quad>::TangentJacobian ad;
  rtoc::Rk4<Quad>::TangentInputJacobian bd;
  ASSERT_EQ(rf.step_tangent(xf, u.cast<float>(), xfn, af, bf), Status::Success);
  ASSERT_EQ(rd.step_tangent(xf.cast<double>(), u, xdn, ad, bd), Status::Success);
  EXPECT_LT(rel_err(af.cast<double>().eval(), ad), 1e-5);
  EXPECT_LT(rel_err(bf.cast<double>().eval(), bd), 1e-5);
}

// ---------------------------------------------------------------- second order

// A model with curvature in every block of z = (x, u) and two inputs, for the second-order
// pass (the cart-pole has none in u-u and a single input):
//   f = (x1 x2 + u0^2,  sin(x0) u1,  x0 u0 u1 + cos(x2)).
// Fixed or Dynamic sizes (run-time sizes 3 and 2).
template <int NX_, int NU_>
struct CurvedModel {
  using Scalar = double;
  static constexpr int nx = NX_;
  static constexpr int nu = NU_;
  using State = rtoc::Vec<double, nx>;
  using Input = rtoc::Vec<double, nu>;
  using StateJacobian = rtoc::Mat<double, nx, nx>;
  using InputJacobian = rtoc::Mat<double, nx, nu>;
  using Hessian = rtoc::SqMat<double, rtoc::size_add(nx, nu)>;
  rtoc::Index state_dim() const noexcept { return 3; }
  rtoc::Index input_dim() const noexcept { return 2; }
  void f(const State& x, const Input& u, State& xdot) const {
    xdot(0) = x(1) * x(2) + u(0) * u(0);
    xdot(1) = std::sin(x(0)) * u(1);
    xdot(2) = x(0) * u(0) * u(1) + std::cos(x(2));
  }
  void jacobians(const State& x, const Input& u, StateJacobian& fx, InputJacobian& fu) const {
    fx << 0, x(2), x(1), std::cos(x(0)) * u(1), 0, 0, u(0) * u(1), 0, -std::sin(x(2));
    fu << 2 * u(0), 0, 0, std::sin(x(0)), x(0) * u(1), x(0) * u(0);
  }
  // z = (x0, x1, x2, u0, u1)
  void hessian_contraction(const State& x, const Input& u, const State& a, Hessian& h) const {
    h.setZero(5, 5);
    h(1, 2) = h(2, 1) = a(0);
    h(3, 3) = 2 * a(0);
    h(0, 0) = -std::sin(x(0)) * u(1) * a(1);
    h(0, 4) = h(4, 0) = std::cos(x(0)) * a(1) + u(0) * a(2);
    h(0, 3) = h(3, 0) = u(1) * a(2);
    h(3, 4) = h(4, 3) = x(0) * a(2);
    h(2, 2) = -std::cos(x(2)) * a(2);
  }
};
using Curved = CurvedModel<3, 2>;
using CurvedDyn = CurvedModel<rtoc::Dynamic, rtoc::Dynamic>;

// Central differences in z = (x, u) of the vector g(z) = [Jx Ju]' a (the gradient of a'f
// or a'F, from exact Jacobians): its Jacobian is the Hessian of a'f. Errors as for
// fd_jacobian (Jacobian entries are O(1..100) here), so kFdTol applies.
template <class Hess, class State, class Input, class Grad>
Hess fd_hessian(const State& x, const Input& u, Grad&& grad) {
  const rtoc::Index nx = x.size(), nu = u.size(), nz = nx + nu;
  Hess h = Hess::Zero(nz, nz);
  Hess gp = Hess::Zero(nz, 1), gm = gp;  // column storage (fixed Hess is square)
  for (rtoc::Index j = 0; j < nz; ++j) {
    State xp = x, xm = x;
    Input up = u, um = u;
    if (j < nx) {
      xp(j) += kFdStep;
      xm(j) -= kFdStep;
    } else {
      up(j - nx) += kFdStep;
      um(j - nx) -= kFdStep;
    }
    Eigen::VectorXd a = grad(xp, up), b = grad(xm, um);
    h.col(j) = (a - b) / (2 * kFdStep);
  }
  return h;
}

template <class Model>
void check_model_hessian(const Model& m, const typename Model::State& x, const typename Model::Input& u,
                         const typename Model::State& a) {
  using H = rtoc::SqMat<double, rtoc::size_add(Model::nx, Model::nu)>;
  const rtoc::Index nx = m.state_dim(), nu = m.input_dim();
  H h = H::Zero(nx + nu, nx + nu);
  m.hessian_contraction(x, u, a, h);
  const H fd = fd_hessian<Eigen::MatrixXd>(x, u, [&](const typename Model::State& xv, const typename Model::Input& uv) {
    typename Model::StateJacobian fx = Model::StateJacobian::Zero(nx, nx);
    typename Model::InputJacobian fu = Model::InputJacobian::Zero(nx, nu);
    m.jacobians(xv, uv, fx, fu);
    Eigen::VectorXd g(nx + nu);
    g << fx.transpose() * a, fu.transpose() * a;
    return g;
  });
  EXPECT_LT(rel_err(h, fd), kFdTol);
  EXPECT_EQ(h, h.transpose());
}

TEST(CartPole, HessianContractionMatchesFiniteDifferencesOfTheJacobians) {
  const CartPole m;
  for (int t = 0; t < 200; ++t) {
    CartPole::State a;
    for (int i = 0; i < 4; ++i) a(i) = uniform(-3, 3);
    check_model_hessian(m, random_cartpole_state(), CartPole::Input(uniform(-10, 10)), a);
  }
  const Curved c;
  check_model_hessian(c, Curved::State(0.3, -1.2, 0.7), Curved::Input(0.5, -2.0), Curved::State(1.0, -0.5, 2.0));
}

// d^2 (v'F) / dz^2 of a step from the recorded tape, against central differences of the
// step's exact Jacobians (themselves checked against differences of the step above).
template <class Integrator, class Model>
void check_step_hessian(const Model& m, double dt, const typename Model::State& x, const typename Model::Input& u,
                        const typename Model::State& v) {
  Integrator integ(m, dt);
  const rtoc::Index nx = m.state_dim(), nu = m.input_dim();
  typename Integrator::Tape tape = integ.make_tape();
  typename Model::State xn = Model::State::Zero(nx), xn_plain = xn;
  typename Integrator::TangentJacobian a = Integrator::TangentJacobian::Zero(nx, nx), a_plain = a;
  typename Integrator::TangentInputJacobian b = Integrator::TangentInputJacobian::Zero(nx, nu), b_plain = b;
  ASSERT_EQ(integ.step_tangent(x, u, xn, a, b, tape), Status::Success);
  ASSERT_EQ(integ.step_tangent(x, u, xn_plain, a_plain, b_plain), Status::Success);
  EXPECT_EQ(xn, xn_plain);  // recording does not change the step
  EXPECT_EQ(a, a_plain);
  EXPECT_EQ(b, b_plain);
  typename Integrator::Hessian h = Integrator::Hessian::Zero(nx + nu, nx + nu);
  integ.hessian(tape, v, h);
  const Eigen::MatrixXd fd =
      fd_hessian<Eigen::MatrixXd>(x, u, [&](const typename Model::State& xv, const typename Model::Input& uv) {
        typename Model::State o = Model::State::Zero(nx);
        typename Model::StateJacobian fx = Model::StateJacobian::Zero(nx, nx);
        typename Model::InputJacobian fu = Model::InputJacobian::Zero(nx, nu);
        EXPECT_EQ(integ.step(xv, uv, o, fx, fu), Status::Success);
        Eigen::VectorXd g(nx + nu);
        g << fx.transpose() * v, fu.transpose() * v;
        return g;
      });
  EXPECT_LT(rel_err(h, fd), kFdTol);
  // Symmetric up to the rounding of the sums Z' M Z.
  EXPECT_LT(rel_err(h, h.transpose().eval()), 1e-14);
}

TEST(Rk4, SecondOrderPassMatchesFiniteDifferencesOfTheStepJacobians) {
  static_assert(rtoc::Rk4<CartPole>::has_exact_hessian && rtoc::Euler<Curved>::has_exact_hessian, "");
  static_assert(!rtoc::Rk4<Quad>::has_exact_hessian, "no hook, and a manifold");
  const CartPole cp;
  const Curved c;
  const CurvedDyn cd;
  for (int t = 0; t < 50; ++t) {
    CartPole::State v;
    for (int i = 0; i < 4; ++i) v(i) = uniform(-3, 3);
    const CartPole::State x = random_cartpole_state();
    const CartPole::Input u(uniform(-10, 10));
    check_step_hessian<rtoc::Rk4<CartPole>>(cp, 0.05, x, u, v);
    check_step_hessian<rtoc::Euler<CartPole>>(cp, 0.05, x, u, v);
    const Curved::State xc(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)), vc(uniform(-2, 2), uniform(-2, 2), uniform(-2, 2));
    const Curved::Input uc(uniform(-1, 1), uniform(-1, 1));
    check_step_hessian<rtoc::Rk4<Curved>>(c, 0.1, xc, uc, vc);
    check_step_hessian<rtoc::Euler<Curved>>(c, 0.1, xc, uc, vc);
    const CurvedDyn::State xd = xc, vd = vc;
    const CurvedDyn::Input ud = uc;
    check_step_hessian<rtoc::Rk4<CurvedDyn>>(cd, 0.1, xd, ud, vd);
  }
}

TEST(Rk4, SecondOrderPassIsZeroForALinearModel) {
  // The double integrator's contraction is 0, so the recorded sweep must give exactly 0.
  using DI = rtoc::models::DoubleIntegrator<double, 2>;
  rtoc::Rk4<DI> rk4(DI{}, 0.1);
  auto tape = rk4.make_tape();
  DI::State x(1, 2, 3, 4), xn;
  rtoc::Rk4<DI>::TangentJacobian a;
  rtoc::Rk4<DI>::TangentInputJacobian b;
  ASSERT_EQ(rk4.step_tangent(x, DI::Input(0.5, -0.5), xn, a, b, tape), Status::Success);
  rtoc::Rk4<DI>::Hessian h = rtoc::Rk4<DI>::Hessian::Constant(7.0);
  rk4.hessian(tape, DI::State(1, -1, 2, -2), h);
  EXPECT_TRUE((h.array() == 0.0).all());
}

// ---------------------------------------------------------------- allocations

TEST(Allocations, HotPathsAllocateNothing) {
  const CartPole cp;
  const Quad quad;
  rtoc::Rk4<CartPole> rc(cp, 0.02);
  rtoc::Rk4<Quad> rq(quad, 0.02);
  rtoc::Euler<Quad> eq(quad, 0.02);
  using Dyn = rtoc::models::DoubleIntegrator<double, rtoc::Dynamic>;
  Dyn md(4);
  rtoc::Rk4<Dyn> rd(md, 0.05);
  Dyn::State xd = Dyn::State::Ones(8), xdn(8);
  Dyn::Input ud = Dyn::Input::Ones(4);
  Dyn::StateJacobian ad(8, 8);
  Dyn::InputJacobian bd(8, 4);

  CartPole::State xc = random_cartpole_state(), xcn;
  CartPole::StateJacobian fxc;
  CartPole::InputJacobian fuc;
  Quad::State x = random_quad_state(), xn;
  Quad::StateJacobian fx;
  Quad::InputJacobian fu;
  rtoc::Rk4<Quad>::TangentJacobian a;
  rtoc::Rk4<Quad>::TangentInputJacobian b;
  RB::Tangent dx = RB::Tangent::Constant(0.1);
  Eigen::Matrix<double, 13, 12> jint;
  Eigen::Matrix<double, 12, 13> j0, j1;
  rtoc::Rk4<CartPole>::Tape tape = rc.make_tape();
  rtoc::Rk4<CartPole>::TangentJacobian ac;
  rtoc::Rk4<CartPole>::TangentInputJacobian bc;
  rtoc::Rk4<CartPole>::Hessian hc;

  rtoc::testing::AllocationScope scope;
  cp.f(xc, CartPole::Input(1), xcn);
  cp.jacobians(xc, CartPole::Input(1), fxc, fuc);
  EXPECT_EQ(rc.step(xc, CartPole::Input(1), xcn), Status::Success);
  EXPECT_EQ(rc.step(xc, CartPole::Input(1), xcn, fxc, fuc), Status::Success);
  quad.f(x, quad.hover_input(), xn);
  quad.jacobians(x, quad.hover_input(), fx, fu);
  EXPECT_EQ(rq.step(x, quad.hover_input(), xn), Status::Success);
  EXPECT_EQ(rq.step_tangent(x, quad.hover_input(), xn, a, b), Status::Success);
  EXPECT_EQ(eq.step_tangent(x, quad.hover_input(), xn, a, b), Status::Success);
  RB::integrate(x, dx, xn);
  RB::difference(x, xn, dx);
  RB::jacobian_integrate_dx(x, dx, jint);
  RB::jacobian_difference(x, xn, j0, j1);
  EXPECT_EQ(rd.step(xd, ud, xdn), Status::Success);
  EXPECT_EQ(rd.step(xd, ud, xdn, ad, bd), Status::Success);
  EXPECT_EQ(rd.step_tangent(xd, ud, xdn, ad, bd), Status::Success);
  EXPECT_EQ(rc.step_tangent(xc, CartPole::Input(1), xcn, ac, bc, tape), Status::Success);
  rc.hessian(tape, xcn, hc);
  EXPECT_EQ(scope.allocations(), 0u);
}

}  // namespace
