// libFuzzer target: rtoc::RiccatiIpm::solve on an OcpQp with Dynamic sizes
// (N <= 6, nx <= 4, nu <= 3, ng <= 3), decoded by FuzzInput.
//
// Input layout: sizes, settings, a "hostile" flag (when set every number is drawn with
// FuzzInput::number: NaN/Inf/huge/denormal/raw bits; otherwise with nice()), the stage
// data (dynamics, cost in one of four forms, bounds of six kinds including equalities and
// crossed ones, soft penalties), x0 fixed or free, then up to two further solves on the
// same solver after a data change (new x0, gradient, bound; optional shift()) and a new
// warm-start level, by solve() or resolve() (the matrices are unchanged, as resolve()
// requires: with no inequality it reuses the kept factorisation).
//
// Invariants after every solve:
//   - the status is one of those solve() documents; iterations <= max_iterations;
//   - InvalidInput exactly when the settings are out of range or the data violates
//     OcpQp::validate() (recomputed here: NaN/Inf, crossed or +-inf-inverted bounds,
//     negative penalties, non-finite x0 when fixed, asymmetric Q or R);
//   - Success: check_ocp_qp_success (ocp_qp_check.hpp: scaled KKT residuals within the
//     tolerances, signs, x_0 = x0, objective);
//   - any other status: every solution accessor bit for bit as before the call, finite.
#include <cstddef>
#include <cstdint>

#include "fuzz_check.hpp"
#include "fuzz_input.hpp"
#include "ocp_qp_check.hpp"
#include "rtoc/core/checks.hpp"
#include "rtoc/qp/riccati_ipm.hpp"

namespace {

using rtoc::Dynamic;
using rtoc::Status;
using Eigen::Index;
using Qp = rtoc::OcpQp<double, Dynamic, Dynamic, Dynamic, Dynamic>;
using Solver = rtoc::RiccatiIpm<double, Dynamic, Dynamic, Dynamic, Dynamic>;
using rtoc_fuzz::FuzzInput;
using rtoc_fuzz::kInf;

struct Decoder {
  FuzzInput& in;
  bool hostile;
  double num(double lo, double hi) { return hostile ? in.number(lo, hi) : in.nice(lo, hi); }
  template <typename D>
  void fill(Eigen::DenseBase<D>& m, double lo, double hi) {
    for (Index j = 0; j < m.cols(); ++j)
      for (Index i = 0; i < m.rows(); ++i) m(i, j) = num(lo, hi);
  }
  // One row's bounds: none, lower, upper, both, equality or crossed (lb > ub).
  void bounds(double& lb, double& ub) {
    const std::uint8_t kind = in.byte();
    const double c = num(-5, 5), w = num(0, 5);
    lb = -kInf;
    ub = kInf;
    if (kind < 80) return;
    if (kind < 120) lb = c;
    else if (kind < 160) ub = c;
    else if (kind < 230) { lb = c - w; ub = c + w; }
    else if (kind < 250) lb = ub = c;
    else { lb = c + w + 1; ub = c - w - 1; }
  }
};

// Stage cost in one of four forms: diagonal, M'M + d I (coupled, PSD), raw symmetric
// (possibly indefinite), or M'M scaled by 10^e, e in [-8, 8].
void fill_cost(Decoder& d, Qp::Stage& s, Index nx, Index nu, bool terminal) {
  const int form = d.in.integer(0, 3);
  const Index n = nx + nu;
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n, n);
  if (form == 0) {
    for (Index i = 0; i < nx; ++i) h(i, i) = d.num(0, 10);
    for (Index i = nx; i < n; ++i) h(i, i) = d.num(1e-3, 10);
  } else if (form == 2) {
    for (Index j = 0; j < n; ++j)
      for (Index i = j; i < n; ++i) h(i, j) = h(j, i) = d.num(-5, 5);
  } else {
    Eigen::MatrixXd m(n, n);
    d.fill(m, -2, 2);
    h = m.transpose() * m;
    h.diagonal().array() += d.num(0, 1);
    if (form == 3) h *= std::pow(10.0, double(d.in.integer(-8, 8)));
  }
  s.Q = h.topLeftCorner(nx, nx);
  if (!terminal) {
    s.S = h.bottomLeftCorner(nu, nx);
    s.R = h.bottomRightCorner(nu, nu);
  }
  if (d.in.flag(10)) s.Q(0, nx - 1) += d.num(-1, 1);  // occasionally asymmetric
}

void fill_stage(Decoder& d, Qp& qp, Index k) {
  const Index nx = qp.nx(), nu = qp.nu(), ng = qp.ng(), n = qp.horizon();
  auto& s = qp[k];
  const bool term = (k == n);
  if (!term) {
    if (d.in.flag(50)) {
      s.A.setIdentity();
      for (Index j = 0; j < nx; ++j)
        for (Index i = 0; i < nx; ++i) s.A(i, j) += 0.5 * d.num(-1, 1);
    } else {
      d.fill(s.A, -2, 2);
    }
    d.fill(s.B, -2, 2);
    if (d.in.flag(30)) d.fill(s.b, -1, 1);
    d.fill(s.r, -10, 10);
    for (Index i = 0; i < nu; ++i) d.bounds(s.lbu(i), s.ubu(i));
    if (ng > 0) d.fill(s.D, -2, 2);
  }
  fill_cost(d, s, nx, nu, term);
  d.fill(s.q, -10, 10);
  for (Index i = 0; i < nx; ++i) d.bounds(s.lbx(i), s.ubx(i));
  if (ng > 0) {
    d.fill(s.C, -2, 2);
    for (Index i = 0; i < ng; ++i) d.bounds(s.lg(i), s.ug(i));
  }
  if (d.in.flag(25)) {
    for (Index i = 0; i < s.zl.size(); ++i) {
      if (!d.in.flag(40)) continue;
      s.zl(i) = d.in.flag() ? d.num(0, 100) : 0.0;
      s.zu(i) = d.in.flag() ? d.num(0, 100) : 0.0;
      s.Zl(i) = d.in.flag() ? d.num(0, 100) : 0.0;
      s.Zu(i) = d.in.flag() ? d.num(0, 100) : 0.0;
    }
  }
}

// OcpQp::validate() recomputed from its documentation, with the symmetry test of
// rtoc::is_symmetric (default tolerance) as the only shared code.
template <typename V>
bool bounds_bad(const V& lb, const V& ub) {
  for (Index i = 0; i < lb.size(); ++i)
    if (!(lb(i) <= ub(i)) || lb(i) == kInf || ub(i) == -kInf) return true;
  return false;
}
template <typename V>
bool penalty_bad(const V& z) {
  for (Index i = 0; i < z.size(); ++i)
    if (!(z(i) >= 0) || !std::isfinite(z(i))) return true;
  return false;
}
bool data_invalid(const Qp& qp) {
  using rtoc_fuzz::finite;
  if (qp.x0_fixed && !finite(qp.x0)) return true;
  for (Index k = 0; k <= qp.horizon(); ++k) {
    const auto& s = qp[k];
    if (!finite(s.Q) || !finite(s.q) || !finite(s.C) || !rtoc::is_symmetric(s.Q)) return true;
    if (bounds_bad(s.lbx, s.ubx) || bounds_bad(s.lg, s.ug)) return true;
    if (penalty_bad(s.zl) || penalty_bad(s.zu) || penalty_bad(s.Zl) || penalty_bad(s.Zu)) return true;
    if (k == qp.horizon()) continue;
    if (!finite(s.A) || !finite(s.B) || !finite(s.b) || !finite(s.S) || !finite(s.R) || !finite(s.r) ||
        !finite(s.D) || !rtoc::is_symmetric(s.R))
      return true;
    if (bounds_bad(s.lbu, s.ubu)) return true;
  }
  return false;
}

void decode_settings(FuzzInput& in, rtoc::OcpQpIpmSettings<double>& st) {
  st.max_iterations = in.integer(1, 50);
  st.warm_start = rtoc::OcpQpWarmStart(in.integer(0, 2));
  if (in.flag(20)) {
    const double tol = std::pow(10.0, -double(in.integer(4, 12)));
    st.tol_stationarity = st.tol_equality = st.tol_inequality = st.tol_complementarity = tol;
  }
  if (in.flag(10)) st.reg_primal = in.nice(0, 1e-6);
  if (in.flag(10)) st.mu0 = in.nice(1e-3, 1e3);
  if (in.flag(3)) st.tol_stationarity = in.number(-1, 1);  // possibly out of range
  if (in.flag(3)) st.fraction_to_boundary = in.number(0, 1.5);
}

void check_solve(Solver& solver, const Qp& qp, bool resolve = false) {
  const rtoc_fuzz::OcpSolutionCopy before = rtoc_fuzz::OcpSolutionCopy::of(solver);
  if (rtoc_fuzz::dump_enabled()) rtoc_fuzz::dump_ocp_qp(qp);
  const auto& info = resolve ? solver.resolve(qp) : solver.solve(qp);
  const Status s = info.status;
  if (rtoc_fuzz::dump_enabled())
    std::fprintf(stderr, "-> %s, %d iterations, objective %.17g\n", rtoc_fuzz::name(s), info.iterations,
                 info.objective);
  FUZZ_CHECK(rtoc_fuzz::status_in(s, {Status::Success, Status::MaxIterations, Status::MinStepReached,
                                      Status::NotPositiveDefinite, Status::Infeasible, Status::InvalidInput,
                                      Status::NumericalFailure}),
             "undocumented status %s", rtoc_fuzz::name(s));
  const bool settings_bad = solver.settings().validate() != Status::Success;
  if (!settings_bad)
    FUZZ_CHECK(info.iterations <= solver.settings().max_iterations, "%d iterations > cap %d", info.iterations,
               solver.settings().max_iterations);
  const bool invalid = settings_bad || data_invalid(qp);
  FUZZ_CHECK((s == Status::InvalidInput) == invalid, "status %s but the data is %s", rtoc_fuzz::name(s),
             invalid ? "invalid" : "valid");
  if (s == Status::Success) {
    FUZZ_CHECK(solver.has_solution(), "Success without has_solution()");
    rtoc_fuzz::check_ocp_qp_success(qp, solver, "RiccatiIpm");
  } else {
    FUZZ_CHECK(before.unchanged_in(solver), "status %s changed the stored solution", rtoc_fuzz::name(s));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzInput in(data, size);
  const Index n = in.integer(1, 6), nx = in.integer(1, 4), nu = in.integer(1, 3), ng = in.integer(0, 3);
  rtoc::OcpQpIpmSettings<double> st;
  decode_settings(in, st);
  Decoder d{in, in.flag(30)};
  Qp qp(n, nx, nu, ng);
  for (Index k = 0; k <= n; ++k) fill_stage(d, qp, k);
  qp.x0_fixed = in.flag(70);
  d.fill(qp.x0, -5, 5);

  Solver solver(st, n, nx, nu, ng);
  check_solve(solver, qp);
  const int more = in.integer(0, 2);
  for (int r = 0; r < more; ++r) {
    // A data change between solves: new x0, one stage gradient, one bound; optional shift.
    const std::uint8_t what = in.byte();
    if (what & 1) d.fill(qp.x0, -5, 5);
    if (what & 2) d.fill(qp[in.integer(0, int(n))].q, -10, 10);
    if (what & 4) {
      auto& s = qp[in.integer(0, int(n))];
      const Index i = in.integer(0, int(nx) - 1);
      d.bounds(s.lbx(i), s.ubx(i));
    }
    if (what & 8) solver.shift();
    solver.settings().warm_start = rtoc::OcpQpWarmStart(in.integer(0, 2));
    check_solve(solver, qp, (what & 16) != 0);
  }
  return 0;
}
