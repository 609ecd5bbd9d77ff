#pragma once
// Disturbance policies for the double integrator of Mayne, Seron & Rakovic (2005), shared
// by tests/tube and tests/soak: w in W = {|w|_inf <= 0.1}.
#include <Eigen/Core>
#include <random>

namespace rtoc_test {

/// policy 0: a random vertex of W; 1: uniform in W; otherwise an adversary that pushes the
/// velocity x2 towards its bound and switches sign every 7 steps (t = step index).
template <typename Rng, typename Step>
Eigen::Vector2d tube_disturbance(int policy, Step t, const Eigen::Vector2d& x, Rng& rng) {
  std::uniform_real_distribution<double> ud(-0.1, 0.1);
  std::bernoulli_distribution coin(0.5);
  switch (policy) {
    case 0: return Eigen::Vector2d(coin(rng) ? 0.1 : -0.1, coin(rng) ? 0.1 : -0.1);
    case 1: return Eigen::Vector2d(ud(rng), ud(rng));
    default: {
      const double s = ((t / 7) % 2 == 0 || x(1) > 1.5) ? 0.1 : -0.1;
      return Eigen::Vector2d(s, 0.1 * (x(1) > 0 ? 1 : s > 0 ? 1 : -1));
    }
  }
}

}  // namespace rtoc_test
