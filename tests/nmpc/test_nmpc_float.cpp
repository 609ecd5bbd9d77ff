// RTI NMPC in single precision: the cart-pole reference problem (N = 20, dt = 0.05,
// |u| <= 10 N) run in float and in double on the same closed loop. A small executable of
// its own so that the aarch64 CI subset (test suite under qemu) covers float NMPC without
// the whole NMPC suite.
//
// Reference: the double-precision controller on the same plant. The float controller must
// succeed on every tick, stay within the documented float accuracy of the double one, and
// stabilise the pole just as well.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/nmpc/reference_problems.hpp"
#include "rtoc/nmpc/rti_nmpc.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;

template <typename S>
using Mpc = rtoc::RtiNmpc<rtoc::reference::CartPoleOcp<S>, 20>;

template <typename S>
typename Mpc<S>::Settings float_friendly_settings() {
  typename Mpc<S>::Settings s;
  if (std::is_same_v<S, float>) {
    // The QP stops at 1e-5 relative residuals: ~100 float epsilons, what single precision
    // can certify on this problem (docs/qp.md; the same choice as the RiccatiIpm float test).
    s.qp.tol_stationarity = s.qp.tol_equality = s.qp.tol_inequality = s.qp.tol_complementarity = S(1e-5);
  }
  return s;
}

// Closed loop on the double RK4 plant from theta = pi + theta_offset: returns the applied
// inputs and the states (double), counts non-Success feedbacks.
template <typename S>
int closed_loop(double theta_offset, int ticks, std::vector<double>& us, std::vector<Eigen::Vector4d>& xs) {
  const rtoc::Vec<S, 4> up(S(0), S(kPi), S(0), S(0));
  Mpc<S> mpc(rtoc::reference::cartpole_ocp<S>(up, S(10)), float_friendly_settings<S>());
  rtoc::Rk4<rtoc::models::CartPole<double>> plant(rtoc::models::CartPole<double>{}, 0.05);
  Eigen::Vector4d x(0, kPi + theta_offset, 0, 0), xn = Eigen::Vector4d::Zero();
  EXPECT_EQ(mpc.initialize(x.cast<S>(), rtoc::Vec<S, 1>::Zero()), rtoc::Status::Success);
  int failures = 0;
  for (int t = 0; t < ticks; ++t) {
    EXPECT_EQ(mpc.prepare(), rtoc::Status::Success);
    const auto& info = mpc.feedback(x.cast<S>());
    failures += info.status != rtoc::Status::Success;
    const Eigen::Matrix<double, 1, 1> u = mpc.u(0).template cast<double>();
    us.push_back(u(0));
    plant.step(x, u, xn);
    x = xn;
    xs.push_back(x);
    mpc.shift();
  }
  return failures;
}

TEST(RtiNmpcFloat, CartPoleClosedLoopMatchesDouble) {
  std::vector<double> uf, ud;
  std::vector<Eigen::Vector4d> xf, xd;
  const int ticks = 80;  // 4 s
  EXPECT_EQ(closed_loop<float>(0.3, ticks, uf, xf), 0);
  EXPECT_EQ(closed_loop<double>(0.3, ticks, ud, xd), 0);
  double du = 0, dx = 0;
  for (int t = 0; t < ticks; ++t) {
    du = std::max(du, std::abs(uf[size_t(t)] - ud[size_t(t)]));
    dx = std::max(dx, (xf[size_t(t)] - xd[size_t(t)]).lpNorm<Eigen::Infinity>());
  }
  const double err_f = std::abs(xf.back()(1) - kPi), err_d = std::abs(xd.back()(1) - kPi);
  std::printf("[ measured ] float vs double NMPC: max |du| = %.2e N, max |dx| = %.2e, final |theta - pi| float %.2e "
              "double %.2e\n",
              du, dx, err_f, err_d);
  // Tolerances. Each float QP stops at 1e-5 relative residuals instead of 1e-8, and the
  // input error is about the stationarity residual times the sensitivity of u to it (~35 on
  // this QP). The adaptive fraction to the boundary (docs/qp.md, step 8) stops the warm-started
  // QPs of ticks 2-27 after 2 instead of 3 iterations, at stationarity ~8e-5 (within
  // 1e-5 max(1, |q|, |r|)) where the fixed 0.995 overshot to ~1.4e-5: measured max |du|
  // 2.7e-3 N (fixed rule: 7.7e-5 N), the contracting closed loop keeping the state difference
  // at about dt/m times that (2.6e-4). The bounds 1e-2 N and 1e-3 leave a factor ~4 for QPs
  // ending elsewhere inside their tolerance and for other rounding (aarch64 contracts a*b+c
  // into FMAs); a broken float path (wrong casts, precision lost in the linearisation, a diverging loop)
  // gives differences of O(0.1..1).
  EXPECT_LE(du, 1e-2);
  EXPECT_LE(dx, 1e-3);
  // Both end upright: from 0.3 rad the loop is at 2.0e-4 rad from pi after 4 s in either
  // precision (the slow closed-loop decay, not rounding); 1e-3 allows a factor 5.
  EXPECT_LT(err_d, 1e-3);
  EXPECT_LT(err_f, 1e-3);
}

TEST(RtiNmpcFloat, FeedbackAllocatesNothing) {
  const rtoc::Vec<float, 4> up(0.f, float(kPi), 0.f, 0.f);
  Mpc<float> mpc(rtoc::reference::cartpole_ocp<float>(up, 10.f), float_friendly_settings<float>());
  rtoc::Vec<float, 4> x(0.f, float(kPi) + 0.1f, 0.f, 0.f);
  ASSERT_EQ(mpc.initialize(x, rtoc::Vec<float, 1>::Zero()), rtoc::Status::Success);
  ASSERT_EQ(mpc.prepare(), rtoc::Status::Success);
  rtoc::testing::AllocationScope scope;
  const auto& info = mpc.feedback(x);
  mpc.shift();
  const auto prep = mpc.prepare();
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(info.status, rtoc::Status::Success);
  EXPECT_EQ(prep, rtoc::Status::Success);
}

TEST(RtiNmpcFloat, NonFiniteStateIsRejectedAndTheSolutionKept) {
  const rtoc::Vec<float, 4> up(0.f, float(kPi), 0.f, 0.f);
  Mpc<float> mpc(rtoc::reference::cartpole_ocp<float>(up, 10.f), float_friendly_settings<float>());
  rtoc::Vec<float, 4> x(0.f, float(kPi) + 0.1f, 0.f, 0.f);
  ASSERT_EQ(mpc.initialize(x, rtoc::Vec<float, 1>::Zero()), rtoc::Status::Success);
  ASSERT_EQ(mpc.prepare(), rtoc::Status::Success);
  ASSERT_EQ(mpc.feedback(x).status, rtoc::Status::Success);
  const rtoc::Vec<float, 1> u0 = mpc.u(0);
  ASSERT_EQ(mpc.prepare(), rtoc::Status::Success);
  x(2) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(mpc.feedback(x).status, rtoc::Status::InvalidInput);
  EXPECT_TRUE(mpc.u(0).allFinite());
  EXPECT_EQ(mpc.u(0)(0), u0(0));  // the previous solution is kept, bit for bit
}

}  // namespace
