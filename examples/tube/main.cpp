// Tube MPC on the double integrator of Mayne, Seron & Raković (2005):
//   x+ = [1 1; 0 1] x + [0.5; 1] u + w,  |w|_inf <= 0.1,  |u| <= 1,  x2 <= 2,  Q = I, R = 0.01, N = 9.
// Offline: K from the DARE, the epsilon-outer mRPI approximation Z (Raković et al. 2005),
// the tightened sets X (-) Z and U (-) K Z, and the terminal set (maximal invariant set of
// the nominal closed loop). Online: TubeMpc::step in closed loop from x0 = (-5, -2), then a
// soak of restarts under three disturbance policies, counting constraint violations.
//
//   example_tube [--steps N] [--svg tube.svg]     (default N = 10000 soak steps)
//
// The SVG (docs/tube.svg) shows Z, X (-) Z, the terminal set, the tube x_b + Z around the
// nominal trajectory and the real trajectory inside it.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include <rtoc/rt/latency_histogram.hpp>
#include <rtoc/tube/mrpi.hpp>
#include <rtoc/tube/reference_problems.hpp>
#include <rtoc/tube/sets.hpp>
#include <rtoc/tube/tube_mpc.hpp>

namespace {

using V2 = Eigen::Vector2d;

struct Svg {
  std::FILE* f = nullptr;
  double x0 = -9.0, x1 = 4.0, y0 = -3.2, y1 = 2.6, w = 860, h = 500;
  double sx(double x) const { return (x - x0) / (x1 - x0) * w; }
  double sy(double y) const { return h - (y - y0) / (y1 - y0) * h; }
  void polygon(const std::vector<V2>& p, const V2& shift, const char* style) const {
    std::fprintf(f, "<polygon points='");
    for (const V2& v : p) std::fprintf(f, "%.2f,%.2f ", sx(v(0) + shift(0)), sy(v(1) + shift(1)));
    std::fprintf(f, "' style='%s'/>\n", style);
  }
  void polyline(const std::vector<V2>& p, const char* style) const {
    std::fprintf(f, "<polyline points='");
    for (const V2& v : p) std::fprintf(f, "%.2f,%.2f ", sx(v(0)), sy(v(1)));
    std::fprintf(f, "' style='fill:none;%s'/>\n", style);
  }
  void text(double x, double y, const char* s, const char* color) const {
    std::fprintf(f, "<text x='%.1f' y='%.1f' font-family='sans-serif' font-size='14' fill='%s'>%s</text>\n", x, y,
                 color, s);
  }
};

}  // namespace

int main(int argc, char** argv) {
  int soak = 10000;
  const char* svg_path = nullptr;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--steps") && i + 1 < argc) soak = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--svg") && i + 1 < argc) svg_path = argv[++i];
  }

  const rtoc::reference::DoubleIntegratorTube<double> d;
  const Eigen::Matrix2d& a = d.A;
  const V2& b = d.B;
  const Eigen::RowVector2d& k = d.K;
  const Eigen::Matrix2d ak = d.closed_loop();
  const rtoc::Box<double, 2>& w = d.W;
  const auto t0 = std::chrono::steady_clock::now();
  const auto mrpi = rtoc::compute_mrpi<double, 2>(ak, w, 1e-3);
  const double mrpi_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  if (mrpi.status != rtoc::Status::Success) return 1;
  const auto z = mrpi.set.to_zonotope();
  std::printf("K = [%.4f %.4f], rho(A+BK) = %.4f\n", k(0), k(1), rtoc::spectral_radius(ak));
  std::printf("mRPI (eps = 1e-3): s = %d, alpha = %.3e, M(s) = %.4f, %.0f us; Z within |x1| <= %.4f, |x2| <= %.4f\n",
              mrpi.s, mrpi.alpha, mrpi.M, mrpi_us, mrpi.set.support(V2(1, 0)), mrpi.set.support(V2(0, 1)));

  rtoc::TubeMpcSettings<double> fs;
  fs.initial_state = rtoc::TubeInitialState::Free;
  rtoc::TubeMpc<double, 2, 1, 9> fixed, freex(fs);
  if (fixed.setup(d.A, d.B, d.Q, d.R, d.X, d.U, z, d.K, d.P) != rtoc::Status::Success ||
      freex.setup(d.A, d.B, d.Q, d.R, d.X, d.U, z, d.K, d.P) != rtoc::Status::Success) {
    std::printf("setup failed\n");
    return 1;
  }
  std::printf("tightened: x2 <= %.4f, |u| <= %.4f; terminal set: %ld rows\n", fixed.tightened_state_set().g(0),
              fixed.tightened_input_set().g(0), long(fixed.terminal_set().rows()));

  // One transient, recorded for the picture.
  std::mt19937 rng(3);
  std::bernoulli_distribution coin(0.5);
  std::vector<V2> real, nominal;
  V2 x = d.x0;
  for (int t = 0; t < 20; ++t) {
    freex.step(x);
    real.push_back(x);
    nominal.push_back(freex.nominal_state());
    x = a * x + b * freex.u() + V2(coin(rng) ? 0.1 : -0.1, coin(rng) ? 0.1 : -0.1);
  }

  // Soak: restarts every 250 steps, random-vertex / uniform / switching adversary.
  for (auto* mpc : {&fixed, &freex}) {
    rtoc::LatencyHistogram hist;
    std::uniform_real_distribution<double> ud(-0.1, 0.1);
    int fails = 0, violations = 0, retries = 0;
    double max_x2 = -1e300, max_u = 0;
    long iters = 0;
    for (int t = 0; t < soak; ++t) {
      if (t % 250 == 0) {
        x = V2(-5, -2);
        mpc->reset();
      }
      const auto s0 = std::chrono::steady_clock::now();
      const rtoc::Status s = mpc->step(x);
      hist.record(std::chrono::steady_clock::now() - s0);
      fails += s != rtoc::Status::Success;
      retries += mpc->info().retried;
      iters += mpc->info().qp_iterations;
      const double u = mpc->u()(0);
      max_u = std::max(max_u, std::abs(u));
      V2 wk;
      switch ((t / 250) % 3) {
        case 0: wk = V2(coin(rng) ? 0.1 : -0.1, coin(rng) ? 0.1 : -0.1); break;
        case 1: wk = V2(ud(rng), ud(rng)); break;
        default: wk = V2::Constant(((t / 7) % 2 == 0 || x(1) > 1.5) ? 0.1 : -0.1); break;
      }
      x = a * x + b * u + wk;
      max_x2 = std::max(max_x2, x(1));
      violations += (x(1) > 2.0 + 1e-9) || (std::abs(u) > 1.0 + 1e-9);
    }
    std::printf("%-5s soak %d steps: QP failures %d, retries %d, violations %d, max x2 = %.6f, max |u| = %.6f, "
                "%.1f QP iterations/step, step p50 %.1f us, p99 %.1f us, max %.1f us\n",
                mpc == &fixed ? "Fixed" : "Free", soak, fails, retries, violations, max_x2, max_u,
                double(iters) / soak, hist.percentile(50) * 1e-3, hist.percentile(99) * 1e-3, hist.max() * 1e-3);
    if (fails || violations) return 2;
  }

  if (svg_path) {
    Svg s;
    s.f = std::fopen(svg_path, "w");
    if (!s.f) return 1;
    std::fprintf(s.f, "<svg xmlns='http://www.w3.org/2000/svg' width='%.0f' height='%.0f' style='background:white'>\n",
                 s.w, s.h);
    // X: x2 <= 2 (shade the forbidden region), X (-) Z: x2 <= 2 - h_Z(e2).
    const double xt = fixed.tightened_state_set().g(0);
    s.polygon({V2(s.x0, 2), V2(s.x1, 2), V2(s.x1, s.y1), V2(s.x0, s.y1)}, V2::Zero(), "fill:#f4cccc;stroke:none");
    s.polyline({V2(s.x0, xt), V2(s.x1, xt)}, "stroke:#c00;stroke-dasharray:6,4;stroke-width:1.5");
    s.polygon(rtoc::polygon_vertices(fixed.terminal_set()), V2::Zero(), "fill:#d9ead3;stroke:#38761d;stroke-width:1.5");
    const auto zv = rtoc::polygon_vertices(mrpi.set);
    for (const V2& xb : nominal) s.polygon(zv, xb, "fill:#cfe2f3;fill-opacity:0.6;stroke:#3d85c6;stroke-width:1");
    s.polyline(nominal, "stroke:#0b5394;stroke-width:2");
    s.polyline(real, "stroke:#000;stroke-width:1.5;stroke-dasharray:3,2");
    for (const V2& p : real)
      std::fprintf(s.f, "<circle cx='%.2f' cy='%.2f' r='2.5' fill='#000'/>\n", s.sx(p(0)), s.sy(p(1)));
    const double ly = s.h - 100;
    s.text(10, ly, "shaded: x2 > 2, outside X", "#c00");
    s.text(10, ly + 20, "dashed red: x2 = 2 - h_Z(e2), the bound of X (-) Z for the nominal state", "#c00");
    s.text(10, ly + 40, "green: terminal set (maximal invariant set of the nominal loop)", "#38761d");
    s.text(10, ly + 60, "blue: nominal trajectory and the tube x_b + Z around it (Free initial state)", "#0b5394");
    s.text(10, ly + 80, "black: real trajectory from (-5, -2) under random-vertex disturbances", "#000");
    s.text(s.w - 60, s.sy(0) - 6, "x1", "#666");
    s.text(s.sx(0) + 6, s.sy(s.y1) + 16, "x2", "#666");
    s.polyline({V2(s.x0, 0), V2(s.x1, 0)}, "stroke:#999;stroke-width:0.5");
    s.polyline({V2(0, s.y0), V2(0, s.y1)}, "stroke:#999;stroke-width:0.5");
    std::fprintf(s.f, "</svg>\n");
    std::fclose(s.f);
    std::printf("wrote %s\n", svg_path);
  }
  return 0;
}
