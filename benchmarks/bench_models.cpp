// Model evaluation and RK4 step (+ sensitivities, + the exact second-order pass) for the
// cart-pole and quadrotor, and fixed vs Dynamic sizes on the double integrator.
#include <benchmark/benchmark.h>

#include <rtoc/rtoc.hpp>

namespace {

using CartPole = rtoc::models::CartPole<double>;
using Quad = rtoc::models::Quadrotor<double>;

CartPole::State cartpole_state() { return CartPole::State(0.1, 2.0, -0.3, 0.7); }
Quad::State quad_state() {
  Quad q;
  Quad::State x = q.hover_state(Quad::V3(0.1, -0.2, 1.0));
  x.segment<4>(3) = Eigen::Vector4d(0.9, 0.1, -0.2, 0.3).normalized();
  x.segment<3>(7) << 0.2, -0.1, 0.3;
  x.tail<3>() << 0.4, -0.3, 0.2;
  return x;
}

template <class Model>
void run_f(benchmark::State& st, const Model& m, typename Model::State x, typename Model::Input u) {
  typename Model::State xdot(x.size());
  for (auto _ : st) {
    benchmark::DoNotOptimize(x.data());  // the input is opaque: f is recomputed every time
    benchmark::ClobberMemory();
    m.f(x, u, xdot);
    benchmark::DoNotOptimize(xdot.data());
    benchmark::ClobberMemory();
  }
}

template <class Model>
void run_jac(benchmark::State& st, const Model& m, typename Model::State x, typename Model::Input u) {
  typename Model::StateJacobian fx(x.size(), x.size());
  typename Model::InputJacobian fu(x.size(), u.size());
  for (auto _ : st) {
    benchmark::DoNotOptimize(x.data());
    benchmark::ClobberMemory();
    m.jacobians(x, u, fx, fu);
    benchmark::DoNotOptimize(fx.data());
    benchmark::DoNotOptimize(fu.data());
    benchmark::ClobberMemory();
  }
}

template <class Model>
void run_step(benchmark::State& st, const Model& m, typename Model::State x, typename Model::Input u) {
  rtoc::Rk4<Model> rk4(m, 0.02);
  typename Model::State xn(x.size());
  for (auto _ : st) {
    benchmark::DoNotOptimize(rk4.step(x, u, xn));
    benchmark::ClobberMemory();
  }
}

template <class Model>
void run_step_ambient(benchmark::State& st, const Model& m, typename Model::State x,
                      typename Model::Input u) {
  rtoc::Rk4<Model> rk4(m, 0.02);
  typename Model::State xn(x.size());
  typename Model::StateJacobian fx(x.size(), x.size());
  typename Model::InputJacobian fu(x.size(), u.size());
  for (auto _ : st) {
    benchmark::DoNotOptimize(rk4.step(x, u, xn, fx, fu));
    benchmark::ClobberMemory();
  }
}

template <class Model>
void run_step_tangent(benchmark::State& st, const Model& m, typename Model::State x,
                      typename Model::Input u) {
  using I = rtoc::Rk4<Model>;
  I rk4(m, 0.02);
  typename Model::State xn(x.size());
  typename I::TangentJacobian a(rk4.tangent_dim(), rk4.tangent_dim());
  typename I::TangentInputJacobian b(rk4.tangent_dim(), u.size());
  for (auto _ : st) {
    benchmark::DoNotOptimize(rk4.step_tangent(x, u, xn, a, b));
    benchmark::ClobberMemory();
  }
}

// The exact second-order pass: the step recording its tape, and hessian(tape, v, H).
template <class Model>
void run_step_taped(benchmark::State& st, const Model& m, typename Model::State x, typename Model::Input u,
                    bool hessian) {
  using I = rtoc::Rk4<Model>;
  I rk4(m, 0.02);
  typename I::Tape tape = rk4.make_tape();
  typename Model::State xn(x.size());
  typename I::TangentJacobian a(rk4.tangent_dim(), rk4.tangent_dim());
  typename I::TangentInputJacobian b(rk4.tangent_dim(), u.size());
  typename I::Hessian h(x.size() + u.size(), x.size() + u.size());
  if (rk4.step_tangent(x, u, xn, a, b, tape) != rtoc::Status::Success) st.SkipWithError("step failed");
  const typename Model::State v = xn;  // an arbitrary weight
  for (auto _ : st) {
    if (hessian) {
      rk4.hessian(tape, v, h);
      benchmark::DoNotOptimize(h.data());
    } else {
      benchmark::DoNotOptimize(rk4.step_tangent(x, u, xn, a, b, tape));
    }
    benchmark::ClobberMemory();
  }
}

void BM_CartPole_f(benchmark::State& st) { run_f(st, CartPole{}, cartpole_state(), CartPole::Input(1.0)); }
void BM_CartPole_jacobians(benchmark::State& st) {
  run_jac(st, CartPole{}, cartpole_state(), CartPole::Input(1.0));
}
void BM_CartPole_rk4_step(benchmark::State& st) {
  run_step(st, CartPole{}, cartpole_state(), CartPole::Input(1.0));
}
void BM_CartPole_rk4_step_jacobians(benchmark::State& st) {
  run_step_tangent(st, CartPole{}, cartpole_state(), CartPole::Input(1.0));
}
void BM_CartPole_rk4_step_jacobians_taped(benchmark::State& st) {
  run_step_taped(st, CartPole{}, cartpole_state(), CartPole::Input(1.0), false);
}
void BM_CartPole_rk4_hessian(benchmark::State& st) {
  run_step_taped(st, CartPole{}, cartpole_state(), CartPole::Input(1.0), true);
}
void BM_Quadrotor_f(benchmark::State& st) {
  Quad q;
  run_f(st, q, quad_state(), q.hover_input());
}
void BM_Quadrotor_jacobians(benchmark::State& st) {
  Quad q;
  run_jac(st, q, quad_state(), q.hover_input());
}
void BM_Quadrotor_rk4_step(benchmark::State& st) {
  Quad q;
  run_step(st, q, quad_state(), q.hover_input());
}
void BM_Quadrotor_rk4_step_ambient_jacobians(benchmark::State& st) {
  Quad q;
  run_step_ambient(st, q, quad_state(), q.hover_input());
}
void BM_Quadrotor_rk4_step_tangent_jacobians(benchmark::State& st) {
  Quad q;
  run_step_tangent(st, q, quad_state(), q.hover_input());
}

template <int D>
void BM_DoubleIntegrator_rk4_step_jacobians(benchmark::State& st) {
  using M = rtoc::models::DoubleIntegrator<double, D>;
  const rtoc::Index d = st.range(0);
  M m(d);
  typename M::State x = M::State::LinSpaced(2 * d, -1.0, 1.0);
  typename M::Input u = M::Input::Constant(d, 0.5);
  run_step_tangent(st, m, x, u);
}

}  // namespace

BENCHMARK(BM_CartPole_f);
BENCHMARK(BM_CartPole_jacobians);
BENCHMARK(BM_CartPole_rk4_step);
BENCHMARK(BM_CartPole_rk4_step_jacobians);
BENCHMARK(BM_CartPole_rk4_step_jacobians_taped);
BENCHMARK(BM_CartPole_rk4_hessian);
BENCHMARK(BM_Quadrotor_f);
BENCHMARK(BM_Quadrotor_jacobians);
BENCHMARK(BM_Quadrotor_rk4_step);
BENCHMARK(BM_Quadrotor_rk4_step_ambient_jacobians);
BENCHMARK(BM_Quadrotor_rk4_step_tangent_jacobians);
BENCHMARK_TEMPLATE(BM_DoubleIntegrator_rk4_step_jacobians, 3)->Arg(3);
BENCHMARK_TEMPLATE(BM_DoubleIntegrator_rk4_step_jacobians, rtoc::Dynamic)->Arg(3);
BENCHMARK_TEMPLATE(BM_DoubleIntegrator_rk4_step_jacobians, 6)->Arg(6);
BENCHMARK_TEMPLATE(BM_DoubleIntegrator_rk4_step_jacobians, rtoc::Dynamic)->Arg(6);

BENCHMARK_MAIN();
