#pragma once
// Independent check of an OcpQpIpm (RiccatiIpm) result against its problem, used by
// fuzz_riccati_ipm and fuzz_rti.
//
// check_ocp_qp_success() recomputes, from the problem data and the solver's public
// accessors only, what a Success of qp/ocp_qp_ipm.hpp promises (docs/qp.md,
// "Termination"):
//   |rx, ru|_inf <= max(tol_stationarity * max(1, |q, r, z|), 8 eps T)   (T: the largest
//                   term of the stationarity rows; bounded here by their |.|-sums)
//   |rb|_inf     <= tol_equality        * max(1, |b|, |x0|)
//   |rq|_inf     <= tol_inequality      * max(1, |finite bounds|)
//   mu           <= tol_complementarity * max(1, |q, r, z|)
// and the reported objective equals the cost at the solution (when that is finite:
// with x0 fixed it contains x0'Q x0, which overflows for huge finite Q),
// each up to the rounding of evaluating the residual twice (the solver's evaluation
// and this one): an allowance of kRound * eps * (sum of the absolute values of the
// terms). The solver's own reported residuals must meet the tolerances exactly. The
// soft slacks' multipliers ls are not exposed; their sign is checked through
// rs = Z s + z - lam - ls ~ 0 with ls > 0, i.e. Z s + z - lam >= -tol, and only the
// t'lam part of mu is bounded (s'ls >= 0). Sign conventions: lam, t > 0 on present
// sides, lam = 0 and s = 0 where a side is absent, s = 0 on hard sides, s > 0 on soft ones;
// x_0 = x0 (equal values) when x0 is fixed.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "fuzz_check.hpp"
#include "rtoc/qp/ocp_qp_ipm.hpp"

namespace rtoc_fuzz {

/// Factor of the rounding allowance (see the file comment): both evaluations of a
/// residual of at most ~16 products err by at most 16 eps times the sum of |terms| each.
constexpr double kRound = 64.0;

/// Problem scales and inequality count exactly as OcpQpIpm::setup computes them.
struct OcpScales {
  double stat = 1, eq = 1, ineq = 1;
  Eigen::Index m = 0;
};

/// Row bounds of stage k in the solver's numbering [x; u; g], with presence and softness.
struct OcpRows {
  Eigen::VectorXd lb, ub;
  Eigen::Matrix<bool, Eigen::Dynamic, 1> has_l, has_u, soft_l, soft_u;
};

template <class Qp>
OcpRows ocp_rows_of(const Qp& qp, Eigen::Index k) {
  const Eigen::Index nx = qp.nx(), nu = qp.nu(), ng = qp.ng(), nc = nx + nu + ng, n = qp.horizon();
  const auto& s = qp[k];
  OcpRows r;
  r.lb.resize(nc);
  r.ub.resize(nc);
  r.has_l.resize(nc);
  r.has_u.resize(nc);
  r.soft_l.resize(nc);
  r.soft_u.resize(nc);
  r.lb << s.lbx, s.lbu, s.lg;
  r.ub << s.ubx, s.ubu, s.ug;
  for (Eigen::Index i = 0; i < nc; ++i) {
    bool active = true;
    if (i < nx && k == 0 && qp.x0_fixed) active = false;
    if (i >= nx && i < nx + nu && k == n) active = false;
    r.has_l(i) = active && r.lb(i) > -kInf;
    r.has_u(i) = active && r.ub(i) < kInf;
    r.soft_l(i) = r.has_l(i) && (s.zl(i) > 0 || s.Zl(i) > 0);
    r.soft_u(i) = r.has_u(i) && (s.zu(i) > 0 || s.Zu(i) > 0);
  }
  return r;
}

template <class Qp>
OcpScales ocp_scales(const Qp& qp) {
  OcpScales sc;
  const Eigen::Index n = qp.horizon();
  if (qp.x0_fixed) sc.eq = std::max(sc.eq, max_abs(qp.x0));
  for (Eigen::Index k = 0; k <= n; ++k) {
    const auto& s = qp[k];
    const OcpRows r = ocp_rows_of(qp, k);
    for (Eigen::Index i = 0; i < r.lb.size(); ++i) {
      if (r.has_l(i)) sc.ineq = std::max(sc.ineq, std::fabs(r.lb(i)));
      if (r.has_u(i)) sc.ineq = std::max(sc.ineq, std::fabs(r.ub(i)));
      sc.m += Eigen::Index(r.has_l(i)) + Eigen::Index(r.has_u(i)) + Eigen::Index(r.soft_l(i)) +
              Eigen::Index(r.soft_u(i));
      if (r.soft_l(i)) sc.stat = std::max(sc.stat, double(s.zl(i)));
      if (r.soft_u(i)) sc.stat = std::max(sc.stat, double(s.zu(i)));
    }
    sc.stat = std::max(sc.stat, max_abs(s.q));
    if (k < n) {
      sc.stat = std::max(sc.stat, max_abs(s.r));
      sc.eq = std::max(sc.eq, max_abs(s.b));
    }
  }
  return sc;
}

/// Checks of a Success (file comment). `who` names the caller in messages.
template <class Qp, class Solver>
void check_ocp_qp_success(const Qp& qp, const Solver& solver, const char* who) {
  using Eigen::Index;
  using Eigen::MatrixXd;
  using Eigen::VectorXd;
  const auto& info = solver.info();
  const auto& st = solver.settings();
  const Index n = qp.horizon(), nx = qp.nx(), nu = qp.nu(), ng = qp.ng(), nc = nx + nu + ng;
  const OcpScales sc = ocp_scales(qp);
  // The solver's rounding floor 8 eps T of the stationarity test, T = the largest of
  // |Q x + S'u|, |R u + S x|, |E'pi - G'lam| at the solution (rows counted by the solver:
  // rx at stage 0 only with x0 free) and max(1, |C|, |D|) max(|lam_l|, |lam_u|) per stage.
  // Each of the first is at most the |.|-sum of its terms, so this bound of T errs on the
  // side of the solver.
  double tmax = 0;
  for (Index k = 0; k <= n; ++k) {
    const auto& s = qp[k];
    const bool term = (k == n);
    const VectorXd x = solver.x(k);
    const VectorXd uk = term ? VectorXd::Zero(nu) : VectorXd(solver.u(k));
    const VectorXd net = (solver.lam_lower(k) - solver.lam_upper(k)).cwiseAbs();
    VectorXd tx = s.Q.cwiseAbs() * x.cwiseAbs(), cx = net.head(nx);
    if (ng > 0) cx += s.C.transpose().cwiseAbs() * net.tail(ng);
    if (k > 0) cx += solver.pi(k - 1).cwiseAbs();
    if (!term) {
      const VectorXd pi = solver.pi(k).cwiseAbs();
      tx += s.S.transpose().cwiseAbs() * uk.cwiseAbs();
      cx += s.A.transpose().cwiseAbs() * pi;
      VectorXd tu = s.R.cwiseAbs() * uk.cwiseAbs() + s.S.cwiseAbs() * x.cwiseAbs();
      VectorXd cu = net.segment(nx, nu) + s.B.transpose().cwiseAbs() * pi;
      if (ng > 0) cu += s.D.transpose().cwiseAbs() * net.tail(ng);
      tmax = std::max({tmax, max_abs(tu), max_abs(cu)});
    }
    if (k > 0 || !qp.x0_fixed) tmax = std::max({tmax, max_abs(tx), max_abs(cx)});
    // max(1, |C|, |D|) max(|lam_l|, |lam_u|), as the solver adds it at every stage.
    double gmax = 1;
    if (ng > 0) {
      gmax = std::max(gmax, max_abs(s.C));
      if (!term) gmax = std::max(gmax, max_abs(s.D));
    }
    tmax = std::max(tmax, gmax * std::max(max_abs(solver.lam_lower(k)), max_abs(solver.lam_upper(k))));
  }
  // tmax bounds T from above by |.|-sums, which can overflow where T itself does not (terms
  // that cancel at data scales ~1e300): the bound then says nothing, and neither does the floor.
  const double floor_s = std::isfinite(tmax) ? 8 * kEps * tmax * (1 + 1e-6) : std::numeric_limits<double>::infinity();
  const double tol_s = std::max(st.tol_stationarity * sc.stat, floor_s), tol_e = st.tol_equality * sc.eq;
  const double tol_i = st.tol_inequality * sc.ineq, tol_c = st.tol_complementarity * sc.stat;

  FUZZ_CHECK(info.iterations <= st.max_iterations, "%s: %d iterations > cap %d", who, info.iterations,
             st.max_iterations);
  FUZZ_CHECK(info.res_stationarity <= tol_s, "%s: reported stationarity %.3e > %.3e", who,
             info.res_stationarity, tol_s);
  FUZZ_CHECK(info.res_equality <= tol_e, "%s: reported equality residual %.3e > %.3e", who, info.res_equality,
             tol_e);
  FUZZ_CHECK(info.res_inequality <= tol_i, "%s: reported inequality residual %.3e > %.3e", who,
             info.res_inequality, tol_i);
  FUZZ_CHECK(info.res_complementarity <= tol_c, "%s: reported mu %.3e > %.3e", who, info.res_complementarity,
             tol_c);
  FUZZ_CHECK(info.inequality_count == sc.m, "%s: inequality count %ld, expected %ld", who,
             long(info.inequality_count), long(sc.m));
  // x_0 = x0 exactly (as values: the update x_0 += alpha * 0 turns -0 into +0).
  if (qp.x0_fixed)
    FUZZ_CHECK((solver.x(0).array() == qp.x0.array()).all(), "%s: x_0 differs from the fixed x0", who);

  double comp = 0, comp_abs = 0, obj = 0, obj_abs = 0;
  VectorXd v(nc), vabs(nc), net(nc), u(nu), rx(nx), rxa(nx), ru(nu), rua(nu), rb(nx), rba(nx);
  for (Index k = 0; k <= n; ++k) {
    const auto& s = qp[k];
    const bool term = (k == n);
    const OcpRows r = ocp_rows_of(qp, k);
    const VectorXd x = solver.x(k);
    if (term) u.setZero(); else u = solver.u(k);
    const VectorXd ll = solver.lam_lower(k), lu = solver.lam_upper(k);
    const VectorXd sl = solver.slack_lower(k), su = solver.slack_upper(k);
    const VectorXd tl = solver.margin_lower(k), tu = solver.margin_upper(k);
    FUZZ_CHECK(finite(x) && finite(u) && finite(ll) && finite(lu) && finite(sl) && finite(su) && finite(tl) &&
                   finite(tu),
               "%s: non-finite solution at stage %ld", who, long(k));
    if (!term) FUZZ_CHECK(finite(solver.pi(k)), "%s: non-finite pi at stage %ld", who, long(k));
    // Row values and their absolute-value sums.
    v.head(nx) = x;
    vabs.head(nx) = x.cwiseAbs();
    v.segment(nx, nu) = u;
    vabs.segment(nx, nu) = u.cwiseAbs();
    if (ng > 0) {
      v.tail(ng) = s.C * x;
      vabs.tail(ng) = s.C.cwiseAbs() * x.cwiseAbs();
      if (!term) {
        v.tail(ng) += s.D * u;
        vabs.tail(ng) += s.D.cwiseAbs() * u.cwiseAbs();
      }
    }
    for (Index i = 0; i < nc; ++i) {
      if (r.has_l(i)) {
        const double rq = v(i) - r.lb(i) + sl(i) - tl(i);
        const double al = kRound * kEps * (vabs(i) + std::fabs(r.lb(i)) + std::fabs(sl(i)) + std::fabs(tl(i)));
        FUZZ_CHECK(std::fabs(rq) <= tol_i + al, "%s: stage %ld row %ld lower: |rq| = %.3e > %.3e + %.3e", who,
                   long(k), long(i), std::fabs(rq), tol_i, al);
        FUZZ_CHECK(tl(i) > 0 && ll(i) >= 0, "%s: stage %ld row %ld lower: t = %g, lam = %g", who, long(k),
                   long(i), tl(i), ll(i));
        comp += tl(i) * ll(i);
        comp_abs += std::fabs(tl(i) * ll(i));
      } else {
        FUZZ_CHECK(ll(i) == 0, "%s: stage %ld row %ld: absent lower side with lam = %g", who, long(k), long(i),
                   ll(i));
      }
      if (r.has_u(i)) {
        const double rq = r.ub(i) - v(i) + su(i) - tu(i);
        const double al = kRound * kEps * (vabs(i) + std::fabs(r.ub(i)) + std::fabs(su(i)) + std::fabs(tu(i)));
        FUZZ_CHECK(std::fabs(rq) <= tol_i + al, "%s: stage %ld row %ld upper: |rq| = %.3e > %.3e + %.3e", who,
                   long(k), long(i), std::fabs(rq), tol_i, al);
        FUZZ_CHECK(tu(i) > 0 && lu(i) >= 0, "%s: stage %ld row %ld upper: t = %g, lam = %g", who, long(k),
                   long(i), tu(i), lu(i));
        comp += tu(i) * lu(i);
        comp_abs += std::fabs(tu(i) * lu(i));
      } else {
        FUZZ_CHECK(lu(i) == 0, "%s: stage %ld row %ld: absent upper side with lam = %g", who, long(k), long(i),
                   lu(i));
      }
      if (r.soft_l(i)) {
        FUZZ_CHECK(sl(i) > 0, "%s: stage %ld row %ld: soft lower slack %g", who, long(k), long(i), sl(i));
        const double ls = s.Zl(i) * sl(i) + s.zl(i) - ll(i);
        const double al = kRound * kEps * (std::fabs(s.Zl(i) * sl(i)) + s.zl(i) + ll(i));
        FUZZ_CHECK(ls >= -(tol_s + al), "%s: stage %ld row %ld: implied soft multiplier %.3e < 0", who, long(k),
                   long(i), ls);
        obj += s.zl(i) * sl(i) + 0.5 * s.Zl(i) * sl(i) * sl(i);
        obj_abs += s.zl(i) * sl(i) + 0.5 * s.Zl(i) * sl(i) * sl(i);
      } else {
        FUZZ_CHECK(sl(i) == 0, "%s: stage %ld row %ld: hard lower side with slack %g", who, long(k), long(i),
                   sl(i));
      }
      if (r.soft_u(i)) {
        FUZZ_CHECK(su(i) > 0, "%s: stage %ld row %ld: soft upper slack %g", who, long(k), long(i), su(i));
        const double ls = s.Zu(i) * su(i) + s.zu(i) - lu(i);
        const double al = kRound * kEps * (std::fabs(s.Zu(i) * su(i)) + s.zu(i) + lu(i));
        FUZZ_CHECK(ls >= -(tol_s + al), "%s: stage %ld row %ld: implied soft multiplier %.3e < 0", who, long(k),
                   long(i), ls);
        obj += s.zu(i) * su(i) + 0.5 * s.Zu(i) * su(i) * su(i);
        obj_abs += s.zu(i) * su(i) + 0.5 * s.Zu(i) * su(i) * su(i);
      } else {
        FUZZ_CHECK(su(i) == 0, "%s: stage %ld row %ld: hard upper side with slack %g", who, long(k), long(i),
                   su(i));
      }
    }
    // Stationarity.
    net = ll - lu;
    rx = s.Q * x + s.q - net.head(nx);
    rxa = s.Q.cwiseAbs() * x.cwiseAbs() + s.q.cwiseAbs() + net.head(nx).cwiseAbs();
    if (ng > 0) {
      rx -= s.C.transpose() * net.tail(ng);
      rxa += s.C.transpose().cwiseAbs() * net.tail(ng).cwiseAbs();
    }
    if (k > 0) {
      rx -= solver.pi(k - 1);
      rxa += solver.pi(k - 1).cwiseAbs();
    }
    if (!term) {
      const VectorXd pi = solver.pi(k);
      rx += s.A.transpose() * pi + s.S.transpose() * u;
      rxa += s.A.transpose().cwiseAbs() * pi.cwiseAbs() + s.S.transpose().cwiseAbs() * u.cwiseAbs();
      ru = s.R * u + s.S * x + s.r + s.B.transpose() * pi - net.segment(nx, nu);
      rua = s.R.cwiseAbs() * u.cwiseAbs() + s.S.cwiseAbs() * x.cwiseAbs() + s.r.cwiseAbs() +
            s.B.transpose().cwiseAbs() * pi.cwiseAbs() + net.segment(nx, nu).cwiseAbs();
      if (ng > 0) {
        ru -= s.D.transpose() * net.tail(ng);
        rua += s.D.transpose().cwiseAbs() * net.tail(ng).cwiseAbs();
      }
      for (Index i = 0; i < nu; ++i)
        FUZZ_CHECK(std::fabs(ru(i)) <= tol_s + kRound * kEps * rua(i),
                   "%s: stage %ld: |ru_%ld| = %.3e > %.3e + %.3e", who, long(k), long(i), std::fabs(ru(i)), tol_s,
                   kRound * kEps * rua(i));
      // Dynamics.
      const VectorXd xn = solver.x(k + 1);
      rb = s.A * x + s.B * u + s.b - xn;
      rba = s.A.cwiseAbs() * x.cwiseAbs() + s.B.cwiseAbs() * u.cwiseAbs() + s.b.cwiseAbs() + xn.cwiseAbs();
      for (Index i = 0; i < nx; ++i)
        FUZZ_CHECK(std::fabs(rb(i)) <= tol_e + kRound * kEps * rba(i),
                   "%s: stage %ld: |rb_%ld| = %.3e > %.3e + %.3e", who, long(k), long(i), std::fabs(rb(i)), tol_e,
                   kRound * kEps * rba(i));
      obj += 0.5 * u.dot(s.R * u) + s.r.dot(u) + u.dot(s.S * x);
      obj_abs += 0.5 * u.cwiseAbs().dot(s.R.cwiseAbs() * u.cwiseAbs()) + s.r.cwiseAbs().dot(u.cwiseAbs()) +
                 u.cwiseAbs().dot(s.S.cwiseAbs() * x.cwiseAbs());
    }
    if (k > 0 || !qp.x0_fixed) {
      for (Index i = 0; i < nx; ++i)
        FUZZ_CHECK(std::fabs(rx(i)) <= tol_s + kRound * kEps * rxa(i),
                   "%s: stage %ld: |rx_%ld| = %.3e > %.3e + %.3e", who, long(k), long(i), std::fabs(rx(i)), tol_s,
                   kRound * kEps * rxa(i));
    }
    obj += 0.5 * x.dot(s.Q * x) + s.q.dot(x);
    if (dump_enabled()) {
      std::ostringstream o;
      o << "  stage " << k << ": x = " << x.transpose() << ", u = " << u.transpose() << ", sl = " << sl.transpose()
        << ", su = " << su.transpose() << ", objective so far " << obj << "\n";
      std::fprintf(stderr, "%s", o.str().c_str());
    }
    obj_abs += 0.5 * x.cwiseAbs().dot(s.Q.cwiseAbs() * x.cwiseAbs()) + s.q.cwiseAbs().dot(x.cwiseAbs());
  }
  if (sc.m > 0) {
    const double bound = double(sc.m) * tol_c + kRound * kEps * comp_abs;
    FUZZ_CHECK(comp <= bound, "%s: sum t lam = %.3e > m tol = %.3e", who, comp, bound);
  }
  // The objective includes constant terms (x0'Q x0 with x0 fixed) that may overflow on
  // finite data; it is compared only when its absolute-value sum is finite.
  // Plus the absolute error of gradual underflow: a product or sum below the normal range
  // errs by up to one denorm_min, not eps relative (an objective of -6.6e-317 evaluated in
  // two orders differed by one denorm_min); at most ~2 operations per term, in each of the
  // two evaluations, with <= (N + 1)(nx + nu + ng + 1)^2 terms.
  const double nrow = double(qp.nx() + qp.nu() + qp.ng() + 1);
  const double oal = kRound * kEps * obj_abs +
                     4.0 * double(qp.horizon() + 1) * nrow * nrow * std::numeric_limits<double>::denorm_min();
  if (std::isfinite(oal))
    FUZZ_CHECK(std::fabs(obj - info.objective) <= oal, "%s: objective %.17g, recomputed %.17g (allowance %.3e)",
             who, info.objective, obj, oal);
}

/// Print an OcpQp to stderr (for triage: the targets call it when RTOC_FUZZ_DUMP is set).
template <class Qp>
void dump_ocp_qp(const Qp& qp) {
  const Eigen::IOFormat f(17, Eigen::DontAlignCols, " ", "; ", "", "", "[", "]");
  std::fprintf(stderr, "OcpQp N=%ld nx=%ld nu=%ld ng=%ld x0_fixed=%d\n", long(qp.horizon()), long(qp.nx()),
               long(qp.nu()), long(qp.ng()), int(qp.x0_fixed));
  auto p = [&](const char* n, const auto& m) {
    std::ostringstream o;
    o << m.format(f);
    std::fprintf(stderr, "  %s = %s\n", n, o.str().c_str());
  };
  p("x0", qp.x0);
  for (Eigen::Index k = 0; k <= qp.horizon(); ++k) {
    const auto& s = qp[k];
    std::fprintf(stderr, " stage %ld\n", long(k));
    p("A", s.A); p("B", s.B); p("b", s.b); p("Q", s.Q); p("S", s.S); p("R", s.R); p("q", s.q); p("r", s.r);
    p("lbx", s.lbx); p("ubx", s.ubx); p("lbu", s.lbu); p("ubu", s.ubu); p("C", s.C); p("D", s.D);
    p("lg", s.lg); p("ug", s.ug); p("zl", s.zl); p("zu", s.zu); p("Zl", s.Zl); p("Zu", s.Zu);
  }
}

/// Copy of everything an OcpQpIpm exposes as its solution, for the "kept on failure" check.
struct OcpSolutionCopy {
  std::vector<Eigen::VectorXd> x, u, pi, ll, lu, sl, su, tl, tu;

  template <class Solver>
  static OcpSolutionCopy of(const Solver& s) {
    OcpSolutionCopy c;
    const Eigen::Index n = s.horizon();
    for (Eigen::Index k = 0; k <= n; ++k) {
      c.x.push_back(s.x(k));
      if (k < n) {
        c.u.push_back(s.u(k));
        c.pi.push_back(s.pi(k));
      }
      c.ll.push_back(s.lam_lower(k));
      c.lu.push_back(s.lam_upper(k));
      c.sl.push_back(s.slack_lower(k));
      c.su.push_back(s.slack_upper(k));
      c.tl.push_back(s.margin_lower(k));
      c.tu.push_back(s.margin_upper(k));
    }
    return c;
  }

  /// True when `s` still exposes exactly (bit for bit) this copy, all entries finite.
  template <class Solver>
  bool unchanged_in(const Solver& s) const {
    const Eigen::Index n = s.horizon();
    for (Eigen::Index k = 0; k <= n; ++k) {
      const size_t i = size_t(k);
      if (!same_bits(x[i], s.x(k)) || !finite(x[i])) return false;
      if (k < n && (!same_bits(u[i], s.u(k)) || !same_bits(pi[i], s.pi(k)) || !finite(u[i]) || !finite(pi[i])))
        return false;
      if (!same_bits(ll[i], s.lam_lower(k)) || !same_bits(lu[i], s.lam_upper(k)) ||
          !same_bits(sl[i], s.slack_lower(k)) || !same_bits(su[i], s.slack_upper(k)) ||
          !same_bits(tl[i], s.margin_lower(k)) || !same_bits(tu[i], s.margin_upper(k)))
        return false;
    }
    return true;
  }
};

}  // namespace rtoc_fuzz
