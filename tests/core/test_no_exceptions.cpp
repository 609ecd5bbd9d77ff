// Compiled with -fno-exceptions -fno-rtti: the umbrella header must be usable in
// real-time code built that way. A plain program (no gtest): exit 0 on success.
#include <cmath>
#include <cstdio>
#include <rtoc/rtoc.hpp>

int main() {
  int failures = 0;
  auto expect = [&failures](bool ok, const char* what) {
    if (!ok) {
      std::printf("FAILED: %s\n", what);
      ++failures;
    }
  };
  // Quadrotor hover is an equilibrium of the RK4 step (exactly representable: u = mg/4).
  using Quad = rtoc::models::Quadrotor<double>;
  Quad quad;
  rtoc::Rk4<Quad> rk4(quad, 0.01);
  Quad::State x = quad.hover_state(Quad::V3(0, 0, 1));
  Quad::State xn = Quad::State::Zero();
  rtoc::Rk4<Quad>::TangentJacobian a;
  rtoc::Rk4<Quad>::TangentInputJacobian b;
  expect(rk4.step_tangent(x, quad.hover_input(), xn, a, b) == rtoc::Status::Success, "rk4 status");
  expect((xn - x).norm() < 1e-12, "hover stays put");
  // A zero quaternion is rejected with a Status, not NaN.
  Quad::State bad = x;
  bad.segment<4>(3).setZero();
  expect(rtoc::RigidBodyManifold<double>::normalize(bad) == rtoc::Status::InvalidInput,
         "zero quaternion rejected");
  // Cholesky reports an indefinite matrix.
  Eigen::Matrix2d m;
  m << 1, 2, 2, 1;
  rtoc::Cholesky<double, 2> chol;
  expect(chol.compute(m) == rtoc::Status::NotPositiveDefinite, "indefinite detected");
  // A dense QP: min 0.5 |z|^2 - (1, 1)'z  s.t.  z1 + z2 <= 1  ->  z = (0.5, 0.5).
  {
    const Eigen::Matrix2d h = Eigen::Matrix2d::Identity();
    const Eigen::Vector2d g(-1.0, -1.0);
    const Eigen::Matrix<double, 1, 2> c(1.0, 1.0);
    const Eigen::Matrix<double, 1, 1> lb(-1e20), ub(1.0);
    const Eigen::Vector2d zlb(-10, -10), zub(10, 10);
    Eigen::Vector2d z = Eigen::Vector2d::Zero();
    expect(rtoc::solve_dense_qp<double, 2, 1>(h, g, c, lb, ub, zlb, zub, z) == rtoc::Status::Success,
           "dense QP status");
    expect((z - Eigen::Vector2d(0.5, 0.5)).norm() < 1e-12, "dense QP solution");
  }
  std::printf("no-exceptions/no-rtti build: %d failure(s)\n", failures);
  return failures == 0 ? 0 : 1;
}
