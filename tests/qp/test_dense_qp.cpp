// DenseQp (Goldfarb–Idnani dual active set): exhaustive active-set enumeration,
// closed form for one variable, degenerate / dependent / infeasible cases,
// warm start, bad input, fixed vs Dynamic, float vs double, zero allocation.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/qp/dense_qp.hpp"

namespace {

using rtoc::Status;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using Mx = Eigen::MatrixXd;
using Vx = Eigen::VectorXd;

/// A random problem with Dynamic storage (the reference works on these).
struct Problem {
  Mx H, C;
  Vx g, lb, ub, zlb, zub;
};

/// Random strictly convex QP, feasible by construction around a point zf.
/// Each general row is two-sided, one-sided or an equality; at most `max_cons`
/// finite one-sided constraints in total (rows + box) so that enumeration is cheap.
Problem random_problem(std::mt19937& rng, int nv, int nc, int max_box) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::uniform_int_distribution<int> kind(0, 9);
  Problem p;
  Mx a = Mx::NullaryExpr(nv, nv, [&] { return U(rng); });
  p.H = a * a.transpose() + 0.5 * Mx::Identity(nv, nv);
  p.g = Vx::NullaryExpr(nv, [&] { return 3.0 * U(rng); });
  p.C = Mx::NullaryExpr(nc, nv, [&] { return U(rng); });
  const Vx zf = Vx::NullaryExpr(nv, [&] { return 0.5 * U(rng); });
  const Vx czf = p.C * zf;
  p.lb.resize(nc);
  p.ub.resize(nc);
  for (int i = 0; i < nc; ++i) {
    const int k = kind(rng);
    const double lo = czf(i) - 0.5 * (U(rng) + 1.0), hi = czf(i) + 0.5 * (U(rng) + 1.0);
    if (k == 0) {
      p.lb(i) = p.ub(i) = czf(i);  // equality
    } else if (k <= 3) {
      p.lb(i) = lo;
      p.ub(i) = kInf;
    } else if (k <= 6) {
      p.lb(i) = -kInf;
      p.ub(i) = hi;
    } else {
      p.lb(i) = lo;
      p.ub(i) = hi;
    }
  }
  p.zlb = Vx::Constant(nv, -kInf);
  p.zub = Vx::Constant(nv, kInf);
  for (int j = 0; j < std::min(nv, max_box); ++j) {
    p.zlb(j) = zf(j) - 0.4 * (U(rng) + 1.1);
    p.zub(j) = zf(j) + 0.4 * (U(rng) + 1.1);
  }
  return p;
}

/// One-sided constraint list n'z >= b (eq: n'z = b) of a problem.
struct OneSided {
  Vx n;
  double b;
  int row;   // which two-sided row (general or box) it comes from
  bool eq;
};

std::vector<OneSided> one_sided(const Problem& p) {
  std::vector<OneSided> out;
  const int nv = int(p.g.size());
  auto add_row = [&](const Vx& c, double lo, double hi, int row) {
    if (lo == hi) {
      out.push_back({c, lo, row, true});
      return;
    }
    if (lo > -kInf) out.push_back({c, lo, row, false});
    if (hi < kInf) out.push_back({-c, -hi, row, false});
  };
  for (int i = 0; i < p.C.rows(); ++i) add_row(p.C.row(i).transpose(), p.lb(i), p.ub(i), i);
  for (int j = 0; j < nv; ++j) add_row(Vx::Unit(nv, j), p.zlb(j), p.zub(j), int(p.C.rows()) + j);
  return out;
}

/// Exhaustive reference: every subset W of one-sided constraints with at most one
/// side per row, |W| <= nv and independent normals; solve the KKT system of the
/// equality-constrained QP on W and accept it when it satisfies every constraint
/// (equalities included) and the inequality multipliers are >= 0 (KKT conditions,
/// sufficient for a convex QP; an equality left out of W has multiplier 0). Strict convexity makes the optimum unique, so
/// every accepted point must be the same; returns false when none exists.
bool enumerate(const Problem& p, Vx& z_ref, double& f_ref) {
  const auto cons = one_sided(p);
  const int nv = int(p.g.size()), m = int(cons.size());
  bool found = false;
  std::vector<int> w;
  const long total = 1L << m;
  for (long mask = 0; mask < total; ++mask) {
    w.clear();
    bool ok = true;
    for (int k = 0; k < m && ok; ++k) {
      const bool in = (mask >> k) & 1;
      if (in) {
        for (int o : w)
          if (cons[o].row == cons[k].row) ok = false;
        w.push_back(k);
      }
    }
    if (!ok || int(w.size()) > nv) continue;
    const int q = int(w.size());
    Mx K = Mx::Zero(nv + q, nv + q);
    Vx rhs(nv + q);
    K.topLeftCorner(nv, nv) = p.H;
    rhs.head(nv) = -p.g;
    for (int k = 0; k < q; ++k) {
      K.block(0, nv + k, nv, 1) = -cons[w[k]].n;
      K.block(nv + k, 0, 1, nv) = cons[w[k]].n.transpose();
      rhs(nv + k) = cons[w[k]].b;
    }
    Eigen::FullPivLU<Mx> lu(K);
    if (lu.rank() < nv + q) continue;  // dependent normals: a subset covers this point
    const Vx sol = lu.solve(K.rows() ? rhs : rhs);
    const Vx z = sol.head(nv);
    bool kkt = true;
    for (int k = 0; k < q; ++k)
      if (!cons[w[k]].eq && sol(nv + k) < -1e-9) kkt = false;
    for (const auto& c : cons) {
      const double s = c.n.dot(z) - c.b;
      if (s < -1e-9 || (c.eq && std::abs(s) > 1e-9)) kkt = false;
    }
    if (!kkt) continue;
    if (found) {
      EXPECT_LT((z - z_ref).norm(), 1e-7) << "enumeration found two different KKT points";
    } else {
      z_ref = z;
      f_ref = 0.5 * z.dot(p.H * z) + p.g.dot(z);
      found = true;
    }
  }
  return found;
}

using DynQp = rtoc::DenseQp<double, rtoc::Dynamic, rtoc::Dynamic>;

TEST(DenseQpSettings, DefaultsValidate) {
  EXPECT_EQ(rtoc::DenseQpSettings<double>{}.validate(), Status::Success);
  EXPECT_EQ(rtoc::DenseQpSettings<float>{}.validate(), Status::Success);
  rtoc::DenseQpSettings<double> s;
  s.max_iterations = 0;
  EXPECT_EQ(s.validate(), Status::InvalidInput);
  s = {};
  s.primal_tolerance = -1;
  EXPECT_EQ(s.validate(), Status::InvalidInput);
  // Below 16 eps the feasibility test would see the rounding of n'z (documented range).
  s.primal_tolerance = 8 * std::numeric_limits<double>::epsilon();
  EXPECT_EQ(s.validate(), Status::InvalidInput);
  s.primal_tolerance = 16 * std::numeric_limits<double>::epsilon();
  EXPECT_EQ(s.validate(), Status::Success);
  s = {};
  s.dependency_tolerance = kNaN;
  EXPECT_EQ(s.validate(), Status::InvalidInput);
}

// Random problems vs exhaustive enumeration (NV <= 6, NC <= 8). Tolerance 1e-8:
// H = AA' + 0.5 I has condition number <= ~30 for these sizes and data are O(1),
// so both the GI iterate and the LU-solved KKT point are accurate to ~1e-13; 1e-8
// leaves room for the 1e-9 acceptance slack of the enumeration.
TEST(DenseQp, MatchesExhaustiveEnumerationOnRandomProblems) {
  std::mt19937 rng(12345);
  int solved = 0, total_iters = 0;
  for (int trial = 0; trial < 160; ++trial) {
    const int nv = 1 + trial % 6;
    const int nc = (trial / 6) % 9;
    const int max_box = std::max(0, 9 - nc - 1);
    Problem p = random_problem(rng, nv, nc, std::min(max_box, nv));
    if (one_sided(p).size() > 13) continue;  // keep the enumeration cheap
    Vx z_ref;
    double f_ref = 0;
    const bool feasible = enumerate(p, z_ref, f_ref);
    DynQp qp({}, nv, nc);
    const auto& info = qp.solve(p.H, p.g, p.C, p.lb, p.ub, p.zlb, p.zub);
    ASSERT_TRUE(feasible) << "construction guarantees feasibility; trial " << trial << " nv " << nv << " nc " << nc << " gi " << rtoc::to_string(info.status) << " z " << qp.solution().transpose() << " lb " << p.lb.transpose() << " ub " << p.ub.transpose() << " cz " << (p.C*qp.solution()).transpose() << " zlb " << p.zlb.transpose() << " zub " << p.zub.transpose();
    ASSERT_EQ(info.status, Status::Success) << "trial " << trial << ": " << rtoc::to_string(info.status);
    EXPECT_LT((qp.solution() - z_ref).lpNorm<Eigen::Infinity>(), 1e-8) << "trial " << trial;
    EXPECT_NEAR(info.objective, f_ref, 1e-8 * (1 + std::abs(f_ref)));
    // KKT residuals reported by the solver must be at round-off level.
    EXPECT_LT(info.stationarity, 1e-10);
    EXPECT_LT(info.primal_residual, 1e-10);
    EXPECT_LT(info.dual_residual, 1e-12);
    EXPECT_LT(info.complementarity, 1e-10);
    // Independent stationarity check from the returned multipliers.
    const Vx res = p.H * qp.solution() + p.g + p.C.transpose() * qp.multipliers() + qp.box_multipliers();
    EXPECT_LT(res.lpNorm<Eigen::Infinity>(), 1e-10);
    ++solved;
    total_iters += info.iterations;
  }
  EXPECT_GE(solved, 120);
  RecordProperty("total_iterations", total_iters);
}

// NV = 1: the feasible set is an interval [lo, hi] (intersection of all rows and the
// box), so z* = clamp(-g/h, lo, hi) exactly; empty interval -> Infeasible. 1e-12
// relative: a handful of flops on O(1) data.
TEST(DenseQp, ClosedFormForOneVariable) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-2.0, 2.0);
  rtoc::DenseQp<double, 1, 3> qp;
  int infeasible = 0;
  for (int trial = 0; trial < 400; ++trial) {
    Eigen::Matrix<double, 1, 1> h, g, zlb, zub;
    h(0) = 0.1 + std::abs(U(rng));
    g(0) = 3 * U(rng);
    Eigen::Matrix<double, 3, 1> c, lb, ub;
    double lo = -kInf, hi = kInf;
    for (int i = 0; i < 3; ++i) {
      c(i) = U(rng);
      if (trial % 17 == 0 && i == 2) c(i) = 0;  // zero row with bounds around 0
      double a = U(rng), b = U(rng);
      if (a > b) std::swap(a, b);
      lb(i) = (trial + i) % 5 == 0 ? -kInf : a;
      ub(i) = (trial + i) % 7 == 0 ? kInf : b;
      if (c(i) == 0) {
        lb(i) = -1;
        ub(i) = 1;
        continue;
      }
      double l = lb(i) / c(i), u = ub(i) / c(i);
      if (c(i) < 0) std::swap(l, u);
      lo = std::max(lo, l);
      hi = std::min(hi, u);
    }
    zlb(0) = trial % 3 == 0 ? -kInf : -3 + U(rng) * 0.1;
    zub(0) = trial % 4 == 0 ? kInf : 3 + U(rng) * 0.1;
    lo = std::max(lo, zlb(0));
    hi = std::min(hi, zub(0));
    const auto& info = qp.solve(h, g, c, lb, ub, zlb, zub);
    if (lo > hi + 1e-12) {
      EXPECT_EQ(info.status, Status::Infeasible) << "trial " << trial;
      ++infeasible;
      continue;
    }
    if (lo > hi - 1e-12) continue;  // numerically a point: either answer is acceptable
    ASSERT_EQ(info.status, Status::Success) << "trial " << trial;
    const double ref = std::clamp(-g(0) / h(0), lo, hi);
    EXPECT_NEAR(qp.solution()(0), ref, 1e-12 * (1 + std::abs(ref))) << "trial " << trial;
  }
  EXPECT_GT(infeasible, 10);  // the generator does produce empty intervals
}

// A degenerate vertex: unconstrained minimum (2,2), rows z1 <= 1 (three copies),
// z2 <= 1, z1 + z2 <= 2, 2 z1 + 2 z2 <= 4 (parallel, same plane) all pass through
// (1,1), which is the optimum (projection of (2,2) onto the quadrant {z <= 1}).
// Exact answer (1,1); 1e-13 = a few ulps of the O(1) data.
TEST(DenseQp, DegenerateDuplicatedAndParallelRows) {
  rtoc::DenseQp<double, 2, 6> qp;
  Eigen::Matrix2d h = Eigen::Matrix2d::Identity();
  Eigen::Vector2d g(-2, -2);
  Eigen::Matrix<double, 6, 2> c;
  c << 1, 0, 1, 0, 1, 0, 0, 1, 1, 1, 2, 2;
  Eigen::Matrix<double, 6, 1> lb = Eigen::Matrix<double, 6, 1>::Constant(-kInf), ub;
  ub << 1, 1, 1, 1, 2, 4;
  const Eigen::Vector2d zlb(-kInf, -kInf), zub(kInf, kInf);
  const auto& info = qp.solve(h, g, c, lb, ub, zlb, zub);
  ASSERT_EQ(info.status, Status::Success);
  EXPECT_NEAR(qp.solution()(0), 1.0, 1e-13);
  EXPECT_NEAR(qp.solution()(1), 1.0, 1e-13);
  EXPECT_LE(info.active_constraints, 2);  // never more than nv independent normals
  EXPECT_LT(info.stationarity, 1e-13);
  EXPECT_LT(info.dual_residual, 1e-15);
  // Parallel rows with different offsets: z1 <= 3, z1 <= 1.5, z1 <= 0.5 -> 0.5.
  c << 1, 0, 1, 0, 1, 0, 0, 0, 0, 0, 0, 0;
  ub << 3, 1.5, 0.5, 1, 1, 1;
  const auto& info2 = qp.solve(h, g, c, lb, ub, zlb, zub);
  ASSERT_EQ(info2.status, Status::Success);
  EXPECT_NEAR(qp.solution()(0), 0.5, 1e-13);
  EXPECT_NEAR(qp.solution()(1), 2.0, 1e-13);
  // A row duplicating a box bound, and an equality duplicated: z1 = 0.25 twice,
  // z1 <= 0.25 as a row and as a box bound.
  c << 1, 0, 1, 0, 1, 0, 0, 0, 0, 0, 0, 0;
  lb << 0.25, 0.25, -kInf, -kInf, -kInf, -kInf;
  ub << 0.25, 0.25, 0.25, 1, 1, 1;
  const Eigen::Vector2d zub2(0.25, kInf);
  const auto& info3 = qp.solve(h, g, c, lb, ub, zlb, zub2);
  ASSERT_EQ(info3.status, Status::Success);
  EXPECT_NEAR(qp.solution()(0), 0.25, 1e-13);
  EXPECT_NEAR(qp.solution()(1), 2.0, 1e-13);
}

// Equality rows: compare with the closed-form KKT solution of the EQP
// [H -A'; A 0][z; l] = [-g; b] (FullPivLU; residual level 1e-12 for O(1) data).
TEST(DenseQp, EqualityConstrainedMatchesKktSolve) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    const int nv = 4, ne = 1 + trial % 3;
    Mx a = Mx::NullaryExpr(nv, nv, [&] { return U(rng); });
    Mx h = a * a.transpose() + Mx::Identity(nv, nv);
    Vx g = Vx::NullaryExpr(nv, [&] { return U(rng); });
    Mx c = Mx::NullaryExpr(ne, nv, [&] { return U(rng); });
    Vx b = Vx::NullaryExpr(ne, [&] { return U(rng); });
    Mx k = Mx::Zero(nv + ne, nv + ne);
    k.topLeftCorner(nv, nv) = h;
    k.topRightCorner(nv, ne) = -c.transpose();
    k.bottomLeftCorner(ne, nv) = c;
    Vx rhs(nv + ne);
    rhs << -g, b;
    const Vx ref = k.fullPivLu().solve(rhs);
    DynQp qp({}, nv, ne);
    const auto& info = qp.solve(h, g, c, b, b, Vx::Constant(nv, -kInf), Vx::Constant(nv, kInf));
    ASSERT_EQ(info.status, Status::Success);
    EXPECT_LT((qp.solution() - ref.head(nv)).norm(), 1e-12);
    EXPECT_LT((qp.multipliers() + ref.tail(ne)).norm(), 1e-11);  // y = -lambda
  }
}

// A flat Hessian (1e-3 in five directions, |H^{-1} g| ~ 1e4), nearly parallel rows and a
// dependency tolerance of 5.2e-7 (allowed; the default is 1e4 eps): rows 1..5 are taken as
// dependent on the way, their tiny primal steps dropped, and the iterate ended 8e-5 off the
// optimum along the active set (stationarity 6e-4) before the final null-space Newton step
// (fuzz_dense_qp finding). Reference: the KKT system of the optimal active set {row 0
// lower, row 7 upper, z0 upper} solved in exact rational arithmetic (Python fractions on the
// doubles below), rounded to double. Tolerance 1e-7 on |z| ~ 600 (2e-10 relative): the
// measured error is ~1e-12, the error without the step 8e-5.
TEST(DenseQp, FlatHessianPastNearlyParallelRowsMatchesExactKkt) {
  rtoc::DenseQpSettings<double> s;
  s.dependency_tolerance = 5.158922713054094e-07;
  DynQp qp(s, 6, 8);
  Vx hd(6);
  hd << 0.001, 0.001, 0.001, 0.001, 0.001, 7.6472941176470588;
  const Mx h = hd.asDiagonal();
  Vx g(6);
  g << 8.7316700999465944, 8.7450980392156872, 9.682612344548712, 9.6862745098039191, 9.6862745098039191,
      9.6862745098039191;
  const double a = 1.9372549019607841, b = 1.0588235294117645;
  Mx c(8, 6);
  c << a, a, a, a, a, 1.0589456015869381, a, a, a, a, a, b, a, a, a, a, a, b, a, a, a, a, a, b, a, a, a, a, a, b, a,
      a, a, a, a, b, a, a, a, a, 3.0518043793392735e-05, b, a, a, a, a, -1.5, 1.0469214923323413;
  Vx lb(8), ub(8);
  lb << -5.982032826769708, -6.2169606808324227, -6.2169606808324227, -6.2169606808324227, -6.2169606808324227,
      -6.2169606808324227, -0.41202724312025563, 4.1185517305867094;
  ub << 1.8994049968054805, 1.9006867544616943, 1.9006867544616943, 1.9006867544616943, 1.9006867544616943,
      1.9006867544616943, 7.7056201921738614, 12.236199165880826;
  Vx zlb(6), zub(6);
  zlb << -6.6597392589608599, -kInf, -kInf, -kInf, -6.8600292194399941, -7.0588237176470585;
  zub << 1.4579081763332566, kInf, 6.0102942426470589, kInf, 1.0615398236972613, 1.0588237176470585;
  {
    rtoc::testing::AllocationScope scope;  // the refinement path allocates nothing either
    qp.solve(h, g, c, lb, ub, zlb, zub);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  const auto& info = qp.info();
  ASSERT_EQ(info.status, Status::Success);
  Vx z_ref(6);
  z_ref << 1.4579081763332566, 626.5897448334603, -310.92456049956456, -314.5867257547717, -5.298140187949051,
      -0.5966063843345659;
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(qp.solution()(i), z_ref(i), 1e-7) << "z_" << i;
  // Multipliers of the active set (y < 0: lower side), the other rows and bounds at 0.
  EXPECT_NEAR(qp.multipliers()(0), -4.927593392281174, 1e-9);
  EXPECT_NEAR(qp.multipliers()(7), 0.08998127703313152, 1e-9);
  EXPECT_NEAR(qp.box_multipliers()(0), 0.6385597759262198, 1e-9);
  for (int i = 1; i < 7; ++i) EXPECT_EQ(qp.multipliers()(i), 0.0);
  for (int j = 1; j < 6; ++j) EXPECT_EQ(qp.box_multipliers()(j), 0.0);
  EXPECT_LT(info.stationarity, 1e-10);  // measured 2.8e-12; 6.0e-4 without the step
}

// Six active constraints on six variables, three of them rows that are nearly dependent
// (multipliers ~2e5 of opposite signs), and a dependency tolerance of 1.5e-7: the dual
// steps for rows taken as dependent left the multipliers of the final active set off by a
// factor of two (stationarity 0.39) until they were recomputed from the final point,
// u = R^{-1} J1'(H x + g) (fuzz_dense_qp finding). Reference: the active set {row 2, 5, 7
// lower, row 6 upper, z3, z5 lower} solved in exact rational arithmetic (x from the six
// active equations, then the multipliers from stationarity), rounded to double.
// Tolerances: multipliers 1e-6 relative (measured 1.3e-8; cond of the active normals
// ~1e5 times eps |u|), x 1e-8 (measured 4e-10), stationarity 1e-6 of |C| |y| ~ 4e5
// (measured 3.8e-9; 0.39 with the dual steps' multipliers).
TEST(DenseQp, NearlyDependentActiveRowsGetTheMultipliersOfTheFinalPoint) {
  rtoc::DenseQpSettings<double> s;
  s.primal_tolerance = 2.2204460492503131e-13;
  s.dependency_tolerance = 1.5149156939040205e-07;
  DynQp qp(s, 6, 8);
  Mx h(6, 6), c(8, 6);
  h << 7.5133456491696589e-05, 7.2995139552731135e-05, 7.9076488091230993e-05,
      0.00010290382777052225, 0.00012682078278782329, 0.00010299344310853203,
      7.2995139552731135e-05, 8.8165941072642414e-05, 8.6146865392987141e-05,
      0.00011424311212239531, 0.00013816006713969636, 0.00011006382041028817,
      7.9076488091230993e-05, 8.6146865392987141e-05, 0.00010142698961937717,
      0.00012147820069204154, 0.00014964705882352942, 0.00012147820069204154,
      0.00010290382777052225, 0.00011424311212239531, 0.00012147820069204154,
      0.00017477231833910037, 0.00019482352941176473, 0.00014964705882352942,
      0.00012682078278782329, 0.00013816006713969636, 0.00014964705882352942,
      0.00019482352941176473, 0.00024811764705882358, 0.00019482352941176473,
      0.00010299344310853203, 0.00011006382041028817, 0.00012147820069204154,
      0.00014964705882352942, 0.00019482352941176473, 0.00017477231833910037;
  c << 1.2470588235294118, 1.0588235294117645, -2,
      1.0588235294117645, 1.2470588235294118, 1.2470588235294118,
      1.2470588235294118, 1.0469214923323413, -2,
      1.0588235294117645, 1.2470588235294118, 1.2470588235294118,
      1.2470588235294118, 1.0588235294117645, 2,
      1.2470588235294118, 1.2470588235294118, 1.2470588235294118,
      1.2470588235294118, -0.84745555809872597, -2,
      1.2470588235294118, 1.2470588235294118, 1.2470588235294118,
      1.0595559624628059, 1.4509803921568629, -2,
      1.2470588235294118, 1.2470588235294118, 1.2470588235294118,
      1.0588235294117645, -1.9999389639124132, -2,
      1.2470588235294118, 1.2470588235294118, 1.2470588235294118,
      1.0588235294117645, -2, 0.8549019607843138,
      1.2470588235294118, 1.2470588235294118, 1.2470588235294118,
      1.0588235294117645, -2, 1.0588235294117645,
      1.2470588235294118, 1.2470588235294118, 1.2470588235294118;
  Vx g(6), lb(8), ub(8), zlb(6), zub(6);
  g << 6.235294117647058, 6.235294117647058, 6.235294117647058,
      6.235294117647058, 6.235294117647058, 6.235294117647058;
  lb << -0.9411764705882355, -0.9411764705882355, -0.9411764705882355,
      -1.796826123445487, -1.1764705882352944, -1.1764705882352944,
      -8.8235294117647065, -1.1764705882352944;
  ub << 7.1764705882352935, 7.1764705882352935, 7.1764705882352935,
      2.1095597772182804, 6.4705882352941169, 6.4705882352941169,
      -1.1764705882352944, 6.7058823529411757;
  zlb << -0.9411764705882355, -0.97276264591439698, -0.9411764705882355,
      -0.9411764705882355, -0.9411764705882355, -1.1615930418860154;
  zub << 7.1764705882352935, 7.144884412909132, 7.1764705882352935,
      7.1764705882352935, 6.9420920119020364, 6.4705882352941169;
  {
    rtoc::testing::AllocationScope scope;
    qp.solve(h, g, c, lb, ub, zlb, zub);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  const auto& info = qp.info();
  ASSERT_EQ(info.status, Status::Success);
  const double x_ref[6] = {1.249999999999999, 0.0, 0.0, -0.9411764705882355, 0.09805253134217647, -1.1615930418860154};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(qp.solution()(i), x_ref[i], 1e-8) << "x_" << i;
  const int rows[4] = {2, 5, 6, 7};
  const double y_ref[4] = {-5.000437978893834, -15389.951537722665, 230830.80975434947, -215440.85759676842};
  for (int k = 0; k < 4; ++k)
    EXPECT_NEAR(qp.multipliers()(rows[k]), y_ref[k], 1e-6 * std::abs(y_ref[k])) << "y_" << rows[k];
  EXPECT_NEAR(qp.box_multipliers()(3), -3.62265850480842e-05, 1e-6);
  EXPECT_NEAR(qp.box_multipliers()(5), -3.080058066520735e-05, 1e-6);
  const Vx r = h * qp.solution() + g + c.transpose() * qp.multipliers() + qp.box_multipliers();
  EXPECT_LT(r.lpNorm<Eigen::Infinity>(), 1e-6);
}

TEST(DenseQp, DetectsInfeasibleRows) {
  rtoc::DenseQp<double, 2, 3> qp;
  const Eigen::Matrix2d h = Eigen::Matrix2d::Identity();
  const Eigen::Vector2d g(0.3, -0.1), zlb(-kInf, -kInf), zub(kInf, kInf);
  Eigen::Matrix<double, 3, 2> c;
  Eigen::Vector3d lb, ub;
  // z1 >= 1, z2 >= 1, z1 + z2 <= 1: empty (sum >= 2 > 1).
  c << 1, 0, 0, 1, 1, 1;
  lb << 1, 1, -kInf;
  ub << kInf, kInf, 1;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::Infeasible);
  // Parallel contradictory rows: z1 >= 2 and 2 z1 <= 2.
  c << 1, 0, 2, 0, 0, 0;
  lb << 2, -kInf, -1;
  ub << kInf, 2, 1;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::Infeasible);
  // Contradictory equalities on the same normal: z1 + z2 = 1 and 2 z1 + 2 z2 = 3.
  c << 1, 1, 2, 2, 0, 0;
  lb << 1, 3, -1;
  ub << 1, 3, 1;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::Infeasible);
  // Consistent duplicated equality: z1 + z2 = 1 and 2 z1 + 2 z2 = 2 -> feasible,
  // z = projection of -g onto the line: -g + t (1,1), t = (1 - sum(-g)) / 2.
  lb << 1, 2, -1;
  ub << 1, 2, 1;
  const auto& ok = qp.solve(h, g, c, lb, ub, zlb, zub);
  ASSERT_EQ(ok.status, Status::Success);
  const double t = (1 - (-g.sum())) / 2;
  EXPECT_NEAR(qp.solution()(0), -g(0) + t, 1e-13);
  EXPECT_NEAR(qp.solution()(1), -g(1) + t, 1e-13);
  // Zero row whose bounds exclude 0.
  c << 0, 0, 0, 0, 0, 0;
  lb << 0.1, -1, -1;
  ub << 1, 1, 1;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::Infeasible);
}

TEST(DenseQp, DetectsRowBoxContradiction) {
  rtoc::DenseQp<double, 2, 1> qp;
  const Eigen::Matrix2d h = Eigen::Matrix2d::Identity();
  const Eigen::Vector2d g(0, 0), zlb(-1, -1), zub(1, 1);
  Eigen::Matrix<double, 1, 2> c(1, 1);
  Eigen::Matrix<double, 1, 1> lb, ub;
  lb << 2.5;  // z1 + z2 >= 2.5 but z1 + z2 <= 2 in the box
  ub << kInf;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::Infeasible);
  lb << 2.0;  // the vertex (1,1) is the only feasible point
  const auto& info = qp.solve(h, g, c, lb, ub, zlb, zub);
  ASSERT_EQ(info.status, Status::Success);
  EXPECT_NEAR(qp.solution()(0), 1, 1e-13);
  EXPECT_NEAR(qp.solution()(1), 1, 1e-13);
}

TEST(DenseQp, RejectsIndefiniteAndSingularHessian) {
  rtoc::DenseQp<double, 2, 0> qp;
  const Eigen::Vector2d g(1, 1), zlb(-1, -1), zub(1, 1);
  const Eigen::Matrix<double, 0, 2> c;
  const Eigen::Matrix<double, 0, 1> e;
  Eigen::Matrix2d h;
  h << 1, 2, 2, 1;  // eigenvalues 3, -1
  EXPECT_EQ(qp.solve(h, g, c, e, e, zlb, zub).status, Status::NotPositiveDefinite);
  h << 1, 1, 1, 1;  // singular PSD: not strictly convex
  EXPECT_EQ(qp.solve(h, g, c, e, e, zlb, zub).status, Status::NotPositiveDefinite);
  EXPECT_EQ(qp.set_hessian(h), Status::NotPositiveDefinite);
  // Without a valid Hessian the H-less overload refuses too.
  EXPECT_EQ(qp.solve(g, c, e, e, zlb, zub).status, Status::NotPositiveDefinite);
}

TEST(DenseQp, RejectsAsymmetricHessian) {
  rtoc::DenseQp<double, 2, 0> qp;
  Eigen::Matrix2d h;
  h << 2, 0.5, 0, 2;
  EXPECT_EQ(qp.set_hessian(h), Status::InvalidInput);
}

TEST(DenseQp, RejectsNoHessian) {
  rtoc::DenseQp<double, 1, 0> qp;
  const Eigen::Matrix<double, 1, 1> g(1.0), zlb(-1.0), zub(1.0);
  EXPECT_EQ(qp.solve(g, {}, {}, {}, zlb, zub).status, Status::InvalidInput);
}

struct BadInputFixture : ::testing::Test {
  rtoc::DenseQp<double, 2, 1> qp;
  Eigen::Matrix2d h = Eigen::Matrix2d::Identity();
  Eigen::Vector2d g{-3, 0.5}, zlb{-1, -1}, zub{1, 1};
  Eigen::Matrix<double, 1, 2> c{1, 1};
  Eigen::Matrix<double, 1, 1> lb{-0.5}, ub{0.5};
  void SetUp() override {
    ASSERT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::Success);
    good = qp.solution();
  }
  // On failure the previous solution must be bit-identical.
  void expect_kept() const { EXPECT_EQ(qp.solution(), good); }
  Eigen::Vector2d good;
};

TEST_F(BadInputFixture, NanInLinearCost) {
  g(1) = kNaN;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::InvalidInput);
  expect_kept();
}
TEST_F(BadInputFixture, InfInConstraintMatrix) {
  c(0) = kInf;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::InvalidInput);
  expect_kept();
}
TEST_F(BadInputFixture, NanInHessian) {
  h(0, 0) = kNaN;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::InvalidInput);
  expect_kept();
}
TEST_F(BadInputFixture, RowBoundsCrossed) {
  lb(0) = 1;
  ub(0) = 0.5;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::InvalidInput);
  expect_kept();
}
TEST_F(BadInputFixture, BoxBoundsCrossed) {
  zlb(1) = 2;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::InvalidInput);
  expect_kept();
}
TEST_F(BadInputFixture, NanBound) {
  ub(0) = kNaN;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::InvalidInput);
  expect_kept();
}
TEST_F(BadInputFixture, LowerBoundPlusInfinity) {
  zlb(0) = kInf;
  zub(0) = kInf;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::InvalidInput);
  expect_kept();
}
TEST_F(BadInputFixture, InvalidSettings) {
  qp.settings().max_iterations = 0;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::InvalidInput);
  expect_kept();
}
TEST_F(BadInputFixture, InfeasibleKeepsSolution) {
  lb(0) = 5;
  ub(0) = 6;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::Infeasible);
  expect_kept();
}

// The cap counts active-set changes; this problem needs two adds (z1 <= 1 and
// z2 >= -1 from the unconstrained minimiser (3, -3)), so a cap of 1 must stop.
TEST_F(BadInputFixture, IterationCap) {
  qp.clear_warm_start();
  g << -3, 3;
  lb(0) = -kInf;
  ub(0) = kInf;
  qp.settings().max_iterations = 1;
  EXPECT_EQ(qp.solve(h, g, c, lb, ub, zlb, zub).status, Status::MaxIterations);
  expect_kept();
  qp.settings().max_iterations = 2;
  const auto& info = qp.solve(h, g, c, lb, ub, zlb, zub);
  ASSERT_EQ(info.status, Status::Success);
  EXPECT_EQ(info.iterations, 2);
  EXPECT_EQ(qp.solution(), Eigen::Vector2d(1, -1));
}

// Warm start over a smoothly changing sequence: same optimum as a cold solver
// (1e-12: both are the exact GI optimum of the same data) and fewer iterations.
TEST(DenseQp, WarmStartMatchesColdAndSavesIterations) {
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> U(-1, 1);
  constexpr int NV = 4, NC = 8;
  using Qp = rtoc::DenseQp<double, NV, NC>;
  Eigen::Matrix4d a = Eigen::Matrix4d::NullaryExpr([&] { return U(rng); });
  const Eigen::Matrix4d h = a * a.transpose() + Eigen::Matrix4d::Identity();
  const Eigen::Matrix<double, NC, NV> c = Eigen::Matrix<double, NC, NV>::NullaryExpr([&] { return U(rng); });
  const Eigen::Matrix<double, NC, 1> lb = Eigen::Matrix<double, NC, 1>::Constant(-1.0);
  const Eigen::Matrix<double, NC, 1> ub = Eigen::Matrix<double, NC, 1>::Constant(1.0);
  const Eigen::Vector4d zlb = Eigen::Vector4d::Constant(-0.8), zub = Eigen::Vector4d::Constant(0.8);
  Qp warm, cold(rtoc::DenseQpSettings<double>{500, 1e3 * 2.2e-16, 1e4 * 2.2e-16, false});
  ASSERT_EQ(warm.set_hessian(h), Status::Success);
  ASSERT_EQ(cold.set_hessian(h), Status::Success);
  int it_warm = 0, it_cold = 0, accepted = 0;
  for (int k = 0; k < 300; ++k) {
    const double t = 0.02 * k;
    const Eigen::Vector4d g(4 * std::sin(t), 4 * std::cos(1.3 * t), 3 * std::sin(0.7 * t + 1), -2);
    const auto& iw = warm.solve(g, c, lb, ub, zlb, zub);
    const auto& ic = cold.solve(g, c, lb, ub, zlb, zub);
    ASSERT_EQ(iw.status, Status::Success);
    ASSERT_EQ(ic.status, Status::Success);
    EXPECT_LT((warm.solution() - cold.solution()).lpNorm<Eigen::Infinity>(), 1e-12);
    it_warm += iw.iterations;
    it_cold += ic.iterations;
    accepted += iw.warm_started;
  }
  EXPECT_LT(it_warm, it_cold / 2);
  EXPECT_GT(accepted, 200);
  RecordProperty("iterations_warm", it_warm);
  RecordProperty("iterations_cold", it_cold);
}

TEST(DenseQp, WarmStartFarFromTheUnconstrainedMinimiserGivesTheColdSolution) {
  // H = diag(1e-3, 7.2), |g1| up to 2.3e278: the unconstrained minimiser z0 = -H^-1 g is
  // 1e153 and more away from the solutions. The warm start's multipliers, from b - N'z0,
  // carry the rounding eps |n| |z0|; in the third solve the row 1.4e5 z1 - 2 z2 <= 7.45
  // has the true multiplier -18.4 but came out +1.7e142, the wrong active set was
  // accepted and z2 = -3.73 returned for the optimum 1.39 (regression of fuzz_dense_qp;
  // exact data of its input). Reference: the closed form of the optimum with only the box
  // z1 <= 1.7e-77 active, z2 = -g2 / h22, w1 = -g1 - h11 z1, and a cold solve. Tolerances:
  // 4 eps relative (one or two roundings in each quantity), except z1: the refinement onto
  // the box from a start 1e153 away meets it to the documented primal tolerance,
  // ptol max(1, |z|) = 3.1e-13 (z1 = 1.7e-77 on x86-64, 0 on aarch64, where the
  // compiler contracts other multiply-adds).
  Eigen::Matrix2d h;
  h << 0x1.0624dd2f1a9fcp-10, 0, 0, 0x1.cd3760fe08edbp+2;
  Eigen::Matrix2d c;
  c << -1.5, -1.5, 0x1.08a8ac30060dbp+17, -2;
  const double inf = std::numeric_limits<double>::infinity();
  using Qp = rtoc::DenseQp<double, rtoc::Dynamic, rtoc::Dynamic>;
  Qp warm({}, 2, 2);
  Eigen::Vector2d g(-0x1.9f9f9f9f9f9f8p+924, -7.5), lb(-5, -inf), ub(inf, 0x1.dd089d089d088p+2);
  Eigen::Vector2d zlb(-inf, -inf), zub(0x1.1138d138d138cp+2, inf);
  ASSERT_EQ(warm.solve(h, g, c, lb, ub, zlb, zub).status, Status::Success);
  g << -0x1.38d352e5096afp+498, -0x1.3ffd7ffd7ffd8p+3;
  lb(0) = -inf;
  ASSERT_EQ(warm.solve(g, c, lb, ub, zlb, zub).status, Status::Success);
  zlb(0) = -0x1.7e43c8800759cp+996;
  zub(0) = 0x1.00000fffff9f9p-255;
  ASSERT_EQ(warm.solve(g, c, lb, ub, zlb, zub).status, Status::Success);
  Qp cold(rtoc::DenseQpSettings<double>{500, 1e3 * 2.2e-16, 1e4 * 2.2e-16, false}, 2, 2);
  ASSERT_EQ(cold.solve(h, g, c, lb, ub, zlb, zub).status, Status::Success);
  const double e4 = 4 * std::numeric_limits<double>::epsilon();
  const double z2 = -g(1) / h(1, 1);
  for (const Qp* qp : {&warm, &cold}) {
    EXPECT_NEAR(qp->solution()(0), zub(0), 1e3 * std::numeric_limits<double>::epsilon() * std::abs(z2));
    EXPECT_NEAR(qp->solution()(1), z2, e4 * std::abs(z2));
    EXPECT_NEAR(qp->box_multipliers()(0), -g(0), e4 * std::abs(g(0)));
    EXPECT_EQ(qp->multipliers()(1), 0.0);
    EXPECT_EQ(qp->box_multipliers()(1), 0.0);
  }
}

// Same problems through fixed-size and Dynamic instantiations, and in float.
// Fixed vs Dynamic: identical arithmetic up to vectorisation order -> 1e-12.
// float: the data are O(1) and cond(H) <= ~30, so 1e-4 (~1e3 float epsilons).
TEST(DenseQp, FixedDynamicAndFloatAgree) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 30; ++trial) {
    Problem p = random_problem(rng, 3, 5, 3);
    rtoc::DenseQp<double, 3, 5> fixed;
    DynQp dyn({}, 3, 5);
    rtoc::DenseQp<float, 3, 5> flt;
    const Eigen::Matrix3d h = p.H;
    const Eigen::Vector3d g = p.g, zlb = p.zlb, zub = p.zub;
    const Eigen::Matrix<double, 5, 3> c = p.C;
    const Eigen::Matrix<double, 5, 1> lb = p.lb, ub = p.ub;
    ASSERT_EQ(fixed.solve(h, g, c, lb, ub, zlb, zub).status, Status::Success);
    ASSERT_EQ(dyn.solve(p.H, p.g, p.C, p.lb, p.ub, p.zlb, p.zub).status, Status::Success);
    EXPECT_LT((fixed.solution() - dyn.solution()).norm(), 1e-12);
    const auto& fi = flt.solve(h.cast<float>(), g.cast<float>(), c.cast<float>(), lb.cast<float>(),
                               ub.cast<float>(), zlb.cast<float>(), zub.cast<float>());
    ASSERT_EQ(fi.status, Status::Success) << "trial " << trial;
    EXPECT_LT((flt.solution().cast<double>() - fixed.solution()).norm(), 1e-4) << "trial " << trial;
  }
}

TEST(DenseQp, SolveDoesNotAllocate) {
  std::mt19937 rng(11);
  Problem p = random_problem(rng, 6, 8, 0);
  // Dynamic sizes: the workspace is allocated in the constructor only.
  DynQp dyn({}, 6, 8);
  ASSERT_EQ(dyn.solve(p.H, p.g, p.C, p.lb, p.ub, p.zlb, p.zub).status, Status::Success);
  rtoc::DenseQp<double, 6, 8> fixed;
  const Eigen::Matrix<double, 6, 6> h = p.H;
  const Eigen::Matrix<double, 6, 1> g = p.g, zlb = p.zlb, zub = p.zub;
  const Eigen::Matrix<double, 8, 6> c = p.C;
  const Eigen::Matrix<double, 8, 1> lb = p.lb, ub = p.ub;
  {
    rtoc::testing::AllocationScope scope;
    dyn.solve(p.H, p.g, p.C, p.lb, p.ub, p.zlb, p.zub);  // warm
    dyn.clear_warm_start();
    dyn.solve(p.g, p.C, p.lb, p.ub, p.zlb, p.zub);  // cold, Hessian kept
    fixed.solve(h, g, c, lb, ub, zlb, zub);
    fixed.solve(g, c, lb, ub, zlb, zub);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(dyn.info().status, Status::Success);
  EXPECT_LT((fixed.solution() - dyn.solution()).norm(), 1e-12);
}

TEST(DenseQp, FreeFunctionWrapper) {
  const Eigen::Matrix2d h = Eigen::Vector2d(2, 4).asDiagonal();
  const Eigen::Vector2d g(-2, -4), zlb(-kInf, -kInf), zub(0.5, kInf);
  const Eigen::Matrix<double, 0, 2> c;
  const Eigen::Matrix<double, 0, 1> e;
  Eigen::Vector2d z(0, 0);
  // Separable: z = clamp(-g ./ diag(h)) = (min(1, 0.5), 1).
  ASSERT_EQ((rtoc::solve_dense_qp<double, 2, 0>(h, g, c, e, e, zlb, zub, z)), Status::Success);
  EXPECT_NEAR(z(0), 0.5, 1e-15);
  EXPECT_NEAR(z(1), 1.0, 1e-15);
}

}  // namespace
