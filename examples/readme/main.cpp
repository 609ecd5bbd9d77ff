// The two code examples of README.md ("LQR in ten lines", "NMPC in thirty"), compiled and
// run by the tests so that the README cannot drift from the API. Keep the two marked blocks
// identical to the README's.
//
// Exit code 0 when the LQR holds the cart-pole upright from a 0.1 rad offset and the NMPC
// brings it back from a 0.2 rad offset, each on the RK4 model.
#include <cmath>
#include <cstdio>

#include <rtoc/rtoc.hpp>

namespace {

bool lqr_example() {
  const double pi = 3.14159265358979323846;
  // ---- README: LQR in ten lines
  using CartPole = rtoc::models::CartPole<double>;
  rtoc::Rk4<CartPole> rk4(CartPole{}, 0.01);                      // 100 Hz, exact RK4 Jacobians
  const CartPole::State up(0, pi, 0, 0);
  CartPole::State x_next = CartPole::State::Zero();
  Eigen::Matrix4d A;
  Eigen::Vector4d B;
  rk4.step(up, CartPole::Input::Zero(), x_next, A, B);            // linearise about the upright
  const auto lqr = rtoc::solve_dare<double, 4, 1>(A, B, Eigen::Vector4d(1, 50, 1, 1).asDiagonal(),
                                                  Eigen::Matrix<double, 1, 1>(0.01));
  if (lqr.status != rtoc::Status::Success) return false;          // e.g. NotStabilizable: fall back
  // every tick:  u = -K (x - x_up)
  // ---- end
  CartPole::State x(0, pi + 0.1, 0, 0);
  for (int t = 0; t < 500; ++t) {
    const CartPole::Input u = -lqr.K * (x - up);
    rk4.step(x, u, x_next);
    x = x_next;
  }
  std::printf("README LQR: after 5 s |theta - pi| = %.1e, |p| = %.1e\n", std::abs(x(1) - pi), std::abs(x(0)));
  return std::abs(x(1) - pi) < 1e-3 && std::abs(x(0)) < 1e-2;
}

bool nmpc_example() {
  const double pi = 3.14159265358979323846;
  int ticks = 0;
  rtoc::Rk4<rtoc::models::CartPole<double>> plant(rtoc::models::CartPole<double>{}, 0.05);
  Eigen::Vector4d x_plant(0, pi + 0.2, 0, 0), x_next = Eigen::Vector4d::Zero();
  const auto read_sensors = [&] { return x_plant; };
  const auto apply = [&](const Eigen::Matrix<double, 1, 1>& u) {
    plant.step(x_plant, u, x_next);
    x_plant = x_next;
    ++ticks;
  };
  const auto x_measured = read_sensors();
  const auto lqr_fallback = [] { return Eigen::Matrix<double, 1, 1>::Zero(); };
  int failures = 0;
  // ---- README: NMPC in thirty lines
  using CartPole = rtoc::models::CartPole<double>;
  using Cost = rtoc::LinearLeastSquaresCost<double, 4, 1, 5, 4>;  // y = [x; u], y_N = x_N
  using Ocp = rtoc::NmpcOcp<rtoc::Rk4<CartPole>, Cost>;

  Eigen::Matrix<double, 5, 4> Vx = Eigen::Matrix<double, 5, 4>::Zero();
  Vx.topRows<4>().setIdentity();
  Eigen::Matrix<double, 5, 1> Vu = Eigen::Matrix<double, 5, 1>::Zero();
  Vu(4) = 1;
  Eigen::Matrix<double, 5, 1> w, y_ref;
  w << 10, 10, 1, 1, 0.01;
  y_ref << 0, pi, 0, 0, 0;                                        // upright, zero force
  Cost cost(Vx, Vu, w.asDiagonal(), Eigen::Matrix4d::Identity(), Eigen::Vector4d(20, 20, 2, 2).asDiagonal());
  cost.set_reference(0, y_ref);
  cost.set_terminal_reference(y_ref.head<4>());
  Ocp ocp{rtoc::Rk4<CartPole>(CartPole{}, 0.05), cost};           // 20 Hz, RK4 sensitivities
  ocp.lbu(0) = -10;
  ocp.ubu(0) = 10;                                                // |u| <= 10 N

  rtoc::RtiNmpc<Ocp, 20> mpc(ocp);                                // every buffer allocated here
  mpc.initialize(x_measured, CartPole::Input::Zero());
  while (ticks < 100) {                                           // the control loop
    mpc.prepare();                                                // before the measurement
    const auto& info = mpc.feedback(read_sensors());              // one QP, no heap, no throw
    failures += info.status != rtoc::Status::Success;
    apply(info.status == rtoc::Status::Success ? mpc.u(0) : lqr_fallback());
    mpc.shift();                                                  // warm start of the next tick
  }
  // ---- end
  std::printf("README NMPC: after 5 s |theta - pi| = %.1e, |p| = %.1e, %d non-Success ticks\n",
              std::abs(x_plant(1) - pi), std::abs(x_plant(0)), failures);
  return failures == 0 && std::abs(x_plant(1) - pi) < 1e-3 && std::abs(x_plant(0)) < 1e-2;
}

}  // namespace

int main() {
  const bool a = lqr_example();
  const bool b = nmpc_example();
  std::printf("readme examples: %s\n", a && b ? "OK" : "FAILED");
  return a && b ? 0 : 1;
}
