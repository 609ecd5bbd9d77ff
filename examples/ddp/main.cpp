// Trajectory optimisation with rtoc::IlqrSolver: the cart-pole swing-up demo
// (terminal weight 1e3, ends within 1e-2 rad of upright, |u| <= 10 N) and the
// 13-state quadrotor point-to-point problem (thrusts 0..10 N), with the verbose
// iteration table for the quadrotor. Exit code 0 only when both converge.
#include <cmath>
#include <cstdio>
#include <vector>

#include <rtoc/core/integrator.hpp>
#include <rtoc/ddp/ilqr.hpp>
#include <rtoc/ddp/quadratic_cost.hpp>
#include <rtoc/models/cartpole.hpp>
#include <rtoc/models/quadrotor.hpp>

int main() {
  // --- cart-pole swing-up: x0 = 0 (hanging), target (0, pi, 0, 0), N = 200, dt = 0.02
  using CartPole = rtoc::models::CartPole<double>;
  using U1 = Eigen::Matrix<double, 1, 1>;
  rtoc::QuadraticTrackingCost<double, 4, 1> cp_cost(Eigen::Matrix4d::Zero(), U1::Constant(0.01),
                                                    1e3 * Eigen::Matrix4d::Identity(),
                                                    Eigen::Vector4d(0, M_PI, 0, 0), U1::Zero());
  const auto cp = rtoc::make_ddp_problem(rtoc::Rk4<CartPole>(CartPole{}, 0.02), cp_cost, U1(-10), U1(10));
  rtoc::IlqrSolver<std::decay_t<decltype(cp)>, 200> cp_solver(cp);
  const auto& cpi = cp_solver.solve(Eigen::Vector4d::Zero(), std::vector<U1>(200, U1::Zero()));
  const Eigen::Vector4d xn = cp_solver.states().back();
  std::printf("cart-pole swing-up: %s, %d iterations, cost %.6f, theta_N - pi = %.2e, p_N = %.3f\n",
              rtoc::to_string(cpi.status), cpi.iterations, cpi.cost, xn(1) - M_PI, xn(0));

  // --- quadrotor: hover at (0,0,1) to hover at (2,1,1.5), N = 40, dt = 0.05
  using Quad = rtoc::models::Quadrotor<double>;
  const Quad quad;
  rtoc::Vec<double, 13> w;
  w << 100, 100, 100, 10, 10, 10, 10, 1, 1, 1, 0.1, 0.1, 0.1;
  const rtoc::SqMat<double, 13> wx = w.asDiagonal();
  rtoc::QuadraticTrackingCost<double, 13, 4> q_cost(wx, 0.01 * Eigen::Matrix4d::Identity(), 10 * wx,
                                                    quad.hover_state(Quad::V3(2, 1, 1.5)), quad.hover_input());
  const auto qp = rtoc::make_ddp_problem(rtoc::Rk4<Quad>(quad, 0.05), q_cost, Eigen::Vector4d::Zero(),
                                         Eigen::Vector4d::Constant(10));
  rtoc::IlqrSolver<std::decay_t<decltype(qp)>, 40> q_solver(qp);
  q_solver.set_callback(&decltype(q_solver)::print_iteration);
  const auto& qi = q_solver.solve(quad.hover_state(Quad::V3(0, 0, 1)), std::vector<Eigen::Vector4d>(40, quad.hover_input()));
  const Eigen::Vector3d pn = q_solver.states().back().head<3>();
  std::printf("quadrotor point-to-point: %s, %d iterations, cost %.4f, p_N = (%.4f, %.4f, %.4f)\n",
              rtoc::to_string(qi.status), qi.iterations, qi.cost, pn(0), pn(1), pn(2));
  return (cpi.status == rtoc::Status::Success && qi.status == rtoc::Status::Success &&
          std::abs(xn(1) - M_PI) < 1e-2)
             ? 0
             : 1;
}
