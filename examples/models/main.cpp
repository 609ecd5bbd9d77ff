// examples/models: a free swing of the cart-pole and a hover of the quadrotor on RK4.
// Prints energy drift (cart-pole, u = 0: energy is conserved by the dynamics, so any
// drift is integration error) and the quaternion norm and position drift (quadrotor
// at the hover thrust, with a small initial body rate so the attitude moves).
#include <cmath>
#include <cstdio>
#include <rtoc/rtoc.hpp>

int main() {
  using CartPole = rtoc::models::CartPole<double>;
  using Quad = rtoc::models::Quadrotor<double>;

  std::printf("rtoc %s — model check on RK4\n\n", rtoc::version_string);
  std::printf("Cart-pole free swing from theta = 2.5 rad, 10 s, u = 0\n");
  std::printf("  %-8s %-10s %-14s %-14s\n", "dt [s]", "steps", "|dE|max [J]", "|dE|/E0");
  CartPole cp;
  int failures = 0;
  double prev = 0;
  for (double dt : {0.04, 0.02, 0.01, 0.005}) {
    rtoc::Rk4<CartPole> rk4(cp, dt);
    CartPole::State x(0.0, 2.5, 0.0, 0.0), xn = CartPole::State::Zero();
    const CartPole::Input u = CartPole::Input::Zero();
    const double e0 = cp.energy(x);
    double worst = 0;
    const int steps = static_cast<int>(std::lround(10.0 / dt));
    for (int k = 0; k < steps; ++k) {
      if (rk4.step(x, u, xn) != rtoc::Status::Success) return 1;
      x = xn;
      worst = std::fmax(worst, std::abs(cp.energy(x) - e0));
    }
    std::printf("  %-8.3f %-10d %-14.3e %-14.3e", dt, steps, worst, worst / std::abs(e0));
    if (prev > 0) std::printf("  ratio to 2*dt: %.1f (4th order: >= 16)", prev / worst);
    std::printf("\n");
    prev = worst;
  }

  std::printf("\nQuadrotor, 10 s: hover thrust (m g / 4 per rotor) at rest, and free fall spinning at w0 = (0.3, -0.2, 0.5) rad/s\n");
  std::printf("  %-8s %-10s %-18s %-14s\n", "dt [s]", "steps", "max ||q|-1|", "|p - p0| [m]");
  Quad quad;
  for (double dt : {0.02, 0.01}) {
    rtoc::Rk4<Quad> rk4(quad, dt);
    Quad::State x = quad.hover_state(Quad::V3(0, 0, 1)), xn = Quad::State::Zero();
    // Torque-free rotation with a nonzero rate tilts the thrust: start with zero rate for a
    // true hover, and separately report the normalisation on a spinning body.
    const int steps = static_cast<int>(std::lround(10.0 / dt));
    double qerr = 0;
    for (int k = 0; k < steps; ++k) {
      if (rk4.step(x, quad.hover_input(), xn) != rtoc::Status::Success) return 1;
      x = xn;
      qerr = std::fmax(qerr, std::abs(x.segment<4>(3).norm() - 1.0));
    }
    const double drift = (x.head<3>() - Quad::V3(0, 0, 1)).norm();
    std::printf("  %-8.3f %-10d %-18.3e %-14.3e  (hover, w0 = 0)\n", dt, steps, qerr, drift);
    failures += drift > 1e-9;

    x = quad.hover_state(Quad::V3(0, 0, 1));
    x.tail<3>() << 0.3, -0.2, 0.5;
    qerr = 0;
    for (int k = 0; k < steps; ++k) {
      if (rk4.step(x, Quad::Input::Zero(), xn) != rtoc::Status::Success) return 1;
      x = xn;
      qerr = std::fmax(qerr, std::abs(x.segment<4>(3).norm() - 1.0));
    }
    std::printf("  %-8.3f %-10d %-18.3e %-14s  (free fall, spinning)\n", dt, steps, qerr, "-");
    failures += qerr > 1e-12;
  }
  std::printf("\n%s\n", failures == 0 ? "all model checks passed" : "MODEL CHECK FAILED");
  return failures == 0 ? 0 : 1;
}
