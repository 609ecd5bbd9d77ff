// libFuzzer target: rtoc::solve_dare / rtoc::DareSolver with Dynamic sizes nx, nu in
// 1..6, decoded by FuzzInput.
//
// Input layout: sizes, settings (method, stability check, iteration caps, occasionally
// out-of-range tolerances), a "hostile" flag (every number from FuzzInput::number: NaN,
// Inf, huge, denormal, raw bits; otherwise nice()), A (random, diagonal, identity +
// perturbation, or scaled by 10^e), B (random, optionally with zero columns or scaled),
// the weights [Q S; S' R] in one of four forms (diagonal, M'M + dI with cross term,
// raw symmetric, scaled M'M), whether S is passed, then a second problem (a perturbation
// of A and Q) for a second solve on the same solver.
//
// Calls: solve_dare (one-off), DareSolver::solve on the same data (its result must equal
// the one-off's), DareSolver::solve on the second problem.
// Invariants after every call:
//   - the status is one of those solve() documents; NaN/Inf data or bad settings give
//     InvalidInput; NotStabilizable never when B has full row rank with
//     sigma_min(B) >= 1e-4 max(1, |[A B]|_F) (then (A, B) is controllable);
//   - Success: P, K finite, P exactly symmetric; with verify_stability P >= 0 up to a
//     tolerance that grows with the residual; K = (R + B'PB)^{-1}(B'PA + S') up to
//     backward-stable rounding;
//     the reported residual is at least the recomputed relative Riccati residual minus
//     rounding; with verify_stability: spectral_radius < 1 and rho(A - BK) recomputed by
//     Eigen's EigenSolver < 1 + 1e-6; condition >= 1; iterations within the cap of the
//     method that produced the result; method resolved (never Automatic);
//   - any other status: P, K, residual, spectral_radius, condition bit for bit as
//     before the call, P and K finite.
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <cstddef>
#include <cstdint>
#include <sstream>

#include "fuzz_check.hpp"
#include "fuzz_input.hpp"
#include "rtoc/lqr/dare.hpp"

namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using rtoc::Dynamic;
using rtoc::Status;
using rtoc_fuzz::FuzzInput;
using rtoc_fuzz::kEps;
using rtoc_fuzz::max_abs;
using Solver = rtoc::DareSolver<double, Dynamic, Dynamic>;
using Result = rtoc::DareResult<double, Dynamic, Dynamic>;

struct Data {
  MatrixXd a, b, q, r, s;
  bool with_s = false;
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
  void state_matrix(MatrixXd& a) {
    const Index n = a.rows();
    switch (in.integer(0, 3)) {
      case 0: fill(a, -2, 2); break;
      case 1:
        a.setZero();
        for (Index i = 0; i < n; ++i) a(i, i) = num(-1.5, 1.5);
        break;
      case 2:
        a.setIdentity();
        for (Index j = 0; j < n; ++j)
          for (Index i = 0; i < n; ++i) a(i, j) += 0.1 * num(-1, 1);
        break;
      default:
        fill(a, -2, 2);
        a *= std::pow(10.0, double(in.integer(-6, 6)));
    }
  }
  void input_matrix(MatrixXd& b) {
    fill(b, -2, 2);
    if (in.flag(15)) b.col(in.integer(0, int(b.cols()) - 1)).setZero();
    if (in.flag(10)) b *= std::pow(10.0, double(in.integer(-6, 6)));
  }
  // [Q S; S' R] in one of four forms; S is zero unless the form couples it.
  void weights(Data& d) {
    const Index n = d.a.rows(), m = d.b.cols(), k = n + m;
    MatrixXd w = MatrixXd::Zero(k, k);
    const int form = in.integer(0, 3);
    if (form == 0) {
      for (Index i = 0; i < n; ++i) w(i, i) = num(0, 10);
      for (Index i = n; i < k; ++i) w(i, i) = in.flag(10) ? 0.0 : num(1e-3, 10);
    } else if (form == 2) {
      for (Index j = 0; j < k; ++j)
        for (Index i = j; i < k; ++i) w(i, j) = w(j, i) = num(-3, 3);
    } else {
      MatrixXd f(k, k);
      fill(f, -2, 2);
      w = f.transpose() * f;
      w.diagonal().array() += num(0, 1);
      if (form == 3) w *= std::pow(10.0, double(in.integer(-10, 10)));
    }
    d.q = w.topLeftCorner(n, n);
    d.r = w.bottomRightCorner(m, m);
    d.s = w.topRightCorner(n, m);
    d.with_s = in.flag(50);
    if (!d.with_s) d.s.setZero();
    if (in.flag(5)) d.q(0, n - 1) += num(-1, 1);  // occasionally asymmetric
  }
};

bool data_finite(const Data& d) {
  return rtoc_fuzz::finite(d.a) && rtoc_fuzz::finite(d.b) && rtoc_fuzz::finite(d.q) && rtoc_fuzz::finite(d.r) &&
         rtoc_fuzz::finite(d.s);
}

// (A, B) is controllable with margin: B has full row rank, sigma_min(B) >= 1e-4 max(1, |[A B]|_F).
bool clearly_controllable(const Data& d) {
  const Index n = d.a.rows(), m = d.b.cols();
  if (m < n || !data_finite(d)) return false;
  Eigen::JacobiSVD<MatrixXd> svd(d.b);
  const double smin = svd.singularValues()(n - 1);
  const double scale = std::max(1.0, std::sqrt(d.a.squaredNorm() + d.b.squaredNorm()));
  return std::isfinite(scale) && smin >= 1e-4 * scale;
}

void dump(const Data& d, const rtoc::DareSettings<double>& st) {
  const Eigen::IOFormat f(17, Eigen::DontAlignCols, " ", "; ", "", "", "[", "]");
  std::ostringstream o;
  o << "method " << rtoc::to_string(st.method) << " verify " << st.verify_stability << "\nA = " << d.a.format(f)
    << "\nB = " << d.b.format(f) << "\nQ = " << d.q.format(f) << "\nR = " << d.r.format(f)
    << "\nS = " << d.s.format(f) << " (passed " << d.with_s << ")\n";
  std::fprintf(stderr, "%s", o.str().c_str());
}

void check_success(const Data& d, const Result& res, const rtoc::DareSettings<double>& st) {
  const Index n = d.a.rows(), m = d.b.cols();
  const MatrixXd& p = res.P;
  const MatrixXd& k = res.K;
  FUZZ_CHECK(rtoc_fuzz::finite(p) && rtoc_fuzz::finite(k), "Success with non-finite P or K");
  FUZZ_CHECK(rtoc_fuzz::same_bits(p, MatrixXd(p.transpose())), "P not symmetric");
  FUZZ_CHECK(res.method != rtoc::DareMethod::Automatic, "method not resolved");
  if (st.method != rtoc::DareMethod::Automatic)
    FUZZ_CHECK(res.method == st.method, "method %s, requested %s", rtoc::to_string(res.method),
               rtoc::to_string(st.method));
  if (res.method == rtoc::DareMethod::Doubling)
    FUZZ_CHECK(res.iterations >= 1 && res.iterations <= st.max_doubling_iterations, "doubling: %d iterations",
               res.iterations);
  if (res.method == rtoc::DareMethod::Iterative)
    FUZZ_CHECK(res.iterations >= 1 && res.iterations <= st.max_iterations, "iterative: %d iterations",
               res.iterations);
  FUZZ_CHECK(res.iterations >= 0, "negative iteration count");
  FUZZ_CHECK(std::isfinite(res.residual) && res.residual >= 0, "residual %g", res.residual);
  FUZZ_CHECK(std::isfinite(res.condition) && res.condition >= 1 - 1e-12, "condition %g", res.condition);
  const MatrixXd& s = d.s;
  // Rounding allowances from the absolute values of the terms: forming R + B'PB and
  // B'PA + S' errs by ~eps |B|'|P||B| and ~eps |B|'|P||A| (which can be far above
  // eps |B'PB| when P nearly annihilates B), the Cholesky solve is backward stable.
  // Q and R as the solver uses them: symmetrised (asymmetry within is_symmetric's
  // tolerance is accepted).
  const MatrixXd qs = 0.5 * (d.q + d.q.transpose()), rs = 0.5 * (d.r + d.r.transpose());
  const MatrixXd pb = p * d.b, pa = p * d.a;
  const MatrixXd h = rs + d.b.transpose() * pb, g = s.transpose() + d.b.transpose() * pa;
  const MatrixXd ab = d.a.cwiseAbs(), bb = d.b.cwiseAbs(), pp = p.cwiseAbs(), kk = k.cwiseAbs();
  const MatrixXd habs = d.r.cwiseAbs() + bb.transpose() * pp * bb;
  const MatrixXd gabs = s.transpose().cwiseAbs() + bb.transpose() * pp * ab;
  if (!rtoc_fuzz::finite(h) || !rtoc_fuzz::finite(g) || !rtoc_fuzz::finite(habs) || !rtoc_fuzz::finite(gabs))
    return;
  const double sz = double(std::max(n, m));
  // Subnormal data: the solver divides Q, S, R by sigma = max|Q, S, R| and forms R + B'PB
  // from them; every scaled entry and product below DBL_MIN carries an absolute error up
  // to the smallest subnormal, i.e. sigma * 2^-1074 unscaled (plus DBL_MIN for the check's
  // own products).
  const double sigma = std::max({max_abs(d.q), max_abs(d.r), max_abs(d.s)});
  // P is returned unscaled (sigma P_scaled): its entries below DBL_MIN are rounded to
  // multiples of 2^-1074, an absolute error dP that this check's own B'PB and B'PA amplify
  // by |B|'|dP||B| and |B|'|dP||A| (seen: Q = R = DBL_MIN, |B| = 9e61, residual 1.3e-262).
  const double dp = std::numeric_limits<double>::denorm_min() * double(n);
  const double sub_p = dp * max_abs(bb) * double(n) * (max_abs(bb) * max_abs(k) * double(m) + max_abs(ab));
  // This check's own B'P (before the product with A or B) can underflow entirely where the
  // solver, working on the scaled weights, did not; K then multiplies that absolute error
  // (seen: B = -5.3e-136, Q = 3.5e-303, R = 0: B'PA = 3e-439 -> 0 against G'K = 1.1e-304,
  // K = A / B = -3.3e134).
  const double own = std::numeric_limits<double>::denorm_min() * double(n) * (1 + max_abs(ab) + max_abs(bb)) *
                     (1 + max_abs(k) * double(m));
  // The solver's own P A and P B (scaled data, before the product with B') carry an
  // absolute underflow error up to n 2^-1074 per entry, which B' multiplies (seen:
  // A = 3e-25, B = 2e122, Q = 6e-11, R = 1e290: P A = 1.8e-325 scaled -> 0, so K = 0
  // against the exact 3.9e-203, |(R + B'PB)K - B'PA| = 3.9e87 unscaled).
  // (sigma 2^-1074 first: 8 sigma overflows for weights near DBL_MAX; |B| |K| before the
  // factor m: B = R = DBL_MIN give |K| = 6e307, m |K| = inf, and inf * 0 was NaN.)
  const double sigma_dm = sigma * std::numeric_limits<double>::denorm_min();
  const double scaled_pa =
      2 * sigma_dm * double(n * n) * (max_abs(bb) + max_abs(bb) * max_abs(k) * double(m));
  double sub = 8 * sigma_dm * (1 + max_abs(k) * double(m)) + std::numeric_limits<double>::min() + sub_p +
               own + scaled_pa;
  // An allowance that overflows (inf, or NaN from inf * 0 of a zero factor) bounds nothing.
  if (std::isnan(sub)) sub = std::numeric_limits<double>::infinity();
  // Normwise, not entry by entry: a Cholesky solve is backward stable in norm, and an
  // entry of (R + B'PB)K - G whose own |H||K| + |G| is tiny (H with entries from 1e-3 down
  // to exact zeros, A with a 1e-203 coupling) still carries rounding at the scale of the
  // largest entries (seen: 1.1e-16 against an entrywise bound of 3.9e-24).
  // Plus |H| 2^-1074 m: an entry of K below the subnormal range is rounded to a multiple
  // of the smallest subnormal (seen: K = A / B = 1e-318 / 1e150 -> 0 with |H| = 5e300).
  const double kal = 1e3 * sz * kEps * (max_abs(habs) * max_abs(kk) * double(m) + max_abs(gabs)) +
                     max_abs(habs) * std::numeric_limits<double>::denorm_min() * double(m);
  const MatrixXd kres = (h * k - g).cwiseAbs();
  for (Index j = 0; j < n; ++j)
    for (Index i = 0; i < m; ++i)
      FUZZ_CHECK(kres(i, j) <= kal + sub,
                 "K inconsistent with P: |(R + B'PB)K - (B'PA + S')|_%ld%ld = %.3e > %.3e", long(i), long(j),
                 kres(i, j), kal + sub);
  // Riccati residual A'PA - P - G'K + Q, relative as DareResult documents.
  const MatrixXd e = d.a.transpose() * pa - p - g.transpose() * k + qs;
  const MatrixXd eabs = ab.transpose() * pp * ab + pp + gabs.transpose() * kk + d.q.cwiseAbs();
  const double pn = p.stableNorm();
  const double mine = e.stableNorm() / std::max(1.0, pn);
  const double eal = 1e3 * sz * kEps * eabs.stableNorm() / std::max(1.0, pn) + sub;
  if (std::isfinite(mine) && std::isfinite(eal))
    FUZZ_CHECK(mine <= res.residual * (1 + 1e-6) + eal, "residual reported %.3e, recomputed %.3e (+ %.3e)",
               res.residual, mine, eal);
  // P >= 0 for a stabilising solution, up to about the residual times the condition of
  // the Lyapunov operator, 1 / (1 - rho^2); without verify_stability a result need not be
  // the stabilising solution (a unit-circle mode), so nothing is claimed.
  Eigen::SelfAdjointEigenSolver<MatrixXd> ep(p, Eigen::EigenvaluesOnly);
  if (st.verify_stability && ep.info() == Eigen::Success) {
    const double lmin = ep.eigenvalues().minCoeff(), lmax = std::max(1.0, ep.eigenvalues().cwiseAbs().maxCoeff());
    // Gain of the Lyapunov operator: 1 / (1 - rho^2) for a normal closed loop (the solver
    // accepts rho < 1 - 64 eps, so up to 1 / (128 eps)); a non-normal one can amplify
    // far more (A = [2 -2; 2 -2] is nilpotent, rho = 0, yet P = Q + A'QA). x'Px sums
    // [x_k; u_k]' W [x_k; u_k] along the closed loop, so W >= -delta I gives
    // lambda_min(P) >= -delta |X| with X = Acl' X Acl + I + K'K, solved here by Kronecker
    // products (n <= 6: 36 unknowns).
    double lyap = 1 / std::max(128 * kEps, 1 - res.spectral_radius * res.spectral_radius);
    {
      const MatrixXd acl = d.a - d.b * k;
      const MatrixXd rhs = MatrixXd::Identity(n, n) + k.transpose() * k;
      if (rtoc_fuzz::finite(acl) && rtoc_fuzz::finite(rhs)) {
        MatrixXd kr = MatrixXd::Identity(n * n, n * n);
        for (Index i = 0; i < n; ++i)
          for (Index j = 0; j < n; ++j) kr.block(i * n, j * n, n, n) -= acl(j, i) * acl.transpose();
        const Eigen::VectorXd x = kr.fullPivLu().solve(Eigen::Map<const Eigen::VectorXd>(rhs.data(), n * n));
        // stableNorm: |X| can be finite where the sum of squares of its entries is not
        // (seen: R = 1e-300, S = -1.4e-150, B = 0: K = S/R = -1.4e150, |X| = 2.6e300; the
        // plain norm gave inf, the gain fell back to 1 / (1 - rho^2) = 1.3 and the check
        // claimed P >= 0 for the correct P = (Q - S^2/R) / (1 - A^2) = -1.33, the weights
        // being PSD only within psd_tolerance).
        const double g = x.stableNorm();
        if (std::isfinite(g)) lyap = std::max(lyap, g);
      } else {
        // K'K overflows (seen: R = 3e-308 with S = -5e-79, K = S'/R = -1.6e229): the
        // allowance delta |X| is unbounded, so nothing is claimed about lambda_min(P).
        lyap = std::numeric_limits<double>::infinity();
      }
    }
    // The weights themselves are only PSD to psd_tolerance * sigma (the solver's test).
    // With S, the cross term is eliminated (Q - S R^-1 S'), which rounds at ~eps times
    // |Q| + |S R^-1 S'| even when the exact difference is 0 (singular PSD [Q S; S' R]:
    // Q = R = S = 2e300 gave P = -2.2e284 = -eps |Q|); P carries it through the Lyapunov
    // operator.
    double elim = 0;
    if (d.with_s) {
      const MatrixXd srs = d.s * d.r.ldlt().solve(d.s.transpose());
      if (rtoc_fuzz::finite(srs)) elim = 64 * sz * kEps * (max_abs(d.q) + max_abs(srs)) * lyap;
    }
    // The residual of P is known only to the rounding of its evaluation (eal, above): the
    // reported one can be 0 where that rounding is far above eps (seen: A = 1.4e5 ones(2),
    // B = 1.4 ones(2), weights ~1e-8: A'PA and G'K ~ 6e12 cancel to P ~ 76, residual 0 by
    // the symmetry of the data, P off by 4e-4 (below eps |A|_2^2 |P| = 2.8e-3) from the exact one,
    // lambda_min(P) = -4.1e-4). So res.residual + eal bounds the true residual; where eal
    // overflows nothing bounds it and nothing is claimed (was taken as 0: a finding with
    // A'PA ~ 1e308 and lambda_min(P) = -3.5e7 then looked like a bug of the check, while it
    // was the solver's Success without a verifiable residual, now NumericalFailure).
    const double ptol = (1e-9 + 1e3 * (res.residual + eal) * lyap) * lmax + st.psd_tolerance * sigma * lyap + elim;
    if (std::isfinite(lyap) && std::isfinite(ptol))
      FUZZ_CHECK(lmin >= -ptol, "P not PSD: lambda_min = %.3e < -%.3e (residual %.3e, rho %.6f)", lmin, ptol,
                 res.residual, res.spectral_radius);
  }
  if (st.verify_stability) {
    FUZZ_CHECK(res.spectral_radius < 1, "spectral radius %.17g >= 1", res.spectral_radius);
    const MatrixXd acl = d.a - d.b * k;
    if (rtoc_fuzz::finite(acl)) {
      Eigen::EigenSolver<MatrixXd> es(acl, false);
      if (es.info() == Eigen::Success) {
        const double rho = es.eigenvalues().cwiseAbs().maxCoeff();
        FUZZ_CHECK(rho < 1 + 1e-6, "rho(A - BK) = %.17g recomputed, reported %.17g", rho, res.spectral_radius);
      }
    }
  } else {
    FUZZ_CHECK(std::isnan(res.spectral_radius), "spectral radius %g without verify_stability",
               res.spectral_radius);
  }
}

void check_result(const Data& d, const Result& res, const Result& before, const rtoc::DareSettings<double>& st) {
  const Status s = res.status;
  if (rtoc_fuzz::dump_enabled())
    std::fprintf(stderr, "-> %s by %s, %d iterations, residual %.3e, rho %.6f\n", rtoc_fuzz::name(s),
                 rtoc::to_string(res.method), res.iterations, res.residual, res.spectral_radius);
  FUZZ_CHECK(rtoc_fuzz::status_in(s, {Status::Success, Status::InvalidInput, Status::NotPositiveDefinite,
                                      Status::NotStabilizable, Status::MaxIterations, Status::NumericalFailure}),
             "undocumented status %s", rtoc_fuzz::name(s));
  if (!data_finite(d) || st.validate() != Status::Success)
    FUZZ_CHECK(s == Status::InvalidInput, "status %s for non-finite data or bad settings", rtoc_fuzz::name(s));
  if (s == Status::NotStabilizable)
    FUZZ_CHECK(!clearly_controllable(d), "NotStabilizable with B of full row rank (controllable)");
  if (s == Status::Success) {
    check_success(d, res, st);
  } else {
    FUZZ_CHECK(rtoc_fuzz::same_bits(res.P, before.P) && rtoc_fuzz::same_bits(res.K, before.K) &&
                   rtoc_fuzz::same_bits(res.residual, before.residual) &&
                   rtoc_fuzz::same_bits(res.spectral_radius, before.spectral_radius) &&
                   rtoc_fuzz::same_bits(res.condition, before.condition),
               "status %s changed the stored solution", rtoc_fuzz::name(s));
    FUZZ_CHECK(rtoc_fuzz::finite(res.P) && rtoc_fuzz::finite(res.K), "kept solution not finite");
  }
}

Result solve(Solver& solver, const Data& d) {
  return d.with_s ? solver.solve(d.a, d.b, d.q, d.r, d.s) : solver.solve(d.a, d.b, d.q, d.r);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzInput in(data, size);
  const Index n = in.integer(1, 6), m = in.integer(1, 6);
  rtoc::DareSettings<double> st;
  st.method = rtoc::DareMethod(in.integer(0, 3));
  st.verify_stability = in.flag(85);
  if (in.flag(30)) st.max_doubling_iterations = in.integer(1, 60);
  st.max_iterations = in.integer(1, 500);
  if (in.flag(3)) st.tolerance = in.number(0, 1e-6);
  if (in.flag(3)) st.psd_tolerance = in.number(0, 1e-6);
  Decoder dec{in, in.flag(25)};
  Data d;
  d.a.resize(n, n);
  d.b.resize(n, m);
  dec.state_matrix(d.a);
  dec.input_matrix(d.b);
  dec.weights(d);
  if (rtoc_fuzz::dump_enabled()) dump(d, st);

  // One-off solve; its zero-initialised result is the "previous solution".
  Result fresh;
  fresh.P = MatrixXd::Zero(n, n);
  fresh.K = MatrixXd::Zero(m, n);
  const Result once =
      d.with_s ? rtoc::solve_dare(d.a, d.b, d.q, d.r, d.s, st) : rtoc::solve_dare(d.a, d.b, d.q, d.r, st);
  check_result(d, once, fresh, st);

  Solver solver(st, n, m);
  const Result first = solve(solver, d);
  FUZZ_CHECK(first.status == once.status && rtoc_fuzz::same_bits(first.P, once.P) &&
                 rtoc_fuzz::same_bits(first.K, once.K) && rtoc_fuzz::same_bits(first.residual, once.residual),
             "DareSolver::solve differs from solve_dare on the same data");

  // Second problem on the same solver: perturbed A and Q (the kept-solution check).
  Data d2 = d;
  for (Index j = 0; j < n; ++j)
    for (Index i = 0; i < n; ++i) d2.a(i, j) += 0.1 * dec.num(-1, 1);
  if (in.flag()) {
    const Index i = in.integer(0, int(n) - 1);
    d2.q(i, i) += dec.num(-1, 5);
  }
  if (rtoc_fuzz::dump_enabled()) dump(d2, st);
  const Result second = solve(solver, d2);
  check_result(d2, second, first, st);
  return 0;
}
