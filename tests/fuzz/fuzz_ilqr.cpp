// libFuzzer target: rtoc::IlqrSolver (iLQR / box-DDP / FDDP) on the cart-pole, N = 10,
// RK4, quadratic tracking cost, decoded by FuzzInput.
//
// Input layout: dt, settings (iteration cap 0..15, regularisation mode, lambda and line
// search parameters, occasionally out of range), a "hostile" flag (weights, references,
// bounds, x0 and guesses from FuzzInput::number: NaN, Inf, huge, denormal, raw bits),
// Q, R, Qf (diagonal or M'M), references (constant or time-varying), the input box,
// x0 and the control guess; then a second solve on the same solver: FDDP from a state
// guess, or a warm start from the last solution after a new x0 / reference. The last byte
// selects the second-order backward pass (DynamicsHessian::FiniteDifference, Exact) for 1 in
// 4 each.
//
// Invariants after every solve:
//   - the status is one of those solve() documents; iterations <= max_iterations;
//     NaN/Inf in x0, a guess, a reference or a weight, a NaN or crossed bound, or bad
//     settings give InvalidInput;
//   - Success: states() and inputs() finite; x_0 = x0; x_{k+1} = F(x_k, u_k) exactly
//     (same integrator); lower <= u_k <= upper; gap_norm = 0; info.cost equals the
//     cost of (states, inputs) up to rounding; expected_reduction <= tolerance (1 + |J|);
//     feedforward and gains finite;
//   - any other status: states(), inputs(), feedforward(), feedback_gains() bit for bit
//     as before the call, finite.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "fuzz_check.hpp"
#include "fuzz_input.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/ddp/ilqr.hpp"
#include "rtoc/ddp/problem.hpp"
#include "rtoc/ddp/quadratic_cost.hpp"
#include "rtoc/models/cartpole.hpp"

namespace {

using Eigen::Index;
using rtoc::Status;
using rtoc_fuzz::FuzzInput;
using rtoc_fuzz::kInf;
using Model = rtoc::models::CartPole<double>;
using Integrator = rtoc::Rk4<Model>;
using Cost = rtoc::QuadraticTrackingCost<double, 4, 1>;
using Problem = rtoc::DdpProblem<Integrator, Cost>;
constexpr int kN = 10;
using Solver = rtoc::IlqrSolver<Problem, kN>;
using State = Model::State;
using Input = Model::Input;
using Mat4 = Eigen::Matrix4d;
using Mat1 = Eigen::Matrix<double, 1, 1>;

struct Decoder {
  FuzzInput& in;
  bool hostile;
  double num(double lo, double hi) { return hostile ? in.number(lo, hi) : in.nice(lo, hi); }
  template <typename D>
  void fill(Eigen::DenseBase<D>& m, double lo, double hi) {
    for (Index j = 0; j < m.cols(); ++j)
      for (Index i = 0; i < m.rows(); ++i) m(i, j) = num(lo, hi);
  }
  template <typename M>
  void weight(M& w, double lo, double hi) {
    if (in.flag(70)) {
      w.setZero();
      for (Index i = 0; i < w.rows(); ++i) w(i, i) = num(lo, hi);
    } else {
      M f;
      fill(f, -2, 2);
      w = f.transpose() * f;
    }
  }
};

struct Copy {
  std::vector<State> xs;
  std::vector<Input> us, kf;
  std::vector<Solver::GainMat> kb;
  static Copy of(const Solver& s) { return {s.states(), s.inputs(), s.feedforward(), s.feedback_gains()}; }
  bool unchanged_in(const Solver& s) const {
    for (int k = 0; k <= kN; ++k)
      if (!rtoc_fuzz::same_bits(xs[size_t(k)], s.states()[size_t(k)]) || !rtoc_fuzz::finite(xs[size_t(k)]))
        return false;
    for (int k = 0; k < kN; ++k) {
      const size_t i = size_t(k);
      if (!rtoc_fuzz::same_bits(us[i], s.inputs()[i]) || !rtoc_fuzz::same_bits(kf[i], s.feedforward()[i]) ||
          !rtoc_fuzz::same_bits(kb[i], s.feedback_gains()[i]) || !rtoc_fuzz::finite(us[i]))
        return false;
    }
    return true;
  }
};

bool cost_finite(const Cost& c) {
  if (!rtoc_fuzz::finite(c.q()) || !rtoc_fuzz::finite(c.r()) || !rtoc_fuzz::finite(c.qf())) return false;
  for (int k = 0; k <= kN; ++k)
    if (!rtoc_fuzz::finite(c.state_reference(k))) return false;
  for (int k = 0; k < kN; ++k)
    if (!rtoc_fuzz::finite(c.input_reference(k))) return false;
  return true;
}

void check(Solver& solver, const State& x0, const std::vector<State>* xs_guess, const std::vector<Input>* us_guess) {
  const Copy before = Copy::of(solver);
  const Problem& pr = solver.problem();
  const auto& info = xs_guess ? solver.solve(x0, *xs_guess, *us_guess)
                              : (us_guess ? solver.solve(x0, *us_guess) : solver.solve(x0));
  const Status s = info.status;
  if (rtoc_fuzz::dump_enabled())
    std::fprintf(stderr, "-> %s, %d iterations, %d backward passes, cost %.6g, lambda %g\n", rtoc_fuzz::name(s),
                 info.iterations, info.backward_passes, info.cost, info.lambda);
  FUZZ_CHECK(rtoc_fuzz::status_in(s, {Status::Success, Status::MaxIterations, Status::MinStepReached,
                                      Status::NotPositiveDefinite, Status::NumericalFailure, Status::InvalidInput}),
             "undocumented status %s", rtoc_fuzz::name(s));
  const bool settings_bad = solver.settings().validate() != Status::Success;
  if (!settings_bad)
    FUZZ_CHECK(info.iterations <= solver.settings().max_iterations, "%d iterations > cap %d", info.iterations,
               solver.settings().max_iterations);
  bool bad = settings_bad || !rtoc_fuzz::finite(x0) || !cost_finite(pr.cost) ||
             !rtoc::bounds_ordered(pr.lower, pr.upper);
  const std::vector<Input>& ug = us_guess ? *us_guess : before.us;
  for (const Input& u : ug) bad = bad || !rtoc_fuzz::finite(u);
  if (xs_guess)
    for (const State& x : *xs_guess) bad = bad || !rtoc_fuzz::finite(x);
  if (bad) FUZZ_CHECK(s == Status::InvalidInput, "status %s for invalid data", rtoc_fuzz::name(s));
  if (s != Status::Success) {
    FUZZ_CHECK(before.unchanged_in(solver), "status %s changed the stored solution", rtoc_fuzz::name(s));
    return;
  }
  const auto& xs = solver.states();
  const auto& us = solver.inputs();
  FUZZ_CHECK((xs[0].array() == x0.array()).all(), "x_0 differs from x0");
  Integrator integ = pr.integrator;
  State xn;
  for (int k = 0; k < kN; ++k) {
    const size_t i = size_t(k);
    FUZZ_CHECK(rtoc_fuzz::finite(xs[i]) && rtoc_fuzz::finite(us[i]), "non-finite solution at stage %d", k);
    FUZZ_CHECK(rtoc_fuzz::finite(solver.feedforward()[i]) && rtoc_fuzz::finite(solver.feedback_gains()[i]),
               "non-finite gains at stage %d", k);
    FUZZ_CHECK(us[i](0) >= pr.lower(0) && us[i](0) <= pr.upper(0), "u_%d = %g outside [%g, %g]", k, us[i](0),
               pr.lower(0), pr.upper(0));
    FUZZ_CHECK(integ.step(xs[i], us[i], xn) == Status::Success, "the solution's rollout fails at stage %d", k);
    FUZZ_CHECK((xn.array() == xs[i + 1].array()).all(), "x_%d != F(x_%d, u_%d)", k + 1, k, k);
  }
  FUZZ_CHECK(rtoc_fuzz::finite(xs[kN]), "non-finite terminal state");
  FUZZ_CHECK(info.gap_norm == 0, "Success with gap %g", info.gap_norm);
  const double j = solver.evaluate_cost(xs, us);
  double jabs = 0;  // cost of the absolute deviations: the rounding scale of both evaluations
  // Products W_ij dx_j below DBL_MIN are rounded on the subnormal grid (absolute error up to
  // 2^-1075 each), which the other factor dx_i then scales: seen with Q_03 = 2^-1074, |dx_3|
  // ~ 10 and |dx_0| ~ 1e150, the two evaluations (dx'(Q dx) and 0.5 dx'(2 Q dx)) 5 % apart
  // at a cost of 5e-173. nx terms per row.
  double jsub = 0;
  for (int k = 0; k <= kN; ++k) {
    const State dx = (xs[size_t(k)] - pr.cost.state_reference(k)).cwiseAbs();
    jabs += dx.dot((k < kN ? pr.cost.q() : pr.cost.qf()).cwiseAbs() * dx);
    jsub += dx.sum() * double(dx.size());
    if (k < kN) {
      const Input du = (us[size_t(k)] - pr.cost.input_reference(k)).cwiseAbs();
      jabs += du.dot(pr.cost.r().cwiseAbs() * du);
      jsub += du.sum() * double(du.size());
    }
  }
  jsub *= 2 * std::numeric_limits<double>::denorm_min();
  if (std::isfinite(jabs) && std::isfinite(jsub))
    FUZZ_CHECK(std::fabs(info.cost - j) <= 1e-12 * jabs + jsub + 1e-300,
               "info.cost %.17g, cost of the solution %.17g", info.cost, j);
  FUZZ_CHECK(info.expected_reduction <= solver.settings().tolerance * (1 + std::fabs(info.cost)),
             "Success with expected reduction %.3e", info.expected_reduction);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzInput in(data, size);
  const double dt = in.nice(0.005, 0.1);
  rtoc::IlqrSettings<double> st;
  st.max_iterations = in.integer(0, 15);
  if (in.flag(30)) st.regularization = rtoc::RegularizationMode::ValueHessian;
  if (in.flag(20)) st.lambda_init = in.nice(0, 1);
  if (in.flag(20)) st.alpha_min = in.nice(1e-3, 1);
  if (in.flag(3)) st.tolerance = in.number(0, 1e-6);
  if (in.flag(3)) st.armijo = in.number(0, 1);
  // The second-order backward pass for one input in four each (differences, exact), chosen
  // by the last byte so that the decoding of everything else (and of the committed corpus)
  // stays as it was.
  if (size > 0 && (data[size - 1] & 3) == 3) st.dynamics_hessian = rtoc::DynamicsHessian::FiniteDifference;
  if (size > 0 && (data[size - 1] & 3) == 2) st.dynamics_hessian = rtoc::DynamicsHessian::Exact;
  Decoder d{in, in.flag(25)};

  Mat4 q, qf;
  Mat1 r;
  d.weight(q, 0, 20);
  d.weight(r, 1e-4, 1);
  d.weight(qf, 0, 50);
  if (in.flag(5)) q(0, 3) += d.num(-1, 1);  // occasionally asymmetric
  State xref;
  d.fill(xref, -3, 3);
  Input uref;
  d.fill(uref, -5, 5);
  Cost cost(q, r, qf, xref, uref);
  if (in.flag(30)) {
    cost.make_time_varying(kN);
    for (int k = 0; k <= kN; ++k) {
      if (!in.flag(30)) continue;
      State x;
      d.fill(x, -3, 3);
      cost.set_state_reference(k, x);
      if (k < kN) {
        Input u;
        d.fill(u, -5, 5);
        cost.set_input_reference(k, u);
      }
    }
  }
  Input lower = Input::Constant(-kInf), upper = Input::Constant(kInf);
  const std::uint8_t box = in.byte();
  if (box >= 80) {
    const double c = d.num(-10, 10), w = d.num(0, 20);
    lower(0) = box < 240 ? c - w : c + w + 1;  // 240..255: crossed
    upper(0) = box < 240 ? c + w : c - w - 1;
  }
  Problem problem = rtoc::make_ddp_problem(Integrator(Model{}, dt), cost, lower, upper);
  Solver solver(problem, st);

  State x0;
  for (Index i = 0; i < 4; ++i) x0(i) = d.num(-3, 3);
  std::vector<Input> us(kN);
  for (auto& u : us) u(0) = in.flag(50) ? 0.0 : d.num(-20, 20);
  if (rtoc_fuzz::dump_enabled())
    std::fprintf(stderr, "dt %g x0 [%g %g %g %g] box [%g %g] q00 %g r %g qf00 %g\n", dt, x0(0), x0(1), x0(2), x0(3),
                 lower(0), upper(0), q(0, 0), r(0, 0), qf(0, 0));
  check(solver, x0, nullptr, &us);

  const std::uint8_t next = in.byte();
  if (next < 100) {
    // FDDP from an infeasible state guess.
    std::vector<State> xs(kN + 1);
    for (auto& x : xs)
      for (Index i = 0; i < 4; ++i) x(i) = d.num(-3, 3);
    check(solver, x0, &xs, &us);
  } else if (next < 200) {
    // Warm start after a new x0 and reference.
    for (Index i = 0; i < 4; ++i) x0(i) += 0.1 * d.num(-1, 1);
    State x;
    d.fill(x, -3, 3);
    solver.problem().cost.set_state_reference(kN, x);
    check(solver, x0, nullptr, nullptr);
  }
  return 0;
}
