// The MuJoCo adapter (ext/mujoco.hpp) against rtoc's models: MuJoCo's accelerations
// equal CartPole::f and Quadrotor::f on the MJCF files in examples/, the state maps are
// exact inverses, rtoc's LQR gain balances MuJoCo's cart-pole, bad data is a Status, and
// a zero-order-hold step allocates nothing (neither operator new nor C malloc).
#include <gtest/gtest.h>

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <utility>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/ext/mujoco.hpp"
#include "rtoc/lqr/dare.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/models/quadrotor.hpp"

// ------------------------------------------------------------ C heap counting
// AllocationScope sees operator new and Eigen's mallocs; MuJoCo is C and allocates with
// malloc / aligned_alloc directly. With glibc, an executable may interpose the C
// allocator: these definitions count every call and forward to glibc's own entry points.
// Not under AddressSanitizer, which interposes the same functions itself.
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(memory_sanitizer)
#define RTOC_TEST_SANITIZED_HEAP 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define RTOC_TEST_SANITIZED_HEAP 1
#endif
#if defined(__GLIBC__) && !defined(RTOC_TEST_SANITIZED_HEAP)
#define RTOC_TEST_COUNT_C_HEAP 1
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* ptr, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* ptr);
}
namespace {
std::atomic<unsigned long>& c_heap_calls() {
  static std::atomic<unsigned long> n{0};
  return n;
}
}  // namespace
extern "C" {
void* malloc(std::size_t size) noexcept {
  c_heap_calls().fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  c_heap_calls().fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(count, size);
}
void* realloc(void* ptr, std::size_t size) noexcept {
  c_heap_calls().fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(ptr, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  c_heap_calls().fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  c_heap_calls().fetch_add(1, std::memory_order_relaxed);
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
void free(void* ptr) noexcept { __libc_free(ptr); }
}
#endif

namespace {

using rtoc::Status;
using CartPole = rtoc::models::CartPole<double>;
using Quad = rtoc::models::Quadrotor<double>;
using CartPoleMap = rtoc::ext::CartPoleMap<double>;
using QuadMap = rtoc::ext::QuadrotorMap<double>;
using rtoc::ext::MujocoSim;

constexpr double kPi = 3.14159265358979323846;
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

const std::string kCartPoleXml = std::string(RTOC_EXAMPLES_DIR) + "/cartpole/cartpole.xml";
const std::string kQuadXml = std::string(RTOC_EXAMPLES_DIR) + "/quadrotor/quadrotor.xml";

unsigned long c_heap_count() {
#ifdef RTOC_TEST_COUNT_C_HEAP
  return c_heap_calls().load(std::memory_order_relaxed);
#else
  return 0;
#endif
}

std::mt19937& rng() {
  static std::mt19937 g(20240611);
  return g;
}
double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng()); }

// max_i |a_i - b_i| / max(1, |b_i|)
template <class A, class B>
double rel_err(const A& a, const B& b) {
  double e = 0;
  for (Eigen::Index i = 0; i < a.size(); ++i) e = std::max(e, std::abs(a(i) - b(i)) / std::max(1.0, std::abs(b(i))));
  return e;
}

Eigen::Vector4d random_unit_quat() {
  Eigen::Vector4d q;
  do {
    for (int i = 0; i < 4; ++i) q(i) = uniform(-1, 1);
  } while (q.norm() < 0.1);
  return q.normalized();
}

CartPole::State random_cartpole_state() {
  return CartPole::State(uniform(-2, 2), uniform(-4, 4), uniform(-3, 3), uniform(-6, 6));
}

Quad::State random_quad_state() {
  Quad::State x;
  for (int i = 0; i < 3; ++i) x(i) = uniform(-2, 2);
  x.segment<4>(3) = random_unit_quat();
  for (int i = 7; i < 10; ++i) x(i) = uniform(-3, 3);
  for (int i = 10; i < 13; ++i) x(i) = uniform(-5, 5);
  return x;
}

// Replaces MuJoCo's warning handler while alive (the default one prints and appends to
// MUJOCO_LOG.TXT in the working directory), counting the warnings; restores it after.
class WarningCapture {
 public:
  WarningCapture() : previous_(mju_user_warning) {
    count() = 0;
    mju_user_warning = &WarningCapture::handler;
  }
  ~WarningCapture() { mju_user_warning = previous_; }
  WarningCapture(const WarningCapture&) = delete;
  WarningCapture& operator=(const WarningCapture&) = delete;
  static int& count() {
    static int n = 0;
    return n;
  }

 private:
  static void handler(const char*) { ++count(); }
  void (*previous_)(const char*);
};

struct CartPoleSim {
  MujocoSim sim;
  CartPoleMap map;
  CartPoleSim() {
    EXPECT_EQ(sim.load(kCartPoleXml.c_str()), Status::Success) << sim.error();
    EXPECT_EQ(map.bind(sim), Status::Success) << map.error();
  }
};

struct QuadSim {
  MujocoSim sim;
  QuadMap map;
  QuadSim() {
    EXPECT_EQ(sim.load(kQuadXml.c_str()), Status::Success) << sim.error();
    EXPECT_EQ(map.bind(sim), Status::Success) << map.error();
  }
};

// ---------------------------------------------------------------- loading

TEST(MujocoSim, LoadsTheExampleModels) {
  CartPoleSim c;
  ASSERT_TRUE(c.sim.loaded());
  EXPECT_EQ(c.sim.timestep(), 0.002);
  EXPECT_EQ(c.sim.nq(), 2);
  EXPECT_EQ(c.sim.nv(), 2);
  EXPECT_EQ(c.sim.nu(), 1);
  EXPECT_EQ(c.sim.model()->opt.integrator, mjINT_EULER);
  EXPECT_EQ(c.map.slider_qpos, 0);
  EXPECT_EQ(c.map.hinge_qpos, 1);
  QuadSim q;
  ASSERT_TRUE(q.sim.loaded());
  EXPECT_EQ(q.sim.nq(), 7);
  EXPECT_EQ(q.sim.nv(), 6);
  EXPECT_EQ(q.sim.nu(), 4);
  // Masses and inertias as in rtoc's defaults; the geoms add nothing.
  const Quad quad;
  const int body = mj_name2id(q.sim.model(), mjOBJ_BODY, "quadrotor");
  EXPECT_EQ(q.sim.model()->body_mass[body], quad.mass);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(q.sim.model()->body_inertia[3 * body + k], quad.inertia(k));
  const CartPole cp;
  EXPECT_EQ(c.sim.model()->body_subtreemass[mj_name2id(c.sim.model(), mjOBJ_BODY, "cart")],
            cp.cart_mass + cp.pole_mass);
}

TEST(MujocoSim, MoveTransfersOwnership) {
  MujocoSim a;
  ASSERT_EQ(a.load(kCartPoleXml.c_str()), Status::Success) << a.error();
  const mjModel* m = a.model();
  MujocoSim b(std::move(a));
  EXPECT_FALSE(a.loaded());  // NOLINT(bugprone-use-after-move): moved-from state is specified
  EXPECT_TRUE(b.loaded());
  EXPECT_EQ(b.model(), m);
  MujocoSim c;
  c = std::move(b);
  EXPECT_TRUE(c.loaded());
  EXPECT_EQ(c.model(), m);
  EXPECT_EQ(c.step(Eigen::VectorXd::Zero(1), 0.01), Status::Success);
}

// ---------------------------------------------------------------- dynamics

// Tolerance 1e-8 (relative to max(1, |value|)): MuJoCo's joint-space dynamics of these
// models are the same equations as rtoc's, evaluated in a different order, so they agree
// to a few hundred rounding errors (~1e-14); the only modelling difference is the pole's
// 1e-12 kg m^2 rotational inertia (the MJCF cannot hold an exact point mass), which
// changes the hinge inertia 0.025 by a relative 4e-11 and thetaddot by at most that.
// 1e-8 leaves a margin of more than 100 over both and still catches any sign, frame or
// parameter error (those show at 1e-3 or above).
TEST(MujocoCartPole, AccelerationsMatchRtocModel) {
  CartPoleSim c;
  const CartPole model;
  double worst = 0;
  for (int t = 0; t < 200; ++t) {
    const CartPole::State x = random_cartpole_state();
    const CartPole::Input u(uniform(-20, 20));
    c.map.write_input(u, c.sim);
    c.map.write(x, c.sim);  // runs mj_forward
    CartPole::State ref;
    model.f(x, u, ref);
    const CartPole::State got = c.map.read_derivative(c.sim);
    const double e = rel_err(got, ref);
    worst = std::max(worst, e);
    EXPECT_LT(e, 1e-8) << "x = " << x.transpose() << ", u = " << u(0) << "\nmujoco " << got.transpose()
                       << "\nrtoc   " << ref.transpose();
  }
  std::printf("[ measured ] cart-pole: largest relative acceleration mismatch %.3g\n", worst);
  RecordProperty("max_rel_mismatch", std::to_string(worst));
}

// Same tolerance and reasoning as the cart-pole (here no approximation at all: a free
// rigid body with its centre of mass at the joint; the mismatch is pure rounding).
// vdot is compared in the world frame (MuJoCo's free-joint linear qacc), omegadot in the
// body frame (the derivative of MuJoCo's body-frame angular velocity).
TEST(MujocoQuadrotor, AccelerationsMatchRtocModel) {
  QuadSim q;
  const Quad model;
  double worst = 0;
  for (int t = 0; t < 200; ++t) {
    const Quad::State x = random_quad_state();
    Quad::Input u;
    for (int i = 0; i < 4; ++i) u(i) = uniform(0, 10);
    q.map.write_input(u, q.sim);
    q.map.write(x, q.sim);
    Quad::State ref;
    model.f(x, u, ref);
    const Quad::State got = q.map.read_derivative(q.sim);
    const double e = rel_err(got.tail<6>(), ref.tail<6>());
    worst = std::max(worst, e);
    EXPECT_LT(e, 1e-8) << "x = " << x.transpose() << ", u = " << u.transpose() << "\nmujoco "
                       << got.tail<6>().transpose() << "\nrtoc   " << ref.tail<6>().transpose();
    // The kinematic part is the map's own formula (q' = 0.5 q (0, w)); same as rtoc's.
    EXPECT_LT(rel_err(got.head<7>(), ref.head<7>()), 1e-15);
  }
  std::printf("[ measured ] quadrotor: largest relative acceleration mismatch %.3g\n", worst);
  RecordProperty("max_rel_mismatch", std::to_string(worst));
}

// The mixer's individual columns, one rotor at a time: each rotor's wrench in MuJoCo
// equals the corresponding column of rtoc's mixer (tolerance as above). This pins the
// rotor positions and yaw signs separately from the random test.
TEST(MujocoQuadrotor, EachRotorMatchesItsMixerColumn) {
  QuadSim q;
  const Quad model;
  const Quad::State x = model.hover_state();
  for (int r = 0; r < 4; ++r) {
    Quad::Input u = Quad::Input::Zero();
    u(r) = 4.0;
    q.map.write_input(u, q.sim);
    q.map.write(x, q.sim);
    Quad::State ref;
    model.f(x, u, ref);
    EXPECT_LT(rel_err(q.map.read_derivative(q.sim).tail<6>(), ref.tail<6>()), 1e-8) << "rotor " << r + 1;
  }
}

// ---------------------------------------------------------------- maps

// 1e-15: write/read copy doubles, so the round trip is exact (0); for float the
// conversion float -> double -> float is exact as well.
TEST(MujocoMaps, WriteReadRoundTripIsIdentity) {
  CartPoleSim c;
  QuadSim q;
  for (int t = 0; t < 100; ++t) {
    const CartPole::State x = random_cartpole_state();
    c.map.write(x, c.sim);
    EXPECT_LE((c.map.read(c.sim) - x).cwiseAbs().maxCoeff(), 1e-15);
    const Quad::State y = random_quad_state();
    q.map.write(y, q.sim);
    EXPECT_LE((q.map.read(q.sim) - y).cwiseAbs().maxCoeff(), 1e-15);
  }
  rtoc::ext::CartPoleMap<float> cf;
  rtoc::ext::QuadrotorMap<float> qf;
  ASSERT_EQ(cf.bind(c.sim), Status::Success);
  ASSERT_EQ(qf.bind(q.sim), Status::Success);
  const Eigen::Vector4f xf(0.25f, 3.0f, -1.5f, 0.125f);
  cf.write(xf, c.sim);
  EXPECT_EQ(cf.read(c.sim), xf);
  const Eigen::Matrix<float, 13, 1> yf = random_quad_state().cast<float>();
  qf.write(yf, q.sim);
  EXPECT_EQ(qf.read(q.sim), yf);
}

TEST(MujocoMaps, InputToCtrlUsesActuatorOrder) {
  QuadSim q;
  Eigen::VectorXd ctrl = Eigen::VectorXd::Zero(4);
  q.map.input_to_ctrl(Quad::Input(1, 2, 3, 4), ctrl);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(ctrl(q.map.thrust_ctrl[i]), i + 1.0);
}

// ---------------------------------------------------------------- closed loop

// rtoc's LQR on MuJoCo's cart-pole. Gain: DARE on the RK4 discretisation (dt = 0.01) of
// rtoc's model about the upright, Q = diag(10, 10, 1, 1), R = 0.01; control period 0.01 s
// held over 5 MuJoCo steps of 2 ms (semi-implicit Euler), |u| <= 10 N, from
// theta = pi + 0.2. The same loop also runs on rtoc's own model (RK4, 2 ms sub-steps) as
// the reference.
// Tolerances: the upright is an exact equilibrium of both plants, so MuJoCo's integrator
// and the 1e-12 inertia leave no offset; they only perturb the closed loop slightly. The
// error then decays with the slowest closed-loop mode, rho(A - BK) = 0.976 per period
// (time constant 0.41 s): over 500 periods (5 s) rho^500 = 5e-6, so from a 0.2 rad tilt
// the final |theta - pi| and |p| are ~1e-5 (measured 2.6e-6 and 5.2e-6; RK4 reference 4.0e-6, 5.2e-6). The bounds
// |theta - pi| < 1e-3 and |p| < 1e-2 are set by that decay, not by the MuJoCo/rtoc
// mismatch (the RK4 reference ends at the same order): margins of ~100 and more; a sign
// or frame error diverges instead.
// The whole trajectory is compared too: semi-implicit Euler is first order, its global
// error is ~ h/2 max|xddot| over the ~0.5 s transient (h = 2 ms, |thetaddot| up to
// ~30 rad/s^2: ~1e-2); the bound 2e-2 on the max-norm deviation (measured 7.3e-3, in
// thetadot) catches a wrong model while allowing that integrator difference.
TEST(MujocoClosedLoop, RtocLqrBalancesMujocoCartPole) {
  CartPoleSim c;
  rtoc::Rk4<CartPole> rk4(CartPole{}, 0.01);
  Eigen::Matrix4d a;
  Eigen::Vector4d b;
  CartPole::State xn = CartPole::State::Zero();
  const CartPole::State xr(0, kPi, 0, 0);
  ASSERT_EQ(rk4.step(xr, CartPole::Input::Zero(), xn, a, b), Status::Success);
  const auto dare = rtoc::solve_dare<double, 4, 1>(a, b, Eigen::Vector4d(10, 10, 1, 1).asDiagonal(),
                                                   Eigen::Matrix<double, 1, 1>(0.01));
  ASSERT_EQ(dare.status, Status::Success);
  const double rho = (a - b * dare.K).eigenvalues().cwiseAbs().maxCoeff();
  EXPECT_LT(rho, 0.98);
  auto control = [&](const CartPole::State& x, int& saturated) {
    CartPole::State e = x - xr;
    e(1) = std::remainder(e(1), 2 * kPi);
    const double u_raw = -(dare.K * e)(0);
    const double u = std::clamp(u_raw, -10.0, 10.0);
    if (u != u_raw) ++saturated;
    return u;
  };

  const CartPole::State x0(0, kPi + 0.2, 0, 0);
  ASSERT_EQ(c.sim.reset(), Status::Success);
  c.map.write(x0, c.sim);
  rtoc::Rk4<CartPole> plant(CartPole{}, 0.002);
  CartPole::State xref = x0;
  double u_max = 0, deviation = 0, deviation_time = 0;
  int saturated = 0, saturated_ref = 0;
  Eigen::Index deviation_component = 0;
  auto track = [&](const CartPole::State& x, double t) {
    Eigen::Index i = 0;
    const double d = (x - xref).cwiseAbs().maxCoeff(&i);
    if (d > deviation) {
      deviation = d;
      deviation_component = i;
      deviation_time = t;
    }
  };
  for (int k = 0; k < 500; ++k) {
    const CartPole::State x = c.map.read(c.sim);
    track(x, 0.01 * k);
    const double u = control(x, saturated);
    u_max = std::max(u_max, std::abs(u));
    ASSERT_EQ(c.sim.step(Eigen::Matrix<double, 1, 1>(u), 0.01), Status::Success) << c.sim.error();
    const CartPole::Input uref(control(xref, saturated_ref));
    for (int s = 0; s < 5; ++s) {
      ASSERT_EQ(plant.step(xref, uref, xn), Status::Success);
      xref = xn;
    }
  }
  const CartPole::State x = c.map.read(c.sim);
  track(x, 5.0);
  const double theta_err = std::abs(std::remainder(x(1) - kPi, 2 * kPi));
  const double theta_err_ref = std::abs(std::remainder(xref(1) - kPi, 2 * kPi));
  EXPECT_NEAR(c.sim.time(), 5.0, 1e-9);
  EXPECT_LT(theta_err, 1e-3);
  EXPECT_LT(std::abs(x(0)), 1e-2);
  EXPECT_LT(deviation, 2e-2);
  std::printf("[ measured ] LQR on MuJoCo: rho(A-BK) = %.4f, K = [%.3f %.3f %.3f %.3f], max|u| = %.3f N "
              "(%d saturated periods); after 5 s |theta-pi| = %.3g, |p| = %.3g, |pdot| = %.3g, |thetadot| = %.3g\n",
              rho, dare.K(0), dare.K(1), dare.K(2), dare.K(3), u_max, saturated, theta_err, std::abs(x(0)),
              std::abs(x(2)), std::abs(x(3)));
  std::printf("[ measured ] same loop on rtoc's RK4 plant: after 5 s |theta-pi| = %.3g, |p| = %.3g "
              "(%d saturated periods); largest MuJoCo - rtoc state difference %.3g (x(%d), t = %.2f s)\n",
              theta_err_ref, std::abs(xref(0)), saturated_ref, deviation, int(deviation_component), deviation_time);
}

// Hover thrust m g / 4 on each rotor holds the quadrotor at rest. This checks that the
// thrust acts along +z body with the right magnitude and that the four yaw torques and
// arm moments cancel. Tolerance 1e-6 over 1 s: the residual force is a rounding error
// (4 (m g / 4) - m g ~ 1e-15 N), which moves the body by ~1e-15 m; an error in the thrust
// direction or scale would move it by centimetres.
TEST(MujocoClosedLoop, QuadrotorHoverThrustHoldsItAtRest) {
  QuadSim q;
  const Quad model;
  const Quad::State x0 = model.hover_state(Quad::V3(0.5, -0.25, 1.0));
  q.map.write(x0, q.sim);
  const Eigen::Vector4d u = model.hover_input();
  for (int k = 0; k < 100; ++k) ASSERT_EQ(q.sim.step(u, 0.01), Status::Success) << q.sim.error();
  const double drift = (q.map.read(q.sim) - x0).cwiseAbs().maxCoeff();
  EXPECT_LT(drift, 1e-6);
  std::printf("[ measured ] quadrotor hover: largest state change after 1 s %.3g\n", drift);
}

// ---------------------------------------------------------------- bad data

TEST(MujocoBadInput, LoadFailuresAreInvalidInputWithAMessage) {
  MujocoSim sim;
  EXPECT_EQ(sim.load("/nonexistent/rtoc/model.xml"), Status::InvalidInput);
  EXPECT_FALSE(sim.loaded());
  EXPECT_GT(std::strlen(sim.error()), 0u);
  EXPECT_NE(std::strstr(sim.error(), "/nonexistent/rtoc/model.xml"), nullptr) << sim.error();

  const std::string path = ::testing::TempDir() + "rtoc_mujoco_malformed.xml";
  std::FILE* f = std::fopen(path.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs("<mujoco><worldbody><body name='b'></worldbody></mujoco>\n", f);
  std::fclose(f);
  MujocoSim bad;
  EXPECT_EQ(bad.load(path.c_str()), Status::InvalidInput);
  EXPECT_FALSE(bad.loaded());
  EXPECT_GT(std::strlen(bad.error()), 0u);
  std::remove(path.c_str());

  EXPECT_EQ(sim.load(nullptr), Status::InvalidInput);
  // A failed load keeps the previous model.
  ASSERT_EQ(sim.load(kCartPoleXml.c_str()), Status::Success);
  EXPECT_EQ(sim.load("/nonexistent/rtoc/model.xml"), Status::InvalidInput);
  EXPECT_TRUE(sim.loaded());
  EXPECT_EQ(sim.nu(), 1);
  // Nothing loaded: every call is InvalidInput, none crashes.
  MujocoSim empty;
  EXPECT_EQ(empty.step(Eigen::VectorXd::Zero(0), 0.01), Status::InvalidInput);
  EXPECT_EQ(empty.reset(), Status::InvalidInput);
  EXPECT_EQ(empty.forward(), Status::InvalidInput);
  EXPECT_EQ(empty.set_body_mass("pole", 1.0), Status::InvalidInput);
  CartPoleMap map;
  EXPECT_EQ(map.bind(empty), Status::InvalidInput);
  EXPECT_FALSE(map.bound());
}

TEST(MujocoBadInput, BindNamesTheMissingObject) {
  CartPoleSim c;
  CartPoleMap map;
  EXPECT_EQ(map.bind(c.sim, "no_such_slider"), Status::InvalidInput);
  EXPECT_NE(std::strstr(map.error(), "no_such_slider"), nullptr) << map.error();
  EXPECT_NE(std::strstr(c.sim.error(), "no_such_slider"), nullptr) << c.sim.error();
  EXPECT_FALSE(map.bound());
  EXPECT_EQ(map.bind(c.sim, "slider", "hinge", "no_such_motor"), Status::InvalidInput);
  EXPECT_NE(std::strstr(map.error(), "no_such_motor"), nullptr) << map.error();
  EXPECT_EQ(map.bind(c.sim, "hinge", "slider"), Status::InvalidInput);  // swapped joint types
  EXPECT_NE(std::strstr(map.error(), "not a slide joint"), nullptr) << map.error();
  QuadMap qmap;
  EXPECT_EQ(qmap.bind(c.sim), Status::InvalidInput);  // the cart-pole has no free joint "root"
  EXPECT_NE(std::strstr(qmap.error(), "root"), nullptr) << qmap.error();
  QuadSim q;
  EXPECT_EQ(qmap.bind(q.sim, "root", "thrust1", "thrust2", "thrust3", "thrust5"), Status::InvalidInput);
  EXPECT_NE(std::strstr(qmap.error(), "thrust5"), nullptr) << qmap.error();
}

TEST(MujocoBadInput, BadStepLeavesTheStateUnchanged) {
  CartPoleSim c;
  c.map.write(CartPole::State(0.1, 2.0, -0.3, 0.7), c.sim);
  ASSERT_EQ(c.sim.step(Eigen::Matrix<double, 1, 1>(0.5), 0.01), Status::Success);
  const CartPole::State x0 = c.map.read(c.sim);
  const double t0 = c.sim.time(), ctrl0 = c.sim.data()->ctrl[0];
  auto unchanged = [&] {
    EXPECT_EQ(c.map.read(c.sim), x0);
    EXPECT_EQ(c.sim.time(), t0);
    EXPECT_EQ(c.sim.data()->ctrl[0], ctrl0);
  };
  EXPECT_EQ(c.sim.step(Eigen::Matrix<double, 1, 1>(kNan), 0.01), Status::InvalidInput);
  EXPECT_NE(std::strstr(c.sim.error(), "not finite"), nullptr) << c.sim.error();
  unchanged();
  EXPECT_EQ(c.sim.step(Eigen::Matrix<double, 1, 1>(std::numeric_limits<double>::infinity()), 0.01),
            Status::InvalidInput);
  unchanged();
  EXPECT_EQ(c.sim.step(Eigen::Vector2d(1, 2), 0.01), Status::InvalidInput);
  EXPECT_NE(std::strstr(c.sim.error(), "nu = 1"), nullptr) << c.sim.error();
  unchanged();
  EXPECT_EQ(c.sim.step(Eigen::VectorXd::Zero(0), 0.01), Status::InvalidInput);
  unchanged();
  for (double period : {0.0, -0.01, 0.003, 0.0101, 0.001, kNan, std::numeric_limits<double>::infinity()}) {
    EXPECT_EQ(c.sim.step(Eigen::Matrix<double, 1, 1>(0.5), period), Status::InvalidInput) << period;
    unchanged();
  }
  EXPECT_EQ(c.sim.steps_per_period(0.01), 5);
  EXPECT_EQ(c.sim.steps_per_period(0.002), 1);
  EXPECT_EQ(c.sim.steps_per_period(0.003), -1);
}

TEST(MujocoBadInput, BodyMassAndForceChecks) {
  CartPoleSim c;
  EXPECT_EQ(c.sim.set_body_mass("no_such_body", 1.0), Status::InvalidInput);
  EXPECT_NE(std::strstr(c.sim.error(), "body 'no_such_body' not found"), nullptr) << c.sim.error();
  EXPECT_EQ(c.sim.set_body_mass("world", 1.0), Status::InvalidInput);
  EXPECT_EQ(c.sim.set_body_mass(nullptr, 1.0), Status::InvalidInput);
  for (double m : {0.0, -1.0, kNan, std::numeric_limits<double>::infinity()})
    EXPECT_EQ(c.sim.set_body_mass("pole", m), Status::InvalidInput) << m;
  const int pole = mj_name2id(c.sim.model(), mjOBJ_BODY, "pole");
  EXPECT_EQ(c.sim.model()->body_mass[pole], 0.1);  // untouched by the rejected calls
  EXPECT_EQ(c.sim.set_applied_force("no_such_body", Eigen::Vector3d(1, 0, 0)), Status::InvalidInput);
  EXPECT_EQ(c.sim.set_applied_force("pole", Eigen::Vector3d(kNan, 0, 0)), Status::InvalidInput);
  EXPECT_EQ(c.sim.data()->xfrc_applied[6 * pole], 0.0);
}

// set_body_mass changes the dynamics exactly like the model parameter and keeps the
// state (mj_setConst alone would move qpos to qpos0). Tolerance as in the dynamics test.
TEST(MujocoSim, SetBodyMassMatchesHeavierPoleModel) {
  CartPoleSim c;
  const CartPole::State x(0.3, 2.5, -0.4, 1.2);
  c.map.write(x, c.sim);
  ASSERT_EQ(c.sim.set_body_mass("pole", 0.11), Status::Success) << c.sim.error();
  EXPECT_EQ(c.map.read(c.sim), x);
  const int pole = mj_name2id(c.sim.model(), mjOBJ_BODY, "pole");
  EXPECT_NEAR(c.sim.model()->body_inertia[3 * pole + 1], 1.1e-12, 1e-24);
  EXPECT_NEAR(c.sim.model()->body_subtreemass[mj_name2id(c.sim.model(), mjOBJ_BODY, "cart")], 1.11, 1e-15);
  CartPole heavy;
  heavy.pole_mass = 0.11;
  for (int t = 0; t < 50; ++t) {
    const CartPole::State y = random_cartpole_state();
    const CartPole::Input u(uniform(-10, 10));
    c.map.write_input(u, c.sim);
    c.map.write(y, c.sim);
    CartPole::State ref;
    heavy.f(y, u, ref);
    EXPECT_LT(rel_err(c.map.read_derivative(c.sim), ref), 1e-8);
  }
}

// An applied force on the pole large enough to overflow qacc: MuJoCo warns "bad qacc"
// and resets its data; step() reports NumericalFailure and restores the state it had
// before the call. Applied forces persist over steps until cleared.
TEST(MujocoBadInput, InstabilityIsNumericalFailureAndStateIsRestored) {
  WarningCapture warnings;
  CartPoleSim c;
  c.map.write(CartPole::State(0.1, 0.5, 0.2, -0.3), c.sim);
  ASSERT_EQ(c.sim.step(Eigen::Matrix<double, 1, 1>(1.0), 0.01), Status::Success);
  ASSERT_EQ(c.sim.set_applied_force("pole", Eigen::Vector3d(1e307, 0, 0)), Status::Success);
  const CartPole::State x0 = c.map.read(c.sim);
  const double t0 = c.sim.time();
  const int pole = mj_name2id(c.sim.model(), mjOBJ_BODY, "pole");
  EXPECT_EQ(c.sim.step(Eigen::Matrix<double, 1, 1>(1.0), 0.01), Status::NumericalFailure);
  EXPECT_NE(std::strstr(c.sim.error(), "bad qacc"), nullptr) << c.sim.error();
  EXPECT_GE(warnings.count(), 1);
  EXPECT_GE(c.sim.data()->warning[mjWARN_BADQACC].number, 1);
  EXPECT_EQ(c.map.read(c.sim), x0);
  EXPECT_EQ(c.sim.time(), t0);
  EXPECT_EQ(c.sim.data()->xfrc_applied[6 * pole], 1e307);  // as before the call
  // Fails again (the force persists), and the counter keeps counting.
  EXPECT_EQ(c.sim.step(Eigen::Matrix<double, 1, 1>(1.0), 0.01), Status::NumericalFailure);
  EXPECT_GE(c.sim.data()->warning[mjWARN_BADQACC].number, 2);
  c.sim.clear_applied_forces();
  EXPECT_EQ(c.sim.step(Eigen::Matrix<double, 1, 1>(1.0), 0.01), Status::Success) << c.sim.error();
  EXPECT_NEAR(c.sim.time(), t0 + 0.01, 1e-12);
}

// ---------------------------------------------------------------- real time

TEST(MujocoRealTime, StepAllocatesNothing) {
  CartPoleSim c;
  QuadSim q;
  const Quad model;
  c.map.write(CartPole::State(0, kPi + 0.1, 0, 0), c.sim);
  q.map.write(model.hover_state(), q.sim);
  Eigen::Matrix<double, 1, 1> u(0.5);
  Eigen::VectorXd ctrl = Eigen::VectorXd::Zero(4);  // a preallocated dynamic-size ctrl
  q.map.input_to_ctrl(model.hover_input(), ctrl);
  // Warm up once (first use of stdio, lazy initialisation in the runtime).
  ASSERT_EQ(c.sim.step(u, 0.01), Status::Success);
  ASSERT_EQ(q.sim.step(ctrl, 0.01), Status::Success);
  const unsigned long c_heap0 = c_heap_count();
  std::uint64_t allocations = 0;
  {
    rtoc::testing::AllocationScope scope;
    for (int k = 0; k < 50; ++k) {
      const CartPole::State x = c.map.read(c.sim);
      u(0) = -0.1 * x(0);
      ASSERT_EQ(c.sim.step(u, 0.01), Status::Success);
      ASSERT_EQ(q.sim.step(ctrl, 0.01), Status::Success);
      q.map.write_input(model.hover_input(), q.sim);
      ASSERT_EQ(q.sim.forward(), Status::Success);
      ASSERT_EQ(c.sim.set_applied_force("pole", Eigen::Vector3d(0.01, 0, 0)), Status::Success);
    }
    c.map.write(CartPole::State(0, kPi, 0, 0), c.sim);
    EXPECT_EQ(c.sim.step(Eigen::Vector2d(1, 2), 0.01), Status::InvalidInput);  // the failure path too
    allocations = scope.allocations();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(c_heap_count() - c_heap0, 0u);
#ifdef RTOC_TEST_COUNT_C_HEAP
  // The C heap counter does see MuJoCo's allocations (so the zero above can fail).
  const unsigned long before_load = c_heap_count();
  MujocoSim other;
  ASSERT_EQ(other.load(kQuadXml.c_str()), Status::Success);
  EXPECT_GT(c_heap_count() - before_load, 0u);
#else
  std::printf("[   note   ] C heap calls not counted in this build (sanitizer or non-glibc)\n");
#endif
}

}  // namespace
