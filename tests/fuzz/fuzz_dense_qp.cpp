// libFuzzer target: rtoc::DenseQp::solve (Goldfarb–Idnani), Dynamic sizes nv <= 6,
// nc <= 8, one to four solves on the same solver (warm starts), decoded by FuzzInput.
//
// Input layout: sizes, settings (iteration cap, warm start, occasionally out-of-range
// tolerances), a "hostile" flag (every number from FuzzInput::number instead of nice()),
// a "feasible by construction" flag (all bounds placed around a point z*, so that the
// problem has a feasible point), the Hessian in one of four forms (diagonal, M'M + dI,
// raw symmetric, M'M scaled by 10^e), g, C with optional duplicated / parallel rows,
// row and box bounds of six kinds (none, lower, upper, both, equality, crossed), then the
// changes before each further solve (g, a bound, a new Hessian, clear_warm_start()).
//
// Invariants after every solve:
//   - the status is Success, Infeasible, MaxIterations, InvalidInput, NotPositiveDefinite
//     or NumericalFailure; iterations <= max_iterations;
//   - InvalidInput exactly as solve() documents it (settings, NaN/Inf, lb > ub, lb = +inf,
//     ub = -inf, no Hessian), NotPositiveDefinite never for a Hessian with
//     lambda_min >= 1e-6 lambda_max (and lambda_max >= 1e-290), Infeasible never when no
//     row has a finite bound or the problem is feasible by construction (z* inside every
//     constraint by >= 1e-6; equalities through z* only for nv = 1; with a dependency
//     tolerance above the default only while tol (nc + nv) |C| |z*| < 1e-6);
//   - Success: finite z, y, w; every row and box side satisfied to the solver's primal
//     tolerance (n'z - b >= -tol max(1, |b|, |n|_2 |z|_inf)) up to rounding; multiplier
//     signs (y_i < 0 only with a finite lower side, > 0 only with a finite upper side);
//     complementarity (a side with a non-zero multiplier is tight to the same tolerance);
//     the reported KKT numbers equal the recomputed ones; for a Hessian with
//     lambda_min >= 1e-4 lambda_max: stationarity |Hz + g + C'y + w| <= 1e-8 (scale) and,
//     for non-hostile data, the solution agrees with a cold solve on a fresh solver (to
//     1e-6 |z| + 1e3 eps |H z, g, C'y, w| / lambda_min(H));
//   - any other status: solution(), multipliers(), box_multipliers() bit for bit as
//     before the call.
#include <Eigen/Eigenvalues>
#include <cstddef>
#include <cstdint>
#include <sstream>

#include "fuzz_check.hpp"
#include "fuzz_input.hpp"
#include "rtoc/core/checks.hpp"
#include "rtoc/qp/dense_qp.hpp"

namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using rtoc::Dynamic;
using rtoc::Status;
using rtoc_fuzz::FuzzInput;
using rtoc_fuzz::kEps;
using rtoc_fuzz::kInf;
using Qp = rtoc::DenseQp<double, Dynamic, Dynamic>;

struct Problem {
  MatrixXd h, c;
  VectorXd g, lb, ub, zlb, zub;
  bool feasible_by_construction = false;
  bool hostile = false;  // numbers drawn with FuzzInput::number
  VectorXd zstar;
};

struct Decoder {
  FuzzInput& in;
  bool hostile;
  double num(double lo, double hi) { return hostile ? in.number(lo, hi) : in.nice(lo, hi); }
  template <typename D>
  void fill(Eigen::DenseBase<D>& m, double lo, double hi) {
    for (Index j = 0; j < m.cols(); ++j)
      for (Index i = 0; i < m.rows(); ++i) m(i, j) = num(lo, hi);
  }
  // Bounds of a value v: around `centre` (v = c'z* when feasible by construction). Around
  // z* every side keeps a margin of at least 1e-6, and equalities (lo = hi = c'z*) occur
  // only for nv = 1: with rounded data, equalities or tight sides of nearly dependent rows
  // (a difference of 1e-5 between two rows amplifies the rounding of b by 1e5) can make
  // the rounded problem infeasible, beyond the solver's tolerance. In one variable every
  // pair of rows is exactly dependent, and consistency to rounding is within tolerance.
  void bounds(double centre, bool around, bool allow_equality, double& lo, double& hi) {
    const std::uint8_t kind = in.byte();
    const double c = around ? centre : num(-5, 5);
    const double w1 = around ? in.nice(1e-6, 5) : num(0, 5), w2 = around ? in.nice(1e-6, 5) : num(0, 5);
    lo = -kInf;
    hi = kInf;
    if (kind < 60) return;
    if (kind < 110) lo = c - w1;
    else if (kind < 160) hi = c + w2;
    else if (kind < 225 || (around && !allow_equality)) { lo = c - w1; hi = c + w2; }
    else if (kind < 250 || around) lo = hi = c;
    else { lo = c + w1 + 1; hi = c - w2 - 1; }
  }
  void hessian(MatrixXd& h) {
    const Index n = h.rows();
    const int form = in.integer(0, 3);
    if (form == 0) {
      h.setZero();
      for (Index i = 0; i < n; ++i) h(i, i) = num(1e-3, 10);
    } else if (form == 2) {
      for (Index j = 0; j < n; ++j)
        for (Index i = j; i < n; ++i) h(i, j) = h(j, i) = num(-5, 5);
    } else {
      MatrixXd m(n, n);
      fill(m, -2, 2);
      h = m.transpose() * m;
      h.diagonal().array() += num(0, 1);
      if (form == 3) h *= std::pow(10.0, double(in.integer(-8, 8)));
    }
    if (in.flag(5)) h(0, n - 1) += num(-1, 1);  // occasionally asymmetric
  }
  void row_bounds(Problem& p, Index i) {
    const double v = p.feasible_by_construction ? p.c.row(i).dot(p.zstar) : 0.0;
    bounds(v, p.feasible_by_construction, p.g.size() == 1, p.lb(i), p.ub(i));
  }
  void box_bounds(Problem& p, Index j) {
    const double v = p.feasible_by_construction ? p.zstar(j) : 0.0;
    bounds(v, p.feasible_by_construction, p.g.size() == 1, p.zlb(j), p.zub(j));
  }
};

template <typename V>
bool bounds_bad(const V& lo, const V& hi) {
  for (Index i = 0; i < lo.size(); ++i)
    if (!(lo(i) <= hi(i)) || lo(i) == kInf || hi(i) == -kInf) return true;
  return false;
}

// lambda_min / lambda_max of a finite symmetric matrix (-1 when not computable, and for
// a matrix of subnormal scale, lambda_max < 1e-290, which rtoc::Cholesky rightly calls
// numerically singular: its pivot floor is 8 eps max(max |H_ii|, DBL_MIN)).
double eig_ratio(const MatrixXd& h) {
  if (!rtoc_fuzz::finite(h)) return -1;
  const MatrixXd hs = 0.5 * (h + h.transpose());
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(hs, Eigen::EigenvaluesOnly);
  if (es.info() != Eigen::Success) return -1;
  const VectorXd ev = es.eigenvalues();
  const double hi = ev.cwiseAbs().maxCoeff();
  if (!(hi >= 1e-290) || !std::isfinite(hi)) return -1;
  return ev.minCoeff() / hi;
}


// Tolerance of one side n'z >= b of a row divided by m (value, bound and the "1" of the
// solver's tolerance all divided by m, so that huge rows do not overflow here): the
// primal tolerance ptol max(1, |b|, |n|_2 |z|_inf) / m plus the rounding of evaluating
// n'z twice at that scale (|n|_1 = nrm1 of the divided row), which also covers a
// primal_tolerance set below eps.
double tol_of(const Qp& qp, double one, double b, double nrm, double zinf, double nrm1) {
  const double ptol = qp.settings().primal_tolerance;
  // Factors first: nrm * zinf alone may overflow for |z| near DBL_MAX.
  return std::max({ptol * one, ptol * std::fabs(b), ptol * nrm * zinf}) + 64 * kEps * nrm1 * zinf +
         64 * kEps * std::fabs(b);
}

// Smallest eigenvalue of the symmetric part of a finite matrix (0 when not computable).
double lambda_min(const MatrixXd& h) {
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(MatrixXd(0.5 * (h + h.transpose())), Eigen::EigenvaluesOnly);
  return es.info() == Eigen::Success ? es.eigenvalues().minCoeff() : 0.0;
}

void check_success(const Qp& qp, const Problem& p, double ratio) {
  const Index nv = p.g.size(), nc = p.lb.size();
  const VectorXd& z = qp.solution();
  const VectorXd& y = qp.multipliers();
  const VectorXd& w = qp.box_multipliers();
  const auto& info = qp.info();
  FUZZ_CHECK(rtoc_fuzz::finite(z) && rtoc_fuzz::finite(y) && rtoc_fuzz::finite(w), "non-finite solution");
  // The solver's tolerance is relative to |z|_inf of the solution (DenseQpSettings).
  // (Before DenseQp::refine_active an active constraint was met only to eps |H^{-1} g|,
  // the scale of GI's start: H = 1e-3, g = -10, z <= 4.1e-3 ended 8.6e-13 above the bound,
  // 4 times this tolerance.)
  const double zinf = rtoc_fuzz::max_abs(z);
  const double mtol = 64 * kEps *
                      std::max({1.0, rtoc_fuzz::max_abs(p.g), rtoc_fuzz::max_abs(y), rtoc_fuzz::max_abs(w)});
  // One row or box entry, divided by m: v = n'z / m, bounds lo / m, hi / m; mult = its
  // multiplier (unscaled, only its sign is used). sc: a further factor applied to one, v,
  // lo and hi (and so to the tolerance) when n'z / m itself overflows.
  auto side = [&](const char* what, Index i, double one, double v, double nrm, double nrm1, double lo, double hi,
                  double mult, double sc = 1.0) {
    if (lo > -kInf) {
      const double t = tol_of(qp, one, lo, nrm, zinf * sc, nrm1);
      FUZZ_CHECK(v - lo >= -t, "%s %ld: lower bound violated, (v - lb) / m = %.3e < -%.3e", what, long(i), v - lo,
                 t);
    }
    if (hi < kInf) {
      const double t = tol_of(qp, one, hi, nrm, zinf * sc, nrm1);
      FUZZ_CHECK(hi - v >= -t, "%s %ld: upper bound violated, (ub - v) / m = %.3e < -%.3e", what, long(i), hi - v,
                 t);
    }
    if (lo == hi) return;
    // Multipliers at rounding level (|m| <= 64 eps max(1, |g|, |y|, |w|)) carry no sign: a
    // partial step leaves the dropped and the remaining multipliers within that of 0
    // (DenseQpInfo::dual_residual measures exactly this).
    if (std::fabs(mult) <= mtol) return;
    if (mult < 0) {
      FUZZ_CHECK(lo > -kInf, "%s %ld: multiplier %g < 0 without a lower side", what, long(i), mult);
      const double t = tol_of(qp, one, lo, nrm, zinf * sc, nrm1);
      FUZZ_CHECK(v - lo <= t, "%s %ld: lower multiplier %g but slack %.3e > %.3e", what, long(i), mult, v - lo, t);
    } else if (mult > 0) {
      FUZZ_CHECK(hi < kInf, "%s %ld: multiplier %g > 0 without an upper side", what, long(i), mult);
      const double t = tol_of(qp, one, hi, nrm, zinf * sc, nrm1);
      FUZZ_CHECK(hi - v <= t, "%s %ld: upper multiplier %g but slack %.3e > %.3e", what, long(i), mult, hi - v, t);
    }
  };
  for (Index i = 0; i < nc; ++i) {
    const double big = rtoc_fuzz::max_abs(p.c.row(i));
    if (!(big > 0)) continue;  // a zero row is checked by solve() against 0 directly
    // Divided by its largest entry only when that is above 1: dividing a row of small
    // entries would push a bound near DBL_MAX over it (lb / m = inf, then inf - inf).
    const double m = std::max(1.0, big);
    const VectorXd cs = p.c.row(i).transpose() / m;
    // A row met at -DBL_MAX: the exact n'z is representable, the rounded sum of its terms
    // may not be (seen: terms -8.99e307, -8.99e307, -1.4e304, -3.5e304 summing to -inf
    // while lb = -DBL_MAX). Then the whole comparison runs at 1/16 scale.
    double v = cs.dot(z), sc = 1.0;
    if (!std::isfinite(v)) {
      sc = 1.0 / 16;
      v = (cs * sc).dot(z);
    }
    // stableNorm: the squared entries of a row ~1e-200 underflow (the solver's norm of its
    // scaled row does not), which would make the tolerance ptol |n|_2 |z|_inf 0 here.
    side("row", i, sc / m, v, cs.stableNorm(), cs.cwiseAbs().sum(), p.lb(i) / m * sc, p.ub(i) / m * sc, y(i), sc);
  }
  for (Index j = 0; j < nv; ++j) side("box", j, 1.0, z(j), 1.0, 1.0, p.zlb(j), p.zub(j), w(j));
  const VectorXd r = p.h * z + p.g + p.c.transpose() * y + w;
  const double stat = rtoc_fuzz::max_abs(r);
  // set_hessian accepts an asymmetry within is_symmetric's relative tolerance and
  // factorises one triangle, so H z is met only to |H - H'| |z| nv, which can be far above
  // 1e-8 |H| |z| (seen: H ~ 1e-8 with 4e-14 asymmetry, |z| ~ 1e8: 2.3e-6).
  const double asym = rtoc_fuzz::max_abs(MatrixXd(p.h - p.h.transpose())) * zinf * double(nv);
  // The multipliers (y, w) of the stacked constraint matrix N = [C; I] come out of one
  // factorisation, each accurate to eps |(y, w)| at best, and N' (y, w) carries that error
  // times |N|: the multiplier term is bounded normwise, max(1, |C|) |(y, w)| (nc + 1), not
  // by |C| |y| + |w| (seen: w = 7.9e269 at a bound, y = 2.3e254 (= eps |w|) on a row with
  // a 1e8 entry: |C' y| = 2.3e262 = 1.5e-8 of the componentwise scale).
  const double mult = std::max(rtoc_fuzz::max_abs(y), rtoc_fuzz::max_abs(w));
  const double scale = rtoc_fuzz::max_abs(p.h) * zinf * double(nv) + rtoc_fuzz::max_abs(p.g) +
                       std::max(1.0, rtoc_fuzz::max_abs(p.c)) * mult * double(nc + 1);
  if (ratio >= 1e-4 && !std::isfinite(scale)) return;
  if (ratio >= 1e-4)
    FUZZ_CHECK(stat <= 1e-8 * std::max(1.0, scale) + asym, "stationarity %.3e > 1e-8 * %.3e + %.3e", stat, scale,
               asym);
  // The reported KKT numbers are those of (z, y, w) up to the rounding of their evaluation.
  const double al = 64 * kEps * std::max(1.0, scale);
  // (Evaluating H z + g can overflow for |g| near DBL_MAX, in either evaluation order.)
  if (std::isfinite(info.stationarity) && std::isfinite(stat))
    FUZZ_CHECK(std::fabs(info.stationarity - stat) <= al,
             "reported stationarity %.3e, recomputed %.3e", info.stationarity, stat);
}

void dump(const Problem& p) {
  const Eigen::IOFormat f(17, Eigen::DontAlignCols, " ", "; ", "", "", "[", "]");
  std::ostringstream o;
  o << "H = " << p.h.format(f) << "\ng = " << p.g.format(f) << "\nC = " << p.c.format(f)
    << "\nlb = " << p.lb.format(f) << "\nub = " << p.ub.format(f) << "\nzlb = " << p.zlb.format(f)
    << "\nzub = " << p.zub.format(f) << "\nfeasible_by_construction = " << p.feasible_by_construction << "\n";
  std::fprintf(stderr, "%s", o.str().c_str());
}

// One solve with every invariant; `with_h`: the overload that sets the Hessian.
void check_solve(Qp& qp, const Problem& p, bool with_h, bool& hessian_set, Status& hessian_status) {
  const VectorXd z0 = qp.solution(), y0 = qp.multipliers(), w0 = qp.box_multipliers();
  if (rtoc_fuzz::dump_enabled()) dump(p);
  const auto& info = with_h ? qp.solve(p.h, p.g, p.c, p.lb, p.ub, p.zlb, p.zub)
                            : qp.solve(p.g, p.c, p.lb, p.ub, p.zlb, p.zub);
  const Status s = info.status;
  if (rtoc_fuzz::dump_enabled())
    std::fprintf(stderr, "-> %s, %d iterations, warm %d\n", rtoc_fuzz::name(s), info.iterations,
                 int(info.warm_started));
  FUZZ_CHECK(rtoc_fuzz::status_in(s, {Status::Success, Status::Infeasible, Status::MaxIterations,
                                      Status::InvalidInput, Status::NotPositiveDefinite,
                                      Status::NumericalFailure}),
             "undocumented status %s", rtoc_fuzz::name(s));
  const bool settings_bad = qp.settings().validate() != Status::Success;
  if (!settings_bad)
    FUZZ_CHECK(info.iterations <= qp.settings().max_iterations, "%d iterations > cap %d", info.iterations,
               qp.settings().max_iterations);
  // Expected status of the input checks, in solve()'s order.
  const double ratio = eig_ratio(p.h);
  if (with_h) {
    hessian_set = true;
    if (!rtoc_fuzz::finite(p.h) || !rtoc::is_symmetric(p.h)) hessian_status = Status::InvalidInput;
    else if (ratio >= 1e-6) hessian_status = Status::Success;
    else hessian_status = s == Status::NotPositiveDefinite ? Status::NotPositiveDefinite : Status::Success;
  }
  const bool data_bad = !rtoc_fuzz::finite(p.g) || !rtoc_fuzz::finite(p.c) || bounds_bad(p.lb, p.ub) ||
                        bounds_bad(p.zlb, p.zub);
  Status expected_check = Status::Success;
  if (with_h && hessian_status != Status::Success) expected_check = hessian_status;
  else if (settings_bad) expected_check = Status::InvalidInput;
  else if (!hessian_set) expected_check = Status::InvalidInput;
  else if (hessian_status != Status::Success) expected_check = hessian_status;
  else if (data_bad) expected_check = Status::InvalidInput;
  if (expected_check != Status::Success)
    FUZZ_CHECK(s == expected_check, "status %s, expected %s from the input checks", rtoc_fuzz::name(s),
               rtoc_fuzz::name(expected_check));
  else
    FUZZ_CHECK(s != Status::InvalidInput && s != Status::NotPositiveDefinite, "status %s on valid data",
               rtoc_fuzz::name(s));
  if (s == Status::Infeasible) {
    bool any_bound = false;
    for (Index i = 0; i < p.lb.size(); ++i) any_bound = any_bound || p.lb(i) > -kInf || p.ub(i) < kInf;
    FUZZ_CHECK(any_bound, "Infeasible with a box only");
    // A dependency tolerance looser than the default is documented to decide a row within
    // it of the active rows' span on that span: its bound is then judged through the
    // combination, off by up to tol |n| |x|, which can exceed z*'s 1e-6 margin (seen:
    // tol = 7.6e-7, C with a singular value 1e-7 of its largest, H ~ 1e-7 so |H^{-1} g| ~
    // 1e10). The invariant holds where that reach, at the scale of z*, is below the margin.
    const double dtol = qp.settings().dependency_tolerance;
    const double dreach = dtol * double(p.lb.size() + p.g.size()) * std::max(1.0, rtoc_fuzz::max_abs(p.c)) *
                          std::max(1.0, rtoc_fuzz::max_abs(p.zstar));
    if (!(dtol > 1e4 * kEps && dreach >= 1e-6))
      FUZZ_CHECK(!p.feasible_by_construction, "Infeasible, but z* is feasible by construction");
  }
  if (s == Status::Success) {
    check_success(qp, p, ratio);
  } else {
    FUZZ_CHECK(rtoc_fuzz::same_bits(z0, qp.solution()) && rtoc_fuzz::same_bits(y0, qp.multipliers()) &&
                   rtoc_fuzz::same_bits(w0, qp.box_multipliers()),
               "status %s changed the stored solution", rtoc_fuzz::name(s));
  }
  // Uniqueness (strictly convex): a warm-started or repeated solve equals a cold one. Only
  // for data of moderate range (not hostile): with rows whose entries span 1e170 (hostile
  // data), points far apart both meet the KKT conditions to their scaled tolerances.
  if (s == Status::Success && ratio >= 1e-4 && !p.hostile) {
    rtoc::DenseQpSettings<double> cs = qp.settings();
    cs.warm_start = false;
    Qp cold(cs, p.g.size(), p.lb.size());
    const auto& ci = cold.solve(p.h, p.g, p.c, p.lb, p.ub, p.zlb, p.zub);
    if (ci.status == Status::Success) {
      // The minimiser is determined only to ~ eps |gradient terms| / lambda_min(H): a
      // rounding-level change of H z + g + C'y + w moves it that far where H is flat.
      const VectorXd& z = qp.solution();
      const double grad = rtoc_fuzz::max_abs(VectorXd(p.h.cwiseAbs() * z.cwiseAbs())) + rtoc_fuzz::max_abs(p.g) +
                          rtoc_fuzz::max_abs(VectorXd(p.c.transpose().cwiseAbs() * qp.multipliers().cwiseAbs())) +
                          rtoc_fuzz::max_abs(qp.box_multipliers());
      // Each active constraint holds only to the primal tolerance ptol, i.e. to a distance
      // ptol max(1, |b|, |n| |z|) / |n| in z, and the active set passes that on amplified by
      // its conditioning (rows 0.89 (z1 + z2) and 1.97 z1 + 0.89 z2, z1 boxed to a width of
      // 2e-6, ptol = 1e-6: warm and cold 3.2e-6 apart, both KKT points to tolerance). An
      // amplification of up to 1e3 is allowed; at the default ptol (1e3 eps) the term is
      // 2e-10 |z|, below the 1e-6 of the solver-independent part.
      double zscale = std::max(1.0, rtoc_fuzz::max_abs(z));
      for (Index i = 0; i < p.lb.size(); ++i) {
        if ((qp.multipliers()(i) == 0 && cold.multipliers()(i) == 0) || !(p.c.row(i).norm() > 0)) continue;
        const double b = std::max(std::fabs(p.lb(i)) < kInf ? std::fabs(p.lb(i)) : 0.0,
                                  std::fabs(p.ub(i)) < kInf ? std::fabs(p.ub(i)) : 0.0);
        zscale = std::max(zscale, std::max(1.0, b) / p.c.row(i).norm());
      }
      for (Index j = 0; j < p.g.size(); ++j) {
        if (qp.box_multipliers()(j) == 0 && cold.box_multipliers()(j) == 0) continue;
        const double b = std::max(std::fabs(p.zlb(j)) < kInf ? std::fabs(p.zlb(j)) : 0.0,
                                  std::fabs(p.zub(j)) < kInf ? std::fabs(p.zub(j)) : 0.0);
        zscale = std::max(zscale, b);
      }
      const double d = rtoc_fuzz::max_abs(VectorXd(cold.solution() - z));
      const double tol = 1e-6 * std::max(1.0, rtoc_fuzz::max_abs(z)) + 1e3 * kEps * grad / lambda_min(p.h) +
                         1e3 * cs.primal_tolerance * zscale;
      FUZZ_CHECK(d <= tol, "warm (%d) and cold solutions differ by %.3e (tolerance %.3e)", int(info.warm_started),
                 d, tol);
    } else {
      // An honest failure of the cold solve (cap, overflow) is allowed; a wrong status is not.
      FUZZ_CHECK(ci.status == Status::MaxIterations || ci.status == Status::NumericalFailure,
                 "cold solve %s, the warm one succeeded",
                 rtoc_fuzz::name(ci.status));
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzInput in(data, size);
  const Index nv = in.integer(1, 6), nc = in.integer(0, 8);
  rtoc::DenseQpSettings<double> st;
  if (in.flag(25)) st.max_iterations = in.integer(1, 20);
  st.warm_start = in.flag(75);
  if (in.flag(3)) st.primal_tolerance = in.number(0, 1e-6);
  if (in.flag(3)) st.dependency_tolerance = in.number(0, 1e-6);
  Decoder d{in, in.flag(25)};
  if (rtoc_fuzz::dump_enabled())
    std::fprintf(stderr, "settings: max_iterations %d, warm_start %d, primal_tolerance %.17g, "
                 "dependency_tolerance %.17g\n", st.max_iterations, int(st.warm_start), st.primal_tolerance,
                 st.dependency_tolerance);
  Problem p;
  p.hostile = d.hostile;
  p.feasible_by_construction = !d.hostile && in.flag(40);
  p.h.resize(nv, nv);
  p.c.resize(nc, nv);
  p.g.resize(nv);
  p.lb.resize(nc);
  p.ub.resize(nc);
  p.zlb.resize(nv);
  p.zub.resize(nv);
  p.zstar = VectorXd::Zero(nv);
  if (p.feasible_by_construction) d.fill(p.zstar, -3, 3);
  d.hessian(p.h);
  d.fill(p.g, -10, 10);
  d.fill(p.c, -2, 2);
  for (Index i = 1; i < nc; ++i)
    if (in.flag(15)) p.c.row(i) = p.c.row(in.integer(0, int(i) - 1)) * d.num(-2, 2);  // parallel rows
  for (Index i = 0; i < nc; ++i) d.row_bounds(p, i);
  for (Index j = 0; j < nv; ++j) d.box_bounds(p, j);

  Qp qp(st, nv, nc);
  bool hessian_set = false;
  Status hessian_status = Status::InvalidInput;
  const int calls = in.integer(1, 4);
  for (int call = 0; call < calls; ++call) {
    bool with_h = call == 0 ? in.flag(85) : false;
    if (call > 0) {
      const std::uint8_t what = in.byte();
      if (what & 1) d.fill(p.g, -10, 10);
      if ((what & 2) && nc > 0) d.row_bounds(p, in.integer(0, int(nc) - 1));
      if (what & 4) d.box_bounds(p, in.integer(0, int(nv) - 1));
      if (what & 8) {
        d.hessian(p.h);
        with_h = true;
      }
      if (what & 16) with_h = true;
      if (what & 32) qp.clear_warm_start();
    }
    check_solve(qp, p, with_h, hessian_set, hessian_status);
  }
  return 0;
}
