// The quadrotor full stack: rtoc's layers on the 13-state quadrotor (models/quadrotor.hpp,
// rotor thrusts T1..T4 in [0, 10] N), in one closed-loop program.
//
//   1. NMPC setpoint     RTI-NMPC (reference::quadrotor_ocp, N = 20, dt = 0.05) behind the
//                        fallback chain (LQR about hover), hover at (0, 0, 1) -> (2, 1, 1.5) on
//                        an RK4 plant with 5 ms sub-steps; passes when |p - p*| < 5 cm after
//                        4 s and the chain never left the NMPC.
//   2. figure-eight      then one lap (8 s) of x = 2 + 1.5 sin(wt), y = 1 + 0.75 sin(2wt),
//                        z = 1.5 from time-varying references (stage k of the tick at t tracks
//                        the hover state at p(t + k dt)); passes when the
//                        RMS position error < 10 cm and no fallback.
//   3a. CBF over a ball  the NMPC flies the straight line (0, y0, 1) -> (4, y0, 1), rest to
//                        rest (minimum-jerk profile, peak speed V), through a ball of radius
//                        1 m whose centre lies below the line; a CBF-QP filter (HOCBF on
//                        h = |p - c|^2 - r^2, alpha_1 = 2, alpha_2 = 6, margin 0.05, 500 Hz
//                        under the 20 Hz NMPC) on the thrusts lifts the vehicle over it. RK4
//                        plant with 1 ms sub-steps, h checked after every sub-step. Run 0 is
//                        logged (and flown once more without the filter, for contrast: it goes
//                        through the ball); the others draw y0, V in [0.6, 1.4] m/s and the
//                        centre height in [0, 0.5] m. Passes when min h >= -1e-9 over every
//                        run, the filter returns Success on every tick and the goal is reached
//                        (< 10 cm); the ticks on which the filter intervened are counted.
//   3b. NMPC around a pillar  the same line across a vertical pillar (an infinite cylinder of
//                        radius 0.4 m): the NMPC avoids it laterally with a nonlinear path
//                        constraint (NmpcOcp's Path: r^2 - |p_xy - c_xy|^2 <= 0 with r = 0.6 m,
//                        soft, L1 weight 1e3); the CBF filter with the real pillar's barrier
//                        (alpha_1 = 4) runs below it as a safety net whose input is applied only
//                        when its QP succeeds. Passes when min h >= -1e-9 (real pillar), the goal
//                        is reached (< 10 cm) and no fallback; the ticks on which the net acted
//                        and on which its QP was infeasible are reported.
//   4. tube MPC          altitude under bounded vertical wind (below); passes when z, vz and
//                        the collective thrust never leave their bounds, no rotor saturates,
//                        the tilt stays within the allowance W was sized for, and TubeMpc
//                        returns Success on every tick.
//   5. MuJoCo plant      stages 1 and 2 against MuJoCo (examples/quadrotor/quadrotor.xml, its
//                        semi-implicit Euler at 2 ms, ZOH over the 50 ms control period) with
//                        the body 10 % heavier than the NMPC's model and a constant horizontal
//                        wind force (0.3, -0.2, 0) N (only when built with MuJoCo). Pass:
//                        setpoint error < 10 cm after 4 s, figure-eight RMS < 15 cm, no
//                        fallback. Looser than stages 1-2 because the NMPC has no integral
//                        action or disturbance estimate: the unmodelled 1.47 N of weight and
//                        the 0.36 N of wind leave a steady offset, which the run measures.
//
// What a CBF-QP on the rotor thrusts can and cannot do on a quadrotor. The thrusts move the
// position only along the body z axis, p'' = R(q) e3 (T1 + T2 + T3 + T4) / m - g e3. A
// barrier on the position, h(p), has L_g h = 0 (relative degree 2: an HOCBF,
// psi_1 = L_f h + alpha_1(h)), and
//     L_g L_f h = (dh/dp)' R(q) e3 / m [1 1 1 1]        (a ball: 2 (p - c)' R e3 / m).
// So the filter has one lever, the collective thrust along the current body z axis: it can
// climb, brake a descent or push along the tilted thrust axis, and it changes the four
// rotors by the same amount (the minimum-norm correction along [1 1 1 1] leaves the torques
// alone). It cannot produce a lateral force: that needs a new attitude, i.e. the torques,
// two integrations further (relative degree 4 in the lateral directions). Where
// (dh/dp)' R e3 = 0 - beside a ball at its equator, or anywhere next to a vertical pillar
// while level - it has no authority at all, and its QP turns infeasible as soon as the
// condition would need it. Hence 3a (the ball below the path: (p - c)' e3 > 0 all along, the
// filter can always lift) and 3b (the lateral avoidance is the NMPC's, with the constraint in
// its prediction; the filter is a net that can only act through the current tilt).
//
// Tube MPC on the altitude channel (stage 4). With the attitude level, m z'' = F - m g + d,
// where F is the collective thrust and d the vertical disturbance force. The tube controller
// runs at 20 Hz on x = (z - z_ref, vz), u = F - m g, the exact ZOH discretisation
//     A = [1 dt; 0 1],  B = [dt^2 / (2m); dt / m],  dt = 0.05 s,
// and W = the box |w_z| <= D dt^2 / (2m), |w_v| <= D dt / m, which contains the effect over
// one period of every disturbance force |d(t)| <= D. D covers the wind (|d_wind| <= 2 N) plus
// the loss of vertical thrust when tilted, F (1 - cos tilt) <= F_max (1 - cos 0.15) for a tilt
// up to 0.15 rad (checked during the run). design_tube (Q = diag(400, 20), R = 0.02) gives K,
// P and the epsilon-outer mRPI set Z (epsilon = 1e-5); TubeMpc (N = 20, Free initial state,
// maximal invariant terminal set) enforces z in [0.8, 1.6] m, |vz| <= 1 m/s and F in
// [6, 34] N, tightened by Z and K Z (6 N and 34 N leave 1.5 N per rotor for the attitude
// torques inside [0, 10] N). What holds the attitude: the
// hover LQR (DARE on the RK4 linearisation at 100 Hz) on the full state, mapped to the wrench
// [F; M] = mixer T, whose F is replaced by the tube's collective thrust and whose torques M
// keep the vehicle level and at x = y = 0 against a horizontal wind (|F_x|, |F_y| <= 0.5 N);
// the torque distribution has zero sum over the rotors, so the collective thrust is exactly
// the tube's (as long as no rotor saturates: counted). The plant is the full nonlinear model
// plus the wind force, RK4 with 2 ms sub-steps; z, vz checked after every sub-step. Each run
// lasts 12 s: set-point 1.55 m (ceiling 1.6 m) for 6 s, then 0.85 m (floor 0.8 m) with a second
// TubeMpc designed for that origin; the wind is drawn from one of three policies per run:
// random vertices held 0.02-0.5 s, uniform noise, and adversarial (vertical force towards the
// nearer bound).
//
// Output: a progress line per stage, one summary table (result, iterations, latency
// p50/p99/max from rtoc::LatencyHistogram) and CSV files in --out (scripts/plot_quadrotor.py
// renders them). Exit code 0 only when every stage that ran passed. --short: fewer random
// runs (the ctest mode).
//
//   example_quadrotor [--out DIR] [--short] [--mjcf FILE] [--budget-ms MS]
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <rtoc/core/integrator.hpp>
#include <rtoc/core/manifold.hpp>
#include <rtoc/lqr/dare.hpp>
#include <rtoc/models/quadrotor.hpp>
#include <rtoc/nmpc/ocp.hpp>
#include <rtoc/nmpc/reference_problems.hpp>
#include <rtoc/nmpc/rti_nmpc.hpp>
#include <rtoc/rt/fallback.hpp>
#include <rtoc/rt/latency_histogram.hpp>
#include <rtoc/safety/barrier.hpp>
#include <rtoc/safety/cbf_qp_filter.hpp>
#include <rtoc/safety/control_affine.hpp>
#include <rtoc/tube/sets.hpp>
#include <rtoc/tube/tube_mpc.hpp>

#include "../common/demo_report.hpp"
#if RTOC_HAVE_MUJOCO
#include <rtoc/ext/mujoco.hpp>
#endif

namespace {

using Quad = rtoc::models::Quadrotor<double>;
using State = Quad::State;
using U4 = Quad::Input;
using V3 = Eigen::Vector3d;
using Ocp = rtoc::reference::QuadrotorOcp<double>;
using Manifold = rtoc::RigidBodyManifold<double>;
using Chain = rtoc::FallbackChain<double, Manifold, 4>;
using Gain = Eigen::Matrix<double, 4, 12>;
using Affine = rtoc::ControlAffine<Quad>;
using Filter = rtoc::CbfQpFilter<Affine, 1>;
using rtoc_examples::Clock;
using rtoc_examples::Csv;
using rtoc_examples::elapsed_ns;
using rtoc_examples::progress;
using rtoc_examples::Row;
using rtoc_examples::strf;
using Options = rtoc_examples::DemoOptions;

constexpr double kPi = 3.14159265358979323846;
constexpr int kN = 20;                // NMPC horizon (1 s)
constexpr double kDt = 0.05;          // NMPC interval [s]
constexpr double kTMax = 10.0;        // rotor thrust limit of the reference problem [N]
constexpr double kEightPeriod = 8.0;  // figure-eight lap [s]
constexpr double kFilterDt = 2e-3;    // CBF filter period [s] (500 Hz)
constexpr double kLineEnd = 4.0;      // stage 3: the line runs from x = 0 to x = 4 at y0, z = 1
const V3 kStart(0, 0, 1), kTarget(2, 1, 1.5);

// Roll, pitch, yaw (Z-Y-X Euler angles) of the body->world quaternion (w, x, y, z).
V3 rpy(const State& x) {
  const double w = x(3), qx = x(4), qy = x(5), qz = x(6);
  return V3(std::atan2(2 * (w * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy)),
            std::asin(std::clamp(2 * (w * qy - qz * qx), -1.0, 1.0)),
            std::atan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz)));
}

// Angle between the body z axis and the world z axis: R33 = 1 - 2 (qx^2 + qy^2) = cos(tilt).
double tilt(const State& x) { return std::acos(std::clamp(1 - 2 * (x(4) * x(4) + x(5) * x(5)), -1.0, 1.0)); }

// One line of a flight CSV: t, p, roll/pitch/yaw, v, thrusts, reference, fallback flag, solve time.
void log_flight(Csv& csv, double t, const State& x, const U4& u, const V3& ref, int fallback, double solve_us) {
  if (!csv.f) return;
  const V3 a = rpy(x);
  std::fprintf(csv.f, "%.3f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.5f,%.5f,%.5f,%.5f,%.6f,%.6f,%.6f,%d,%.3f\n",
               t, x(0), x(1), x(2), a(0), a(1), a(2), x(7), x(8), x(9), u(0), u(1), u(2), u(3), ref(0), ref(1), ref(2),
               fallback, solve_us);
}
constexpr const char* kFlightHeader = "t,x,y,z,roll,pitch,yaw,vx,vy,vz,T1,T2,T3,T4,xref,yref,zref,fallback,solve_us";

// Output reference (17) of the quadrotor problem: hover state at p with velocity v, hover thrust.
Eigen::Matrix<double, 17, 1> reference(const Quad& quad, const V3& p, const V3& v = V3::Zero()) {
  Eigen::Matrix<double, 17, 1> y = rtoc::reference::quadrotor_reference(quad, p);
  y.segment<3>(7) = v;
  return y;
}

// LQR about hover on the RK4 discretisation at period dt (tangent coordinates, 12 x 4), the
// weights of the reference OCP: Q = diag(100 x3, 10 x3, 1 x3, 0.1 x3), R = 0.01 I.
rtoc::DareResult<double, 12, 4> hover_lqr(double dt) {
  const Quad quad;
  rtoc::Rk4<Quad> rk4(quad, dt);
  Eigen::Matrix<double, 12, 12> a = Eigen::Matrix<double, 12, 12>::Zero();
  Eigen::Matrix<double, 12, 4> b = Eigen::Matrix<double, 12, 4>::Zero();
  State xn = State::Zero();
  rk4.step_tangent(quad.hover_state(V3::Zero()), quad.hover_input(), xn, a, b);
  Eigen::Matrix<double, 12, 1> q;
  q << 100, 100, 100, 10, 10, 10, 1, 1, 1, 0.1, 0.1, 0.1;
  return rtoc::solve_dare<double, 12, 4>(a, b, q.asDiagonal(), 0.01 * Eigen::Matrix4d::Identity());
}

Chain::Settings chain_settings(std::int64_t budget_ns) {
  const Quad quad;
  Chain::Settings cs;
  cs.u_min = U4::Zero();
  cs.u_max = U4::Constant(kTMax);
  cs.u_last_resort = quad.hover_input();
  cs.time_budget_ns = budget_ns;
  return cs;
}

bool state_valid(const State& x) { return x.head<3>().norm() < 20 && x.segment<3>(7).norm() < 20; }

// ------------------------------------------------------------------ plants
// rtoc's model integrated by rtoc::Rk4 with fixed sub-steps, zero-order hold over a period.
struct RtocPlant {
  double h;
  rtoc::Rk4<Quad> rk4;
  State x = State::Zero();
  explicit RtocPlant(double substep) : h(substep), rk4(Quad{}, substep) {}
  void reset(const State& x0) { x = x0; }
  State state() const { return x; }
  bool step(const U4& u, double period) {
    State xn = State::Zero();
    for (long i = 0, n = std::lround(period / h); i < n; ++i) {
      if (rk4.step(x, u, xn) != rtoc::Status::Success) return false;
      x = xn;
    }
    return true;
  }
};

#if RTOC_HAVE_MUJOCO
// MuJoCo as the plant: its own integrator and timestep, a heavier body and a constant wind.
struct MujocoPlant {
  rtoc::ext::MujocoSim sim;
  rtoc::ext::QuadrotorMap<double> map;
  Eigen::VectorXd ctrl;
  V3 wind = V3::Zero();
  bool load(const std::string& file, double mass_factor, const V3& wind_force) {
    if (sim.load(file.c_str()) != rtoc::Status::Success || map.bind(sim) != rtoc::Status::Success) {
      std::printf("   MuJoCo model '%s' not usable: %s\n", file.c_str(), sim.error());
      return false;
    }
    ctrl = Eigen::VectorXd::Zero(sim.nu());
    wind = wind_force;
    const double m = sim.model()->body_mass[mj_name2id(sim.model(), mjOBJ_BODY, "quadrotor")];
    return sim.set_body_mass("quadrotor", mass_factor * m) == rtoc::Status::Success;
  }
  void reset(const State& x0) {
    sim.reset();
    sim.clear_applied_forces();
    map.write(x0, sim);
    sim.set_applied_force("quadrotor", wind);
  }
  State state() const { return map.read(sim); }
  bool step(const U4& u, double period) {
    map.input_to_ctrl(u, ctrl);
    return sim.step(ctrl, period) == rtoc::Status::Success;
  }
};
#endif

// ------------------------------------------------------------------ 1-2. NMPC setpoint and figure-eight
V3 eight(double t) {
  const double w = 2 * kPi / kEightPeriod;
  return kTarget + V3(1.5 * std::sin(w * t), 0.75 * std::sin(2 * w * t), 0);
}

struct FlightResult {
  bool plant_ok = true;
  double setpoint_error = 0, rms = 0, max_error = 0;
  long ticks[2] = {0, 0}, fallback[2] = {0, 0}, qp_total[2] = {0, 0};
  int qp_max[2] = {0, 0};
};

template <class Plant>
FlightResult fly_setpoint_and_eight(Plant& plant, const Gain& k, std::int64_t budget_ns, Csv& csv1, Csv& csv2,
                                    rtoc::LatencyHistogram& lat1, rtoc::LatencyHistogram& lat2) {
  const Quad quad;
  Ocp ocp = rtoc::reference::quadrotor_ocp<double>(kTarget, kDt);
  ocp.cost.make_time_varying(kN);  // per-stage references for the figure-eight
  auto mpc = std::make_unique<rtoc::RtiNmpc<Ocp, kN>>(ocp);
  const State x0 = quad.hover_state(kStart);
  plant.reset(x0);
  mpc->initialize(x0, quad.hover_input());
  Chain chain(chain_settings(budget_ns), k, quad.hover_state(kTarget), quad.hover_input());

  FlightResult r;
  int phase = 0;
  rtoc::LatencyHistogram* lat = &lat1;
  std::int64_t last_ns = 0;
  auto primary = [&](const State& xm, U4& u) {
    const rtoc::Status s = mpc->prepare();
    if (s != rtoc::Status::Success) return s;
    const auto t0 = Clock::now();
    const auto& info = mpc->feedback(xm);
    last_ns = elapsed_ns(t0);
    lat->record(std::uint64_t(last_ns));
    r.qp_total[phase] += info.qp_iterations;
    r.qp_max[phase] = std::max(r.qp_max[phase], info.qp_iterations);
    u = mpc->u(0);
    return info.status;
  };
  auto safe_stop = [&](const State&, U4& u) { u = quad.hover_input(); };

  // Phase 1: setpoint, constant reference (all stages), 4 s.
  U4 u = quad.hover_input();
  for (int tick = 0; tick < 80; ++tick) {
    const State x = plant.state();
    const auto& fi = chain.step(x, primary, state_valid, safe_stop, u);
    log_flight(csv1, tick * kDt, x, u, kTarget, fi.level != rtoc::FallbackLevel::Primary, double(last_ns) * 1e-3);
    mpc->shift();
    if (!plant.step(u, kDt)) {
      r.plant_ok = false;
      return r;
    }
  }
  const State x_end = plant.state();
  r.setpoint_error = (x_end.head<3>() - kTarget).norm();
  r.ticks[0] = long(chain.info().ticks);
  r.fallback[0] = long(chain.info().ticks - chain.info().level_count[0]);

  // Phase 2: one lap of the figure-eight; the LQR of the chain follows the reference point.
  phase = 1;
  lat = &lat2;
  double sq = 0;
  const int lap = int(std::lround(kEightPeriod / kDt));
  for (int tick = 0; tick < lap; ++tick) {
    for (int j = 0; j <= kN; ++j) {
      const Eigen::Matrix<double, 17, 1> y = reference(quad, eight((tick + j) * kDt));
      if (j < kN) mpc->ocp().cost.set_reference(j, y);
      else mpc->ocp().cost.set_terminal_reference(y.head<13>());
    }
    chain.set_lqr(k, quad.hover_state(eight(tick * kDt)), quad.hover_input());
    const State x = plant.state();
    const auto& fi = chain.step(x, primary, state_valid, safe_stop, u);
    log_flight(csv2, 4.0 + tick * kDt, x, u, eight(tick * kDt), fi.level != rtoc::FallbackLevel::Primary,
               double(last_ns) * 1e-3);
    mpc->shift();
    if (!plant.step(u, kDt)) {
      r.plant_ok = false;
      return r;
    }
    const State xe = plant.state();
    const double e = (xe.head<3>() - eight((tick + 1) * kDt)).norm();
    sq += e * e;
    r.max_error = std::max(r.max_error, e);
  }
  r.rms = std::sqrt(sq / lap);
  r.ticks[1] = long(chain.info().ticks) - r.ticks[0];
  r.fallback[1] = long(chain.info().ticks - chain.info().level_count[0]) - r.fallback[0];
  return r;
}

std::string qp_column(long total, long ticks, int max) {
  return strf("QP %.1f/%d", ticks ? double(total) / double(ticks) : 0.0, max);
}

// ------------------------------------------------------------------ 3. obstacles
// Vertical pillar (infinite cylinder) as the NMPC's path constraint h(x, u) <= 0, one row:
//   h = r^2 - (x - cx)^2 - (y - cy)^2,  dh/dx = [-2 (x - cx), -2 (y - cy), 0, ...], dh/du = 0.
struct PillarConstraint {
  static constexpr int nh = 1;
  double cx = 2.0, cy = 0.05, radius = 0.6;
  rtoc::Index size() const noexcept { return 1; }
  void eval(const State& x, const U4&, rtoc::Vec<double, 1>& h, rtoc::Mat<double, 1, 13>& hx,
            rtoc::Mat<double, 1, 4>& hu) const noexcept {
    const double dx = x(0) - cx, dy = x(1) - cy;
    h(0) = radius * radius - dx * dx - dy * dy;
    hx.setZero();
    hx(0, 0) = -2 * dx;
    hx(0, 1) = -2 * dy;
    hu.setZero();
  }
};
using PillarOcp = rtoc::NmpcOcp<rtoc::Rk4<Quad>, rtoc::reference::QuadrotorCost<double>, 0, PillarConstraint>;

// The reference quadrotor problem with the pillar as a soft path constraint: L1 weight 1e3
// (above the constraint's multipliers, so the penalty is exact while the hard problem is
// feasible) and L2 weight 1e2; soft, so that a measured state inside the widened radius does
// not make the QP infeasible.
PillarOcp pillar_ocp(const PillarConstraint& pillar) {
  const Ocp base = rtoc::reference::quadrotor_ocp<double>(V3(kLineEnd, 0, 1), kDt);
  PillarOcp ocp{base.integrator, base.cost, pillar};
  ocp.lbu = base.lbu;
  ocp.ubu = base.ubu;
  ocp.soft_l1_h.setConstant(1e3);
  ocp.soft_l2_h.setConstant(1e2);
  ocp.cost.make_time_varying(kN);
  return ocp;
}

struct Line {
  double y0 = 0, speed = 1;  // the line (0, y0, 1) -> (kLineEnd, y0, 1), rest to rest, peak speed [m/s]
};

struct LineRun {
  bool plant_ok = true;
  double min_h = 1e300, max_z = -1e300, final_error = 0;
  long ticks = 0, intervened = 0, not_success = 0, mpc_ticks = 0, fallback_ticks = 0, qp_total = 0;
  int filter_qp_max = 0, qp_max = 0;
};

constexpr const char* kObstacleHeader =
    "t,filtered,x,y,z,roll,pitch,yaw,T1,T2,T3,T4,F_nom,F,h,psi1,active,filter_us,mpc_us,fallback";

// One flight along `line`: NMPC (20 Hz, behind the chain) -> optional CBF filter (500 Hz) ->
// RK4 plant (1 ms sub-steps). `h_of(x)` is the true barrier, evaluated after every sub-step.
template <class OcpT, class H>
LineRun fly_line(const OcpT& ocp, const rtoc::RtiNmpcSettings<double>& settings, const Gain& k, Filter* filter,
                 bool net, const H& h_of, const Line& line, std::int64_t budget_ns, Csv* csv,
                 rtoc::LatencyHistogram* filter_lat, rtoc::LatencyHistogram* mpc_lat) {
  const Quad quad;
  auto mpc = std::make_unique<rtoc::RtiNmpc<OcpT, kN>>(ocp, settings);
  const V3 goal(kLineEnd, line.y0, 1);
  // Rest-to-rest along the line: x = L s(t / T), s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (zero speed
  // and acceleration at both ends), peak speed 1.875 L / T = line.speed.
  const double duration = 1.875 * kLineEnd / line.speed;
  auto p_ref = [&](double t) {
    const double tau = std::min(t / duration, 1.0);
    return V3(kLineEnd * tau * tau * tau * (10 - 15 * tau + 6 * tau * tau), line.y0, 1);
  };
  auto v_ref = [&](double t) {
    const double tau = std::min(t / duration, 1.0);
    return V3(kLineEnd / duration * 30 * tau * tau * (1 - tau) * (1 - tau), 0, 0);
  };
  State x = quad.hover_state(p_ref(0)), xn = State::Zero();
  mpc->initialize(x, quad.hover_input());
  Chain chain(chain_settings(budget_ns), k, quad.hover_state(goal), quad.hover_input());
  rtoc::Rk4<Quad> plant(quad, 1e-3);

  LineRun r;
  std::int64_t mpc_ns = 0;
  auto primary = [&](const State& xm, U4& u) {
    const rtoc::Status s = mpc->prepare();
    if (s != rtoc::Status::Success) return s;
    const auto t0 = Clock::now();
    const auto& info = mpc->feedback(xm);
    mpc_ns = elapsed_ns(t0);
    if (mpc_lat) mpc_lat->record(std::uint64_t(mpc_ns));
    r.qp_total += info.qp_iterations;
    r.qp_max = std::max(r.qp_max, info.qp_iterations);
    u = mpc->u(0);
    return info.status;
  };
  auto safe_stop = [&](const State&, U4& u) { u = quad.hover_input(); };

  const int per_mpc = int(std::lround(kDt / kFilterDt));
  const int ticks = int(std::lround((duration + 2.0) / kFilterDt));
  U4 u_nom = quad.hover_input(), u = u_nom;
  int fallback = 0;
  for (int i = 0; i < ticks; ++i) {
    const double t = i * kFilterDt;
    if (i % per_mpc == 0) {
      for (int j = 0; j <= kN; ++j) {
        const Eigen::Matrix<double, 17, 1> y = reference(quad, p_ref(t + j * kDt), v_ref(t + j * kDt));
        if (j < kN) mpc->ocp().cost.set_reference(j, y);
        else mpc->ocp().cost.set_terminal_reference(y.head<13>());
      }
      chain.set_lqr(k, quad.hover_state(p_ref(t)), quad.hover_input());
      const auto& fi = chain.step(x, primary, state_valid, safe_stop, u_nom);
      fallback = fi.level != rtoc::FallbackLevel::Primary;
      mpc->shift();
    }
    u = u_nom;
    double filter_us = 0, psi1 = std::nan("");
    int active = 0;
    if (filter) {
      const auto t0 = Clock::now();
      const auto& info = filter->filter(x, u_nom);
      const std::int64_t ns = elapsed_ns(t0);
      if (filter_lat) filter_lat->record(std::uint64_t(ns));
      filter_us = double(ns) * 1e-3;
      if (!net || info.status == rtoc::Status::Success) u = filter->input();
      psi1 = info.min_psi1;
      active = info.active_cbfs > 0;
      ++r.ticks;
      r.intervened += active;
      r.not_success += info.status != rtoc::Status::Success;
      r.filter_qp_max = std::max(r.filter_qp_max, info.qp_iterations);
    }
    if (csv && csv->f) {
      const V3 a = rpy(x);
      std::fprintf(csv->f,
                   "%.4f,%d,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.6e,%.6e,%d,%.3f,%.3f,%d\n", t,
                   filter != nullptr, x(0), x(1), x(2), a(0), a(1), a(2), u(0), u(1), u(2), u(3), u_nom.sum(), u.sum(),
                   h_of(x), psi1, active, filter_us, double(mpc_ns) * 1e-3, fallback);
    }
    for (int s = 0; s < 2; ++s) {
      if (plant.step(x, u, xn) != rtoc::Status::Success) {
        r.plant_ok = false;
        return r;
      }
      x = xn;
      r.min_h = std::min(r.min_h, h_of(x));
      r.max_z = std::max(r.max_z, x(2));
    }
  }
  r.final_error = (x.head<3>() - goal).norm();
  r.mpc_ticks = long(chain.info().ticks);
  r.fallback_ticks = long(chain.info().ticks - chain.info().level_count[0]);
  return r;
}

struct ObstacleSummary {
  double min_h = 1e300, max_final_error = 0, max_z = -1e300;
  long runs = 0, ticks = 0, intervened = 0, not_success = 0, fallback_ticks = 0, mpc_ticks = 0, qp_total = 0;
  int filter_qp_max = 0, qp_max = 0;
  bool plant_ok = true;
  void add(const LineRun& r) {
    ++runs;
    plant_ok = plant_ok && r.plant_ok;
    min_h = std::min(min_h, r.min_h);
    max_z = std::max(max_z, r.max_z);
    max_final_error = std::max(max_final_error, r.final_error);
    ticks += r.ticks;
    intervened += r.intervened;
    not_success += r.not_success;
    fallback_ticks += r.fallback_ticks;
    mpc_ticks += r.mpc_ticks;
    qp_total += r.qp_total;
    filter_qp_max = std::max(filter_qp_max, r.filter_qp_max);
    qp_max = std::max(qp_max, r.qp_max);
  }
};

// HOCBF gains: psi_1 = hdot + a1 h >= 0 and psi_1dot + a2 psi_1 >= sigma.
constexpr double kCbfA1 = 2.0, kCbfA2 = 6.0, kCbfMargin = 0.05;
constexpr double kNetA1 = 4.0;  // the net's alpha_1 (pillar): psi_1 >= 0 along a 0.6 m pass up to 1.8 m/s

rtoc::Barrier<double, 13> ball_barrier(const V3& c, double r, bool vertical_axis_only) {
  State centre = State::Zero(), w = State::Zero();
  centre.head<3>() = c;
  w.head<3>() = V3(1, 1, vertical_axis_only ? 0 : 1);  // w_z = 0: an infinite vertical cylinder
  return rtoc::Barrier<double, 13>::ball_obstacle(centre, w, r);
}

std::unique_ptr<Filter> make_filter(const rtoc::Barrier<double, 13>& barrier, double a1 = kCbfA1) {
  auto f = std::make_unique<Filter>(Affine(Quad{}));
  rtoc::Cbf<double, 13> cbf{barrier, 2, rtoc::ClassK<double>::linear(a1), rtoc::ClassK<double>::linear(kCbfA2)};
  cbf.margin = kCbfMargin;
  f->add_cbf(cbf);
  f->set_input_bounds(U4::Zero(), U4::Constant(kTMax));
  return f;
}

// 3a: ball below the line, the filter lifts the vehicle over it. Run 0 is logged, also unfiltered.
ObstacleSummary sphere_stage(int runs, const Gain& k, std::int64_t budget_ns, const std::string& out, Row& row,
                             double& unfiltered_min_h, V3& ball_c, double& ball_r) {
  ball_c = V3(2.0, 0.0, 0.2);
  ball_r = 1.0;
  const Ocp ocp = [] {
    Ocp o = rtoc::reference::quadrotor_ocp<double>(V3(kLineEnd, 0, 1), kDt);
    o.cost.make_time_varying(kN);
    return o;
  }();
  auto filter = make_filter(ball_barrier(ball_c, ball_r, false));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(0, 1);
  ObstacleSummary s;
  Csv csv(out, "cbf_sphere.csv", kObstacleHeader);
  for (int run = 0; run < runs; ++run) {
    Line line;
    V3 c = ball_c;
    if (run > 0) {  // random line offset, speed and obstacle height (centre always below z = 1)
      line.y0 = -0.4 + 0.8 * U(rng);
      line.speed = 0.6 + 0.8 * U(rng);
      c(2) = 0.5 * U(rng);
    }
    filter->cbf(0).barrier = ball_barrier(c, ball_r, false);
    auto h_of = [c, r = ball_r](const State& x) { return (x.head<3>() - c).squaredNorm() - r * r; };
    s.add(fly_line(ocp, {}, k, filter.get(), false, h_of, line, budget_ns, run == 0 ? &csv : nullptr, &row.latency,
                   nullptr));
    if (run == 0) {  // the same flight without the filter
      const LineRun u = fly_line(ocp, {}, k, nullptr, false, h_of, line, budget_ns, &csv, nullptr, nullptr);
      unfiltered_min_h = u.min_h;
    }
  }
  return s;
}

// 3b: pillar across the line; the NMPC's path constraint steers around, the filter is a net.
ObstacleSummary pillar_stage(int runs, const Gain& k, std::int64_t budget_ns, const std::string& out, Row& row,
                             PillarConstraint& pillar, double& pillar_r) {
  pillar = PillarConstraint{};
  pillar_r = 0.4;  // the real pillar; the NMPC keeps pillar.radius = 0.6
  // The soft rows' L1 weight (1e3) sets the scale of their multipliers; from the default cold
  // start (mu0 = 1) the interior point stalled near mu = 2e-2 on one tick per flight
  // (MaxIterations), from mu0 = 100 it converges in <= 15 iterations.
  rtoc::RtiNmpcSettings<double> pillar_settings;
  pillar_settings.qp.mu0 = 100;
  auto filter = make_filter(ball_barrier(V3(pillar.cx, pillar.cy, 0), pillar_r, true), kNetA1);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(0, 1);
  ObstacleSummary s;
  Csv csv(out, "cbf_pillar.csv", kObstacleHeader);
  for (int run = 0; run < runs; ++run) {
    Line line;
    PillarConstraint pc = pillar;
    if (run > 0) {  // random speed and pillar offset across the line
      line.speed = 0.6 + 0.8 * U(rng);
      pc.cy = (U(rng) < 0.5 ? -1 : 1) * (0.05 + 0.25 * U(rng));
    }
    filter->cbf(0).barrier = ball_barrier(V3(pc.cx, pc.cy, 0), pillar_r, true);
    auto h_of = [pc, r = pillar_r](const State& x) {
      const double dx = x(0) - pc.cx, dy = x(1) - pc.cy;
      return dx * dx + dy * dy - r * r;
    };
    s.add(fly_line(pillar_ocp(pc), pillar_settings, k, filter.get(), true, h_of, line, budget_ns,
                   run == 0 ? &csv : nullptr, nullptr, &row.latency));
  }
  return s;
}

// ------------------------------------------------------------------ 4. tube MPC altitude
constexpr int kTubeN = 20;                                // tube MPC horizon (1 s)
constexpr double kTubeDt = 0.05;                          // tube MPC period [s]
constexpr double kInnerDt = 0.01;                         // attitude / lateral LQR period [s]
constexpr double kZMin = 0.8, kZMax = 1.6, kVzMax = 1.0;  // state constraints [m, m, m/s]
constexpr double kFMin = 6.0, kFMax = 34.0;               // collective thrust bounds [N]
constexpr double kWindZ = 2.0, kWindXY = 0.5;             // wind force bounds [N]
constexpr double kZRef[2] = {1.55, 0.85};                 // set-points of the two phases [m]
constexpr double kTiltMax = 0.15;                         // tilt allowance in W [rad]

struct TubeResult {
  rtoc::Status design = rtoc::Status::InvalidInput, setup = rtoc::Status::InvalidInput;
  int mrpi_s = 0;
  double z_tube = 0, v_tube = 0, f_tube = 0, d_bound = 0;  // h_Z(e_z), h_Z(e_v), h_KZ(1), D
  long runs = 0, steps = 0, fails = 0, retries = 0, fallbacks = 0, qp_total = 0;
  int qp_max = 0;
  long z_violations = 0, v_violations = 0, f_violations = 0, saturations = 0, tilt_exceeded = 0;
  long plant_failures = 0;  // RK4 steps of the simulated plant that were not Success
  double min_z = 1e300, max_z = -1e300, max_vz = 0, max_tilt = 0, min_f = 1e300, max_f = -1e300;
};

TubeResult tube_stage(int runs, double seconds, const std::string& out, rtoc::LatencyHistogram& lat) {
  const Quad quad;
  const double m = quad.mass, mg = quad.mass * quad.gravity, dt = kTubeDt;
  TubeResult r;
  Eigen::Matrix2d a;
  a << 1, dt, 0, 1;
  const Eigen::Vector2d b(dt * dt / (2 * m), dt / m);
  r.d_bound = kWindZ + kFMax * (1 - std::cos(kTiltMax));
  const rtoc::Box<double, 2> w(Eigen::Vector2d::Zero(),
                               Eigen::Vector2d(r.d_bound * dt * dt / (2 * m), r.d_bound * dt / m));
  const Eigen::Matrix2d q = Eigen::Vector2d(400, 20).asDiagonal();
  const Eigen::Matrix<double, 1, 1> rr = Eigen::Matrix<double, 1, 1>::Constant(0.02);
  const auto design = rtoc::design_tube<double, 2, 1>(a, b, q, rr, w, 1e-5);
  r.design = design.status;
  if (design.status != rtoc::Status::Success) return r;
  r.mrpi_s = design.mrpi.s;
  const auto z = design.mrpi.set.to_zonotope();
  r.z_tube = z.support(Eigen::Vector2d(1, 0));
  r.v_tube = z.support(Eigen::Vector2d(0, 1));
  r.f_tube = z.support(design.K.transpose());

  // Two set-points, each just inside the nominal's tightened bounds: climb to 1.55 m under the
  // ceiling, then descend to 0.85 m above the floor.
  const double* zref = kZRef;
  rtoc::TubeMpcSettings<double> ts;
  ts.initial_state = rtoc::TubeInitialState::Free;
  rtoc::TubeMpc<double, 2, 1, kTubeN> tubes[2] = {rtoc::TubeMpc<double, 2, 1, kTubeN>(ts),
                                                  rtoc::TubeMpc<double, 2, 1, kTubeN>(ts)};
  for (int i = 0; i < 2; ++i) {
    rtoc::HPolytope<double, 2, 4> xs(2, 4);
    xs.F << 1, 0, -1, 0, 0, 1, 0, -1;
    xs.g << kZMax - zref[i], zref[i] - kZMin, kVzMax, kVzMax;
    rtoc::HPolytope<double, 1, 2> us(1, 2);
    us.F << 1, -1;
    us.g << kFMax - mg, mg - kFMin;
    r.setup = tubes[i].setup(a, b, q, rr, xs, us, z, design.K, design.P);
    if (r.setup != rtoc::Status::Success) return r;
  }
  std::printf("   tube: D = %.3f N, mRPI s = %d, Z: |z - z_nom| <= %.4f m, |vz - vz_nom| <= %.4f m/s, K Z: %.3f N;\n"
              "   tightened for the nominal: z in [%.4f, %.4f] m, F in [%.3f, %.3f] N\n",
              r.d_bound, r.mrpi_s, r.z_tube, r.v_tube, r.f_tube, kZMin + r.z_tube, kZMax - r.z_tube,
              kFMin + r.f_tube, kFMax - r.f_tube);
  {
    Csv d(out, "tube_design.csv", "key,value");
    if (d.f) {
      std::fprintf(d.f, "z_min,%.6f\nz_max,%.6f\nvz_max,%.6f\nF_min,%.6f\nF_max,%.6f\nz_tube,%.6f\nvz_tube,%.6f\n"
                        "F_tube,%.6f\nD,%.6f\nwind_z,%.6f\nmg,%.6f\n",
                   kZMin, kZMax, kVzMax, kFMin, kFMax, r.z_tube, r.v_tube, r.f_tube, r.d_bound, kWindZ, mg);
    }
  }

  // Inner loop: the hover LQR at 100 Hz, its collective thrust replaced by the tube's.
  const auto inner = hover_lqr(kInnerDt);
  const Eigen::Matrix4d mix = quad.mixer(), mix_inv = mix.inverse();
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> U(-1, 1), hold(0.02, 0.5);
  Csv csv(out, "tube_altitude.csv",
          "t,z,vz,z_nom,vz_nom,zref,F,F_nom,wind_x,wind_y,wind_z,x,y,roll,pitch,yaw,T1,T2,T3,T4,tube_us");
  const int inner_ticks = int(std::lround(seconds / kInnerDt)), per_tube = int(std::lround(kTubeDt / kInnerDt));
  const int substeps = 5;
  // Plant: the model with the wind as its external force (Quadrotor::external_force), RK4.
  rtoc::Rk4<Quad> plant(quad, kInnerDt / substeps);
  State x_next = State::Zero();
  for (int run = 0; run < runs; ++run) {
    const int policy = run % 3;  // 0 random vertices, 1 uniform noise, 2 adversarial (towards the nearer bound)
    State x = quad.hover_state(V3(0, 0, 1.0));
    tubes[0].reset();
    tubes[1].reset();
    int phase = 0;
    double f_cmd = mg, f_nom = mg, tube_us = 0, next_switch = 0;
    V3 wind = V3::Zero();
    ++r.runs;
    for (int i = 0; i < inner_ticks; ++i) {
      const double t = i * kInnerDt;
      const int ph = t < seconds / 2 ? 0 : 1;
      if (ph != phase) {
        phase = ph;
        tubes[phase].reset();
      }
      auto& tube = tubes[phase];
      if (i % per_tube == 0) {
        const Eigen::Vector2d e(x(2) - zref[phase], x(9));
        const auto t0 = Clock::now();
        const rtoc::Status st = tube.step(e);
        const std::int64_t ns = elapsed_ns(t0);
        lat.record(std::uint64_t(ns));
        tube_us = double(ns) * 1e-3;
        ++r.steps;
        r.fails += st != rtoc::Status::Success;
        r.retries += tube.info().retried;
        r.fallbacks += tube.info().fallback;
        r.qp_total += tube.info().qp_iterations;
        r.qp_max = std::max(r.qp_max, tube.info().qp_iterations);
        f_cmd = mg + tube.u()(0);
        f_nom = mg + tube.u()(0) - (tube.gain() * (e - tube.nominal_state()))(0);
        r.min_f = std::min(r.min_f, f_cmd);
        r.max_f = std::max(r.max_f, f_cmd);
        r.f_violations += f_cmd < kFMin - 1e-9 || f_cmd > kFMax + 1e-9;
      }
      // Wind: a new value every 10 ms (held over the RK4 sub-steps).
      if (policy == 0) {
        if (t >= next_switch) {
          wind = V3(U(rng) > 0 ? kWindXY : -kWindXY, U(rng) > 0 ? kWindXY : -kWindXY, U(rng) > 0 ? kWindZ : -kWindZ);
          next_switch = t + hold(rng);
        }
      } else if (policy == 1) {
        wind = V3(kWindXY * U(rng), kWindXY * U(rng), kWindZ * U(rng));
      } else {
        wind = V3(kWindXY * std::sin(2 * kPi * 0.5 * t), kWindXY * std::cos(2 * kPi * 0.3 * t),
                  x(2) > zref[phase] ? kWindZ : -kWindZ);
      }
      // Attitude and horizontal position: LQR about hover at (0, 0, z) (its z rows drop out).
      Eigen::Matrix<double, 12, 1> dx = Eigen::Matrix<double, 12, 1>::Zero();
      Manifold::difference(quad.hover_state(V3(0, 0, x(2))), x, dx);
      const U4 u_lqr = quad.hover_input() - inner.K * dx;
      Eigen::Vector4d wrench = mix * u_lqr;
      wrench(0) = f_cmd;
      U4 u = mix_inv * wrench;
      if ((u.array() < 0).any() || (u.array() > kTMax).any()) {
        ++r.saturations;
        u = u.cwiseMax(0.0).cwiseMin(kTMax);
      }
      if (run == 0 && csv.f) {
        const V3 ang = rpy(x);
        const Eigen::Vector2d xb = tube.nominal_state();
        std::fprintf(csv.f,
                     "%.3f,%.6f,%.6f,%.6f,%.6f,%.3f,%.5f,%.5f,%.4f,%.4f,%.4f,%.6f,%.6f,%.6f,%.6f,%.6f,"
                     "%.5f,%.5f,%.5f,%.5f,%.3f\n",
                     t, x(2), x(9), zref[phase] + xb(0), xb(1), zref[phase], u.sum(), f_nom, wind(0), wind(1), wind(2),
                     x(0), x(1), ang(0), ang(1), ang(2), u(0), u(1), u(2), u(3), i % per_tube == 0 ? tube_us : 0.0);
      }
      for (int s = 0; s < substeps; ++s) {
        plant.model().external_force = wind;
        if (plant.step(x, u, x_next) != rtoc::Status::Success) ++r.plant_failures;
        x = x_next;
        r.min_z = std::min(r.min_z, x(2));
        r.max_z = std::max(r.max_z, x(2));
        r.max_vz = std::max(r.max_vz, std::abs(x(9)));
        r.max_tilt = std::max(r.max_tilt, tilt(x));
        r.z_violations += x(2) < kZMin || x(2) > kZMax;
        r.v_violations += std::abs(x(9)) > kVzMax;
        r.tilt_exceeded += tilt(x) > kTiltMax;
      }
    }
  }
  return r;
}

// ------------------------------------------------------------------ summary
std::string flight_summary(const FlightResult& f, int phase) {
  if (!f.plant_ok) return "plant integration failed";
  if (phase == 0)
    return strf("|p - (2, 1, 1.5)| = %.1e m after 4 s, %ld fallback ticks", f.setpoint_error, f.fallback[0]);
  return strf("RMS %.2f cm, max %.2f cm over one 8 s lap, %ld fallback ticks", 100 * f.rms, 100 * f.max_error,
              f.fallback[1]);
}

}  // namespace

int main(int argc, char** argv) {
  const Options opt = rtoc_examples::parse_demo_options(argc, argv, "quadrotor_out");
  std::vector<Row> rows(7);
  const auto lqr = hover_lqr(kDt);
  if (lqr.status != rtoc::Status::Success) {
    std::printf("hover LQR: %s\n", rtoc::to_string(lqr.status));
    return 1;
  }

  // 1-2. NMPC setpoint and figure-eight on the RK4 plant.
  progress("1/5 RTI-NMPC (N = 20, dt = 0.05) hover (0, 0, 1) -> (2, 1, 1.5), RK4 plant with 5 ms sub-steps");
  {
    RtocPlant plant(5e-3);
    Csv c1(opt.out, "setpoint.csv", kFlightHeader);
    Csv c2(opt.out, "eight.csv", kFlightHeader);
    progress("2/5 then one lap of the figure-eight (8 s) from time-varying references");
    const FlightResult f =
        fly_setpoint_and_eight(plant, lqr.K, opt.budget_ns, c1, c2, rows[0].latency, rows[1].latency);
    rows[0].stage = "1 NMPC setpoint";
    rows[0].pass = f.plant_ok && f.setpoint_error < 0.05 && f.fallback[0] == 0;
    rows[0].iterations = qp_column(f.qp_total[0], f.ticks[0], f.qp_max[0]);
    rows[0].result = flight_summary(f, 0) + " (limits 0.05 m, 0)";
    rows[1].stage = "2 NMPC figure-eight";
    rows[1].pass = f.plant_ok && f.rms < 0.10 && f.fallback[1] == 0;
    rows[1].iterations = qp_column(f.qp_total[1], f.ticks[1], f.qp_max[1]);
    rows[1].result = flight_summary(f, 1) + " (limits 10 cm RMS, 0)";
  }

  // 3. Obstacles.
  const int sphere_runs = opt.short_mode ? 4 : 60, pillar_runs = opt.short_mode ? 2 : 20;
  std::printf("-- 3/5 obstacles on the line (0, y0, 1) -> (4, y0, 1): (a) CBF-QP (HOCBF, 500 Hz) lifts the\n"
              "   vehicle over a ball centred below the line (%d runs + 1 unfiltered); (b) NMPC path constraint\n"
              "   around a pillar, CBF filter as the net (%d runs); RK4 plant with 1 ms sub-steps\n",
              sphere_runs, pillar_runs);
  std::fflush(stdout);
  V3 ball_c = V3::Zero();
  double ball_r = 0, pillar_r = 0, unfiltered = 0;
  PillarConstraint pillar;
  {
    Row& row = rows[2];
    row.stage = "3a CBF-QP lifts over a ball";
    const ObstacleSummary s = sphere_stage(sphere_runs, lqr.K, opt.budget_ns, opt.out, row, unfiltered, ball_c, ball_r);
    row.pass = s.plant_ok && s.min_h >= -1e-9 && s.not_success == 0 && s.max_final_error < 0.1;
    row.iterations = strf("QP max %d", s.filter_qp_max);
    row.result = strf("min h = %.2e m^2 over %ld runs (%ld ticks), filter active on %ld ticks (%.1f %%), %ld not "
                      "Success; highest z %.2f m; unfiltered min h = %.2f m^2; goal within %.1e m; %ld fallback ticks",
                      s.min_h, s.runs, s.ticks, s.intervened,
                      100.0 * double(s.intervened) / double(std::max(1L, s.ticks)), s.not_success, s.max_z, unfiltered,
                      s.max_final_error, s.fallback_ticks);
  }
  {
    Row& row = rows[3];
    row.stage = "3b NMPC path constr. + CBF net";
    const ObstacleSummary s = pillar_stage(pillar_runs, lqr.K, opt.budget_ns, opt.out, row, pillar, pillar_r);
    row.pass = s.plant_ok && s.min_h >= -1e-9 && s.max_final_error < 0.1 && s.fallback_ticks == 0;
    row.iterations = qp_column(s.qp_total, s.mpc_ticks, s.qp_max);
    row.result = strf("min h = %.3f m^2 (pillar r = %.1f m, NMPC keeps %.1f m) over %ld runs; net active on %ld of %ld "
                      "ticks, infeasible on %ld; goal within %.1e m; %ld fallback ticks",
                      s.min_h, pillar_r, pillar.radius, s.runs, s.intervened, s.ticks, s.not_success,
                      s.max_final_error, s.fallback_ticks);
  }
  {
    Csv c(opt.out, "obstacles.csv", "kind,cx,cy,cz,r,r_mpc");
    if (c.f) {
      std::fprintf(c.f, "ball,%.6f,%.6f,%.6f,%.6f,\n", ball_c(0), ball_c(1), ball_c(2), ball_r);
      std::fprintf(c.f, "pillar,%.6f,%.6f,,%.6f,%.6f\n", pillar.cx, pillar.cy, pillar_r, pillar.radius);
    }
  }

  // 4. Tube MPC altitude.
  const int tube_runs = opt.short_mode ? 3 : 30;
  std::printf("-- 4/5 tube MPC on the altitude (20 Hz, N = 20) under vertical wind |F_w| <= %.1f N (+ %.1f N lateral), "
              "z in [%.1f, %.1f] m,\n   |vz| <= %.1f m/s, F in [%.0f, %.0f] N; attitude by the hover LQR at 100 Hz; "
              "%d runs of 12 s (set-points %.2f m, %.2f m)\n",
              kWindZ, kWindXY, kZMin, kZMax, kVzMax, kFMin, kFMax, tube_runs, kZRef[0], kZRef[1]);
  std::fflush(stdout);
  {
    Row& row = rows[4];
    row.stage = "4 tube MPC altitude (wind)";
    const TubeResult t = tube_stage(tube_runs, 12.0, opt.out, row.latency);
    const long violations = t.z_violations + t.v_violations + t.f_violations;
    row.pass = t.design == rtoc::Status::Success && t.setup == rtoc::Status::Success && t.fails == 0 &&
               violations == 0 && t.saturations == 0 && t.tilt_exceeded == 0 &&
               t.plant_failures == 0;
    row.iterations = qp_column(t.qp_total, t.steps, t.qp_max);
    if (t.design != rtoc::Status::Success || t.setup != rtoc::Status::Success)
      row.result = strf("design %s, setup %s", rtoc::to_string(t.design), rtoc::to_string(t.setup));
    else
      row.result = strf("%ld runs, %ld steps: %ld not Success (%ld retries); violations z %ld, vz %ld, F %ld, "
                        "saturated %ld; z in [%.3f, %.3f] m (bounds [%.1f, %.1f]), max|vz| %.2f, F in [%.1f, %.1f] N, "
                        "max tilt %.3f rad (allowance %.2f)",
                        t.runs, t.steps, t.fails, t.retries, t.z_violations, t.v_violations, t.f_violations,
                        t.saturations, t.min_z, t.max_z, kZMin, kZMax, t.max_vz, t.min_f, t.max_f, t.max_tilt,
                        kTiltMax);
  }

  // 5. MuJoCo.
  rows[5].stage = "5a MuJoCo setpoint (+10 % m, wind)";
  rows[6].stage = "5b MuJoCo figure-eight";
#if RTOC_HAVE_MUJOCO
  {
    const std::string mjcf = opt.mjcf.empty() ? std::string(RTOC_QUADROTOR_MJCF) : opt.mjcf;
    progress("5/5 stages 1-2 against MuJoCo (semi-implicit Euler, 2 ms, ZOH over 50 ms): body mass 1.65 kg instead\n"
             "   of 1.5, constant wind (0.3, -0.2, 0) N; the NMPC's model unchanged");
    MujocoPlant plant;
    if (!plant.load(mjcf, 1.1, V3(0.3, -0.2, 0))) {
      rows[5].result = rows[6].result = "MuJoCo model could not be loaded";
    } else {
      Csv c1(opt.out, "mujoco_setpoint.csv", kFlightHeader);
      Csv c2(opt.out, "mujoco_eight.csv", kFlightHeader);
      const FlightResult f =
          fly_setpoint_and_eight(plant, lqr.K, opt.budget_ns, c1, c2, rows[5].latency, rows[6].latency);
      rows[5].pass = f.plant_ok && f.setpoint_error < 0.10 && f.fallback[0] == 0;
      rows[5].iterations = qp_column(f.qp_total[0], f.ticks[0], f.qp_max[0]);
      rows[5].result = flight_summary(f, 0) + " (limits 0.10 m, 0)";
      rows[6].pass = f.plant_ok && f.rms < 0.15 && f.fallback[1] == 0;
      rows[6].iterations = qp_column(f.qp_total[1], f.ticks[1], f.qp_max[1]);
      rows[6].result = flight_summary(f, 1) + " (limits 15 cm RMS, 0)";
    }
  }
#else
  progress("5/5 MuJoCo plant: skipped (built without MuJoCo; install libmujoco-dev and reconfigure)");
  rows[5].ran = rows[6].ran = false;
  rows[5].result = rows[6].result = "skipped: built without MuJoCo";
#endif

  rtoc_examples::print_table(rows, 34,
                             "(latency: NMPC feedback (QP) for 1, 2, 3b and 5; one CbfQpFilter::filter() call for "
                             "3a; one TubeMpc::step() for 4)");
  const bool ok = rtoc_examples::all_passed(rows);
  std::printf("\nCSV in %s/; plots: scripts/plot_quadrotor.py %s\nquadrotor demo: %s\n", opt.out.c_str(),
              opt.out.c_str(), ok ? "OK" : "FAILED");
  return ok ? 0 : 1;
}
