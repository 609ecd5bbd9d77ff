// libFuzzer target: rtoc::CbfQpFilter::filter on the cart-pole or the 2-D double
// integrator (ControlAffine adapter, up to 4 CBFs), decoded by FuzzInput.
//
// Input layout: the model, filter settings (slack on/off, slack weight, QP iteration cap;
// possibly out of range), input weights and bounds (possibly invalid), up to five CBFs
// (track limits, half spaces, ball obstacles / keep-in balls; relative degree 1 or 2,
// occasionally invalid; linear or cubic class-K gains; margin; soft flag), then one to
// five ticks, each with a state and a nominal input (FuzzInput::number: NaN, Inf, huge,
// denormal, raw bits) and optionally new bounds or an in-place CBF parameter change.
//
// Invariants:
//   - set_settings / set_input_weights / set_input_bounds / add_cbf return InvalidInput
//     exactly for the documented bad values; valid weights or settings whose QP Hessian
//     diag(W, slack_weight) is beyond the Cholesky pivot threshold give NotPositiveDefinite
//     (recomputed here up to rounding at the threshold); a rejected change leaves the old
//     one in force (tracked here and checked through the filter's behaviour);
//   - after every tick: the status is Success, Infeasible, InvalidInput, NumericalFailure,
//     MaxIterations or NotPositiveDefinite; input() is finite and inside the current
//     bounds; NaN/Inf in x or u_nom gives InvalidInput; qp_iterations <= 2 caps;
//   - Success: not a fallback; the inner QP's solution z = [u; delta] satisfies every CBF
//     row a'u + s delta >= b (recomputed here with build_cbf_row) to the QP's primal
//     tolerance; input() = clamp(z_u) to the bounds; slack = max(0, delta) and 0 without
//     use_slack; min_h, min_psi1 and intervention equal their recomputed values;
//   - Infeasible: a fallback;
//   - any other status: input() = the previous input clamped to the current bounds, bit
//     for bit, and a fallback.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "fuzz_check.hpp"
#include "fuzz_input.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/models/double_integrator.hpp"
#include "rtoc/safety/cbf.hpp"
#include "rtoc/safety/cbf_qp_filter.hpp"
#include "rtoc/safety/control_affine.hpp"

namespace {

using Eigen::Index;
using rtoc::Status;
using rtoc_fuzz::FuzzInput;
using rtoc_fuzz::kEps;
using rtoc_fuzz::kInf;

constexpr int kCap = 4;

template <typename Model>
struct Harness {
  using Sys = rtoc::ControlAffine<Model>;
  using Filter = rtoc::CbfQpFilter<Sys, kCap>;
  using State = typename Model::State;
  using Input = typename Model::Input;
  using CbfT = rtoc::Cbf<double, 4>;
  using BarrierT = rtoc::Barrier<double, 4>;

  Harness(FuzzInput& input, bool hostile_values) : in(input), hostile(hostile_values) {}

  FuzzInput& in;
  bool hostile;
  Sys sys{Model{}};
  Filter filter{sys};
  rtoc::CbfQpFilterSettings<double> settings{};
  Input weights = Input::Ones();  // in force (the filter's default until a change succeeds)
  Input umin = Input::Constant(-kInf), umax = Input::Constant(kInf);
  std::vector<CbfT> cbfs;

  double num(double lo, double hi) { return hostile ? in.number(lo, hi) : in.nice(lo, hi); }
  template <typename V>
  void fill(V& v, double lo, double hi) {
    for (Index i = 0; i < v.size(); ++i) v(i) = num(lo, hi);
  }

  // The QP Hessian is diag(weights, slack_weight); its Cholesky refuses pivots at or below
  // 8 eps times the largest diagonal entry. 0: clearly accepted (min > 16 eps max), 2: clearly
  // refused (min <= 4 eps max), 1: within rounding of the threshold, either outcome.
  static int hessian_class(const Input& w, double k) {
    double hi = k, lo = k;
    for (Index i = 0; i < w.size(); ++i) {
      hi = std::max(hi, w(i));
      lo = std::min(lo, w(i));
    }
    const double eps = std::numeric_limits<double>::epsilon();
    return lo > 16 * eps * hi ? 0 : lo <= 4 * eps * hi ? 2 : 1;
  }
  // A valid change returns Success or NotPositiveDefinite as hessian_class says.
  static bool expected_for_valid(Status r, int cls) {
    return cls == 0 ? r == Status::Success
                    : cls == 2 ? r == Status::NotPositiveDefinite
                               : (r == Status::Success || r == Status::NotPositiveDefinite);
  }

  void decode_settings() {
    rtoc::CbfQpFilterSettings<double> s;
    s.use_slack = in.flag(40);
    if (in.flag(50)) s.slack_weight = num(1e-3, 1e8);
    if (in.flag(20)) s.qp.max_iterations = in.integer(0, 20);
    const bool valid = (s.slack_weight > 0 && std::isfinite(s.slack_weight)) && s.qp.validate() == Status::Success;
    const Status r = filter.set_settings(s);
    FUZZ_CHECK(valid ? expected_for_valid(r, hessian_class(weights, s.slack_weight)) : r == Status::InvalidInput,
               "set_settings returned %s for %s settings", rtoc_fuzz::name(r), valid ? "valid" : "invalid");
    FUZZ_CHECK(filter.settings().slack_weight == (r == Status::Success ? s : settings).slack_weight,
               "set_settings: the settings in force are not the %s ones", r == Status::Success ? "new" : "old");
    if (r == Status::Success) settings = s;
  }

  void decode_weights() {
    Input w;
    fill(w, 0.01, 100);
    bool valid = true;
    for (Index i = 0; i < w.size(); ++i) valid = valid && w(i) > 0 && std::isfinite(w(i));
    const Status r = filter.set_input_weights(w);
    FUZZ_CHECK(valid ? expected_for_valid(r, hessian_class(w, settings.slack_weight)) : r == Status::InvalidInput,
               "set_input_weights returned %s", rtoc_fuzz::name(r));
    if (r == Status::Success) weights = w;
  }

  void decode_bounds() {
    Input lo, hi;
    for (Index i = 0; i < lo.size(); ++i) {
      const std::uint8_t kind = in.byte();
      const double c = num(-20, 20), w = num(0, 20);
      lo(i) = -kInf;
      hi(i) = kInf;
      if (kind < 50) continue;
      if (kind < 200) { lo(i) = c - w; hi(i) = c + w; }
      else if (kind < 225) lo(i) = hi(i) = c;
      else if (kind < 240) { lo(i) = c + w + 1; hi(i) = c - w - 1; }
      else { lo(i) = num(-20, 20); hi(i) = num(-20, 20); }
    }
    bool valid = true;
    for (Index i = 0; i < lo.size(); ++i) valid = valid && lo(i) <= hi(i) && lo(i) != kInf && hi(i) != -kInf;
    const Status r = filter.set_input_bounds(lo, hi);
    FUZZ_CHECK((r == Status::Success) == valid, "set_input_bounds returned %s for %s bounds", rtoc_fuzz::name(r),
               valid ? "valid" : "invalid");
    if (r == Status::Success) {
      umin = lo;
      umax = hi;
    }
  }

  rtoc::ClassK<double> class_k() {
    const double k = num(0.01, 20);
    return in.flag(70) ? rtoc::ClassK<double>::linear(k) : rtoc::ClassK<double>::cubic(k);
  }

  BarrierT barrier() {
    switch (in.integer(0, 4)) {
      case 0: return BarrierT::upper_limit(in.integer(0, 3), num(-5, 5));
      case 1: return BarrierT::lower_limit(in.integer(0, 3), num(-5, 5));
      case 2: {
        State a;
        fill(a, -2, 2);
        return BarrierT::half_space(a, num(-5, 5));
      }
      default: {
        State c, w = State::Zero();
        fill(c, -3, 3);
        w(0) = 1;
        if (Model::nu == 2) w(1) = 1;  // double integrator: both position coordinates
        if (in.flag(10)) fill(w, 0, 1);
        const double r = num(0, 2);
        return in.flag() ? BarrierT::ball_obstacle(c, w, r) : BarrierT::ball_keep_in(c, w, r);
      }
    }
  }

  void decode_cbf() {
    CbfT c{barrier()};
    c.relative_degree = in.flag(90) ? in.integer(1, 2) : in.integer(-1, 4);
    c.alpha1 = class_k();
    c.alpha2 = class_k();
    c.soft = in.flag(60);
    if (in.flag(30)) c.margin = num(0, 1);
    const bool valid = c.validate() == Status::Success && Index(cbfs.size()) < kCap;
    const Status r = filter.add_cbf(c);
    FUZZ_CHECK((r == Status::Success) == valid, "add_cbf returned %s", rtoc_fuzz::name(r));
    if (r == Status::Success) cbfs.push_back(c);
  }

  Input clamp(const Input& u) const {
    Input c;
    for (Index i = 0; i < u.size(); ++i) c(i) = std::min(std::max(u(i), umin(i)), umax(i));
    return c;
  }

  void tick(const State& x, const Input& u_nom) {
    const Input prev = filter.input();
    const auto& info = filter.filter(x, u_nom);
    const Status s = info.status;
    const Input& u = filter.input();
    if (rtoc_fuzz::dump_enabled())
      std::fprintf(stderr, "bounds [%g, %g], use_slack %d, slack weight %g, %zu CBFs, QP iterations %d\n", umin(0),
                   umax(0), int(settings.use_slack), settings.slack_weight, cbfs.size(), info.qp_iterations);
    if (rtoc_fuzz::dump_enabled())
      std::fprintf(stderr, "tick x = [%g %g %g %g], u_nom(0) = %g -> %s, u(0) = %g\n", x(0), x(1), x(2), x(3),
                   u_nom(0), rtoc_fuzz::name(s), u(0));
    FUZZ_CHECK(rtoc_fuzz::status_in(s, {Status::Success, Status::Infeasible, Status::InvalidInput,
                                        Status::NumericalFailure, Status::MaxIterations,
                                        Status::NotPositiveDefinite}),
               "undocumented status %s", rtoc_fuzz::name(s));
    FUZZ_CHECK(rtoc_fuzz::finite(u), "non-finite input after %s", rtoc_fuzz::name(s));
    for (Index i = 0; i < u.size(); ++i)
      FUZZ_CHECK(u(i) >= umin(i) && u(i) <= umax(i), "input %ld = %g outside [%g, %g] after %s", long(i), u(i),
                 umin(i), umax(i), rtoc_fuzz::name(s));
    FUZZ_CHECK(info.qp_iterations <= 2 * settings.qp.max_iterations, "%d QP iterations > 2 x %d",
               info.qp_iterations, settings.qp.max_iterations);
    if (!rtoc_fuzz::finite(x) || !rtoc_fuzz::finite(u_nom))
      FUZZ_CHECK(s == Status::InvalidInput, "status %s for a non-finite state or nominal input",
                 rtoc_fuzz::name(s));
    if (s == Status::Success) {
      FUZZ_CHECK(!info.fallback, "Success flagged as a fallback");
      check_success(x, u_nom, info);
    } else if (s == Status::Infeasible) {
      FUZZ_CHECK(info.fallback, "Infeasible without the fallback flag");
    } else {
      FUZZ_CHECK(info.fallback, "%s without the fallback flag", rtoc_fuzz::name(s));
      FUZZ_CHECK(rtoc_fuzz::same_bits(u, clamp(prev)), "%s: input is not the previous one clamped",
                 rtoc_fuzz::name(s));
    }
  }

  void check_success(const State& x, const Input& u_nom, const rtoc::CbfQpFilterInfo<double>& info) {
    const auto& qp = filter.qp();
    const auto z = qp.solution();
    const Index nu = u_nom.size();
    const Input& u = filter.input();
    FUZZ_CHECK(rtoc_fuzz::same_bits(u, clamp(z.head(nu))), "input is not the QP solution clamped to the bounds");
    FUZZ_CHECK(info.slack == std::max(0.0, z(nu)), "slack %g, QP delta %g", info.slack, z(nu));
    if (!settings.use_slack) FUZZ_CHECK(info.slack == 0, "slack %g without use_slack", info.slack);
    const double zinf = rtoc_fuzz::max_abs(z);
    const double ptol = settings.qp.primal_tolerance;
    State f0;
    typename Model::StateJacobian df0;
    typename Model::InputJacobian g;
    sys.evaluate(x, f0, df0, g);
    rtoc::CbfWorkspace<double, 4> ws;
    rtoc::CbfRow<double, Model::nu> row;
    double min_h = kInf, min_psi = kInf;
    if (rtoc_fuzz::dump_enabled())
      for (size_t i = 0; i < cbfs.size(); ++i) {
        rtoc::build_cbf_row(cbfs[i], x, f0, df0, g, row, ws);
        std::fprintf(stderr, "  row %zu (soft %d): a = %.17g, b = %.17g; multiplier %g\n", i, int(cbfs[i].soft),
                     row.a(0), row.b, qp.multipliers()(Index(i)));
      }
    for (size_t i = 0; i < cbfs.size(); ++i) {
      const Status rs = rtoc::build_cbf_row(cbfs[i], x, f0, df0, g, row, ws);
      FUZZ_CHECK(rs == Status::Success, "CBF %zu: row not computable (%s) but the filter succeeded", i,
                 rtoc_fuzz::name(rs));
      min_h = std::min(min_h, row.h);
      min_psi = std::min(min_psi, row.psi1);
      if (rtoc_fuzz::dump_enabled())
        std::fprintf(stderr, "  CBF %zu: shape %d degree %d b %g: row a(0) = %.17g, b = %.17g, h = %g; z = %g %g\n",
                     i, int(cbfs[i].barrier.shape), cbfs[i].relative_degree, cbfs[i].barrier.b, row.a(0), row.b,
                     row.h, z(0), z(nu));
      const double sc = (settings.use_slack && cbfs[i].soft) ? 1.0 : 0.0;
      // The QP row [a; s] >= b divided by m = max(1, |a, s|) (the solver scales rows too), so
      // that rows near DBL_MAX do not overflow here; the tolerance is the QP's primal
      // tolerance ptol max(1, |b|, |row|_2 |z|_inf) / m plus rounding.
      const double big = std::max(rtoc_fuzz::max_abs(row.a), sc);
      if (!(big > 0)) {
        FUZZ_CHECK(row.b <= 0, "CBF %zu: zero row with b = %g > 0 at Success", i, row.b);
        continue;
      }
      // Only rows with entries above 1 are divided (a division by a small m could push b
      // near DBL_MAX over it).
      const double m = std::max(1.0, big);
      const Eigen::VectorXd as = row.a / m;
      const double lhs = as.dot(z.head(nu)) + (sc / m) * z(nu), bs = row.b / m;
      // Without underflow: a row of entries ~1e-200 has a zero sum of squares, and the
      // tolerance ptol |row|_2 |z|_inf that the solver applies (on its power-of-two scaled
      // row, the same value) would be taken as 0 (seen: a = (0, 1e-200), b = 536, |z| = 1e300).
      Eigen::VectorXd full(nu + 1);
      full << as, sc / m;
      const double nrm = full.stableNorm();
      const double nrm1 = as.cwiseAbs().sum() + sc / m;
      const double tol = std::max({ptol / m, ptol * std::fabs(bs), ptol * nrm * zinf}) + 64 * kEps * nrm1 * zinf +
                         64 * kEps * std::fabs(bs);
      FUZZ_CHECK(lhs - bs >= -tol, "CBF %zu violated at the QP solution: (a'z - b) / m = %.3e < -%.3e (z_u %.17g, lhs %.17g, bs %.17g, m %g)",
                 i, lhs - bs, tol, z(0), lhs, bs, m);
    }
    FUZZ_CHECK(rtoc_fuzz::same_bits(info.min_h, min_h) && rtoc_fuzz::same_bits(info.min_psi1, min_psi),
               "min_h %g / min_psi1 %g, recomputed %g / %g", info.min_h, info.min_psi1, min_h, min_psi);
    const double intervention = (u - u_nom).cwiseAbs().maxCoeff();
    FUZZ_CHECK(rtoc_fuzz::same_bits(info.intervention, intervention), "intervention %g, recomputed %g",
               info.intervention, intervention);
  }

  void run() {
    decode_settings();
    if (in.flag(60)) decode_weights();
    if (in.flag(80)) decode_bounds();
    const int ncbf = in.integer(0, kCap + 1);
    for (int i = 0; i < ncbf; ++i) decode_cbf();
    const int ticks = in.integer(1, 5);
    for (int t = 0; t < ticks; ++t) {
      State x;
      Input u_nom;
      for (Index i = 0; i < x.size(); ++i) x(i) = in.flag(85) ? in.nice(-6, 6) : in.number(-6, 6);
      for (Index i = 0; i < u_nom.size(); ++i) u_nom(i) = in.flag(85) ? in.nice(-30, 30) : in.number(-30, 30);
      tick(x, u_nom);
      const std::uint8_t what = in.byte();
      if (what & 1) decode_bounds();
      if ((what & 2) && !cbfs.empty()) {
        // In-place parameter change (a moving obstacle): the filter's copy and ours.
        const Index i = in.integer(0, int(cbfs.size()) - 1);
        const double b = num(-5, 5);
        filter.cbf(i).barrier.b = b;
        cbfs[size_t(i)].barrier.b = b;
      }
      if (what & 4) decode_settings();
    }
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzInput in(data, size);
  const bool cartpole = in.flag();
  const bool hostile = in.flag(25);
  if (cartpole) {
    Harness<rtoc::models::CartPole<double>> h(in, hostile);
    h.run();
  } else {
    Harness<rtoc::models::DoubleIntegrator<double, 2>> h(in, hostile);
    h.run();
  }
  return 0;
}
