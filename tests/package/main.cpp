// Downstream consumer: includes the umbrella header, integrates the cart-pole one
// step and checks a value it can compute independently. Exit code 0 = success.
#include <cmath>
#include <cstdio>
#include <rtoc/rtoc.hpp>

int main() {
  using Model = rtoc::models::CartPole<double>;
  Model model;
  rtoc::Rk4<Model> rk4(model, 0.01);
  Model::State x = Model::State::Zero();
  x(1) = 1e-3;  // small angle from hanging: theta(t) ~ theta0 cos(w t)
  Model::Input u = Model::Input::Zero();
  Model::State xn;
  if (rk4.step(x, u, xn) != rtoc::Status::Success) return 1;
  // Linearised pendulum on a free cart: w^2 = g (mc + mp) / (mc l).
  const double w = std::sqrt(model.gravity * (model.cart_mass + model.pole_mass) /
                             (model.cart_mass * model.pole_length));
  const double expected = 1e-3 * std::cos(w * 0.01);
  const double err = std::abs(xn(1) - expected);
  std::printf("rtoc consumer: theta(0.01) = %.12g (linear theory %.12g), |err| = %.2e\n",
              xn(1), expected, err);
  return err < 1e-9 ? 0 : 2;  // nonlinearity at 1e-3 rad is O(1e-9) relative
}
