// The cart-pole full stack: every rtoc layer on one model, in one closed-loop program.
//
//   1. LQR balance      DARE gain at 100 Hz from theta0 = pi + 0.3, |u| <= 10 N;
//                       passes when |theta - pi| <= 0.01 from some t <= 2 s on.
//   2. box-DDP plan     swing-up from hanging to upright, N = 80, dt = 0.05, |u| <= 10 N,
//                       terminal weight 1e3; passes on Success with |theta_N - pi| < 1e-2.
//   3. RTI-NMPC + LQR   the NMPC (N = 20, dt = 0.05, behind the fallback chain) tracks the
//                       plan on an RK4 plant with 1 ms sub-steps, hands over to the LQR
//                       near the top; passes when upright (|theta - pi| < 0.01, |p| < 0.05)
//                       after 3 s of LQR and the fallback chain was never needed.
//   4. CBF-QP filter    an aggressive nominal policy drives the cart at 3 m against a track
//                       |p| <= 1 m; the HOCBF filter keeps min h >= -1e-9 over many runs
//                       (the same policy unfiltered leaves the track: shown for contrast).
//   5. MuJoCo plant     stages 1 and 3 against MuJoCo's own integrator with a 10 % heavier
//                       pole and two pushes of 0.5 N x 0.1 s on the pole after the handover,
//                       5 s of LQR (only when built with MuJoCo); same pass criteria.
//
// Output: a progress line per stage, one summary table (result, iterations, solve-time
// p50/p99/max from the latency histograms) and CSV files of every trajectory in --out
// (scripts/plot_cartpole.py turns them into plots). Exit code 0 only when every stage
// that ran passed.
//
//   example_cartpole [--out DIR] [--short] [--mjcf FILE] [--budget-ms MS]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <rtoc/core/integrator.hpp>
#include <rtoc/ddp/ilqr.hpp>
#include <rtoc/ddp/quadratic_cost.hpp>
#include <rtoc/lqr/dare.hpp>
#include <rtoc/models/cartpole.hpp>
#include <rtoc/nmpc/reference_problems.hpp>
#include <rtoc/nmpc/rti_nmpc.hpp>
#include <rtoc/rt/fallback.hpp>
#include <rtoc/rt/latency_histogram.hpp>
#include <rtoc/safety/barrier.hpp>
#include <rtoc/safety/cbf_qp_filter.hpp>
#include <rtoc/safety/control_affine.hpp>

#include "../common/demo_report.hpp"
#if RTOC_HAVE_MUJOCO
#include <rtoc/ext/mujoco.hpp>
#endif

namespace {

using CartPole = rtoc::models::CartPole<double>;
using State = CartPole::State;
using U1 = CartPole::Input;
using rtoc_examples::Clock;
using rtoc_examples::Csv;
using rtoc_examples::progress;
using rtoc_examples::Row;
using rtoc_examples::strf;
constexpr double kPi = 3.14159265358979323846;
constexpr double kUMax = 10.0;       // actuator limit [N], every stage
constexpr double kLqrPeriod = 0.01;  // LQR loop period [s]
constexpr double kMpcPeriod = 0.05;  // NMPC / plan interval [s]
constexpr int kPlan = 80;            // plan length (4 s)
constexpr int kHorizon = 20;         // NMPC horizon (1 s)

// ------------------------------------------------------------------ small utilities
double wrap_to_pi(double a) { return std::remainder(a, 2 * kPi); }
double upright_error(const State& x) { return std::abs(wrap_to_pi(x(1) - kPi)); }

// ------------------------------------------------------------------ plants
// rtoc's own model integrated by RK4 with 1 ms sub-steps, zero-order hold over a period.
struct RtocPlant {
  rtoc::Rk4<CartPole> rk4{CartPole{}, 1e-3};
  State x = State::Zero();
  void reset(const State& x0) { x = x0; }
  State state() const { return x; }
  bool step(const U1& u, double period) {
    State xn = State::Zero();
    for (long i = 0, n = std::lround(period / 1e-3); i < n; ++i) {
      if (rk4.step(x, u, xn) != rtoc::Status::Success) return false;
      x = xn;
    }
    return true;
  }
  void push(double /*force*/) {}
};

#if RTOC_HAVE_MUJOCO
// MuJoCo as the plant: its own integrator and timestep, optional heavier pole and pushes.
struct MujocoPlant {
  rtoc::ext::MujocoSim sim;
  rtoc::ext::CartPoleMap<double> map;
  bool load(const std::string& file, double pole_mass_factor) {
    if (sim.load(file.c_str()) != rtoc::Status::Success || map.bind(sim) != rtoc::Status::Success) {
      std::printf("   MuJoCo model '%s' not usable: %s\n", file.c_str(), sim.error());
      return false;
    }
    const double m = sim.model()->body_mass[mj_name2id(sim.model(), mjOBJ_BODY, "pole")];
    return sim.set_body_mass("pole", pole_mass_factor * m) == rtoc::Status::Success;
  }
  void reset(const State& x0) {
    sim.reset();
    sim.clear_applied_forces();
    map.write(x0, sim);
  }
  State state() const { return map.read(sim); }
  bool step(const U1& u, double period) { return sim.step(u, period) == rtoc::Status::Success; }
  void push(double force) { sim.set_applied_force("pole", Eigen::Vector3d(force, 0, 0)); }
};
#endif

// ------------------------------------------------------------------ 1. LQR balance
struct Lqr {
  Eigen::Matrix<double, 1, 4> K = Eigen::Matrix<double, 1, 4>::Zero();
  rtoc::Status status = rtoc::Status::InvalidInput;
  int iterations = 0;
  U1 operator()(const State& x) const {
    State e = x - State(0, kPi, 0, 0);
    e(1) = wrap_to_pi(e(1));
    return U1(std::clamp(-(K * e)(0), -kUMax, kUMax));
  }
};

// Q = diag(1, 50, 1, 1), R = 0.01 on the RK4 discretisation at 100 Hz about the upright: the
// angle weighted well above the cart position, so that the cart's return to p = 0 does not
// need a large pole lean (with Q_p = Q_theta = 10 the 0.3 rad start settles only after 2.3 s).
Lqr design_lqr() {
  rtoc::Rk4<CartPole> rk4(CartPole{}, kLqrPeriod);
  Eigen::Matrix4d a;
  Eigen::Vector4d b;
  State xn = State::Zero();
  rk4.step(State(0, kPi, 0, 0), U1::Zero(), xn, a, b);
  const auto dare = rtoc::solve_dare<double, 4, 1>(a, b, Eigen::Vector4d(1, 50, 1, 1).asDiagonal(), U1(0.01));
  return Lqr{dare.K, dare.status, dare.iterations};
}

struct BalanceResult {
  double settle_time = 1e9, final_error = 0;
  bool ok = false;
};

template <class Plant>
BalanceResult balance(Plant& plant, const Lqr& lqr, double theta0, double seconds, Csv& csv,
                      rtoc::LatencyHistogram& lat) {
  plant.reset(State(0, theta0, 0, 0));
  BalanceResult r;
  double last_outside = 0;
  const int ticks = int(std::lround(seconds / kLqrPeriod));
  for (int t = 0; t < ticks; ++t) {
    const State x = plant.state();
    const auto t0 = Clock::now();
    const U1 u = lqr(x);
    lat.record(Clock::now() - t0);
    if (csv.f) std::fprintf(csv.f, "%.3f,%.6f,%.6f,%.6f,%.6f,%.6f\n", t * kLqrPeriod, x(0), x(1), x(2), x(3), u(0));
    if (upright_error(x) > 0.01) last_outside = (t + 1) * kLqrPeriod;
    if (!plant.step(u, kLqrPeriod)) return r;
  }
  r.settle_time = last_outside;
  r.final_error = upright_error(plant.state());
  r.ok = last_outside <= 2.0;
  return r;
}

// ------------------------------------------------------------------ 2. box-DDP plan
struct Plan {
  std::vector<State> xs;
  std::vector<U1> us;
  rtoc::IlqrInfo<double> info;
};

Plan plan_swingup(int repeats, Row& row, const std::string& out) {
  rtoc::QuadraticTrackingCost<double, 4, 1> cost(Eigen::Matrix4d::Zero(), U1::Constant(0.01),
                                                 1e3 * Eigen::Matrix4d::Identity(), State(0, kPi, 0, 0), U1::Zero());
  const auto problem =
      rtoc::make_ddp_problem(rtoc::Rk4<CartPole>(CartPole{}, kMpcPeriod), cost, U1(-kUMax), U1(kUMax));
  using Ddp = rtoc::IlqrSolver<std::decay_t<decltype(problem)>, kPlan>;
  // The exact second-order (DDP) backward pass: the curvature of the dynamics that
  // Gauss-Newton drops is large where the terminal residual is (docs/ddp.md).
  rtoc::IlqrSettings<double> settings;
  settings.dynamics_hessian = rtoc::DynamicsHessian::Exact;
  auto ddp = std::make_unique<Ddp>(problem, settings);
  const typename Ddp::InputTrajectory zero(kPlan, U1::Zero());
  Plan plan;
  for (int i = 0; i < repeats; ++i) {  // cold start every time: the latency of a fresh plan
    const auto t0 = Clock::now();
    plan.info = ddp->solve(State::Zero(), zero);
    row.latency.record(Clock::now() - t0);
  }
  plan.xs.assign(ddp->states().begin(), ddp->states().end());
  plan.us.assign(ddp->inputs().begin(), ddp->inputs().end());
  double umax = 0;
  for (const auto& u : plan.us) umax = std::max(umax, std::abs(u(0)));
  const double err = std::abs(plan.xs.back()(1) - kPi);
  row.pass = plan.info.status == rtoc::Status::Success && err < 1e-2 && umax <= kUMax;
  row.result = std::string(rtoc::to_string(plan.info.status)) +
               strf(", |theta_N - pi| = %.1e, max|u| = %.2f N, cost %.3f", err, umax, plan.info.cost);
  row.iterations = strf("%d DDP", plan.info.iterations);
  Csv csv(out, "ddp_plan.csv", "t,p,theta,pdot,thetadot,u");
  for (int k = 0; k <= kPlan && csv.f; ++k) {
    const State& x = plan.xs[size_t(k)];
    std::fprintf(csv.f, "%.3f,%.6f,%.6f,%.6f,%.6f,%.6f\n", k * kMpcPeriod, x(0), x(1), x(2), x(3),
                 k < kPlan ? plan.us[size_t(k)](0) : 0.0);
  }
  return plan;
}

// ------------------------------------------------------------------ 3. NMPC swing-up + LQR
struct SwingResult {
  bool handed_over = false, upright = false, plant_ok = true;
  double handover_time = 0, max_track_error = 0, final_error = 0, final_p = 0, hold = 0, max_lean = 0;
  long mpc_ticks = 0, fallback_ticks = 0, qp_iterations = 0;
  int qp_iterations_max = 0;
};

template <class Plant>
SwingResult swing_up(Plant& plant, const Plan& plan, const Lqr& lqr, std::int64_t budget_ns, bool pushes,
                     double hold_seconds, Csv& csv, rtoc::LatencyHistogram& lat) {
  using Ocp = rtoc::reference::CartPoleOcp<double>;
  const State up(0, kPi, 0, 0);
  Ocp ocp = rtoc::reference::cartpole_ocp<double>(up, kUMax, kMpcPeriod);
  ocp.cost.make_time_varying(kHorizon);
  auto mpc = std::make_unique<rtoc::RtiNmpc<Ocp, kHorizon>>(ocp);
  for (int k = 0; k <= kHorizon; ++k)
    mpc->set_guess(k, plan.xs[size_t(k)], plan.us[size_t(std::min(k, kHorizon - 1))]);

  using Chain = rtoc::FallbackChain<double, rtoc::EuclideanManifold<double, 4>, 1>;
  Chain::Settings cs;
  cs.u_min = U1(-kUMax);
  cs.u_max = U1(kUMax);
  cs.u_last_resort = U1(0);
  cs.time_budget_ns = budget_ns;
  Chain chain(cs, lqr.K, up, U1::Zero());
  SwingResult r;
  std::int64_t last_ns = 0;
  auto primary = [&](const State& xm, U1& u) {
    rtoc::Status s = mpc->prepare();
    if (s != rtoc::Status::Success) return s;
    const auto t0 = Clock::now();
    const auto& info = mpc->feedback(xm);
    last_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count();
    lat.record(std::uint64_t(last_ns));
    r.qp_iterations += info.qp_iterations;
    r.qp_iterations_max = std::max(r.qp_iterations_max, info.qp_iterations);
    u = mpc->u(0);
    return info.status;
  };
  auto valid = [](const State& xm) { return std::abs(xm(0)) < 5 && xm.allFinite(); };
  auto brake = [](const State& xm, U1& u) { u(0) = -5 * xm(2); };

  plant.reset(State::Zero());
  double t = 0;
  // NMPC phase: one tick per plan interval, at most the plan length plus one horizon.
  for (int tick = 0; tick < kPlan + kHorizon; ++tick) {
    const State x = plant.state();
    if (tick >= kPlan / 2 && upright_error(x) < 0.15 && std::abs(x(3)) < 1.0) {
      r.handed_over = true;
      r.handover_time = t;
      break;
    }
    for (int k = 0; k <= kHorizon; ++k) {  // reference: the plan, then upright
      const int i = tick + k;
      Eigen::Matrix<double, 5, 1> y;
      if (i < kPlan) y << plan.xs[size_t(i)], plan.us[size_t(i)];
      else y << up, 0;
      if (k < kHorizon) mpc->ocp().cost.set_reference(k, y);
      else mpc->ocp().cost.set_terminal_reference(y.head<4>());
    }
    U1 u = U1::Zero();
    chain.step(x, primary, valid, brake, u);
    if (csv.f)
      std::fprintf(csv.f, "%.3f,%.6f,%.6f,%.6f,%.6f,%.6f,nmpc,%d,%.3f\n", t, x(0), x(1), x(2), x(3), u(0),
                   int(chain.info().level_count[0] != chain.info().ticks), double(last_ns) * 1e-3);
    if (tick < kPlan) r.max_track_error = std::max(r.max_track_error, std::abs(x(1) - plan.xs[size_t(tick)](1)));
    if (!plant.step(u, kMpcPeriod)) {
      r.plant_ok = false;
      return r;
    }
    t += kMpcPeriod;
    mpc->shift();
  }
  r.mpc_ticks = long(chain.info().ticks);
  r.fallback_ticks = long(chain.info().ticks - chain.info().level_count[0]);
  if (!r.handed_over) return r;
  // LQR phase: hold_seconds at 100 Hz; with pushes, +0.5 N on the pole for 0.1 s at 0.5 s and -0.5 N at
  // 1.5 s (impulses of 0.05 N s: about 0.9 rad/s of pole rate each).
  const int hold = int(std::lround(hold_seconds / kLqrPeriod));
  for (int tick = 0; tick < hold; ++tick) {
    if (pushes) plant.push(tick >= 50 && tick < 60 ? 0.5 : tick >= 150 && tick < 160 ? -0.5 : 0.0);
    const State x = plant.state();
    r.max_lean = std::max(r.max_lean, upright_error(x));
    const U1 u = lqr(x);
    if (csv.f) std::fprintf(csv.f, "%.3f,%.6f,%.6f,%.6f,%.6f,%.6f,lqr,0,\n", t, x(0), x(1), x(2), x(3), u(0));
    if (!plant.step(u, kLqrPeriod)) {
      r.plant_ok = false;
      return r;
    }
    t += kLqrPeriod;
  }
  const State x = plant.state();
  r.final_error = upright_error(x);
  r.final_p = x(0);
  r.hold = hold_seconds;
  r.upright = r.final_error < 0.01 && std::abs(x(0)) < 0.05;
  return r;
}

std::string swing_summary(const SwingResult& r) {
  if (!r.plant_ok) return "plant integration failed";
  if (!r.handed_over) return "never reached the top: no handover";
  return strf("handover at %.2f s, max lean %.3f rad, after %.0f s of LQR |theta - pi| = %.1e", r.handover_time,
             r.max_lean, r.hold, r.final_error) +
         strf(", p = %.3f m", r.final_p) +
         strf(", %ld fallback ticks", r.fallback_ticks);
}

// ------------------------------------------------------------------ 4. CBF track limits
struct CbfResult {
  double min_h = 1e300, max_p_unfiltered = 0;
  long ticks = 0, not_success = 0, intervened = 0;
  int qp_iterations_max = 0;
};

CbfResult track_limits(int runs, Csv& csv, rtoc::LatencyHistogram& lat) {
  using B = rtoc::Barrier<double, 4>;
  const CartPole cp;
  const double xmax = 1.0, a1 = 2.0, a2 = 4.0, dt = 2e-3;
  rtoc::CbfQpFilter<rtoc::ControlAffine<CartPole>, 2> f{rtoc::ControlAffine<CartPole>(cp)};
  f.add_cbf({B::upper_limit(0, xmax), 2, rtoc::ClassK<double>::linear(a1), rtoc::ClassK<double>::linear(a2)});
  f.add_cbf({B::lower_limit(0, -xmax), 2, rtoc::ClassK<double>::linear(a1), rtoc::ClassK<double>::linear(a2)});
  f.set_input_bounds(U1(-20), U1(20));
  rtoc::Rk4<CartPole> rk4(cp, dt / 2);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1, 1);
  CbfResult r;
  for (int run = 0; run < runs; ++run) {
    // Run 0 is the logged one: from rest at the centre, pushed towards +3 m.
    State x0 = State::Zero();
    double target = 3 * xmax, ph = 0;
    if (run > 0) {
      do {  // random states inside the safe set, where the HOCBF's psi_1 >= 0 as well
        x0 << 0.95 * xmax * U(rng), kPi * U(rng), 1.5 * U(rng), 2 * U(rng);
      } while (-x0(2) + a1 * (xmax - x0(0)) < 0 || x0(2) + a1 * (x0(0) + xmax) < 0);
      target = (U(rng) > 0 ? 3 : -3) * xmax;
      ph = kPi * U(rng);
    }
    auto nominal = [&](const State& x, double t) {
      return U1(25 * (target - x(0)) - 2 * x(2) + 10 * std::sin(6 * t + ph));
    };
    for (int pass = 0; pass < (run == 0 ? 2 : 1); ++pass) {  // run 0 also unfiltered, for contrast
      const bool filtered = pass == 0;
      State x = x0, xn = State::Zero();
      for (int k = 0; k < 1500; ++k) {
        const double t = k * dt;
        const U1 un = nominal(x, t);
        U1 u = un;
        double filter_us = 0;
        if (filtered) {
          const auto t0 = Clock::now();
          const auto& info = f.filter(x, un);
          const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count();
          lat.record(std::uint64_t(ns));
          filter_us = double(ns) * 1e-3;
          u = f.input();
          ++r.ticks;
          r.not_success += info.status != rtoc::Status::Success;
          r.intervened += info.active_cbfs > 0;
          r.qp_iterations_max = std::max(r.qp_iterations_max, info.qp_iterations);
        } else {
          u(0) = std::clamp(u(0), -20.0, 20.0);
        }
        if (run == 0 && csv.f)
          std::fprintf(csv.f, "%.4f,%d,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.3f\n", t, int(filtered), x(0), x(1), x(2),
                       x(3), un(0), u(0), filter_us);
        for (int s = 0; s < 2; ++s) {
          rk4.step(x, u, xn);
          x = xn;
          if (filtered) r.min_h = std::min(r.min_h, std::min(xmax - x(0), x(0) + xmax));
          else r.max_p_unfiltered = std::max(r.max_p_unfiltered, std::abs(x(0)));
        }
      }
    }
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const rtoc_examples::DemoOptions opt = rtoc_examples::parse_demo_options(argc, argv, "cartpole_out");
  std::vector<Row> rows(5);

  // 1. LQR balance.
  progress("1/5 LQR balance from theta0 = pi + 0.3 (100 Hz, |u| <= 10 N, RK4 plant with 1 ms sub-steps)");
  const Lqr lqr = design_lqr();
  {
    Row& row = rows[0];
    row.stage = "1 LQR balance";
    RtocPlant plant;
    Csv csv(opt.out, "lqr_balance.csv", "t,p,theta,pdot,thetadot,u");
    const BalanceResult b = balance(plant, lqr, kPi + 0.3, 5.0, csv, row.latency);
    row.pass = lqr.status == rtoc::Status::Success && b.ok;
    row.iterations = strf("%d DARE", lqr.iterations);
    row.result = strf("|theta - pi| <= 0.01 from t = %.2f s on (limit 2 s), final %.1e rad", b.settle_time, b.final_error);
  }

  // 2. Swing-up plan.
  progress("2/5 box-DDP swing-up plan (N = 80, dt = 0.05, |u| <= 10 N), cold-started solves");
  const Plan plan = plan_swingup(opt.short_mode ? 3 : 20, rows[1], opt.out);
  rows[1].stage = "2 box-DDP swing-up plan";

  // 3. NMPC tracking and LQR handover.
  progress("3/5 RTI-NMPC (N = 20) tracks the plan, LQR takes over at the top (RK4 plant)");
  {
    Row& row = rows[2];
    row.stage = "3 RTI-NMPC swing-up + LQR";
    RtocPlant plant;
    Csv csv(opt.out, "nmpc_swingup.csv", "t,p,theta,pdot,thetadot,u,mode,fallback,solve_us");
    const SwingResult s = swing_up(plant, plan, lqr, opt.budget_ns, false, 3.0, csv, row.latency);
    row.pass = s.upright && s.fallback_ticks == 0;
    row.iterations = strf("QP %.1f/%d", s.mpc_ticks ? double(s.qp_iterations) / double(s.mpc_ticks) : 0.0,
                         s.qp_iterations_max);
    row.result = swing_summary(s) + strf(", max |theta - plan| %.1e rad", s.max_track_error);
  }

  // 4. CBF track limits.
  const int runs = opt.short_mode ? 20 : 1000;
  std::printf("-- 4/5 CBF-QP filter on |p| <= 1 m against a nominal policy aiming at +-3 m (%d runs of 3 s)\n", runs);
  std::fflush(stdout);
  {
    Row& row = rows[3];
    row.stage = "4 CBF-QP track limits";
    Csv csv(opt.out, "cbf_track.csv", "t,filtered,p,theta,pdot,thetadot,u_nom,u,filter_us");
    const CbfResult c = track_limits(runs, csv, row.latency);
    row.pass = c.min_h >= -1e-9 && c.not_success == 0;
    row.iterations = strf("QP max %d", c.qp_iterations_max);
    row.result = strf("min h = %.2e m over %.0f ticks, a CBF active on %.1f %%; unfiltered max|p| = %.2f m",
                     c.min_h, double(c.ticks), 100.0 * double(c.intervened) / double(c.ticks), c.max_p_unfiltered);
  }

  // 5. MuJoCo.
  {
    Row& row = rows[4];
    row.stage = "5 MuJoCo plant (+10 % pole)";
#if RTOC_HAVE_MUJOCO
    const std::string mjcf = opt.mjcf.empty() ? std::string(RTOC_CARTPOLE_MJCF) : opt.mjcf;
    progress("5/5 the same LQR balance and NMPC swing-up against MuJoCo (semi-implicit Euler, 2 ms): pole mass\n"
             "   0.11 kg instead of 0.1, two pushes of 0.5 N x 0.1 s on the pole after the handover");
    MujocoPlant plant;
    if (!plant.load(mjcf, 1.1)) {
      row.ran = true;
      row.result = "MuJoCo model could not be loaded";
    } else {
      Csv bcsv(opt.out, "mujoco_balance.csv", "t,p,theta,pdot,thetadot,u");
      rtoc::LatencyHistogram lqr_lat;
      const BalanceResult b = balance(plant, lqr, kPi + 0.3, 5.0, bcsv, lqr_lat);
      Csv csv(opt.out, "mujoco_swingup.csv", "t,p,theta,pdot,thetadot,u,mode,fallback,solve_us");
      const SwingResult s = swing_up(plant, plan, lqr, opt.budget_ns, true, 5.0, csv, row.latency);
      row.pass = b.ok && s.upright;
      row.iterations = strf("QP %.1f/%d", s.mpc_ticks ? double(s.qp_iterations) / double(s.mpc_ticks) : 0.0,
                           s.qp_iterations_max);
      row.result = strf("balance: settled at %.2f s; swing-up: ", b.settle_time) + swing_summary(s);
    }
#else
    progress("5/5 MuJoCo plant: skipped (built without MuJoCo; install libmujoco-dev and reconfigure)");
    row.ran = false;
    row.result = "skipped: built without MuJoCo";
#endif
  }

  rtoc_examples::print_table(rows, 30);
  const bool ok = rtoc_examples::all_passed(rows);
  std::printf("\nCSV in %s/; plots: scripts/plot_cartpole.py %s\ncart-pole demo: %s\n", opt.out.c_str(),
              opt.out.c_str(), ok ? "OK" : "FAILED");
  return ok ? 0 : 1;
}
