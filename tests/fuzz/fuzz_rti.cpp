// libFuzzer target: rtoc::RtiNmpc::feedback (real-time iteration) on the cart-pole
// reference problem (rtoc::reference::cartpole_ocp, RK4, dt = 0.05), N = 20, decoded by
// FuzzInput.
//
// Input layout: reference state and input bound (possibly NaN, negative, huge), QP
// settings (iteration cap, warm start, tolerances; occasionally out of range), optional
// hard or soft cart-position bounds, the initial guess, then one to five ticks. Each tick
// may update the stage / terminal reference or the input bound (hostile values), then
// runs prepare() + feedback(x), step(x) or feedback(x) without prepare(), with a state x
// drawn by FuzzInput::number (NaN, Inf, huge, denormal, raw bits), and may shift().
//
// Invariants:
//   - initialize() is InvalidInput exactly for a non-finite guess; prepare() never
//     changes the plan and is InvalidInput for a non-finite reference, a NaN or crossed
//     bound or bad settings;
//   - feedback()/step(): the status is Success or a status the QP solver documents, or
//     InvalidInput (no prepare(), non-finite x); qp_iterations <= the QP cap;
//   - Success: the QP solution passes check_ocp_qp_success (ocp_qp_check.hpp) on the
//     prepared QP; the new plan is exactly x̄_0 = x, x̄_k + dx_k, ū_k + du_k, finite, and
//     within the input bounds up to the QP's inequality tolerance -- the bounds in force
//     at the prepare() that built the QP (a bound changed between prepare() and feedback()
//     takes effect at the next prepare(), as RtiNmpc documents); prepared() is false;
//   - any other status: the plan (x̄, ū) bit for bit as before the call.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "fuzz_check.hpp"
#include "fuzz_input.hpp"
#include "ocp_qp_check.hpp"
#include "rtoc/nmpc/reference_problems.hpp"
#include "rtoc/nmpc/rti_nmpc.hpp"

namespace {

using Eigen::Index;
using rtoc::Status;
using rtoc_fuzz::FuzzInput;
using rtoc_fuzz::kEps;
using rtoc_fuzz::kInf;
using Ocp = rtoc::reference::CartPoleOcp<double>;
constexpr int kN = 20;
using Mpc = rtoc::RtiNmpc<Ocp, kN>;
using State = Ocp::State;
using Input = Ocp::Input;

struct Plan {
  std::vector<State> x;
  std::vector<Input> u;
  static Plan of(const Mpc& m) {
    Plan p;
    for (int k = 0; k <= kN; ++k) p.x.push_back(m.x(k));
    for (int k = 0; k < kN; ++k) p.u.push_back(m.u(k));
    return p;
  }
  bool same_as(const Mpc& m) const {
    for (int k = 0; k <= kN; ++k)
      if (!rtoc_fuzz::same_bits(x[size_t(k)], m.x(k))) return false;
    for (int k = 0; k < kN; ++k)
      if (!rtoc_fuzz::same_bits(u[size_t(k)], m.u(k))) return false;
    return true;
  }
};

struct Harness {
  FuzzInput& in;
  bool hostile;
  Mpc& mpc;
  Input prepared_lbu = Input::Zero(), prepared_ubu = Input::Zero();  // bounds of the prepared QP

  double num(double lo, double hi) { return hostile ? in.number(lo, hi) : in.nice(lo, hi); }

  // Data that makes prepare() InvalidInput (OcpQp-independent recomputation).
  bool ocp_invalid() const {
    const Ocp& o = mpc.ocp();
    const auto& c = o.cost;
    if (!rtoc_fuzz::finite(c.reference(0)) || !rtoc_fuzz::finite(c.terminal_reference())) return true;
    auto crossed = [](const auto& lo, const auto& hi) {
      for (Index i = 0; i < lo.size(); ++i)
        if (!(lo(i) <= hi(i)) || lo(i) == kInf || hi(i) == -kInf) return true;
      return false;
    };
    return crossed(o.lbu, o.ubu) || crossed(o.lbx, o.ubx) || crossed(o.lbx_terminal, o.ubx_terminal);
  }

  void prepare() {
    const Plan before = Plan::of(mpc);
    const Status s = mpc.prepare();
    FUZZ_CHECK(rtoc_fuzz::status_in(s, {Status::Success, Status::InvalidInput, Status::NumericalFailure}),
               "prepare: undocumented status %s", rtoc_fuzz::name(s));
    FUZZ_CHECK(before.same_as(mpc), "prepare changed the plan");
    if (ocp_invalid()) FUZZ_CHECK(s == Status::InvalidInput, "prepare: %s on invalid data", rtoc_fuzz::name(s));
    FUZZ_CHECK(mpc.prepared() == (s == Status::Success), "prepared() inconsistent with %s", rtoc_fuzz::name(s));
    if (s == Status::Success) {
      prepared_lbu = mpc.ocp().lbu;
      prepared_ubu = mpc.ocp().ubu;
    }
  }

  void feedback(const State& x, bool monolithic) {
    const Plan before = Plan::of(mpc);
    const bool was_prepared = mpc.prepared();
    // step() prepares with the bounds in force now, but only for a finite measurement: it
    // rejects a non-finite one before prepare(), and an earlier preparation stays in force.
    if (monolithic && rtoc_fuzz::finite(x)) {
      prepared_lbu = mpc.ocp().lbu;
      prepared_ubu = mpc.ocp().ubu;
    }
    const auto& info = monolithic ? mpc.step(x) : mpc.feedback(x);
    const Status s = info.status;
    if (rtoc_fuzz::dump_enabled())
      std::fprintf(stderr, "%s x = [%g %g %g %g] -> %s (QP %s, %d iterations)\n", monolithic ? "step" : "feedback",
                   x(0), x(1), x(2), x(3), rtoc_fuzz::name(s), rtoc_fuzz::name(info.qp_status), info.qp_iterations);
    FUZZ_CHECK(rtoc_fuzz::status_in(s, {Status::Success, Status::MaxIterations, Status::MinStepReached,
                                        Status::NotPositiveDefinite, Status::Infeasible, Status::InvalidInput,
                                        Status::NumericalFailure}),
               "undocumented status %s", rtoc_fuzz::name(s));
    if ((!monolithic && !was_prepared) || !rtoc_fuzz::finite(x))
      FUZZ_CHECK(s == Status::InvalidInput, "status %s without prepare() or for a non-finite state",
                 rtoc_fuzz::name(s));
    if (monolithic && !rtoc_fuzz::finite(x))
      FUZZ_CHECK(mpc.prepared() == was_prepared, "step() with a non-finite state changed prepared()");
    if (s != Status::Success) {
      FUZZ_CHECK(before.same_as(mpc), "status %s changed the plan", rtoc_fuzz::name(s));
      return;
    }
    const auto& qs = mpc.qp_solver();
    FUZZ_CHECK(info.qp_iterations <= qs.settings().max_iterations && info.sqp_iterations == 1,
               "%d QP iterations (cap %d), %d SQP iterations", info.qp_iterations, qs.settings().max_iterations,
               info.sqp_iterations);
    FUZZ_CHECK(!mpc.prepared(), "still prepared after a successful feedback");
    rtoc_fuzz::check_ocp_qp_success(mpc.qp(), qs, "RtiNmpc QP");
    const rtoc_fuzz::OcpScales sc = rtoc_fuzz::ocp_scales(mpc.qp());
    const double tol_i = qs.settings().tol_inequality * sc.ineq;
    const Input lbu = prepared_lbu, ubu = prepared_ubu;
    FUZZ_CHECK((mpc.x(0).array() == x.array()).all(), "x̄_0 is not the measured state");
    for (int k = 0; k <= kN; ++k) {
      const State xk = before.x[size_t(k)] + qs.x(k);
      FUZZ_CHECK(rtoc_fuzz::finite(mpc.x(k)), "Success with a non-finite planned state %d", k);
      if (k > 0) FUZZ_CHECK(rtoc_fuzz::same_bits(mpc.x(k), xk), "x̄_%d is not x̄_%d + dx_%d", k, k, k);
      if (k == kN) break;
      const Input uk = before.u[size_t(k)] + qs.u(k);
      FUZZ_CHECK(rtoc_fuzz::finite(mpc.u(k)), "Success with a non-finite planned input %d", k);
      FUZZ_CHECK(rtoc_fuzz::same_bits(mpc.u(k), uk), "ū_%d is not ū_%d + du_%d", k, k, k);
      const double al = 4 * kEps * (std::fabs(before.u[size_t(k)](0)) + std::fabs(qs.u(k)(0)));
      FUZZ_CHECK(uk(0) >= lbu(0) - tol_i - al - 4 * kEps * std::fabs(lbu(0)) &&
                     uk(0) <= ubu(0) + tol_i + al + 4 * kEps * std::fabs(ubu(0)),
                 "ū_%d = %.17g outside [%g, %g] beyond the QP tolerance %.3e", k, uk(0), lbu(0), ubu(0), tol_i);
    }
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzInput in(data, size);
  const bool hostile = in.flag(25);
  auto num = [&](double lo, double hi) { return hostile ? in.number(lo, hi) : in.nice(lo, hi); };
  State xref;
  for (Index i = 0; i < 4; ++i) xref(i) = in.nice(-3.5, 3.5);
  const double u_max = in.flag(90) ? in.nice(0.1, 20) : in.number(-1, 20);
  Ocp ocp = rtoc::reference::cartpole_ocp<double>(xref, u_max);
  if (in.flag(20)) {
    // Cart position bounds at k >= 1, hard or soft.
    const double p = in.nice(0.1, 3);
    ocp.lbx(0) = ocp.lbx_terminal(0) = -p;
    ocp.ubx(0) = ocp.ubx_terminal(0) = p;
    if (in.flag()) ocp.soft_l1_x(0) = in.nice(0, 1e3);
    if (in.flag()) ocp.soft_l2_x(0) = in.nice(0, 1e3);
  }
  rtoc::RtiNmpcSettings<double> st;
  st.qp.max_iterations = in.integer(1, 50);
  st.qp.warm_start = rtoc::OcpQpWarmStart(in.integer(0, 2));
  if (in.flag(20)) {
    const double tol = std::pow(10.0, -double(in.integer(4, 12)));
    st.qp.tol_stationarity = st.qp.tol_equality = st.qp.tol_inequality = st.qp.tol_complementarity = tol;
  }
  if (in.flag(3)) st.qp.mu0 = in.number(-1, 10);
  Mpc mpc(ocp, st);
  Harness h{in, hostile, mpc};

  State xg;
  for (Index i = 0; i < 4; ++i) xg(i) = num(-3, 3);
  Input ug(num(-5, 5));
  const Status is = mpc.initialize(xg, ug);
  FUZZ_CHECK((is == Status::Success) == (rtoc_fuzz::finite(xg) && rtoc_fuzz::finite(ug)),
             "initialize returned %s", rtoc_fuzz::name(is));

  const int ticks = in.integer(1, 5);
  for (int t = 0; t < ticks; ++t) {
    const std::uint8_t what = in.byte();
    if (what & 1) {
      Eigen::Matrix<double, 5, 1> y;
      for (Index i = 0; i < 5; ++i) y(i) = i < 4 ? num(-3.5, 3.5) : 0.0;
      mpc.ocp().cost.set_reference(0, y);
      mpc.ocp().cost.set_terminal_reference(y.head<4>());
    }
    if (what & 2) {
      const double m = in.flag(80) ? in.nice(0.1, 20) : in.number(-1, 20);
      mpc.ocp().lbu(0) = -m;
      mpc.ocp().ubu(0) = m;
    }
    State x;
    for (Index i = 0; i < 4; ++i) x(i) = in.flag(85) ? in.nice(-4, 4) : in.number(-4, 4);
    const int mode = (what >> 2) & 7;
    if (mode < 5) {
      h.prepare();
      h.feedback(x, false);
    } else if (mode < 7) {
      h.feedback(x, true);
    } else {
      h.feedback(x, false);  // possibly without prepare()
    }
    if (what & 32) mpc.shift();
  }
  return 0;
}
