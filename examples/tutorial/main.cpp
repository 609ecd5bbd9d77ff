// The code of docs/tutorial.md, "from a model of your own to a running NMPC": a
// torque-limited pendulum written as an rtoc model, its Jacobians checked by finite
// differences, an LQR about the upright as the fallback, an RTI-NMPC that swings it up
// behind the fallback chain, and a CBF filter that caps the angular rate.
// Each numbered block matches a step of the tutorial; keep them in sync.
//
// Exit code 0 when the Jacobian check passes, the pendulum ends upright (|theta - pi| <
// 0.01) and the rate never exceeds the CBF's cap.
#include <cmath>
#include <cstdio>

#include <rtoc/rtoc.hpp>

// ---- 1. The model: xdot = f(x, u) with analytic Jacobians.
// State x = [theta, omega] (theta = 0 hanging down), input u = torque [N m]:
//   theta_dot = omega,   omega_dot = -(g / l) sin(theta) - b omega + u / (m l^2)
template <typename S = double>
struct Pendulum {
  using Scalar = S;
  static constexpr int nx = 2;
  static constexpr int nu = 1;
  using State = rtoc::Vec<S, 2>;
  using Input = rtoc::Vec<S, 1>;
  using StateJacobian = rtoc::Mat<S, 2, 2>;
  using InputJacobian = rtoc::Mat<S, 2, 1>;

  S mass = S(1), length = S(1), damping = S(0.1), gravity = S(9.81);

  rtoc::Index state_dim() const noexcept { return nx; }
  rtoc::Index input_dim() const noexcept { return nu; }
  void f(const State& x, const Input& u, State& xdot) const noexcept {
    xdot(0) = x(1);
    xdot(1) = -gravity / length * std::sin(x(0)) - damping * x(1) + u(0) / (mass * length * length);
  }
  void jacobians(const State& x, const Input&, StateJacobian& fx, InputJacobian& fu) const noexcept {
    fx << S(0), S(1), -gravity / length * std::cos(x(0)), -damping;
    fu << S(0), S(1) / (mass * length * length);
  }
};
static_assert(rtoc::is_model_v<Pendulum<double>>, "Pendulum satisfies the model concept");
// ---- end 1

namespace {

constexpr double kPi = 3.14159265358979323846;
using Model = Pendulum<double>;
using State = Model::State;
using Input = Model::Input;

// ---- 2. Check the Jacobians against central differences (do this once, in a test).
bool check_jacobians(const Model& model) {
  Model::StateJacobian fx;
  Model::InputJacobian fu;
  double worst = 0;
  for (double th : {-2.0, 0.3, 1.7}) {
    const State x(th, 0.5);
    const Input u(0.7);
    model.jacobians(x, u, fx, fu);
    const double h = 1e-6;  // central differences: error ~ h^2 |f'''| ~ 1e-12, rounding ~ eps/h ~ 1e-10
    for (int j = 0; j < 3; ++j) {
      State xp = x, xm = x, fp, fm;
      Input up = u, um = u;
      if (j < 2) xp(j) += h, xm(j) -= h;
      else up(0) += h, um(0) -= h;
      model.f(xp, up, fp);
      model.f(xm, um, fm);
      const State fd = (fp - fm) / (2 * h);
      const State an = j < 2 ? State(fx.col(j)) : State(fu.col(0));
      worst = std::max(worst, (fd - an).cwiseAbs().maxCoeff());
    }
  }
  std::printf("tutorial: largest Jacobian error vs central differences %.1e\n", worst);
  return worst < 1e-8;
}
// ---- end 2

}  // namespace

int main() {
  const Model model;
  bool ok = check_jacobians(model);

  // ---- 3. Discretise with RK4 (exact sensitivities of the RK4 map) and design the LQR.
  const double dt = 0.05;
  rtoc::Rk4<Model> rk4(model, dt);
  const State up(kPi, 0);
  State xn = State::Zero();
  Eigen::Matrix2d a;
  Eigen::Vector2d b;
  rk4.step(up, Input::Zero(), xn, a, b);
  const auto lqr = rtoc::solve_dare<double, 2, 1>(a, b, Eigen::Vector2d(10, 1).asDiagonal(),
                                                  Eigen::Matrix<double, 1, 1>(0.1));
  if (lqr.status != rtoc::Status::Success) return 1;
  // ---- end 3

  // ---- 4. The NMPC problem: least-squares tracking of the upright, |u| <= 3 N m (the
  // torque cannot lift the pendulum directly: m g l = 9.81 N m, so it must pump energy).
  using Cost = rtoc::LinearLeastSquaresCost<double, 2, 1, 3, 2>;  // y = [x; u], y_N = x_N
  using Ocp = rtoc::NmpcOcp<rtoc::Rk4<Model>, Cost>;
  Eigen::Matrix<double, 3, 2> vx = Eigen::Matrix<double, 3, 2>::Zero();
  vx.topRows<2>().setIdentity();
  Eigen::Matrix<double, 3, 1> vu(0, 0, 1), w(10, 0.1, 0.01), y_ref(kPi, 0, 0);
  Cost cost(vx, vu, w.asDiagonal(), Eigen::Matrix2d::Identity(), Eigen::Vector2d(100, 10).asDiagonal());
  cost.set_reference(0, y_ref);
  cost.set_terminal_reference(y_ref.head<2>());
  Ocp ocp{rk4, cost};
  ocp.lbu(0) = -3;
  ocp.ubu(0) = 3;
  ocp.lbx(1) = -6;  // the rate limit that the CBF of step 6 enforces: plan within it, so that
  ocp.ubx(1) = 6;   // the filter is a safety net and does not fight the plan
  rtoc::RtiNmpc<Ocp, 60> mpc(ocp);  // 3 s horizon; every buffer is allocated here
  mpc.initialize(State::Zero(), Input::Zero());
  // A swing-up is far from the linearisation of a constant guess: solve the first problem
  // to convergence by SQP (line search on the l1 merit) before the loop starts; the real-time
  // iterations then track that solution, one QP per tick.
  const auto& first = mpc.solve(State::Zero());
  std::printf("tutorial: first SQP solve: %s, %d SQP iterations\n", rtoc::to_string(first.status),
              first.sqp_iterations);
  // ---- end 4

  // ---- 5. The fallback chain: MPC -> LQR about the upright -> safe stop (brake).
  using Chain = rtoc::FallbackChain<double, rtoc::EuclideanManifold<double, 2>, 1>;
  Chain::Settings cs;
  cs.u_min = Input(-3);
  cs.u_max = Input(3);
  cs.u_last_resort = Input(0);
  cs.time_budget_ns = 0;  // 0: no wall-clock budget here; set it to your control period
  Chain chain(cs, lqr.K, up, Input::Zero());
  auto primary = [&](const State& x, Input& u) {
    const rtoc::Status s = mpc.prepare();
    if (s != rtoc::Status::Success) return s;
    const auto& info = mpc.feedback(x);
    u = mpc.u(0);
    return info.status;
  };
  auto valid = [](const State& x) { return x.allFinite() && std::abs(x(1)) < 50; };
  auto brake = [](const State& x, Input& u) { u(0) = -2 * x(1); };
  // ---- end 5

  // ---- 6. A CBF filter between the chain and the actuator: |omega| <= 6 rad/s
  // (relative degree 1 in omega: h = 6 - omega, alpha(h) = 5 h, and the mirror image).
  using B = rtoc::Barrier<double, 2>;
  rtoc::CbfQpFilter<rtoc::ControlAffine<Model>, 2> filter{rtoc::ControlAffine<Model>(model)};
  filter.add_cbf({B::upper_limit(1, 6.0), 1, rtoc::ClassK<double>::linear(5)});
  filter.add_cbf({B::lower_limit(1, -6.0), 1, rtoc::ClassK<double>::linear(5)});
  filter.set_input_bounds(Input(-3), Input(3));
  // ---- end 6

  // ---- 7. The loop (on a real system: a PeriodicLoop, docs/rt.md).
  State x = State::Zero();  // hanging, at rest
  double max_rate = 0;
  int filtered = 0;
  Input u = Input::Zero();
  for (int t = 0; t < 200; ++t) {  // 10 s
    chain.step(x, primary, valid, brake, u);
    const auto& fi = filter.filter(x, u);  // u_safe = filter.input(), never NaN (docs/safety.md)
    filtered += fi.intervention > 1e-9;
    rk4.step(x, filter.input(), xn);
    x = xn;
    mpc.shift();
    max_rate = std::max(max_rate, std::abs(x(1)));
  }
  // ---- end 7

  const double err = std::abs(std::remainder(x(0) - kPi, 2 * kPi));
  const auto& fi = chain.info();
  std::printf("tutorial: after 10 s |theta - pi| = %.1e, max |omega| = %.2f rad/s (cap 6, filter acted on %d "
              "ticks), MPC ticks %llu of %llu\n",
              err, max_rate, filtered, (unsigned long long)fi.level_count[0], (unsigned long long)fi.ticks);
  ok = ok && err < 0.01 && max_rate <= 6.0 + 1e-6;
  std::printf("tutorial example: %s\n", ok ? "OK" : "FAILED");
  return ok ? 0 : 1;
}
