// Tube module: DenseLp, support functions and half-space forms, the mRPI outer
// approximation, constraint tightening, the maximal invariant set and TubeMpc.
// References: brute-force vertex enumeration (LP), explicit vertex sums and convex hulls
// (sets, 2-D mRPI), the analytic scalar mRPI, long truncated Minkowski sums (epsilon
// bound), analytic box differences, and closed-loop simulation for tube MPC.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "rtoc/core/allocation_counter.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/lqr/dare.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/qp/dense_qp.hpp"
#include "rtoc/tube/lp.hpp"
#include "rtoc/tube/mrpi.hpp"
#include "rtoc/tube/reference_problems.hpp"
#include "rtoc/tube/sets.hpp"
#include "rtoc/tube/tightening.hpp"
#include "rtoc/tube/tube_mpc.hpp"
#include "tube/tube_disturbance.hpp"

namespace {

using rtoc::Index;
using rtoc::Status;
using MatX = Eigen::MatrixXd;
using VecX = Eigen::VectorXd;
using V2 = Eigen::Vector2d;

constexpr double kInf = std::numeric_limits<double>::infinity();

// --- references written for the tests -------------------------------------------------

// min c'x s.t. A x <= b by enumerating every n-subset of rows (vertex candidates).
// Returns +inf when no vertex is feasible.
double brute_force_lp(const VecX& c, const MatX& a, const VecX& b, VecX* arg = nullptr) {
  const Index n = a.cols(), m = a.rows();
  double best = kInf;
  std::vector<int> pick(size_t(m), 0);
  std::fill(pick.begin(), pick.begin() + n, 1);
  std::sort(pick.begin(), pick.end());
  do {
    MatX as(n, n);
    VecX bs(n);
    Index r = 0;
    for (Index i = 0; i < m; ++i)
      if (pick[size_t(i)]) {
        as.row(r) = a.row(i);
        bs(r++) = b(i);
      }
    Eigen::FullPivLU<MatX> lu(as);
    if (lu.rank() < n) continue;
    const VecX x = lu.solve(bs);
    if (((a * x - b).array() > 1e-9 * (1 + b.cwiseAbs().array())).any()) continue;
    if (c.dot(x) < best) {
      best = c.dot(x);
      if (arg) *arg = x;
    }
  } while (std::next_permutation(pick.begin(), pick.end()));
  return best;
}

// Convex hull (counter-clockwise, no collinear points) by Andrew's monotone chain.
std::vector<V2> convex_hull(std::vector<V2> p) {
  std::sort(p.begin(), p.end(), [](const V2& a, const V2& b) { return a(0) < b(0) || (a(0) == b(0) && a(1) < b(1)); });
  auto cross = [](const V2& o, const V2& a, const V2& b) {
    return (a(0) - o(0)) * (b(1) - o(1)) - (a(1) - o(1)) * (b(0) - o(0));
  };
  std::vector<V2> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 1e-12) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 1e-12) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

// Every vertex of a in b and vice versa (same polygon up to ordering), to `tol`.
void expect_same_polygon(const std::vector<V2>& a, const std::vector<V2>& b, double tol) {
  ASSERT_EQ(a.size(), b.size());
  for (const V2& p : a) {
    double d = kInf;
    for (const V2& q : b) d = std::min(d, (p - q).norm());
    EXPECT_LE(d, tol) << p.transpose();
  }
}

// Vertices of a zonotope (all sign combinations of the generators), 2-D.
std::vector<V2> zonotope_points(const V2& c, const Eigen::Matrix2Xd& g) {
  std::vector<V2> pts;
  const Index p = g.cols();
  for (long mask = 0; mask < (1L << p); ++mask) {
    V2 x = c;
    for (Index j = 0; j < p; ++j) x += ((mask >> j) & 1) ? V2(g.col(j)) : V2(-g.col(j));
    pts.push_back(x);
  }
  return pts;
}

MatX random_stable(std::mt19937& rng, Index n, double radius) {
  std::normal_distribution<double> nd;
  MatX a(n, n);
  for (Index i = 0; i < n; ++i)
    for (Index j = 0; j < n; ++j) a(i, j) = nd(rng);
  return a * (radius / rtoc::spectral_radius(a));
}

VecX random_unit(std::mt19937& rng, Index n) {
  std::normal_distribution<double> nd;
  VecX v(n);
  for (Index i = 0; i < n; ++i) v(i) = nd(rng);
  return v.normalized();
}

// --- DenseLp ---------------------------------------------------------------------------

// Random bounded polytopes (rows = random unit normals plus a bounding box, offsets > 0):
// the LP optimum equals the best feasible vertex, the multipliers satisfy KKT. Tolerance
// 1e-9: both are exact vertex computations in double (LU of n x n systems, n <= 4).
TEST(DenseLp, MatchesVertexEnumeration) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ud(0.2, 2.0);
  for (int trial = 0; trial < 60; ++trial) {
    const Index n = 2 + trial % 3, m = 2 * n + 6;
    MatX a(m, n);
    VecX b(m);
    for (Index i = 0; i < m; ++i) {
      a.row(i) = random_unit(rng, n).transpose() * ud(rng);
      b(i) = ud(rng);
    }
    a.topRows(n).setIdentity();
    a.middleRows(n, n) = -MatX::Identity(n, n);
    const VecX c = random_unit(rng, n);
    rtoc::DenseLp<double, rtoc::Dynamic, rtoc::Dynamic> lp({}, n, m);
    const auto& info = lp.solve(c, a, b);
    ASSERT_EQ(info.status, Status::Success) << trial;
    const double ref = brute_force_lp(c, a, b);
    EXPECT_NEAR(info.objective, ref, 1e-9 * (1 + std::abs(ref))) << trial;
    // KKT: c + A'lam = 0, lam >= 0, lam_i (a_i'x - b_i) = 0.
    const VecX lam = lp.multipliers();
    EXPECT_LE((c + a.transpose() * lam).cwiseAbs().maxCoeff(), 1e-10);
    EXPECT_GE(lam.minCoeff(), 0.0);
    EXPECT_LE((lam.array() * (a * lp.x() - b).array()).abs().maxCoeff(), 1e-10);
    EXPECT_LE(info.max_violation, 0.0);
  }
}

// Degenerate vertices: a pyramid whose apex lies on 6 planes in 3-D, and duplicated rows.
// The apex (0, 0, 1) is the exact maximiser of z (analytic).
TEST(DenseLp, DegenerateApexAndDuplicateRows) {
  const int k = 6;
  MatX a(k + 2, 3);
  VecX b(k + 2);
  for (int i = 0; i < k; ++i) {
    const double t = 2 * M_PI * i / k;
    a.row(i) << std::cos(t), std::sin(t), 1.0;  // cos t x + sin t y + z <= 1
    b(i) = 1;
  }
  a.row(k) << 0, 0, -1;  // z >= 0
  b(k) = 0;
  a.row(k + 1) = a.row(0);  // duplicate
  b(k + 1) = 1;
  rtoc::DenseLp<double, 3, k + 2> lp;
  const auto& info = lp.solve(Eigen::Vector3d(0, 0, -1), a, b);
  ASSERT_EQ(info.status, Status::Success);
  EXPECT_NEAR(info.objective, -1.0, 1e-12);
  EXPECT_LE((lp.x() - Eigen::Vector3d(0, 0, 1)).norm(), 1e-12);
  // A direction tilted off the axis still ends at the apex (it is the unique maximiser
  // of 0.1x + z: the tilt is smaller than the faces' slopes).
  EXPECT_EQ(lp.solve(Eigen::Vector3d(-0.1, 0, -1), a, b).status, Status::Success);
  EXPECT_LE((lp.x() - Eigen::Vector3d(0, 0, 1)).norm(), 1e-12);
}

TEST(DenseLp, InfeasibleUnboundedAndInvalid) {
  rtoc::DenseLp<double, 2, 3> lp;
  Eigen::Matrix<double, 3, 2> a;
  Eigen::Vector3d b;
  a << 1, 0, -1, 0, 0, 1;
  b << -1, -1, 1;  // x <= -1 and x >= 1: empty
  EXPECT_EQ(lp.solve(V2(1, 1), a, b).status, Status::Infeasible);
  b << 1, 1, 1;  // strip |x| <= 1, y <= 1: max y = 1, min y unbounded
  EXPECT_EQ(lp.solve(V2(0, -1), a, b).status, Status::Success);
  EXPECT_NEAR(lp.x()(1), 1.0, 1e-14);
  EXPECT_EQ(lp.solve(V2(0, 1), a, b).status, Status::Unbounded);
  EXPECT_EQ(lp.solve(V2(1, -0.0), a, b).status, Status::Success);  // min x = -1
  const V2 keep = lp.x();
  EXPECT_NEAR(keep(0), -1.0, 1e-14);
  b(0) = std::nan("");
  EXPECT_EQ(lp.solve(V2(1, 0), a, b).status, Status::InvalidInput);
  b(0) = 1;
  a(1, 1) = kInf;
  EXPECT_EQ(lp.solve(V2(1, 0), a, b).status, Status::InvalidInput);
  EXPECT_EQ(lp.x(), keep);  // last solution kept
  a(1, 1) = 0;
  b(2) = kInf;  // an absent row: the strip, min x still -1
  EXPECT_EQ(lp.solve(V2(1, 0), a, b).status, Status::Success);
  EXPECT_NEAR(lp.x()(0), -1.0, 1e-14);
}

TEST(DenseLp, FixedSizeSolveDoesNotAllocate) {
  Eigen::Matrix<double, 8, 3> a;
  Eigen::Matrix<double, 8, 1> b;
  std::mt19937 rng(3);
  for (int i = 0; i < 8; ++i) a.row(i) = random_unit(rng, 3).transpose();
  a.topRows(3).setIdentity();
  a.middleRows(3, 3) = -Eigen::Matrix3d::Identity();
  b.setOnes();
  rtoc::DenseLp<double, 3, 8> lp;
  rtoc::testing::AllocationScope scope;
  const auto& info = lp.solve(Eigen::Vector3d(1, 2, 3), a, b);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(info.status, Status::Success);
}

// --- sets ------------------------------------------------------------------------------

// Closed-form support functions against the maximum over explicit vertices (all sign
// combinations of box radii / generators): equal to rounding (1e-12).
TEST(Sets, SupportFunctionsMatchVertexMaxima) {
  std::mt19937 rng(11);
  const Eigen::Vector3d c(0.3, -0.2, 0.5), r(1.0, 0.5, 2.0);
  rtoc::Box<double, 3> box(c, r);
  Eigen::Matrix<double, 3, 4> g;
  g.setRandom();
  rtoc::Zonotope<double, 3, 4> zono(c, g);
  for (int t = 0; t < 200; ++t) {
    const Eigen::Vector3d a = random_unit(rng, 3);
    double hb = -kInf, hz = -kInf;
    for (int mask = 0; mask < 8; ++mask) {
      Eigen::Vector3d v = c;
      for (int j = 0; j < 3; ++j) v(j) += ((mask >> j) & 1) ? r(j) : -r(j);
      hb = std::max(hb, a.dot(v));
    }
    for (int mask = 0; mask < 16; ++mask) {
      Eigen::Vector3d v = c;
      for (int j = 0; j < 4; ++j) v += ((mask >> j) & 1) ? Eigen::Vector3d(g.col(j)) : Eigen::Vector3d(-g.col(j));
      hz = std::max(hz, a.dot(v));
    }
    EXPECT_NEAR(box.support(a), hb, 1e-12);
    EXPECT_NEAR(zono.support(a), hz, 1e-12);
    EXPECT_NEAR(a.dot(box.support_point(a)), hb, 1e-12);
    EXPECT_NEAR(a.dot(zono.support_point(a)), hz, 1e-12);
    // Composition rules: h_{MS}(a) = h_S(M'a), h_{S1+S2} = h_S1 + h_S2, h_{tS} = t h_S.
    const Eigen::Matrix3d m = Eigen::Matrix3d::Random();
    EXPECT_NEAR(rtoc::linear_image(m, box).support(a), box.support(m.transpose() * a), 1e-12);
    EXPECT_NEAR(rtoc::minkowski_sum(box, zono).support(a), hb + hz, 1e-12);
    EXPECT_NEAR(rtoc::scale(2.5, zono).support(a), 2.5 * hz, 1e-12);
  }
}

// Exact half-space forms: the LP support of halfspaces(S) equals the closed-form support of
// S in every direction (equal sets have equal support functions). 1e-9: LP vertex
// solves on rows of norm 1.
TEST(Sets, HalfspaceFormsReproduceTheSet) {
  std::mt19937 rng(5);
  for (Index n = 2; n <= 4; ++n) {
    rtoc::Zonotope<double, rtoc::Dynamic, rtoc::Dynamic> z(n, n + 2);
    z.generators.setRandom();
    z.center.setRandom();
    // A parallel generator (merged) and a zero one (dropped) must not change the set.
    z.generators.col(n + 1) = 0.5 * z.generators.col(0);
    rtoc::HPolytopeX<double, rtoc::Dynamic> hz(n, 0);
    ASSERT_EQ(rtoc::halfspaces(z, hz), Status::Success);
    rtoc::VPolytope<double, rtoc::Dynamic, rtoc::Dynamic> v(n, 3 * n + 2);
    v.vertices.setRandom();
    rtoc::HPolytopeX<double, rtoc::Dynamic> hv(n, 0);
    ASSERT_EQ(rtoc::halfspaces(v, hv), Status::Success);
    rtoc::Box<double, rtoc::Dynamic> b(VecX::Random(n), VecX::Random(n).cwiseAbs());
    rtoc::HPolytopeX<double, rtoc::Dynamic> hb(n, 0);
    ASSERT_EQ(rtoc::halfspaces(b, hb), Status::Success);
    for (int t = 0; t < 100; ++t) {
      const VecX a = random_unit(rng, n);
      EXPECT_NEAR(hz.support(a), z.support(a), 1e-9) << n;
      EXPECT_NEAR(hv.support(a), v.support(a), 1e-9) << n;
      EXPECT_NEAR(hb.support(a), b.support(a), 1e-9) << n;
    }
  }
  // Not full-dimensional: a flat zonotope has no facet description.
  rtoc::Zonotope<double, 3, 2> flat;
  flat.generators.setRandom();
  rtoc::HPolytopeX<double, 3> out(3, 0);
  EXPECT_EQ(rtoc::halfspaces(flat, out), Status::InvalidInput);
}

// 2-D: polygon_vertices of a Minkowski sum (box + rotated box + zonotope) equals the convex
// hull of all sums of vertices, built independently here. 1e-9: vertices of LP-free sets.
TEST(Sets, PolygonVerticesOfMinkowskiSumMatchHullOfVertexSums) {
  rtoc::Box<double, 2> box(V2(0.5, 0), V2(1.0, 0.3));
  Eigen::Matrix2d rot;
  rot << std::cos(0.4), -std::sin(0.4), std::sin(0.4), std::cos(0.4);
  Eigen::Matrix<double, 2, 3> g;
  g << 0.3, -0.2, 0.1, 0.1, 0.4, -0.3;
  rtoc::Zonotope<double, 2, 3> z(V2(0, 1), g);
  const auto sum = rtoc::minkowski_sum(rtoc::minkowski_sum(box, rtoc::linear_image(rot, box)), z);
  const auto verts = rtoc::polygon_vertices(sum);
  // Reference: all sums of vertices of the three parts, then their convex hull.
  std::vector<V2> bv = zonotope_points(box.center, box.radius.asDiagonal().toDenseMatrix());
  std::vector<V2> zv = zonotope_points(z.center, g);
  std::vector<V2> pts;
  for (const V2& p : bv)
    for (const V2& q : bv)
      for (const V2& s : zv) pts.push_back(p + rot * q + s);
  expect_same_polygon(verts, convex_hull(pts), 1e-9);
  // H-polytope support points (LP) give the same polygon for the square |x|_inf <= 1.
  Eigen::Matrix<double, 4, 2> f;
  f << 1, 0, -1, 0, 0, 1, 0, -1;
  rtoc::HPolytope<double, 2, 4> sq(f, Eigen::Vector4d::Ones());
  expect_same_polygon(rtoc::polygon_vertices(sq), {V2(1, 1), V2(-1, 1), V2(-1, -1), V2(1, -1)}, 1e-12);
}

// --- mRPI -----------------------------------------------------------------------------

// x+ = a x + w, |w| <= 1: the mRPI is |x| <= 1/(1-|a|) (geometric series). The outer
// approximation contains it and exceeds it by at most epsilon (Raković et al., Thm 2).
TEST(Mrpi, ScalarSystemMatchesAnalyticSet) {
  for (double a : {0.5, -0.8, 0.0, 0.95}) {
    for (double eps : {1e-1, 1e-3, 1e-6}) {
      rtoc::Box<double, 1> w(Eigen::Matrix<double, 1, 1>(0.0), Eigen::Matrix<double, 1, 1>(1.0));
      const auto r = rtoc::compute_mrpi<double, 1>(Eigen::Matrix<double, 1, 1>(a), w, eps);
      ASSERT_EQ(r.status, Status::Success);
      const double exact = 1.0 / (1.0 - std::abs(a));
      const double hp = r.set.support(Eigen::Matrix<double, 1, 1>(1.0));
      const double hm = r.set.support(Eigen::Matrix<double, 1, 1>(-1.0));
      EXPECT_GE(hp, exact - 1e-12) << a << " " << eps;
      EXPECT_LE(hp, exact + eps) << a << " " << eps;
      EXPECT_NEAR(hm, hp, 1e-12);
      // alpha(s) = |a|^s and M(s) = sum_{k<s} |a|^k here, and s is the smallest with the bound.
      EXPECT_NEAR(r.alpha, std::pow(std::abs(a), r.s), 1e-15);
      if (r.s > 1) {
        const double ap = std::pow(std::abs(a), r.s - 1);
        const double mp = (1 - std::pow(std::abs(a), r.s - 1)) / (1 - std::abs(a));
        EXPECT_GT(ap, eps / (eps + mp));
      }
    }
  }
}

// Robust invariance A_K Z (+) W subset Z, checked through support functions: in 1000 random
// directions and in all facet directions of Z (its exact zonotope facets, so the facet check
// is a proof for polytopes). Also Z is within epsilon of F_inf: a truncated sum with
// rho^K < 1e-16 is a lower bound of h_{F_inf} to 1e-12. Random stable systems of 2..6 states
// with box, zonotope and H-polytope W.
TEST(Mrpi, RandomSystemsAreInvariantAndEpsilonClose) {
  std::mt19937 rng(2024);
  for (int trial = 0; trial < 15; ++trial) {
    const Index n = 2 + trial % 5;
    const MatX ak = random_stable(rng, n, 0.4 + 0.03 * trial);  // spectral radius 0.4 .. 0.82
    const double eps = 1e-2;
    // Powers (A_K^k)' for a truncated sum with rho^K < 1e-16.
    const int kmax = int(std::ceil(std::log(1e-16) / std::log(rtoc::spectral_radius(ak)))) + 5;
    std::vector<MatX> powt{MatX::Identity(n, n)};
    for (int k = 1; k < kmax; ++k) powt.push_back(ak.transpose() * powt.back());
    auto check = [&](const auto& w, const char* what, int directions) {
      const auto r = rtoc::compute_mrpi<double, rtoc::Dynamic>(ak, w, eps);
      EXPECT_EQ(r.status, Status::Success) << what;
      if (r.status != Status::Success) return r;
      EXPECT_LT(r.alpha, 1.0);
      const auto& z = r.set;
      auto h_inf = [&](const VecX& a) {  // a lower bound of h_{F_inf}(a), to 1e-16 |a| |W|
        double h = 0;
        for (const MatX& p : powt) h += w.support(VecX(p * a));
        return h;
      };
      double worst = -kInf;
      for (int t = 0; t < directions; ++t) {
        const VecX a = random_unit(rng, n);
        worst = std::max(worst, z.support(VecX(ak.transpose() * a)) + w.support(a) - z.support(a));
        const double hz = z.support(a), hi = h_inf(a);
        EXPECT_GE(hz, hi - 1e-10) << what;                              // F_inf subset Z
        EXPECT_LE(hz, hi + eps * a.cwiseAbs().sum() + 1e-10) << what;  // Z subset F_inf + B(eps)
      }
      EXPECT_LE(worst, 1e-10) << what;
      return r;
    };
    rtoc::Box<double, rtoc::Dynamic> wb(VecX::Zero(n), VecX::Constant(n, 0.1) + 0.1 * VecX::Random(n).cwiseAbs());
    const auto rb = check(wb, "box", 1000);
    MatX gz = 0.1 * MatX::Random(n, n + 1);
    gz.leftCols(n) += 0.2 * MatX::Identity(n, n);
    rtoc::Zonotope<double, rtoc::Dynamic, rtoc::Dynamic> wz(VecX::Zero(n), gz);
    check(wz, "zonotope", 1000);
    MatX f(2 * n + 2, n);
    f << MatX::Identity(n, n), -MatX::Identity(n, n), MatX::Ones(1, n), -MatX::Ones(1, n);
    VecX g = VecX::Constant(2 * n + 2, 0.1);
    g(0) = 0.05;  // not symmetric: the origin is inside but not at the centre
    rtoc::HPolytopeX<double, rtoc::Dynamic> wh(f, g);
    check(wh, "hpolytope", 100);  // an LP per support term: fewer directions
    // The facets of Z (box W: Z is a zonotope) certify invariance exactly (n <= 3: few facets).
    if (n <= 3) {
      rtoc::HPolytopeX<double, rtoc::Dynamic> hz(n, 0);
      ASSERT_EQ(rtoc::halfspaces(rb.set.to_zonotope(), hz), Status::Success);
      for (Index i = 0; i < hz.rows(); ++i) {
        const VecX a = hz.F.row(i).transpose();
        EXPECT_NEAR(rb.set.support(a), hz.g(i), 1e-10);
        EXPECT_LE(rb.set.support(VecX(ak.transpose() * a)) + wb.support(a), hz.g(i) + 1e-10);
      }
    }
  }
}

// 2-D: the vertices of F_s match the convex hull of all sums of vertices of A^k W, built
// explicitly (W a box: 4 vertices, s terms -> 4^s sums; s is small here).
TEST(Mrpi, PlanarVerticesMatchExplicitMinkowskiSum) {
  Eigen::Matrix2d ak;
  ak << 0.3, 0.4, -0.2, 0.1;
  rtoc::Box<double, 2> w(V2(0, 0), V2(0.1, 0.05));
  const auto r = rtoc::compute_mrpi<double, 2>(ak, w, 1e-3);
  ASSERT_EQ(r.status, Status::Success);
  ASSERT_LE(r.s, 9);
  std::vector<V2> pts{V2::Zero()};
  const std::vector<V2> wv = zonotope_points(w.center, w.radius.asDiagonal().toDenseMatrix());
  Eigen::Matrix2d p = Eigen::Matrix2d::Identity();
  for (int k = 0; k < r.s; ++k) {
    std::vector<V2> next;
    for (const V2& a : pts)
      for (const V2& b : wv) next.push_back(a + p * b);
    pts = convex_hull(next);  // hull after each sum keeps the point count small
    p = ak * p;
  }
  for (V2& q : pts) q *= 1.0 / (1.0 - r.alpha);
  expect_same_polygon(rtoc::polygon_vertices(r.set), pts, 1e-12);
}

TEST(Mrpi, BadInputGivesStatus) {
  rtoc::Box<double, 2> w(V2(0, 0), V2(0.1, 0.1));
  Eigen::Matrix2d unstable;
  unstable << 1.0, 1.0, 0.0, 1.0;
  EXPECT_EQ((rtoc::compute_mrpi<double, 2>(unstable, w, 1e-3).status), Status::InvalidInput);
  Eigen::Matrix2d ak = 0.5 * Eigen::Matrix2d::Identity();
  rtoc::Box<double, 2> off(V2(0.2, 0), V2(0.1, 0.1));  // origin outside W
  EXPECT_EQ((rtoc::compute_mrpi<double, 2>(ak, off, 1e-3).status), Status::InvalidInput);
  rtoc::Box<double, 2> edge(V2(0.1, 0), V2(0.1, 0.1));  // origin on the boundary of W
  EXPECT_EQ((rtoc::compute_mrpi<double, 2>(ak, edge, 1e-3).status), Status::InvalidInput);
  EXPECT_EQ((rtoc::compute_mrpi<double, 2>(ak, w, -1.0).status), Status::InvalidInput);
  EXPECT_EQ((rtoc::compute_mrpi<double, 2>(ak, w, std::nan("")).status), Status::InvalidInput);
  Eigen::Matrix2d nan = ak;
  nan(0, 1) = std::nan("");
  EXPECT_EQ((rtoc::compute_mrpi<double, 2>(nan, w, 1e-3).status), Status::InvalidInput);
  rtoc::MrpiSettings few;
  few.max_s = 2;  // 0.5^2 = 0.25 > 1e-3 / (1e-3 + M): cap reached
  const auto r = rtoc::compute_mrpi<double, 2>(ak, w, 1e-3, few);
  EXPECT_EQ(r.status, Status::MaxIterations);
  EXPECT_EQ(r.s, 2);
  // Unbounded W (a half-plane) is refused.
  Eigen::Matrix<double, 1, 2> f(1.0, 0.0);
  rtoc::HPolytope<double, 2, 1> half(f, Eigen::Matrix<double, 1, 1>(1.0));
  EXPECT_EQ((rtoc::compute_mrpi<double, 2>(ak, half, 1e-3).status), Status::InvalidInput);
}

// --- tightening and invariant sets ----------------------------------------------------

// Box (-) box is the box with radii shrunk (analytic); an over-large Z leaves it empty.
TEST(Tightening, BoxDifferenceIsAnalyticAndEmptinessIsReported) {
  rtoc::Box<double, 2> xb(V2(0.5, 0), V2(2, 1));
  rtoc::HPolytopeX<double, 2> xh(2, 0);
  ASSERT_EQ(rtoc::halfspaces(xb, xh), Status::Success);
  rtoc::Box<double, 2> zb(V2(0, 0), V2(0.5, 0.25));
  rtoc::HPolytopeX<double, 2> out(2, 0);
  ASSERT_EQ(rtoc::pontryagin_difference(xh, zb, out), Status::Success);
  const rtoc::Box<double, 2> expect(V2(0.5, 0), V2(1.5, 0.75));
  std::mt19937 rng(1);
  for (int t = 0; t < 100; ++t) {
    const V2 a = random_unit(rng, 2);
    EXPECT_NEAR(out.support(a), expect.support(a), 1e-12);
  }
  rtoc::Box<double, 2> big(V2(0, 0), V2(3, 0.1));
  EXPECT_EQ(rtoc::pontryagin_difference(xh, big, out), Status::Infeasible);
  rtoc::Box<double, 2> bad(V2(0, std::nan("")), V2(3, 0.1));
  EXPECT_EQ(rtoc::pontryagin_difference(xh, bad, out), Status::InvalidInput);
}

// Maximal invariant set of x+ = A_K x in {|x|_inf <= 1, |K x| <= 0.5}: every vertex maps
// inside (invariance), and a point 0.1% outside each facet leaves the constraint set within
// 200 steps (maximality, by simulation).
TEST(Tightening, MaximalInvariantSetIsInvariantAndMaximal) {
  Eigen::Matrix2d a;
  a << 1, 1, 0, 1;
  const Eigen::Vector2d b(0.5, 1);
  const auto dare = rtoc::solve_dare<double, 2, 1>(a, b, Eigen::Matrix2d::Identity(), Eigen::Matrix<double, 1, 1>(1.0));
  ASSERT_EQ(dare.status, Status::Success);
  const Eigen::RowVector2d k = -dare.K;
  const Eigen::Matrix2d ak = a + b * k;
  MatX f(6, 2);
  f << 1, 0, -1, 0, 0, 1, 0, -1, k, -k;
  VecX g(6);
  g << 1, 1, 1, 1, 0.1, 0.1;
  const auto inv = rtoc::maximal_invariant_set(ak, rtoc::HPolytopeX<double, 2>(f, g));
  ASSERT_EQ(inv.status, Status::Success);
  EXPECT_GT(inv.steps, 1);
  const auto verts = rtoc::polygon_vertices(inv.set);
  ASSERT_GE(verts.size(), 4u);
  rtoc::HPolytopeX<double, 2> c(f, g);
  for (const V2& v : verts) {
    EXPECT_TRUE(c.contains(v, 1e-9));
    EXPECT_TRUE(inv.set.contains(V2(ak * v), 1e-9));
  }
  for (Index i = 0; i < inv.set.rows(); ++i) {
    // The point of facet i furthest along its normal, pushed out by 0.1 %.
    V2 x = inv.set.support_point(inv.set.F.row(i).transpose()) * 1.001;
    bool left = false;
    for (int t = 0; t < 200 && !left; ++t) {
      left = !c.contains(x, 0.0);
      x = ak * x;
    }
    EXPECT_TRUE(left) << "facet " << i;
  }
}

// --- tube MPC -------------------------------------------------------------------------

// Mayne, Seron & Raković 2005, Sec. 5: x2 <= 2, |u| <= 1, |w|_inf <= 0.1, Q = I, R = 0.01.
using DoubleIntegratorTube = rtoc::reference::DoubleIntegratorTube<double>;

// 10,000 steps per variant (Fixed and Free nominal initial state), the plant restarted at
// x0 = (-5, -2) every 250 steps so that the constrained transient recurs 40 times, with the
// three disturbance policies in turn: the original constraints are never violated (to
// 1e-7: the nominal plan satisfies its rows to the IPM tolerance 1e-8 relative) and every QP
// is solved (recursive feasibility, Mayne et al. 2005, Thm 1).
TEST(TubeMpc, DoubleIntegratorNeverViolatesConstraints) {
  DoubleIntegratorTube d;
  const Eigen::Matrix2d ak = d.A + d.B * d.K;
  const auto mrpi = rtoc::compute_mrpi<double, 2>(ak, d.W, 1e-3);
  ASSERT_EQ(mrpi.status, Status::Success);
  const auto zono = mrpi.set.to_zonotope();
  for (auto init : {rtoc::TubeInitialState::Fixed, rtoc::TubeInitialState::Free}) {
    rtoc::TubeMpcSettings<double> settings;
    settings.initial_state = init;
    rtoc::TubeMpc<double, 2, 1, 9> mpc(settings);
    ASSERT_EQ(mpc.setup(d.A, d.B, d.Q, d.R, d.X, d.U, zono, d.K, d.P), Status::Success);
    std::mt19937 rng(42);
    V2 x(-5, -2);
    double max_x2 = -kInf, max_u = 0;
    int failures = 0, retries = 0;
    for (int t = 0; t < 10000; ++t) {
      if (t % 250 == 0) {
        x = V2(-5, -2);
        mpc.reset();
      }
      const Status s = mpc.step(x);
      if (s != Status::Success && ++failures <= 3)
        ADD_FAILURE() << "t = " << t << ", x = " << x.transpose() << ": " << rtoc::to_string(s);
      retries += mpc.info().retried;
      const double u = mpc.u()(0);
      max_u = std::max(max_u, std::abs(u));
      x = d.A * x + d.B * u + rtoc_test::tube_disturbance((t / 250) % 3, t, x, rng);
      max_x2 = std::max(max_x2, x(1));
    }
    EXPECT_EQ(failures, 0) << int(init);
    // The Free variant's retry at the prediction is the exception (x on the boundary of X).
    EXPECT_LE(retries, 20) << int(init);
    EXPECT_LE(max_u, 1.0 + 1e-7) << int(init);
    EXPECT_LE(max_x2, 2.0 + 1e-7) << int(init);
    // The constraint is reached, not avoided by accident: the velocity comes near its bound.
    EXPECT_GT(max_x2, 1.0) << int(init);
  }
}

// design_tube = DARE + compute_mrpi: the same K, P and set as the two calls made by hand
// (identical arithmetic: equal to the last bit); an uncontrollable unstable pair is refused.
TEST(TubeMpc, DesignTubeIsDareThenMrpi) {
  DoubleIntegratorTube d;
  const auto t = rtoc::design_tube<double, 2, 1>(d.A, d.B, d.Q, d.R, d.W, 1e-3);
  ASSERT_EQ(t.status, Status::Success);
  EXPECT_EQ(t.K, d.K);
  EXPECT_EQ(t.P, d.P);
  const auto m = rtoc::compute_mrpi<double, 2>(d.closed_loop(), d.W, 1e-3);
  EXPECT_EQ(t.mrpi.s, m.s);
  EXPECT_EQ(t.mrpi.alpha, m.alpha);
  Eigen::Vector2d bz(0.5, 0.0);  // B reaches x1 only, and the mode x2+ = 1.2 x2 is unstable
  Eigen::Matrix2d au;
  au << 1.0, 0.0, 0.0, 1.2;
  const auto bad = rtoc::design_tube<double, 2, 1>(au, bz, d.Q, d.R, d.W, 1e-3);
  EXPECT_EQ(bad.status, Status::NotStabilizable);
}

// Without tightening (Z = {0}: nominal MPC on the original constraints) the same adversary
// drives the velocity above its bound or the QP infeasible: the test above can fail.
TEST(TubeMpc, WithoutTighteningTheAdversaryWins) {
  DoubleIntegratorTube d;
  rtoc::Box<double, 2> zero(V2::Zero(), V2::Zero());
  rtoc::TubeMpcSettings<double> settings;
  settings.terminal = rtoc::TubeTerminal::Tightened;
  rtoc::TubeMpc<double, 2, 1, 9> mpc(settings);
  ASSERT_EQ(mpc.setup(d.A, d.B, d.Q, d.R, d.X, d.U, zero, d.K, d.P), Status::Success);
  std::mt19937 rng(42);
  V2 x(-5, -2);
  bool violated = false;
  for (int t = 0; t < 250 && !violated; ++t) {
    // Plain MPC: re-plan from the measured state every step.
    mpc.reset();
    const Status s = mpc.step(x);
    x = d.A * x + d.B * mpc.u()(0) + V2(0.1, 0.1);
    violated = s != Status::Success || x(1) > 2.0 + 1e-7;
  }
  EXPECT_TRUE(violated);
}

// The first nominal plan equals the solution of the same QP by an independent method:
// DenseQp on the condensed problem (inputs only, states eliminated), with the tightened
// rows TubeMpc reports. 1e-6: the IPM stops at 1e-8 relative residuals and the rows are
// active, so the input error is O(sqrt(tol)) at worst... measured ~1e-9.
TEST(TubeMpc, FirstPlanMatchesCondensedDenseQp) {
  DoubleIntegratorTube d;
  const auto mrpi = rtoc::compute_mrpi<double, 2>(d.A + d.B * d.K, d.W, 1e-3);
  constexpr int N = 9;
  rtoc::TubeMpc<double, 2, 1, N> mpc;
  ASSERT_EQ(mpc.setup(d.A, d.B, d.Q, d.R, d.X, d.U, mrpi.set, d.K, d.P), Status::Success);
  const V2 x0(-5, -2);
  ASSERT_EQ(mpc.step(x0), Status::Success);
  // Condensed: x_k = A^k x0 + sum_j A^{k-1-j} B u_j.
  MatX phi(2 * (N + 1), 2), gam = MatX::Zero(2 * (N + 1), N);
  Eigen::Matrix2d ap = Eigen::Matrix2d::Identity();
  for (int kk = 0; kk <= N; ++kk) {
    phi.middleRows(2 * kk, 2) = ap;
    for (int j = 0; j < kk; ++j) {
      Eigen::Matrix2d p = Eigen::Matrix2d::Identity();
      for (int i = 0; i < kk - 1 - j; ++i) p = d.A * p;
      gam.block(2 * kk, j, 2, 1) = p * d.B;
    }
    ap = d.A * ap;
  }
  MatX qbar = MatX::Zero(2 * (N + 1), 2 * (N + 1));
  for (int kk = 0; kk < N; ++kk) qbar.block(2 * kk, 2 * kk, 2, 2) = d.Q;
  qbar.block(2 * N, 2 * N, 2, 2) = d.P;
  const MatX h = gam.transpose() * qbar * gam + d.R(0) * MatX::Identity(N, N);
  const VecX g = gam.transpose() * qbar * phi * x0;
  // Rows: tightened X at k = 1..N-1, terminal set at N; input bounds from the tightened U.
  const auto& xt = mpc.tightened_state_set();
  const auto& xf = mpc.terminal_set();
  const auto& ut = mpc.tightened_input_set();
  const Index nrow = xt.rows() * (N - 1) + xf.rows();
  MatX c(nrow, N);
  VecX lb = VecX::Constant(nrow, -kInf), ub(nrow);
  Index row = 0;
  for (int kk = 1; kk < N; ++kk)
    for (Index i = 0; i < xt.rows(); ++i, ++row) {
      c.row(row) = xt.F.row(i) * gam.middleRows(2 * kk, 2);
      ub(row) = xt.g(i) - (xt.F.row(i) * phi.middleRows(2 * kk, 2) * x0)(0);
    }
  for (Index i = 0; i < xf.rows(); ++i, ++row) {
    c.row(row) = xf.F.row(i) * gam.middleRows(2 * N, 2);
    ub(row) = xf.g(i) - (xf.F.row(i) * phi.middleRows(2 * N, 2) * x0)(0);
  }
  // U (-) K Z = {|u| <= ubar}: both rows of ut are +-u <= g.
  ASSERT_EQ(ut.rows(), 2);
  const double ubar = std::min(ut.g(0) / std::abs(ut.F(0, 0)), ut.g(1) / std::abs(ut.F(1, 0)));
  rtoc::DenseQp<double, rtoc::Dynamic, rtoc::Dynamic> qp({}, N, nrow);
  ASSERT_EQ(qp.set_hessian(h), Status::Success);
  const auto& info = qp.solve(g, c, lb, ub, VecX::Constant(N, -ubar), VecX::Constant(N, ubar));
  ASSERT_EQ(info.status, Status::Success);
  for (int kk = 0; kk < N; ++kk) EXPECT_NEAR(mpc.plan_inputs()(0, kk), qp.solution()(kk), 1e-6) << kk;
}

// Linearised cart-pole about upright (RK4, dt = 0.05 s) with |u| <= 8 N, |p| <= 0.5 m and an
// additive disturbance box on the velocities: 10,000 steps, restarts every 500 steps from a
// displaced state, random-vertex disturbances; no constraint violation, every QP solved.
TEST(TubeMpc, LinearisedCartPoleKeepsTrackAndInputLimits) {
  using CP = rtoc::models::CartPole<double>;
  rtoc::Rk4<CP> rk(CP{}, 0.05);
  Eigen::Vector4d xu(0, M_PI, 0, 0), xn = Eigen::Vector4d::Zero();
  Eigen::Matrix4d a;
  Eigen::Vector4d b;
  ASSERT_EQ(rk.step(xu, Eigen::Matrix<double, 1, 1>::Zero(), xn, a, b), Status::Success);
  Eigen::Matrix4d q = Eigen::Vector4d(10, 10, 1, 1).asDiagonal();
  Eigen::Matrix<double, 1, 1> r(0.1);
  const auto dare = rtoc::solve_dare<double, 4, 1>(a, b, q, r);
  ASSERT_EQ(dare.status, Status::Success);
  const Eigen::RowVector4d k = -dare.K;
  rtoc::Box<double, 4> w(Eigen::Vector4d::Zero(), Eigen::Vector4d(1e-4, 1e-4, 2e-3, 4e-3));
  const auto mrpi = rtoc::compute_mrpi<double, 4>(Eigen::Matrix4d(a + b * k), w, 1e-4);
  ASSERT_EQ(mrpi.status, Status::Success);
  rtoc::HPolytope<double, 4, 2> xs(4, 2);
  xs.F << 1, 0, 0, 0, -1, 0, 0, 0;
  xs.g << 0.5, 0.5;
  rtoc::HPolytope<double, 1, 2> us(1, 2);
  us.F << 1, -1;
  us.g << 8, 8;
  rtoc::TubeMpc<double, 4, 1, 20> mpc;
  ASSERT_EQ(mpc.setup(a, b, q, r, xs, us, mrpi.set, k, dare.P), Status::Success);
  std::mt19937 rng(9);
  std::bernoulli_distribution coin(0.5);
  std::uniform_real_distribution<double> start(-1, 1);
  Eigen::Vector4d e;
  double max_p = 0, max_u = 0;
  int failures = 0;
  for (int t = 0; t < 10000; ++t) {
    if (t % 500 == 0) {
      e << 0.3 * start(rng), 0.1 * start(rng), 0.2 * start(rng), 0.2 * start(rng);
      mpc.reset();
    }
    if (mpc.step(e) != Status::Success) ++failures;
    const double u = mpc.u()(0);
    Eigen::Vector4d wv;
    for (int i = 0; i < 4; ++i) wv(i) = coin(rng) ? w.radius(i) : -w.radius(i);
    e = a * e + b * u + wv;
    max_p = std::max(max_p, std::abs(e(0)));
    max_u = std::max(max_u, std::abs(u));
  }
  EXPECT_EQ(failures, 0);
  EXPECT_LE(max_p, 0.5 + 1e-7);
  EXPECT_LE(max_u, 8.0 + 1e-7);
  EXPECT_GT(max_u, 1.0);  // the input limit is approached in the restarts
}

TEST(TubeMpc, StepDoesNotAllocateAndRejectsBadInput) {
  DoubleIntegratorTube d;
  const auto mrpi = rtoc::compute_mrpi<double, 2>(d.A + d.B * d.K, d.W, 1e-3);
  rtoc::TubeMpcSettings<double> settings;
  settings.initial_state = rtoc::TubeInitialState::Free;
  rtoc::TubeMpc<double, 2, 1, 9> mpc(settings);
  EXPECT_EQ(mpc.step(V2(-5, -2)), Status::InvalidInput);  // before setup
  ASSERT_EQ(mpc.setup(d.A, d.B, d.Q, d.R, d.X, d.U, mrpi.set.to_zonotope(), d.K, d.P), Status::Success);
  ASSERT_EQ(mpc.step(V2(-5, -2)), Status::Success);
  {
    rtoc::testing::AllocationScope scope;
    for (int t = 0; t < 20; ++t) mpc.step(V2(-4.0 + 0.1 * t, -1.5));
    EXPECT_EQ(scope.allocations(), 0u);
  }
  mpc.step(V2(-5, -2));
  const auto u_ok = mpc.u();
  EXPECT_EQ(mpc.step(V2(std::nan(""), 0)), Status::InvalidInput);
  EXPECT_EQ(mpc.u(), u_ok);
  // A state far outside the tube around the plan (velocity 30 >> 2): the Free problem is
  // infeasible, the retry at the prediction succeeds, and u = ub + K e is finite.
  EXPECT_EQ(mpc.step(V2(-5, 30)), Status::Success);
  EXPECT_TRUE(mpc.info().retried);
  EXPECT_TRUE(std::isfinite(mpc.u()(0)));
  // A QP that cannot finish (one iteration allowed): the status is passed on, the input is
  // the terminal law of the file comment (no plan yet: u = K x), finite.
  rtoc::TubeMpcSettings<double> one = settings;
  one.qp.max_iterations = 1;
  rtoc::TubeMpc<double, 2, 1, 9> capped(one);
  ASSERT_EQ(capped.setup(d.A, d.B, d.Q, d.R, d.X, d.U, mrpi.set.to_zonotope(), d.K, d.P), Status::Success);
  EXPECT_EQ(capped.step(V2(-5, -2)), Status::MaxIterations);
  EXPECT_TRUE(capped.info().fallback);
  EXPECT_NEAR(capped.u()(0), (d.K * V2(-5, -2))(0), 1e-15);
  // Disturbance set too large for the input: the tightened input set is empty.
  rtoc::Box<double, 2> huge(V2::Zero(), V2::Constant(3.0));
  const auto big = rtoc::compute_mrpi<double, 2>(d.A + d.B * d.K, huge, 1e-3);
  ASSERT_EQ(big.status, Status::Success);
  EXPECT_EQ(mpc.setup(d.A, d.B, d.Q, d.R, d.X, d.U, big.set.to_zonotope(), d.K, d.P), Status::Infeasible);
  Eigen::Matrix2d bad = d.A;
  bad(0, 0) = kInf;
  EXPECT_EQ(mpc.setup(bad, d.B, d.Q, d.R, d.X, d.U, mrpi.set, d.K, d.P), Status::InvalidInput);
}

// Single precision: the tube of the double integrator in float agrees with double to
// float rounding of the support values (1e-4 relative: sums of ~s * 4 terms in float).
TEST(TubeMpc, FloatMatchesDouble) {
  DoubleIntegratorTube d;
  const Eigen::Matrix2d ak = d.A + d.B * d.K;
  const auto rd = rtoc::compute_mrpi<double, 2>(ak, d.W, 1e-3);
  const rtoc::reference::DoubleIntegratorTube<float> df;  // the same problem, DARE in float
  const auto rf = rtoc::compute_mrpi<float, 2>(df.closed_loop(), df.W, 1e-3f);
  ASSERT_EQ(rf.status, Status::Success);
  EXPECT_EQ(rf.s, rd.s);
  for (int t = 0; t < 8; ++t) {
    const V2 a(std::cos(0.7 * t), std::sin(0.7 * t));
    EXPECT_NEAR(rf.set.support(Eigen::Vector2f(a.cast<float>())), rd.set.support(a), 1e-4 * rd.set.support(a));
  }
  rtoc::TubeMpcSettings<float> fs;
  // 1e-5 relative tolerances: ~100 float epsilons, what single precision can certify.
  fs.qp.tol_stationarity = fs.qp.tol_equality = fs.qp.tol_inequality = fs.qp.tol_complementarity = 1e-5f;
  rtoc::TubeMpc<float, 2, 1, 9> mpc(fs);
  ASSERT_EQ(mpc.setup(df.A, df.B, df.Q, df.R, df.X, df.U, rf.set, df.K, df.P), Status::Success);
  rtoc::TubeMpc<double, 2, 1, 9> mpcd;
  ASSERT_EQ(mpcd.setup(d.A, d.B, d.Q, d.R, d.X, d.U, rd.set, d.K, d.P), Status::Success);
  ASSERT_EQ(mpc.step(Eigen::Vector2f(-5, -2)), Status::Success);
  ASSERT_EQ(mpcd.step(V2(-5, -2)), Status::Success);
  EXPECT_NEAR(mpc.u()(0), mpcd.u()(0), 1e-3);  // float IPM tolerance ~1e-4 on active rows
}

}  // namespace
