// Riccati OCP-QP interior point: references are an independent dense KKT solve,
// manufactured KKT points, the dense-KKT IPM baseline, closed forms and perturbation tests.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <utility>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/qp/ocp_qp.hpp"
#include "rtoc/qp/ocp_qp_dense.hpp"
#include "rtoc/qp/riccati_ipm.hpp"
#include "ocp_qp_random.hpp"

namespace {

using rtoc::Index;
using rtoc::Status;
using MatX = Eigen::MatrixXd;
using VecX = Eigen::VectorXd;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int D = rtoc::Dynamic;

using DynQp = rtoc::OcpQp<double, D, D, D, D>;
using DynIpm = rtoc::RiccatiIpm<double, D, D, D, D>;
using DynDense = rtoc::OcpQpDenseIpm<double, D, D, D, D>;
using ocp_qp_random::add_feasible_bounds;
using ocp_qp_random::fill_random;
using ocp_qp_random::max_diff_solvers;
using ocp_qp_random::tight;
using ocp_qp_random::trial_problem;


/// Independent reference for a QP without inequalities: assemble the full KKT matrix of
/// min 0.5 z'Hz + g'z s.t. E z = e (z = [x_0?, u_0, x_1, ..., x_N]) and solve it by LDLT
/// with partial-pivoting LU as a cross-check of the factorisation.
struct DenseReference {
  MatX X, U, Pi;  // columns: stages
};
template <class Qp>
DenseReference dense_equality_solve(const Qp& qp) {
  const Index nx = qp.nx(), nu = qp.nu(), n = qp.horizon();
  const bool fx = qp.x0_fixed;
  auto xo = [&](Index k) { return (fx ? -nx : 0) + k * (nx + nu); };
  auto uo = [&](Index k) { return xo(k) + nx; };
  const Index nz = xo(n) + nx, ne = n * nx, dim = nz + ne;
  MatX K = MatX::Zero(dim, dim);
  VecX rhs = VecX::Zero(dim);
  for (Index k = 0; k <= n; ++k) {
    const auto& s = qp[k];
    const bool hasx = !(k == 0 && fx);
    if (hasx) {
      K.block(xo(k), xo(k), nx, nx) = s.Q;
      rhs.segment(xo(k), nx) = -s.q;
    }
    if (k == n) break;
    K.block(uo(k), uo(k), nu, nu) = s.R;
    rhs.segment(uo(k), nu) = -s.r;
    if (hasx) {
      K.block(uo(k), xo(k), nu, nx) = s.S;
      K.block(xo(k), uo(k), nx, nu) = s.S.transpose();
    } else {
      rhs.segment(uo(k), nu) -= s.S * qp.x0;
    }
    // rows: A x_k + B u_k - x_{k+1} = -b_k
    const Index eo = nz + k * nx;
    if (hasx) {
      K.block(eo, xo(k), nx, nx) = s.A;
      K.block(xo(k), eo, nx, nx) = s.A.transpose();
    }
    K.block(eo, uo(k), nx, nu) = s.B;
    K.block(uo(k), eo, nu, nx) = s.B.transpose();
    K.block(eo, xo(k + 1), nx, nx) = -MatX::Identity(nx, nx);
    K.block(xo(k + 1), eo, nx, nx) = -MatX::Identity(nx, nx);
    rhs.segment(eo, nx) = -s.b;
    if (!hasx) rhs.segment(eo, nx) -= s.A * qp.x0;
  }
  const VecX sol = K.ldlt().solve(rhs);
  const VecX sol_lu = K.partialPivLu().solve(rhs);
  EXPECT_LE((sol - sol_lu).lpNorm<Eigen::Infinity>(), 1e-9 * (1 + sol.lpNorm<Eigen::Infinity>()));
  DenseReference r{MatX(nx, n + 1), MatX(nu, n), MatX(nx, n)};
  for (Index k = 0; k <= n; ++k) {
    r.X.col(k) = (k == 0 && fx) ? VecX(qp.x0) : VecX(sol.segment(xo(k), nx));
    if (k < n) {
      r.U.col(k) = sol.segment(uo(k), nu);
      r.Pi.col(k) = sol.segment(nz + k * nx, nx);
    }
  }
  return r;
}

template <class Solver>
double max_diff_primal(const Solver& s, const DenseReference& r) {
  double e = 0;
  for (Index k = 0; k <= s.horizon(); ++k) {
    e = std::max(e, (s.x(k) - r.X.col(k)).template lpNorm<Eigen::Infinity>());
    if (k < s.horizon()) e = std::max(e, (s.u(k) - r.U.col(k)).template lpNorm<Eigen::Infinity>());
  }
  return e;
}
template <class Solver>
double max_diff_dual(const Solver& s, const DenseReference& r) {
  double e = 0;
  for (Index k = 0; k < s.horizon(); ++k)
    e = std::max(e, (s.pi(k) - r.Pi.col(k)).template lpNorm<Eigen::Infinity>());
  return e;
}


// ---------------------------------------------------------------------------------------
// Problems without inequalities: one Riccati pass, equal to the direct KKT solve.

TEST(RiccatiIpmEquality, MatchesDenseKktAtRandomSizes) {
  std::mt19937 gen(1);
  for (int trial = 0; trial < 12; ++trial) {
    const Index nx = 1 + trial % 6, nu = 1 + trial % 3, n = 1 + 3 * trial;
    DynQp qp(n, nx, nu, 0);
    fill_random(qp, gen);
    qp.x0_fixed = (trial % 2 == 0);
    DynIpm solver({}, n, nx, nu, 0);
    const auto& info = solver.solve(qp);
    ASSERT_EQ(info.status, Status::Success) << rtoc::to_string(info.status);
    // One factorisation: a QP without inequalities is solved by one Newton step.
    EXPECT_EQ(info.iterations, 1);
    const DenseReference ref = dense_equality_solve(qp);
    // 1e-10: both are backward-stable direct solves of a system with condition ~1e3
    // (A scaled to spectral radius 1, Q, R >= 0.1 I), solution entries O(10).
    EXPECT_LE(max_diff_primal(solver, ref), 1e-10) << "trial " << trial;
    EXPECT_LE(max_diff_dual(solver, ref), 1e-10) << "trial " << trial;
  }
}

TEST(RiccatiIpmEquality, GainsPredictTheResponseToAnInitialStatePerturbation) {
  // Without inequalities the solution is affine in x0, u_0(x0 + d) - u_0(x0) = K_0 d exactly;
  // differences of two independent solves check the exported gain.
  std::mt19937 gen(2);
  DynQp qp(15, 4, 2, 0);
  fill_random(qp, gen);
  DynIpm solver({}, 15, 4, 2, 0);
  ASSERT_EQ(solver.solve(qp).status, Status::Success);
  const VecX u0 = solver.u(0), u3 = solver.u(3), x3 = solver.x(3);
  const MatX K0 = solver.gain(0), K3 = solver.gain(3);
  const VecX d = VecX::LinSpaced(4, -0.3, 0.5);
  qp.x0 += d;
  ASSERT_EQ(solver.solve(qp).status, Status::Success);
  // 1e-10: linear algebra round-off on O(1) quantities.
  EXPECT_LE((solver.u(0) - u0 - K0 * d).lpNorm<Eigen::Infinity>(), 1e-10);
  EXPECT_LE((solver.u(3) - u3 - K3 * (solver.x(3) - x3)).lpNorm<Eigen::Infinity>(), 1e-10);
}

TEST(RiccatiIpmEquality, ResolveWithTheKeptFactorisationMatchesDenseKktForNewData) {
  // resolve() skips the factorisation: for new x0, q, r, b with the same matrices its
  // solution must be the direct KKT solve of the new problem (independent reference), with
  // no factorisation counted.
  std::mt19937 gen(3);
  for (int trial = 0; trial < 6; ++trial) {
    const Index nx = 2 + trial, nu = 1 + trial % 3, n = 5 + 4 * trial;
    DynQp qp(n, nx, nu, 0);
    fill_random(qp, gen);
    qp.x0_fixed = (trial % 3 != 2);  // x0 free in two trials: P_0's factor is kept too
    DynIpm solver({}, n, nx, nu, 0);
    ASSERT_EQ(solver.solve(qp).status, Status::Success);
    EXPECT_EQ(solver.info().factorizations, 1);
    std::normal_distribution<double> nd(0.0, 1.0);
    for (int round = 0; round < 3; ++round) {
      for (Index i = 0; i < nx; ++i) qp.x0(i) = nd(gen);
      for (Index k = 0; k <= n; ++k) {
        for (Index i = 0; i < nx; ++i) qp[k].q(i) = nd(gen);
        if (k == n) continue;
        for (Index i = 0; i < nu; ++i) qp[k].r(i) = nd(gen);
        for (Index i = 0; i < nx; ++i) qp[k].b(i) = 0.1 * nd(gen);
      }
      const auto& info = solver.resolve(qp);
      ASSERT_EQ(info.status, Status::Success) << rtoc::to_string(info.status);
      EXPECT_EQ(info.iterations, 1);
      EXPECT_EQ(info.factorizations, 0);
      const DenseReference ref = dense_equality_solve(qp);
      // 1e-10 as in MatchesDenseKktAtRandomSizes: two backward-stable direct solves.
      EXPECT_LE(max_diff_primal(solver, ref), 1e-10) << "trial " << trial << " round " << round;
      EXPECT_LE(max_diff_dual(solver, ref), 1e-10) << "trial " << trial << " round " << round;
    }
  }
}

TEST(RiccatiIpmEquality, ResolveFactorisesWhenTheKeptFactorisationDoesNotApply) {
  // With inequalities (barrier terms change the matrix every iteration), after a change of
  // reg_primal or of the x0 mode, or before any solve, resolve() is solve(): the same
  // iterations and factorisations as a fresh solver's solve() (bit-identical solution).
  std::mt19937 gen(4);
  DynQp qp(12, 3, 2, 0);
  fill_random(qp, gen);
  DynIpm a({}, 12, 3, 2, 0), b({}, 12, 3, 2, 0);
  // Before any solve.
  ASSERT_EQ(a.resolve(qp).status, Status::Success);
  EXPECT_EQ(a.info().factorizations, 1);
  // Another x0 mode than the kept factorisation's.
  qp.x0_fixed = false;
  ASSERT_EQ(a.resolve(qp).status, Status::Success);
  EXPECT_EQ(a.info().factorizations, 1);
  ASSERT_EQ(b.solve(qp).status, Status::Success);
  EXPECT_EQ(max_diff_solvers(a, b, true), 0.0);
  // Another regularisation.
  a.settings().reg_primal = 1e-3;
  b.settings().reg_primal = 1e-3;
  ASSERT_EQ(a.resolve(qp).status, Status::Success);
  EXPECT_EQ(a.info().factorizations, 1);
  ASSERT_EQ(b.solve(qp).status, Status::Success);
  EXPECT_EQ(max_diff_solvers(a, b, true), 0.0);
  // Inequalities: a full interior-point run, one factorisation per iteration.
  add_feasible_bounds(qp, gen);
  const auto& ia = a.resolve(qp);
  ASSERT_EQ(ia.status, Status::Success);
  EXPECT_GT(ia.iterations, 2);
  EXPECT_EQ(ia.factorizations, ia.iterations);
  const auto& ib = b.solve(qp);
  EXPECT_EQ(ia.iterations, ib.iterations);
  EXPECT_EQ(max_diff_solvers(a, b, true), 0.0);
  // And after that run no barrier-free factorisation is kept: the next equality-only
  // resolve() factorises again.
  DynQp eq(12, 3, 2, 0);
  std::mt19937 gen2(4);
  fill_random(eq, gen2);
  eq.x0_fixed = false;
  ASSERT_EQ(a.resolve(eq).status, Status::Success);
  EXPECT_EQ(a.info().factorizations, 1);
  // Rejected input keeps the kept factorisation and the solution.
  const VecX u0 = a.u(0);
  eq[2].q(1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(a.resolve(eq).status, Status::InvalidInput);
  EXPECT_EQ(a.u(0), u0);
  eq[2].q(1) = 0.5;
  ASSERT_EQ(a.resolve(eq).status, Status::Success);
  EXPECT_EQ(a.info().factorizations, 0);
}

// Every accessor of a and b bit for bit equal (primal, duals, slacks, margins).
template <class S1, class S2>
bool same_solution(const S1& a, const S2& b) {
  const auto eq = [](const auto& p, const auto& q) { return (VecX(p).array() == VecX(q).array()).all(); };
  for (Index k = 0; k <= a.horizon(); ++k) {
    if (!eq(a.x(k), b.x(k)) || !eq(a.lam_lower(k), b.lam_lower(k)) || !eq(a.lam_upper(k), b.lam_upper(k)) ||
        !eq(a.slack_lower(k), b.slack_lower(k)) || !eq(a.slack_upper(k), b.slack_upper(k)) ||
        !eq(a.margin_lower(k), b.margin_lower(k)) || !eq(a.margin_upper(k), b.margin_upper(k)))
      return false;
    if (k < a.horizon() && (!eq(a.u(k), b.u(k)) || !eq(a.pi(k), b.pi(k)))) return false;
  }
  return true;
}

TEST(RiccatiIpmHistory, ASolverWithAnyHistoryGivesTheFreshSolversSolution) {
  // A solver keeps per-stage state between solves that depends on the previous problems:
  // masks and bounds cleared only where a stage had rows, the placeholder multipliers and
  // slacks of problems without inequalities written once per iterate buffer, work arrays
  // left part-written by a problem rejected half-way through the validating setup pass.
  // Reference: a fresh solver per problem, which has none of that state. The same
  // arithmetic on the same data gives the same bits, so equality is exact (resolve():
  // the kept factorisation is of the same matrices as the fresh solver's).
  const Index n = 8, nx = 3, nu = 2, ng = 1;
  std::mt19937 gen(31);
  DynQp plain(n, nx, nu, ng);
  fill_random(plain, gen);
  DynQp boxed = plain;
  add_feasible_bounds(boxed, gen, 0.3);  // x, u and general-row bounds, some soft
  DynQp inputs = plain;                  // input bounds on the odd stages only
  for (Index k = 1; k < n; k += 2) {
    inputs[k].lbu.setConstant(-0.2);
    inputs[k].ubu.setConstant(0.2);
  }
  DynQp moved = plain;  // plain with a new x0 and gradients: resolve() keeps the factor
  moved.x0 *= -0.5;
  moved[3].q(0) += 1;
  DynQp bad_late = plain;  // rejected at the last stage, after the others were set up
  bad_late[n].q(nx - 1) = std::numeric_limits<double>::quiet_NaN();
  DynQp bad_mid = boxed;
  bad_mid[n / 2].A(0, 1) = kInf;

  DynIpm solver({}, n, nx, nu, ng);
  struct Step {
    const DynQp* qp;
    bool resolve;
    Status status;
    const char* label;
  };
  const Step steps[] = {
      {&plain, false, Status::Success, "plain"},        {&plain, false, Status::Success, "plain again"},
      {&boxed, false, Status::Success, "boxed"},        {&bad_mid, false, Status::InvalidInput, "bad mid"},
      {&plain, false, Status::Success, "plain after boxed"}, {&plain, false, Status::Success, "plain twice after boxed"},
      {&inputs, false, Status::Success, "inputs"},
      {&plain, false, Status::Success, "plain after inputs"}, {&bad_late, false, Status::InvalidInput, "bad late"},
      {&moved, true, Status::Success, "resolve moved"}, {&boxed, false, Status::Success, "boxed again"},
      {&bad_late, true, Status::InvalidInput, "bad late resolve"}, {&inputs, false, Status::Success, "inputs again"},
      {&moved, false, Status::Success, "moved"},
  };
  for (const Step& st : steps) {
    const auto& info = st.resolve ? solver.resolve(*st.qp) : solver.solve(*st.qp);
    ASSERT_EQ(info.status, st.status) << st.label;
    if (st.status != Status::Success) continue;
    DynIpm fresh({}, n, nx, nu, ng);
    const auto& ref = fresh.solve(*st.qp);
    ASSERT_EQ(ref.status, Status::Success) << st.label;
    EXPECT_EQ(info.iterations, ref.iterations) << st.label;
    if (st.resolve) {
      EXPECT_EQ(info.factorizations, 0) << st.label;
    }
    EXPECT_TRUE(same_solution(solver, fresh)) << st.label;
  }
}

// ---------------------------------------------------------------------------------------
// Manufactured KKT points.

/// Builds bounds and gradients so that a chosen (x*, u*, pi*, lam*) with a chosen active set
/// is the KKT point: per stage at most one active row (an input bound, a general row, or a
/// bound on the next state), which keeps the active constraints linearly independent with
/// the dynamics (LICQ) and the multipliers unique.
struct Manufactured {
  MatX X, U, Pi;
  std::vector<VecX> lam_l, lam_u;
};
template <class Qp>
Manufactured manufacture(Qp& qp, std::mt19937& gen) {
  std::uniform_real_distribution<double> ud(0.0, 1.0);
  std::normal_distribution<double> nd(0.0, 1.0);
  const Index nx = qp.nx(), nu = qp.nu(), ng = qp.ng(), n = qp.horizon(), nc = nx + nu + ng;
  Manufactured m{MatX(nx, n + 1), MatX(nu, n), MatX(nx, n), {}, {}};
  m.X.col(0) = qp.x0;
  for (Index k = 0; k < n; ++k) {
    for (Index i = 0; i < nu; ++i) m.U(i, k) = nd(gen);
    m.X.col(k + 1) = qp[k].A * m.X.col(k) + qp[k].B * m.U.col(k) + qp[k].b;
    for (Index i = 0; i < nx; ++i) m.Pi(i, k) = nd(gen);
  }
  m.lam_l.assign(size_t(n + 1), VecX::Zero(nc));
  m.lam_u.assign(size_t(n + 1), VecX::Zero(nc));
  for (Index k = 0; k <= n; ++k) {
    auto& s = qp[k];
    VecX v(nc);
    v.head(nx) = m.X.col(k);
    v.segment(nx, nu) = (k < n) ? VecX(m.U.col(k)) : VecX::Zero(nu);
    v.tail(ng) = s.C * m.X.col(k) + ((k < n) ? VecX(s.D * m.U.col(k)) : VecX::Zero(ng));
    // Inactive bounds with a margin in [0.5, 1.5] on every side.
    VecX lb(nc), ub(nc);
    for (Index i = 0; i < nc; ++i) {
      lb(i) = v(i) - 0.5 - ud(gen);
      ub(i) = v(i) + 0.5 + ud(gen);
    }
    s.lbx = lb.head(nx);
    s.ubx = ub.head(nx);
    s.lbu = lb.segment(nx, nu);
    s.ubu = ub.segment(nx, nu);
    s.lg = lb.tail(ng);
    s.ug = ub.tail(ng);
  }
  // Active sets: stage k picks one of {none, u row, g row, x_{k+1} row}.
  for (Index k = 0; k < n; ++k) {
    const int kind = int(ud(gen) * 4);
    Index stage = k, row = -1;
    if (kind == 1) row = nx + Index(ud(gen) * double(nu));
    if (kind == 2 && ng > 0) row = nx + nu + Index(ud(gen) * double(ng));
    if (kind == 3) { stage = k + 1; row = Index(ud(gen) * double(nx)); }
    if (row < 0) continue;
    auto& s = qp[stage];
    const bool lower = ud(gen) < 0.5;
    const double lam = 0.5 + ud(gen);
    VecX v(nc);
    v.head(nx) = m.X.col(stage);
    if (stage < n) {
      v.segment(nx, nu) = m.U.col(stage);
      v.tail(ng) = s.C * m.X.col(stage) + s.D * m.U.col(stage);
    } else {
      v.segment(nx, nu).setZero();
      v.tail(ng) = s.C * m.X.col(stage);
    }
    auto set_bound = [&](Index i, double val, bool lo) {
      if (i < nx) (lo ? s.lbx : s.ubx)(i) = val;
      else if (i < nx + nu) (lo ? s.lbu : s.ubu)(i - nx) = val;
      else (lo ? s.lg : s.ug)(i - nx - nu) = val;
    };
    set_bound(row, v(row), lower);
    (lower ? m.lam_l : m.lam_u)[size_t(stage)](row) = lam;
  }
  // Gradients from stationarity.
  for (Index k = 0; k <= n; ++k) {
    auto& s = qp[k];
    const VecX net = m.lam_l[size_t(k)] - m.lam_u[size_t(k)];
    VecX gx = -(s.Q * m.X.col(k)) + net.head(nx) + s.C.transpose() * net.tail(ng);
    if (k > 0) gx += m.Pi.col(k - 1);
    if (k < n) {
      gx -= s.S.transpose() * m.U.col(k) + s.A.transpose() * m.Pi.col(k);
      s.r = -(s.R * m.U.col(k) + s.S * m.X.col(k) + s.B.transpose() * m.Pi.col(k)) +
            net.segment(nx, nu) + s.D.transpose() * net.tail(ng);
    }
    s.q = gx;
  }
  return m;
}

TEST(RiccatiIpmManufactured, RecoversPrimalDualSolutionAtRandomSizes) {
  std::mt19937 gen(3);
  rtoc::OcpQpIpmSettings<double> st;
  st.tol_stationarity = st.tol_equality = st.tol_inequality = st.tol_complementarity = 1e-12;
  for (int trial = 0; trial < 16; ++trial) {
    const Index nx = 1 + trial % 7, nu = 1 + trial % 4, ng = trial % 3, n = 2 + 2 * trial;
    DynQp qp(n, nx, nu, ng);
    fill_random(qp, gen);
    const Manufactured m = manufacture(qp, gen);
    DynIpm solver(st, n, nx, nu, ng);
    const auto& info = solver.solve(qp);
    ASSERT_EQ(info.status, Status::Success) << "trial " << trial << " " << rtoc::to_string(info.status);
    double ep = 0, ed = 0;
    for (Index k = 0; k <= n; ++k) {
      ep = std::max(ep, (solver.x(k) - m.X.col(k)).lpNorm<Eigen::Infinity>());
      ed = std::max(ed, (solver.lam_lower(k) - m.lam_l[size_t(k)]).lpNorm<Eigen::Infinity>());
      ed = std::max(ed, (solver.lam_upper(k) - m.lam_u[size_t(k)]).lpNorm<Eigen::Infinity>());
      if (k < n) {
        ep = std::max(ep, (solver.u(k) - m.U.col(k)).lpNorm<Eigen::Infinity>());
        ed = std::max(ed, (solver.pi(k) - m.Pi.col(k)).lpNorm<Eigen::Infinity>());
      }
    }
    // 1e-7: the IPM stops at mu <= 1e-12; with strict complementarity (lam* >= 0.5, margins
    // >= 0.5) and LICQ the iterate is within O(mu / margin) of the KKT point, amplified by
    // the conditioning of the KKT matrix (~1e3).
    EXPECT_LE(ep, 1e-7) << "trial " << trial << " iterations " << info.iterations;
    EXPECT_LE(ed, 1e-7) << "trial " << trial << " iterations " << info.iterations;
    EXPECT_LE(info.iterations, 25) << "trial " << trial;
    if (std::getenv("RTOC_QP_VERBOSE")) std::printf("trial %d n %ld nx %ld nu %ld ng %ld it %d ep %.2e ed %.2e\n", trial, long(n), long(nx), long(nu), long(ng), info.iterations, ep, ed);
  }
}




TEST(RiccatiIpmStep, AdaptiveFractionToBoundarySavesIterationsAndKeepsTheSolution) {
  // The same manufactured problems as above, at the default tolerances, with the adaptive
  // fraction to the boundary (default) and with the fixed tau = 0.995 (tau_max = tau_min).
  // Both must recover the manufactured KKT point; the adaptive rule must not take more
  // iterations on any problem and must take fewer in total (measured: 96 -> 86 iterations
  // over the 16 problems). 1e-5: default tolerance 1e-8 on mu, error ~ mu / margin (>= 0.5)
  // times the KKT conditioning (~1e3).
  std::mt19937 gen(3);
  rtoc::OcpQpIpmSettings<double> fixed;
  fixed.fraction_to_boundary_max = fixed.fraction_to_boundary;
  int it_adaptive = 0, it_fixed = 0;
  for (int trial = 0; trial < 16; ++trial) {
    const Index nx = 1 + trial % 7, nu = 1 + trial % 4, ng = trial % 3, n = 2 + 2 * trial;
    DynQp qp(n, nx, nu, ng);
    fill_random(qp, gen);
    const Manufactured m = manufacture(qp, gen);
    DynIpm adaptive({}, n, nx, nu, ng), plain(fixed, n, nx, nu, ng);
    const auto& ia = adaptive.solve(qp);
    const auto& ip = plain.solve(qp);
    ASSERT_EQ(ia.status, Status::Success) << "trial " << trial;
    ASSERT_EQ(ip.status, Status::Success) << "trial " << trial;
    double ea = 0, ep = 0;
    for (Index k = 0; k <= n; ++k) {
      ea = std::max(ea, (adaptive.x(k) - m.X.col(k)).lpNorm<Eigen::Infinity>());
      ep = std::max(ep, (plain.x(k) - m.X.col(k)).lpNorm<Eigen::Infinity>());
    }
    EXPECT_LE(ea, 1e-5) << "trial " << trial;
    EXPECT_LE(ep, 1e-5) << "trial " << trial;
    EXPECT_LE(ia.iterations, ip.iterations) << "trial " << trial;
    it_adaptive += ia.iterations;
    it_fixed += ip.iterations;
  }
  EXPECT_LT(it_adaptive, it_fixed);
  if (std::getenv("RTOC_QP_VERBOSE")) std::printf("iterations adaptive %d fixed %d\n", it_adaptive, it_fixed);
}

TEST(RiccatiIpmLastStage, ProductsKeptWithinASolveAreRecomputedForNewData) {
  // Without inequality rows at stage N the backend keeps PA, PB, B'PB, B'PA, A'PA of stage
  // N-1 from the first factorisation of a solve. Reference: a fresh solver on the same data,
  // which must agree bit for bit (same arithmetic) after the kept solver has solved other
  // data: different A_{N-1}, B_{N-1}, Q_N, then a terminal bound (rows at N: nothing kept),
  // then none again. Also against the dense-KKT baseline (1e-8, as in the random tests).
  std::mt19937 gen(21);
  const Index n = 8, nx = 4, nu = 2, ng = 0;
  auto input_boxed = [&](std::mt19937& g) {
    DynQp qp(n, nx, nu, ng);
    fill_random(qp, g, false);
    for (Index k = 0; k < n; ++k) {
      qp[k].lbu.setConstant(-0.3);
      qp[k].ubu.setConstant(0.3);
    }
    return qp;
  };
  const DynQp a = input_boxed(gen);
  DynQp b = a;
  b[n - 1].A *= 0.9;
  b[n - 1].B(0, 0) += 0.5;
  b[n].Q.diagonal().array() += 2.0;
  DynQp c = b;
  c[n].lbx(0) = -1e-3;  // a terminal box: stage N has a row
  c[n].ubx(0) = 1e-3;
  DynIpm kept({}, n, nx, nu, ng);
  int solves = 0;
  for (const DynQp* qp : {&a, static_cast<const DynQp*>(&b), static_cast<const DynQp*>(&c), static_cast<const DynQp*>(&b), &a}) {
    SCOPED_TRACE(solves++);
    ASSERT_EQ(kept.solve(*qp).status, Status::Success);
    DynIpm fresh({}, n, nx, nu, ng);
    ASSERT_EQ(fresh.solve(*qp).status, Status::Success);
    EXPECT_EQ(kept.info().iterations, fresh.info().iterations);
    EXPECT_EQ(max_diff_solvers(kept, fresh, true), 0.0);
    DynDense dense({}, n, nx, nu, ng);
    ASSERT_EQ(dense.solve(*qp).status, Status::Success);
    EXPECT_LE(max_diff_solvers(kept, dense), 1e-8);
    int active = 0;
    for (Index k = 0; k < n; ++k) active += int(((kept.u(k).array().abs() - 0.3).abs() < 1e-6).count());
    EXPECT_GT(active, 0);  // the bounds shape the solution (the barrier terms vary)
  }
}

TEST(RiccatiIpmConstrained, MatchesDenseKktBaselineOnRandomFeasibleProblems) {
  std::mt19937 gen(4);
  for (int trial = 0; trial < 12; ++trial) {
    const DynQp qp = trial_problem(trial, gen);
    const Index nx = qp.nx(), nu = qp.nu(), ng = qp.ng(), n = qp.horizon();
    DynIpm ric(tight(), n, nx, nu, ng);
    DynDense dense(tight(), n, nx, nu, ng);
    const auto& ir = ric.solve(qp);
    const auto& id = dense.solve(qp);
    ASSERT_EQ(ir.status, Status::Success) << "trial " << trial << " it " << ir.iterations << " dense " << rtoc::to_string(id.status) << " mu " << ir.res_complementarity << " " << ir.res_stationarity << " " << ir.res_inequality;
    ASSERT_EQ(id.status, Status::Success) << "trial " << trial;
    // Same iterations in exact arithmetic; the Newton solvers differ by round-off only, which
    // can shift the endgame (mu ~ 1e-13, W ~ 1e12) by up to two iterations.
    EXPECT_NEAR(ir.iterations, id.iterations, 2) << "trial " << trial;
    // 1e-8: both stop at residuals <= 1e-11 (relative); the solution of a strictly convex QP is
    // Lipschitz in the residuals with a constant ~ the KKT condition number (~1e3 here).
    EXPECT_LE(max_diff_solvers(ric, dense), 1e-8) << "trial " << trial;
    EXPECT_NEAR(ir.objective, id.objective, 1e-8 * (1 + std::abs(id.objective)));
    // Bounds hold at the solution up to the inequality tolerance (soft sides: up to their slack).
    for (Index k = 0; k < n; ++k) {
      EXPECT_TRUE(((ric.u(k) - qp[k].lbu + ric.slack_lower(k).segment(nx, nu)).array() >= -1e-9).all());
      EXPECT_TRUE(((qp[k].ubu - ric.u(k) + ric.slack_upper(k).segment(nx, nu)).array() >= -1e-9).all());
    }
    if (std::getenv("RTOC_QP_VERBOSE"))
      std::printf("trial %d it %d/%d passes %d/%d diff %.2e m %ld mu %.1e %.1e st %.1e %.1e\n", trial, ir.iterations,
                  id.iterations, ir.residual_passes, id.residual_passes, max_diff_solvers(ric, dense), long(ir.inequality_count), ir.res_complementarity, id.res_complementarity, ir.res_stationarity, id.res_stationarity);
  }
}

// `ric` solves `qp` at the tight tolerances, as does a dense-KKT baseline of the same
// sizes: both Success, solutions within 1e-8 (the cross-backend tolerance above).
void expect_matches_dense(DynIpm& ric, const DynQp& qp) {
  DynDense dense(tight(), qp.horizon(), qp.nx(), qp.nu(), qp.ng());
  ASSERT_EQ(ric.solve(qp).status, Status::Success);
  ASSERT_EQ(dense.solve(qp).status, Status::Success);
  EXPECT_LE(max_diff_solvers(ric, dense), 1e-8);
}

TEST(RiccatiIpmConstrained, TimeVaryingDataMatchesDenseBaseline) {
  // Stage data differ per stage (fill_random draws A_k, B_k, Q_k, ... independently); the
  // recursion must read stage k's data at stage k. A time-invariant solve of the same
  // problem gives a different answer, so mixing stages up cannot pass.
  std::mt19937 gen(5);
  DynQp qp(12, 3, 2, 1);
  fill_random(qp, gen, true);
  add_feasible_bounds(qp, gen);
  DynIpm ric(tight(), 12, 3, 2, 1);
  expect_matches_dense(ric, qp);
  DynQp tiq = qp;
  for (Index k = 1; k <= 12; ++k) tiq[k].A = qp[0].A;
  DynIpm ti(tight(), 12, 3, 2, 1);
  if (ti.solve(tiq).status == Status::Success) {
    EXPECT_GT(max_diff_solvers(ric, ti), 1e-3);
  }
}

// Stage data repeated bit for bit from the stage before take shortcuts (setup copies the
// transposes A', B' of stage k - 1, validate() skips the symmetry test of a repeated Q or
// R). Piecewise-constant data, with runs of repeated A, B, Q, R that switch at different
// stages (and an A repeated while B changes), against the dense baseline, which builds
// its KKT matrix from the stage data directly; and the fixed-size solver, whose copies are
// plain assignments, against the Dynamic one. A transpose taken from the wrong stage
// changes the solution by O(1) (the time-varying test above).
TEST(RiccatiIpmConstrained, PiecewiseConstantDataMatchesDenseBaseline) {
  std::mt19937 gen(11);
  DynQp qp(12, 3, 2, 1);
  fill_random(qp, gen, true);
  for (Index k = 1; k <= 12; ++k) {
    auto& s = qp[k];
    const auto& p = qp[k - 1];
    if (k % 4 != 0) s.A = p.A;          // A switches at 4, 8, 12
    if (k % 3 != 0) s.B = p.B;          // B at 3, 6, 9, 12
    if (k != 5 && k != 10) s.Q = p.Q;   // Q at 5, 10
    if (k != 7) s.R = p.R;              // R at 7
  }
  add_feasible_bounds(qp, gen);
  DynIpm ric(tight(), 12, 3, 2, 1);
  expect_matches_dense(ric, qp);
  rtoc::OcpQp<double, 3, 2, 1, 12> fq;
  for (Index k = 0; k <= 12; ++k) {
    auto& f = fq[k];
    const auto& d = qp[k];
    f.A = d.A; f.B = d.B; f.b = d.b; f.Q = d.Q; f.R = d.R; f.S = d.S; f.q = d.q; f.r = d.r;
    f.C = d.C; f.D = d.D; f.lg = d.lg; f.ug = d.ug; f.lbx = d.lbx; f.ubx = d.ubx; f.lbu = d.lbu; f.ubu = d.ubu;
  }
  fq.x0 = qp.x0;
  rtoc::RiccatiIpm<double, 3, 2, 1, 12> fixed(tight());
  ASSERT_EQ(fixed.solve(fq).status, Status::Success);
  EXPECT_LE(max_diff_solvers(ric, fixed), 1e-10);
}

TEST(RiccatiIpmConstrained, TerminalBoxIsReachedAndMatchesDense) {
  // Double integrator (h = 0.1) steered from (1, 0) into the terminal box |x_N| <= 0.01,
  // with |u| <= 2 and a cost that alone would not get there in N = 20 steps.
  const Index n = 20;
  rtoc::OcpQp<double, 2, 1, 0, 20> qp;
  for (Index k = 0; k <= n; ++k) {
    auto& s = qp[k];
    s.A << 1, 0.1, 0, 1;
    s.B << 0.005, 0.1;
    s.Q = 1e-3 * Eigen::Matrix2d::Identity();
    s.R(0, 0) = 1.0;
    s.lbu(0) = -2;
    s.ubu(0) = 2;
  }
  qp[n].lbx.setConstant(-0.01);
  qp[n].ubx.setConstant(0.01);
  qp.x0 << 1, 0;
  rtoc::RiccatiIpm<double, 2, 1, 0, 20> ric(tight());
  rtoc::OcpQpDenseIpm<double, 2, 1, 0, 20> dense(tight());
  ASSERT_EQ(ric.solve(qp).status, Status::Success);
  ASSERT_EQ(dense.solve(qp).status, Status::Success);
  // Terminal constraint active (the cost pulls towards 0 only weakly): one side holds with a
  // positive multiplier; 1e-9 is the inequality tolerance scaled by the bound magnitude.
  EXPECT_LE(ric.x(n).cwiseAbs().maxCoeff(), 0.01 + 1e-9);
  EXPECT_GT((ric.lam_lower(n) + ric.lam_upper(n)).head(2).maxCoeff(), 1e-3);
  EXPECT_LE(max_diff_solvers(ric, dense), 1e-8);
  // Without the terminal box the weak cost leaves x_N far outside it.
  qp[n].lbx.setConstant(-kInf);
  qp[n].ubx.setConstant(kInf);
  ASSERT_EQ(ric.solve(qp).status, Status::Success);
  EXPECT_GT(ric.x(n).cwiseAbs().maxCoeff(), 0.05);
}

TEST(RiccatiIpmConstrained, FreeInitialStateWithItsOwnBounds) {
  // x_0 free, pulled towards (3, 3) by q_0, but boxed in [-1, 1]^2: the optimum sits on the
  // box; compare with the dense baseline and check the stage-0 multipliers are positive.
  std::mt19937 gen(6);
  DynQp qp(8, 2, 1, 0);
  fill_random(qp, gen);
  qp.x0_fixed = false;
  qp[0].Q = Eigen::Matrix2d::Identity();
  qp[0].q << -3, -3;
  qp[0].lbx.setConstant(-1);
  qp[0].ubx.setConstant(1);
  DynIpm ric(tight(), 8, 2, 1, 0);
  DynDense dense(tight(), 8, 2, 1, 0);
  ASSERT_EQ(ric.solve(qp).status, Status::Success);
  ASSERT_EQ(dense.solve(qp).status, Status::Success);
  EXPECT_LE(max_diff_solvers(ric, dense), 1e-8);
  EXPECT_LE(ric.x(0).maxCoeff(), 1 + 1e-9);
  EXPECT_GT(ric.lam_upper(0).head(2).maxCoeff(), 1e-3);
}


// ---------------------------------------------------------------------------------------
// Infeasibility and soft constraints on x_{k+1} = x_k + u_k, |u| <= 1, x_0 = 0, N = 3:
// the reachable set of x_3 is [-3, 3].

using Scalar1 = rtoc::OcpQp<double, 1, 1, 0, 3>;
Scalar1 integrator_chain(double terminal_lb) {
  Scalar1 qp;
  for (Index k = 0; k <= 3; ++k) {
    qp[k].A(0, 0) = 1;
    qp[k].B(0, 0) = 1;
    qp[k].R(0, 0) = 1e-2;
    qp[k].lbu(0) = -1;
    qp[k].ubu(0) = 1;
  }
  qp[3].lbx(0) = terminal_lb;
  qp.x0(0) = 0;
  return qp;
}

TEST(RiccatiIpmObjective, CrossTermThatOverflowsInOneOrderGivesTheFiniteCost) {
  // fuzz_riccati_ipm finding: S = DBL_MAX with the fixed x0 = DBL_MIN. The cost's cross term
  // u'S x0 = 4 u is finite, but S'u = DBL_MAX u overflows for |u| > 1, and the objective
  // read off hx = Q x + S'u was +inf. Closed form (x1 = x0 + u, Q_N = 1, R = 1, r = -10,
  // x0 ~ 0): d/du [4u + u^2/2 - 10u + u^2/2] = 0 gives u = 3, cost -9 (the DBL_MIN terms
  // are below 1e-300). Tolerance 1e-7: the IPM's default 1e-8 relative stopping.
  rtoc::OcpQp<double, 1, 1, 0, 1> qp;
  qp[0].A(0, 0) = 1;
  qp[0].B(0, 0) = 1;
  qp[0].S(0, 0) = std::numeric_limits<double>::max();
  qp[0].R(0, 0) = 1;
  qp[0].r(0) = -10;
  qp[1].Q(0, 0) = 1;
  qp.x0(0) = std::numeric_limits<double>::min();
  rtoc::RiccatiIpm<double, 1, 1, 0, 1> solver;
  const auto& info = solver.solve(qp);
  ASSERT_EQ(info.status, Status::Success) << rtoc::to_string(info.status);
  EXPECT_NEAR(solver.u(0)(0), 3.0, 1e-7);
  EXPECT_NEAR(info.objective, -9.0, 1e-7);
}

TEST(RiccatiIpmInfeasible, UnreachableTerminalBoundIsReportedQuickly) {
  const Scalar1 qp = integrator_chain(5.0);
  rtoc::RiccatiIpm<double, 1, 1, 0, 3> solver;
  const auto& info = solver.solve(qp);
  EXPECT_EQ(info.status, Status::Infeasible) << rtoc::to_string(info.status);
  // "Quickly": a Farkas certificate, not the iteration cap (50).
  EXPECT_LE(info.iterations, 25);
  EXPECT_FALSE(solver.has_solution());
}

TEST(RiccatiIpmInfeasible, ContradictoryGeneralRowsAreReported) {
  // Two general rows on u_0: u_0 >= 1 and -u_0 >= 0 (u_0 <= 0), random otherwise-feasible data.
  std::mt19937 gen(7);
  DynQp qp(5, 2, 1, 2);
  fill_random(qp, gen);
  for (Index k = 0; k <= 5; ++k) {
    qp[k].C.setZero();
    qp[k].D.setZero();
  }
  qp[0].D << 1, -1;
  qp[0].lg << 1, 0;
  DynIpm solver({}, 5, 2, 1, 2);
  const auto& info = solver.solve(qp);
  EXPECT_EQ(info.status, Status::Infeasible) << rtoc::to_string(info.status);
  EXPECT_LE(info.iterations, 25);
  // Feasible once the rows agree (u_0 >= 1, u_0 <= 2): the detector must not fire.
  qp[0].lg << 1, -2;
  EXPECT_EQ(solver.solve(qp).status, Status::Success);
}

TEST(RiccatiIpmSoft, SoftTerminalBoundRestoresFeasibilityWithTheExpectedSlack) {
  // Soft x_3 >= 5 with zl = 1, Zl = 1. The penalty's marginal cost zl + Zl s >= 1 exceeds
  // the input cost's 1e-2 |u| <= 1e-2, so all inputs saturate at +1: x_3 = 3, s = 2, and the
  // terminal multiplier equals the penalty's slope zl + Zl s = 3.
  Scalar1 qp = integrator_chain(5.0);
  qp[3].zl(0) = 1;
  qp[3].Zl(0) = 1;
  rtoc::RiccatiIpm<double, 1, 1, 0, 3> solver(tight());
  const auto& info = solver.solve(qp);
  ASSERT_EQ(info.status, Status::Success) << rtoc::to_string(info.status);
  // 1e-8: closed form against an IPM run to 1e-11/1e-13 tolerances.
  EXPECT_NEAR(solver.x(3)(0), 3.0, 1e-8);
  EXPECT_NEAR(solver.slack_lower(3)(0), 2.0, 1e-8);
  EXPECT_NEAR(solver.lam_lower(3)(0), 3.0, 1e-8);
  for (Index k = 0; k < 3; ++k) EXPECT_NEAR(solver.u(k)(0), 1.0, 1e-8);
  // objective: 3 * 0.5e-2 + zl s + 0.5 Zl s^2 = 0.015 + 2 + 2
  EXPECT_NEAR(info.objective, 4.015, 1e-8);
}

TEST(RiccatiIpmSoft, ExactL1PenaltyLeavesAFeasibleConstraintSatisfied) {
  // x_3 >= 2.5 is reachable; with an L1 weight (10) above the hard multiplier the soft
  // problem has the hard solution and zero slack. Reference: the same problem hard.
  Scalar1 qp = integrator_chain(2.5);
  rtoc::RiccatiIpm<double, 1, 1, 0, 3> hard(tight()), soft(tight());
  ASSERT_EQ(hard.solve(qp).status, Status::Success);
  qp[3].zl(0) = 10;
  ASSERT_EQ(soft.solve(qp).status, Status::Success);
  EXPECT_LT(hard.lam_lower(3)(0), 10);
  // 1e-8: slack and solution agree to the IPM's accuracy.
  EXPECT_NEAR(soft.slack_lower(3)(0), 0.0, 1e-8);
  EXPECT_LE(max_diff_solvers(hard, soft), 1e-8);
}

// ---------------------------------------------------------------------------------------
// Rejected inputs: each gives InvalidInput (or its own status) and keeps the previous solution.

struct Kept {
  std::vector<VecX> x, u;
};
template <class Solver>
Kept snapshot(const Solver& s) {
  Kept k;
  for (Index i = 0; i <= s.horizon(); ++i) k.x.push_back(s.x(i));
  for (Index i = 0; i < s.horizon(); ++i) k.u.push_back(s.u(i));
  return k;
}
template <class Solver>
bool unchanged(const Solver& s, const Kept& k) {
  for (Index i = 0; i <= s.horizon(); ++i)
    if (!(VecX(s.x(i)).array() == k.x[size_t(i)].array()).all()) return false;
  for (Index i = 0; i < s.horizon(); ++i)
    if (!(VecX(s.u(i)).array() == k.u[size_t(i)].array()).all()) return false;
  return true;
}

class RiccatiIpmRejects : public ::testing::Test {
 protected:
  void SetUp() override {
    std::mt19937 gen(8);
    fill_random(qp, gen);
    add_feasible_bounds(qp, gen);
    ASSERT_EQ(solver.solve(qp).status, Status::Success);
    kept = snapshot(solver);
  }
  void expect_status(const DynQp& bad, Status expected) {
    EXPECT_EQ(solver.solve(bad).status, expected);
    EXPECT_TRUE(unchanged(solver, kept));
    EXPECT_EQ(solver.solve(qp).status, Status::Success);  // recovers on good data
  }
  DynQp qp{6, 3, 2, 1};
  DynIpm solver{{}, 6, 3, 2, 1};
  Kept kept;
};

// Non-finite data in any field that a solve uses gives InvalidInput. Reference:
// OcpQp::validate() itself, which rejects each of these problems (asserted). Every matrix
// and vector field, at its first and last entry, at stage 0 (where a fixed x0 leaves rx_0
// outside the residual norms), a middle stage and the last stage that uses it, with NaN,
// +Inf and -Inf; on a boxed and an unconstrained problem (the one-step path) with x0 fixed
// and a boxed one with x0 free; Riccati and dense backends. Each must give InvalidInput,
// keep the previous solution bit for bit and solve the good data again to the same bits.
template <class Solver>
void expect_every_non_finite_entry_rejected(const DynQp& good, const char* label) {
  const Index n = good.horizon(), nx = good.nx(), nu = good.nu(), ng = good.ng();
  Solver solver({}, n, nx, nu, ng);
  ASSERT_EQ(solver.solve(good).status, Status::Success) << label;
  const Kept kept = snapshot(solver);
  const double values[] = {std::numeric_limits<double>::quiet_NaN(), kInf, -kInf};
  int cases = 0;
  for (int field = 0; field < 10; ++field) {
    const bool all_stages = (field == 0 || field == 1 || field == 2);  // Q, q, C: also stage N
    for (const Index k : {Index(0), n / 2, all_stages ? n : n - 1}) {
      for (int last = 0; last < 2; ++last) {
        for (const double v : values) {
          DynQp bad = good;
          auto& s = bad[k];
          auto set = [&](auto& m) { (last ? m(m.rows() - 1, m.cols() - 1) : m(0, 0)) = v; };
          auto setv = [&](auto& x) { (last ? x(x.size() - 1) : x(0)) = v; };
          switch (field) {
            case 0: set(s.Q); break;
            case 1: setv(s.q); break;
            case 2: set(s.C); break;
            case 3: set(s.A); break;
            case 4: set(s.B); break;
            case 5: set(s.S); break;
            case 6: set(s.R); break;
            case 7: set(s.D); break;
            case 8: setv(s.r); break;
            default: setv(s.b); break;
          }
          ASSERT_NE(bad.validate(), Status::Success);
          // The per-stage check (the solver's setup pass uses it) flags stage k alone.
          for (Index j = 0; j <= n; ++j)
            EXPECT_EQ(bad.validate_stage(j), j == k ? Status::InvalidInput : Status::Success)
                << label << " field " << field << " stage " << k << " checked " << j;
          const auto& info = solver.solve(bad);
          EXPECT_EQ(info.status, Status::InvalidInput)
              << label << " field " << field << " stage " << k << " last " << last << " value " << v;
          EXPECT_TRUE(unchanged(solver, kept)) << label << " field " << field << " stage " << k;
          ++cases;
        }
      }
    }
  }
  ASSERT_EQ(solver.solve(good).status, Status::Success) << label;
  EXPECT_TRUE(unchanged(solver, kept)) << label;
  EXPECT_EQ(cases, 10 * 3 * 2 * 3);
}

TEST_F(RiccatiIpmRejects, NonFiniteDataAnywhereIsInvalidInput) {
  DynQp plain{6, 3, 2, 1};
  std::mt19937 gen(8);
  fill_random(plain, gen);
  DynQp free_x0 = qp;
  free_x0.x0_fixed = false;
  free_x0[0].lbx = (qp.x0.array() - 1).matrix();  // x_0 free within 1 of the fixed x0
  free_x0[0].ubx = (qp.x0.array() + 1).matrix();
  expect_every_non_finite_entry_rejected<DynIpm>(qp, "riccati boxed");
  expect_every_non_finite_entry_rejected<DynIpm>(plain, "riccati unconstrained");
  expect_every_non_finite_entry_rejected<DynIpm>(free_x0, "riccati free x0");
  expect_every_non_finite_entry_rejected<DynDense>(qp, "dense boxed");
  expect_every_non_finite_entry_rejected<DynDense>(plain, "dense unconstrained");
}

TEST_F(RiccatiIpmRejects, NanInDynamics) {
  DynQp bad = qp;
  bad[2].A(1, 1) = std::numeric_limits<double>::quiet_NaN();
  expect_status(bad, Status::InvalidInput);
}
TEST_F(RiccatiIpmRejects, InfInGradient) {
  DynQp bad = qp;
  bad[6].q(0) = kInf;
  expect_status(bad, Status::InvalidInput);
}
TEST_F(RiccatiIpmRejects, NanInBound) {
  DynQp bad = qp;
  bad[1].ubu(0) = std::numeric_limits<double>::quiet_NaN();
  expect_status(bad, Status::InvalidInput);
}
TEST_F(RiccatiIpmRejects, LowerBoundAboveUpperBound) {
  DynQp bad = qp;
  bad[3].lbx(2) = bad[3].ubx(2) + 1e-9;
  expect_status(bad, Status::InvalidInput);
}
TEST_F(RiccatiIpmRejects, LowerBoundPlusInfinity) {
  DynQp bad = qp;
  bad[2].lg(0) = kInf;
  bad[2].ug(0) = kInf;
  expect_status(bad, Status::InvalidInput);
}
TEST_F(RiccatiIpmRejects, AsymmetricWeight) {
  DynQp bad = qp;
  bad[1].Q(0, 1) += 1e-3;
  expect_status(bad, Status::InvalidInput);
}
// Time-invariant weights: validate() passes a Q_k or R_k that repeats Q_{k-1}, R_{k-1} bit
// for bit without its own symmetry test. One entry changed anywhere (an asymmetry of
// 1e-9 relative, above the test's 1e3 eps) must still be seen, at the first repeated, a
// middle and the last stage; and a NaN in a repeated matrix (a different bit pattern).
TEST_F(RiccatiIpmRejects, AsymmetryInARepeatedWeightMatrix) {
  DynQp ti = qp;
  for (Index k = 1; k <= ti.horizon(); ++k) {
    ti[k].Q = ti[0].Q;
    if (k < ti.horizon()) ti[k].R = ti[0].R;
  }
  ASSERT_EQ(solver.solve(ti).status, Status::Success);
  const Kept good = snapshot(solver);
  const Index n = ti.horizon();
  for (const Index k : {Index(1), n / 2, n}) {
    for (int kind = 0; kind < 2; ++kind) {
      DynQp bad = ti;
      bad[k].Q(0, 1) += kind == 0 ? 1e-9 * bad[k].Q.cwiseAbs().maxCoeff() : std::numeric_limits<double>::quiet_NaN();
      EXPECT_EQ(solver.solve(bad).status, Status::InvalidInput) << "Q stage " << k << " kind " << kind;
      EXPECT_TRUE(unchanged(solver, good));
      if (k == n) continue;
      bad = ti;
      bad[k].R(1, 0) += kind == 0 ? 1e-9 * bad[k].R.cwiseAbs().maxCoeff() : std::numeric_limits<double>::quiet_NaN();
      EXPECT_EQ(solver.solve(bad).status, Status::InvalidInput) << "R stage " << k << " kind " << kind;
      EXPECT_TRUE(unchanged(solver, good));
    }
  }
}

// Every non-finite kind in the weight matrices, on and off the diagonal (an off-diagonal
// pair set symmetrically, so that only the finiteness test can reject it: Inf - Inf is
// NaN, which a maximum may drop), running and terminal stages.
TEST_F(RiccatiIpmRejects, NonFiniteWeightMatrices) {
  const double kinds[] = {std::numeric_limits<double>::quiet_NaN(), kInf, -kInf};
  for (const double v : kinds) {
    for (int where = 0; where < 5; ++where) {
      DynQp bad = qp;
      switch (where) {
        case 0: bad[2].Q(1, 1) = v; break;
        case 1: bad[2].Q(0, 2) = bad[2].Q(2, 0) = v; break;
        case 2: bad[6].Q(2, 2) = v; break;
        case 3: bad[0].R(1, 1) = v; break;
        default: bad[4].R(0, 1) = bad[4].R(1, 0) = v; break;
      }
      SCOPED_TRACE(testing::Message() << "value " << v << " case " << where);
      expect_status(bad, Status::InvalidInput);
    }
  }
}
TEST_F(RiccatiIpmRejects, NegativeSoftPenalty) {
  DynQp bad = qp;
  bad[1].Zu(0) = -1;
  expect_status(bad, Status::InvalidInput);
}
// validate() tests a bound pair through d = ub - lb (NaN-propagating minimum >= 0) and the
// soft penalties through vector reductions; the reference here is the entrywise definition
// of the OcpQp documentation: lb <= ub, lb != +inf, ub != -inf, no NaN; 0 <= z < +inf.
// Every pair of special values (signed zeros, the smallest subnormal, neighbours one ulp
// apart, overflowing differences, infinities, NaN) in every bound block (x, u, general)
// and every value in each penalty vector, at a middle and the terminal stage, fixed and
// Dynamic sizes, double and float. Exact: both sides are predicates, nothing is rounded.
template <typename S, typename Qp>
void expect_bounds_and_penalties_match_definition(Qp base, const char* label) {
  const S inf = std::numeric_limits<S>::infinity(), nan = std::numeric_limits<S>::quiet_NaN();
  const S big = std::numeric_limits<S>::max(), tiny = std::numeric_limits<S>::denorm_min();
  const S values[] = {-inf, -big, S(-1), -tiny, S(-0.0), S(0), tiny, S(1), std::nextafter(S(1), S(2)), big, inf, nan};
  ASSERT_EQ(base.validate(), Status::Success) << label;
  const auto bound_ok = [&](S l, S u) { return l <= u && l != inf && u != -inf; };
  const auto penalty_ok = [&](S z) { return std::isfinite(z) && z >= S(0); };
  int cases = 0;
  for (const Index k : {Index(1), base.horizon()}) {
    for (int block = 0; block < 3; ++block) {
      if (k == base.horizon() && block == 1) continue;  // no input bounds at stage N
      for (const bool first : {true, false}) {  // first or last entry of the block
        for (const S l : values) {
          for (const S u : values) {
            Qp q = base;
            auto& st = q[k];
            Index i = 0;
            const auto set = [&](auto& lo, auto& hi) {
              i = first ? 0 : lo.size() - 1;
              lo(i) = l;
              hi(i) = u;
            };
            if (block == 0) set(st.lbx, st.ubx);
            if (block == 1) set(st.lbu, st.ubu);
            if (block == 2) set(st.lg, st.ug);
            EXPECT_EQ(q.validate() == Status::Success, bound_ok(l, u))
                << label << " stage " << k << " block " << block << " entry " << i << " lb " << l << " ub " << u;
            ++cases;
          }
        }
      }
    }
    for (int which = 0; which < 4; ++which) {
      for (const S z : values) {
        Qp q = base;
        auto& st = q[k];
        auto& v = which == 0 ? st.zl : which == 1 ? st.zu : which == 2 ? st.Zl : st.Zu;
        v(v.size() - 1) = z;
        EXPECT_EQ(q.validate() == Status::Success, penalty_ok(z))
            << label << " stage " << k << " penalty " << which << " value " << z;
        ++cases;
      }
    }
  }
  // Large finite penalties on every side: their sum overflows, each one is valid.
  Qp q = base;
  for (Index k = 0; k <= q.horizon(); ++k) {
    q[k].zl.setConstant(big);
    q[k].zu.setConstant(big);
    q[k].Zl.setConstant(big);
    q[k].Zu.setConstant(big);
  }
  EXPECT_EQ(q.validate(), Status::Success) << label;
  // Stage 1: three blocks, 12 x 12 pairs at two entries, and four penalties of 12 values;
  // stage N: two blocks.
  EXPECT_EQ(cases, (3 * 288 + 4 * 12) + (2 * 288 + 4 * 12)) << label;
}

TEST(OcpQpValidate, BoundsAndPenaltiesMatchTheEntrywiseDefinition) {
  DynQp dyn{4, 3, 2, 1};
  std::mt19937 gen(21);
  fill_random(dyn, gen);
  expect_bounds_and_penalties_match_definition<double>(dyn, "double Dynamic");
  rtoc::OcpQp<double, 3, 2, 1, 4> fixed;
  rtoc::OcpQp<float, 3, 2, 1, 4> single;
  for (Index k = 0; k <= 4; ++k) {
    fixed[k].A = dyn[k].A; fixed[k].B = dyn[k].B; fixed[k].Q = dyn[k].Q; fixed[k].R = dyn[k].R;
    fixed[k].S = dyn[k].S; fixed[k].C = dyn[k].C; fixed[k].D = dyn[k].D;
    single[k].A = dyn[k].A.cast<float>(); single[k].B = dyn[k].B.cast<float>();
    single[k].Q = dyn[k].Q.cast<float>(); single[k].R = dyn[k].R.cast<float>();
  }
  expect_bounds_and_penalties_match_definition<double>(fixed, "double fixed");
  expect_bounds_and_penalties_match_definition<float>(single, "float fixed");
}

TEST_F(RiccatiIpmRejects, NonFiniteFixedInitialState) {
  DynQp bad = qp;
  bad.x0(1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(bad.validate_x0(), Status::InvalidInput);
  for (Index k = 0; k <= bad.horizon(); ++k) EXPECT_EQ(bad.validate_stage(k), Status::Success);
  expect_status(bad, Status::InvalidInput);
}
TEST_F(RiccatiIpmRejects, BadSettings) {
  solver.settings().fraction_to_boundary = 1.0;
  EXPECT_EQ(solver.solve(qp).status, Status::InvalidInput);
  EXPECT_TRUE(unchanged(solver, kept));
  solver.settings() = {};
  solver.settings().max_iterations = 0;
  EXPECT_EQ(solver.solve(qp).status, Status::InvalidInput);
  solver.settings() = {};
  solver.settings().mu0 = -1;
  EXPECT_EQ(solver.solve(qp).status, Status::InvalidInput);
  solver.settings() = {};
  solver.settings().fraction_to_boundary_max = 1.0;  // a step may not reach the boundary
  EXPECT_EQ(solver.solve(qp).status, Status::InvalidInput);
  solver.settings() = {};
  solver.settings().fraction_to_boundary_max = 0.99;  // below tau_min = 0.995
  EXPECT_EQ(solver.solve(qp).status, Status::InvalidInput);
  EXPECT_TRUE(unchanged(solver, kept));
}
TEST_F(RiccatiIpmRejects, IndefiniteInputWeightIsNotPositiveDefinite) {
  // R_k = -10 I makes the reduced Hessian indefinite (no bound is far enough to fix it with
  // W terms of size lam/t ~ 1 at the cold start): the Riccati Cholesky reports it.
  DynQp bad = qp;
  for (Index k = 0; k < 6; ++k) {
    bad[k].R = -10 * MatX::Identity(2, 2);
    bad[k].S.setZero();
  }
  expect_status(bad, Status::NotPositiveDefinite);
}
TEST_F(RiccatiIpmRejects, IterationCapKeepsPreviousSolution) {
  DynQp other = qp;
  other.x0 *= -1;
  solver.settings().max_iterations = 2;
  EXPECT_EQ(solver.solve(other).status, Status::MaxIterations);
  EXPECT_EQ(solver.info().iterations, 2);
  EXPECT_TRUE(unchanged(solver, kept));
}

// ---------------------------------------------------------------------------------------
// Allocation, scalar types, sizes, warm start.

template <class Qp>
void cartpole_like(Qp& qp) {
  // Linearised cart-pole at upright, forward Euler, dt = 0.02 (well scaled, float friendly).
  const double dt = 0.02;
  for (Index k = 0; k <= qp.horizon(); ++k) {
    auto& s = qp[k];
    s.A.setIdentity();
    s.A(0, 2) = dt;
    s.A(1, 3) = dt;
    s.A(2, 1) = -0.981 * dt;
    s.A(3, 1) = 21.582 * dt;
    s.B.setZero();
    s.B(2, 0) = dt;
    s.B(3, 0) = -2 * dt;
    s.Q.setIdentity();
    s.Q(0, 0) = s.Q(1, 1) = 10;
    s.R.setConstant(0.1);
    s.lbu.setConstant(-3);
    s.ubu.setConstant(3);
    s.lbx(0) = -0.5;
    s.ubx(0) = 0.5;
  }
  qp.x0.setZero();
  qp.x0(1) = 0.3;
}

// KKT residuals of a solution, evaluated here from the accessors with plain Eigen products
// (independent of the solver's passes): max |rx, ru| and max |rb| (file comment of
// qp/ocp_qp_ipm.hpp; no general rows, no soft sides).
template <class Qp, class Solver>
std::pair<double, double> kkt_residuals(const Qp& qp, const Solver& s) {
  double st = 0, eq = 0;
  const Index nx = qp.nx(), nu = qp.nu(), n = qp.horizon();
  for (Index k = 0; k <= n; ++k) {
    const auto& d = qp[k];
    VecX rx = d.Q * s.x(k) + d.q + (s.lam_upper(k) - s.lam_lower(k)).head(nx);
    if (k > 0) rx -= s.pi(k - 1);
    if (k < n) {
      rx += d.S.transpose() * s.u(k) + d.A.transpose() * s.pi(k);
      const VecX ru = d.R * s.u(k) + d.S * s.x(k) + d.r + d.B.transpose() * s.pi(k) +
                      (s.lam_upper(k) - s.lam_lower(k)).segment(nx, nu);
      st = std::max(st, ru.lpNorm<Eigen::Infinity>());
      const VecX rb = d.A * s.x(k) + d.B * s.u(k) + d.b - s.x(k + 1);
      eq = std::max(eq, rb.lpNorm<Eigen::Infinity>());
    }
    if (k > 0) st = std::max(st, rx.lpNorm<Eigen::Infinity>());
  }
  return {st, eq};
}

TEST(RiccatiIpmResiduals, CarriedAlongTheStepThenEvaluatedBeforeSuccess) {
  // Between evaluations the stationarity and dynamics residuals are carried along the step,
  // r <- (1 - a) r (qp/ocp_qp_ipm.hpp, "Residuals along the step"); Success rests on an
  // evaluated pass. Reference: the residuals recomputed here from the solution.
  rtoc::OcpQp<double, 4, 1, 0, 30> qp;
  cartpole_like(qp);
  rtoc::RiccatiIpm<double, 4, 1, 0, 30> solver;
  const auto& info = solver.solve(qp);
  ASSERT_EQ(info.status, Status::Success) << rtoc::to_string(info.status);
  // At least one iteration without the product pass (else nothing was carried), and the
  // pass before the first step plus the one that confirmed convergence.
  EXPECT_GE(info.iterations, 4);
  EXPECT_GE(info.residual_passes, 2);
  EXPECT_LT(info.residual_passes, info.iterations);
  const auto [st, eq] = kkt_residuals(qp, solver);
  // The tolerance (1e-8 with q = r = 0, b = 0, |x0| < 1) holds for the recomputed values,
  // and they equal the reported ones up to the rounding of the two evaluation orders:
  // terms up to |Q x|, |pi| ~ 30 here, times a few eps, < 1e-13.
  EXPECT_LE(st, 1e-8);
  EXPECT_LE(eq, 1e-8);
  EXPECT_NEAR(info.res_stationarity, st, 1e-13);
  EXPECT_NEAR(info.res_equality, eq, 1e-13);
}

TEST(RiccatiIpmResiduals, RegularisedStepIsCarriedWithItsShift) {
  // With reg_primal the backend solves with R + reg I, so a step of length a leaves
  // ru <- (1 - a) ru - a reg du (not (1 - a) ru). Carried without the shift, the estimate
  // claims convergence early: the evaluation then fails and the iteration goes on with
  // more evaluated passes. The KKT point itself does not depend on reg (reference: the
  // solve with reg = 0).
  rtoc::OcpQp<double, 4, 1, 0, 30> qp;
  cartpole_like(qp);
  rtoc::RiccatiIpm<double, 4, 1, 0, 30> plain;
  ASSERT_EQ(plain.solve(qp).status, Status::Success);
  rtoc::OcpQpIpmSettings<double> st;
  st.reg_primal = 1e-2;
  rtoc::RiccatiIpm<double, 4, 1, 0, 30> reg(st);
  const auto& info = reg.solve(qp);
  ASSERT_EQ(info.status, Status::Success) << rtoc::to_string(info.status);
  EXPECT_LE(info.residual_passes, plain.info().residual_passes + 1) << "iterations " << info.iterations;
  const auto [s, e] = kkt_residuals(qp, reg);
  EXPECT_LE(s, 1e-8);
  EXPECT_LE(e, 1e-8);
  // Both against the solve at tolerance 1e-12 (reg = 0): a stop at mu <= 1e-8 leaves the
  // iterate O(mu / t) from the KKT point on nearly weakly active rows (here the cart
  // position bound): measured 3.2e-6 (reg = 0) and 3.7e-7 (reg = 1e-2).
  rtoc::OcpQpIpmSettings<double> tight_st;
  tight_st.tol_stationarity = tight_st.tol_equality = tight_st.tol_inequality = tight_st.tol_complementarity = 1e-12;
  rtoc::RiccatiIpm<double, 4, 1, 0, 30> ref(tight_st);
  ASSERT_EQ(ref.solve(qp).status, Status::Success);
  double dr = 0, dp = 0;
  for (Index k = 0; k < 30; ++k) {
    dr = std::max(dr, (reg.u(k) - ref.u(k)).lpNorm<Eigen::Infinity>());
    dp = std::max(dp, (plain.u(k) - ref.u(k)).lpNorm<Eigen::Infinity>());
  }
  EXPECT_LE(dr, 1e-5);
  EXPECT_LE(dp, 1e-5);
  if (std::getenv("RTOC_QP_VERBOSE"))
    std::printf("reg: it %d passes %d (plain %d / %d) du %.2e plain %.2e\n", info.iterations, info.residual_passes,
                plain.info().iterations, plain.info().residual_passes, dr, dp);
}

TEST(RiccatiIpmAllocation, SolveAllocatesNothingFixedAndDynamic) {
  rtoc::OcpQp<double, 4, 1, 0, 30> fq;
  cartpole_like(fq);
  rtoc::RiccatiIpm<double, 4, 1, 0, 30> fs;
  DynQp dq(30, 4, 1, 0);
  cartpole_like(dq);
  DynIpm ds({}, 30, 4, 1, 0);
  {
    rtoc::testing::AllocationScope scope;
    const Status a = fs.solve(fq).status;
    const Status b = ds.solve(dq).status;
    fs.shift();
    ds.shift();
    EXPECT_EQ(fs.resolve(fq).status, Status::Success);
    EXPECT_EQ(ds.resolve(dq).status, Status::Success);
    EXPECT_EQ(scope.allocations(), 0u);
    EXPECT_EQ(a, Status::Success);
    EXPECT_EQ(b, Status::Success);
  }
  // With reg_primal the carried residuals take the per-stage vector path (ru <- (1 - a) ru
  // - a reg du, update_and_estimate): allocation-free as well.
  fs.settings().reg_primal = 1e-2;
  ds.settings().reg_primal = 1e-2;
  Status sr = Status::InvalidInput, sq = Status::InvalidInput;
  {
    rtoc::testing::AllocationScope scope;
    sr = fs.solve(fq).status;
    sq = ds.solve(dq).status;
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(sr, Status::Success);
  EXPECT_EQ(sq, Status::Success);
  fs.settings().reg_primal = 0;
  ds.settings().reg_primal = 0;
  // The path without inequalities (start at zero, one Newton step) allocates nothing either.
  auto fu = fq;
  auto du = dq;
  const double inf = std::numeric_limits<double>::infinity();
  for (Index k = 0; k <= 30; ++k) {
    fu[k].lbu.setConstant(-inf);
    fu[k].ubu.setConstant(inf);
    fu[k].lbx.setConstant(-inf);
    fu[k].ubx.setConstant(inf);
    du[k].lbu = fu[k].lbu;
    du[k].ubu = fu[k].ubu;
    du[k].lbx = fu[k].lbx;
    du[k].ubx = fu[k].ubx;
  }
  Status su = Status::InvalidInput, sd = Status::InvalidInput;
  Index mu = -1, md = -1;
  {
    rtoc::testing::AllocationScope scope;
    su = fs.solve(fu).status;
    mu = fs.info().inequality_count;
    sd = ds.solve(du).status;
    md = ds.info().inequality_count;
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(su, Status::Success);
  EXPECT_EQ(sd, Status::Success);
  EXPECT_EQ(mu, 0);
  EXPECT_EQ(md, 0);
  // Free x0 (x_0 a decision variable: the L D L' of P_0 with its reciprocal pivots).
  auto ff = fq;
  auto df = dq;
  ff.x0_fixed = false;
  df.x0_fixed = false;
  Status sf = Status::InvalidInput, sg = Status::InvalidInput;
  {
    rtoc::testing::AllocationScope scope;
    sf = fs.solve(ff).status;
    sg = ds.solve(df).status;
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(sf, Status::Success);
  EXPECT_EQ(sg, Status::Success);
  // Rejected input and warm start paths allocate nothing either.
  dq[3].A(0, 0) = std::numeric_limits<double>::quiet_NaN();
  ds.settings().warm_start = rtoc::OcpQpWarmStart::PrimalDual;
  {
    rtoc::testing::AllocationScope scope;
    EXPECT_EQ(ds.solve(dq).status, Status::InvalidInput);
    fs.settings().warm_start = rtoc::OcpQpWarmStart::PrimalDual;
    EXPECT_EQ(fs.solve(fq).status, Status::Success);
    EXPECT_EQ(scope.allocations(), 0u);
  }
}

TEST(RiccatiIpmSizes, FixedAndDynamicGiveTheSameSolution) {
  rtoc::OcpQp<double, 4, 1, 0, 30> fq;
  cartpole_like(fq);
  DynQp dq(30, 4, 1, 0);
  cartpole_like(dq);
  rtoc::RiccatiIpm<double, 4, 1, 0, 30> fs;
  DynIpm ds({}, 30, 4, 1, 0);
  const auto& fi = fs.solve(fq);
  const auto& di = ds.solve(dq);
  ASSERT_EQ(fi.status, Status::Success);
  ASSERT_EQ(di.status, Status::Success);
  EXPECT_EQ(fi.iterations, di.iterations);
  // Same algorithm; only Eigen's kernel choice (fixed vs dynamic products) may reorder sums,
  // so the results agree to a few ulps of the O(1) solution.
  EXPECT_LE(max_diff_solvers(fs, ds, true), 1e-12);
  EXPECT_GT(fi.iterations, 2);  // the bounds are active: a real IPM run, not one step
}

TEST(RiccatiIpmFloat, WellScaledProblemMatchesDoubleAtTheSameTolerance) {
  rtoc::OcpQp<float, 4, 1, 0, 30> fq;
  cartpole_like(fq);
  rtoc::OcpQp<double, 4, 1, 0, 30> dq;
  cartpole_like(dq);
  // 1e-5 relative tolerances: ~100 float epsilons, what single precision can certify.
  // The double reference runs at the same tolerances: the two then follow the same iterate
  // sequence and differ by round-off only. (Against a 1e-8 double solution they differ by
  // the 1e-5 stop itself: 3.6e-2 at stage 18 for either precision, where the state bound
  // |x_0| <= 0.5 is nearly weakly active; that measures the tolerance, not float.)
  rtoc::OcpQpIpmSettings<float> fset;
  fset.tol_stationarity = fset.tol_equality = fset.tol_inequality = fset.tol_complementarity = 1e-5f;
  rtoc::OcpQpIpmSettings<double> dset;
  dset.tol_stationarity = dset.tol_equality = dset.tol_inequality = dset.tol_complementarity = 1e-5;
  rtoc::RiccatiIpm<float, 4, 1, 0, 30> fs(fset);
  rtoc::RiccatiIpm<double, 4, 1, 0, 30> ds(dset);
  const auto& fi = fs.solve(fq);
  const auto& di = ds.solve(dq);
  ASSERT_EQ(fi.status, Status::Success);
  ASSERT_EQ(di.status, Status::Success);
  EXPECT_EQ(fi.iterations, di.iterations);
  EXPECT_GT(fi.iterations, 2);  // the bounds are active: a real IPM run
  double e = 0;
  for (Index k = 0; k < 30; ++k) {
    e = std::max(e, (fs.x(k).cast<double>() - ds.x(k)).lpNorm<Eigen::Infinity>());
    e = std::max(e, (fs.u(k).cast<double>() - ds.u(k)).lpNorm<Eigen::Infinity>());
  }
  // 1e-5: float round-off (6e-8 relative on O(1) values) amplified by the KKT
  // conditioning over six iterations (measured 4.5e-7; 1e-5 allows 20x that).
  EXPECT_LE(e, 1e-5);
}

TEST(RiccatiIpmWarmStart, PrimalDualWarmStartFromTheSolutionConvergesFasterToTheSameSolution) {
  DynQp qp(30, 4, 1, 0);
  cartpole_like(qp);
  DynIpm cold(tight(), 30, 4, 1, 0), warm(tight(), 30, 4, 1, 0);
  ASSERT_EQ(cold.solve(qp).status, Status::Success);
  ASSERT_EQ(warm.solve(qp).status, Status::Success);
  warm.settings().warm_start = rtoc::OcpQpWarmStart::PrimalDual;
  qp.x0(1) = 0.29;  // a nearby problem, as in a receding-horizon loop
  const int it_cold = cold.solve(qp).iterations;
  const auto& wi = warm.solve(qp);
  ASSERT_EQ(wi.status, Status::Success);
  EXPECT_LT(wi.iterations, it_cold);
  if (std::getenv("RTOC_QP_VERBOSE")) std::printf("cold %d warm %d diff %.2e\n", it_cold, wi.iterations, max_diff_solvers(cold, warm));
  // Both converge to the same (unique) solution; 1e-8 as in the cross-solver tests.
  EXPECT_LE(max_diff_solvers(cold, warm), 1e-8);
}

}  // namespace
