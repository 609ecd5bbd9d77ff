// CBF-QP safety filter examples: cart-pole track limits, a 2-D double integrator
// passing three circular obstacles with HOCBFs, and the adaptive cruise control
// benchmark of Ames et al. Each runs N random initial states inside the safe set
// with an aggressive nominal policy and an RK4 plant and reports min h(x(t)).
//
//   example_safety [--states N] [--svg obstacles.svg]     (default N = 10000)
// Exit code 1 if any scenario's min h < -1e-9.
// GCC 12 with -march=native (AVX-512) reports false -Warray-bounds / -Wuninitialized
// on run-time-sized blocks of fixed 4-vectors (GCC bug 105593 and relatives).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>

#include <rtoc/core/integrator.hpp>
#include <rtoc/models/cartpole.hpp>
#include <rtoc/models/double_integrator.hpp>
#include <rtoc/safety/adaptive_cruise.hpp>
#include <rtoc/safety/cbf_qp_filter.hpp>
#include <rtoc/safety/control_affine.hpp>

namespace {

struct Result {
  double min_h = 1e300;
  long ticks = 0, not_success = 0;
};

template <class Model, class Filter, class Nominal, class H, class Log>
void simulate(const Model& m, Filter& f, typename Model::State x, double dt, int sub, int steps, Nominal&& nominal,
              H&& h, Result& r, Log&& log) {
  rtoc::Rk4<Model> plant(m, dt / sub);
  typename Model::State xn = x;
  for (int k = 0; k < steps; ++k) {
    const auto& info = f.filter(x, nominal(x, k * dt));
    ++r.ticks;
    r.not_success += info.status != rtoc::Status::Success;
    for (int s = 0; s < sub; ++s) {
      plant.step(x, f.input(), xn);
      x = xn;
      r.min_h = std::min(r.min_h, h(x));
    }
    log(x);
  }
}

Result cartpole(int n) {
  using CP = rtoc::models::CartPole<double>;
  using B = rtoc::Barrier<double, 4>;
  const CP cp;
  const double xmax = 1.0, a1 = 2.0, a2 = 4.0;
  rtoc::CbfQpFilter<rtoc::ControlAffine<CP>, 2> f{rtoc::ControlAffine<CP>(cp)};
  f.add_cbf({B::upper_limit(0, xmax), 2, rtoc::ClassK<double>::linear(a1), rtoc::ClassK<double>::linear(a2)});
  f.add_cbf({B::lower_limit(0, -xmax), 2, rtoc::ClassK<double>::linear(a1), rtoc::ClassK<double>::linear(a2)});
  f.set_input_bounds(CP::Input(-20), CP::Input(20));
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(-1, 1);
  Result r;
  for (int i = 0; i < n; ++i) {
    CP::State x0;
    do {
      x0 << 0.95 * xmax * U(rng), M_PI * U(rng), 1.5 * U(rng), 2 * U(rng);
    } while (-x0(2) + a1 * (xmax - x0(0)) < 0 || x0(2) + a1 * (x0(0) + xmax) < 0);
    const double target = (U(rng) > 0 ? 3 : -3) * xmax, ph = M_PI * U(rng);
    simulate(
        cp, f, x0, 2e-3, 2, 1500,
        [&](const CP::State& x, double t) { return CP::Input(25 * (target - x(0)) - 2 * x(2) + 10 * std::sin(6 * t + ph)); },
        [&](const CP::State& x) { return std::min(xmax - x(0), x(0) + xmax); }, r, [](const CP::State&) {});
  }
  return r;
}

Result obstacles(int n, const char* svg) {
  using DI = rtoc::models::DoubleIntegrator<double, 2>;
  using B = rtoc::Barrier<double, 4>;
  const DI di;
  rtoc::CbfQpFilter<rtoc::ControlAffine<DI>, 3> f{rtoc::ControlAffine<DI>(di)};
  const Eigen::Vector4d w(1, 1, 0, 0);
  const Eigen::Vector4d c[3] = {{2.0, 0.0, 0, 0}, {3.5, 1.0, 0, 0}, {3.5, -1.1, 0, 0}};
  const double rad[3] = {0.6, 0.5, 0.5};
  for (int i = 0; i < 3; ++i)
    f.add_cbf({B::ball_obstacle(c[i], w, rad[i]), 2, rtoc::ClassK<double>::linear(3), rtoc::ClassK<double>::linear(3)});
  f.set_input_bounds(DI::Input(-30, -30), DI::Input(30, 30));
  auto h = [&](const DI::State& x) {
    double m = 1e300;
    for (int i = 0; i < 3; ++i) m = std::min(m, (x.head<2>() - c[i].head<2>()).squaredNorm() - rad[i] * rad[i]);
    return m;
  };
  auto inside = [&](const DI::State& x) {
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector2d d = x.head<2>() - c[i].head<2>();
      if (2 * d.dot(x.tail<2>()) + 3 * (d.squaredNorm() - rad[i] * rad[i]) < 0) return false;
    }
    return h(x) > 0;
  };
  std::FILE* out = svg ? std::fopen(svg, "w") : nullptr;
  const double s = 80, ox = 120, oy = 200;  // world -> pixels
  if (out) {
    std::fprintf(out, "<svg xmlns='http://www.w3.org/2000/svg' width='720' height='400' style='background:white'>\n");
    for (int i = 0; i < 3; ++i)
      std::fprintf(out, "<circle cx='%.1f' cy='%.1f' r='%.1f' fill='#d33' fill-opacity='0.5'/>\n", ox + s * c[i](0),
                   oy - s * c[i](1), s * rad[i]);
    std::fprintf(out, "<circle cx='%.1f' cy='%.1f' r='5' fill='green'/>\n", ox + s * 6.0, oy);
  }
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> U(-1, 1);
  const Eigen::Vector2d goal(6, 0);
  Result r;
  for (int i = 0; i < n; ++i) {
    DI::State x0;
    do {
      x0 << -1.0 + 1.5 * U(rng), 1.5 * U(rng), 1.0 + U(rng), 0.5 * U(rng);
    } while (!inside(x0));
    const bool draw = out && i < 25;
    if (draw) std::fprintf(out, "<polyline fill='none' stroke='#236' stroke-width='1' points='");
    long k = 0;
    simulate(
        di, f, x0, 2e-3, 2, 2000, [&](const DI::State& x, double) { return DI::Input(6 * (goal - x.head<2>()) - 2 * x.tail<2>()); },
        h, r, [&](const DI::State& x) {
          if (draw && (k++ % 10) == 0) std::fprintf(out, "%.1f,%.1f ", ox + s * x(0), oy - s * x(1));
        });
    if (draw) std::fprintf(out, "'/>\n");
  }
  if (out) {
    std::fprintf(out, "</svg>\n");
    std::fclose(out);
  }
  return r;
}

Result cruise(int n) {
  using Acc = rtoc::safety_models::AdaptiveCruise<double>;
  const Acc acc;
  rtoc::CbfQpFilter<rtoc::ControlAffine<Acc>, 1> f{rtoc::ControlAffine<Acc>(acc)};
  const double dt = 1e-2;
  rtoc::Cbf<double, 2> cbf{acc.make_barrier(), 1, rtoc::ClassK<double>::linear(1.0)};
  cbf.margin = 0.5 * dt * 6.7;  // sampled-data margin, see docs/safety.md
  f.add_cbf(cbf);
  f.set_input_bounds(acc.u_min(), acc.u_max());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(0, 1);
  Acc::State g;
  Eigen::Matrix2d hs;
  Result r;
  for (int i = 0; i < n; ++i) {
    const double v = 10 + 20 * U(rng), h0 = 80 * U(rng) * U(rng);
    const double z = h0 + acc.headway * v + 0.5 * (acc.v_lead - v) * (acc.v_lead - v) / (acc.c_d * acc.gravity);
    simulate(
        acc, f, Acc::State(v, z), dt, 2, 2000,
        [&](const Acc::State& x, double) { return Acc::Input(acc.resistance(x(0)) - acc.mass * 2.0 * (x(0) - acc.v_desired)); },
        [&](const Acc::State& x) { return acc.barrier(x, g, hs); }, r, [](const Acc::State&) {});
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  int n = 10000;
  const char* svg = nullptr;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--states") && i + 1 < argc) n = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--svg") && i + 1 < argc) svg = argv[++i];
  }
  const Result r[3] = {cartpole(n), obstacles(n, svg), cruise(n)};
  const char* names[3] = {"cart-pole track limits", "double integrator, 3 obstacles", "adaptive cruise control"};
  bool ok = true;
  for (int i = 0; i < 3; ++i) {
    std::printf("%-32s states %6d  ticks %9ld  non-success %ld  min h %.3e\n", names[i], n, r[i].ticks,
                r[i].not_success, r[i].min_h);
    ok = ok && r[i].min_h >= -1e-9;
  }
  return ok ? 0 : 1;
}
