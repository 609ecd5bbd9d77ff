// Shared helpers of the LQR tests (test_lqr.cpp, test_lqr_fixed.cpp).
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>

#include "rtoc/lqr/dare.hpp"

namespace rtoc_test {

using rtoc::DareMethod;
using rtoc::DareSettings;
using rtoc::Status;
using Eigen::MatrixXd;
using Eigen::VectorXd;


inline constexpr DareMethod kAllMethods[] = {DareMethod::Automatic, DareMethod::Doubling, DareMethod::Schur,
                                      DareMethod::Iterative};

template <typename Scalar = double>
DareSettings<Scalar> with(DareMethod m) {
  DareSettings<Scalar> s;
  s.method = m;
  return s;
}

template <typename D1, typename D2>
double rel_err(const Eigen::MatrixBase<D1>& a, const Eigen::MatrixBase<D2>& b) {
  return double((a - b).norm() / std::max(typename D1::Scalar(1e-300), b.norm()));
}

// Independent residual of the DARE, computed with an explicit inverse (test only).
template <typename MA, typename MB, typename MQ, typename MR, typename MS, typename MP>
double dare_residual(const MA& a, const MB& b, const MQ& q, const MR& r, const MS& s, const MP& p) {
  const MatrixXd A = a.template cast<double>(), B = b.template cast<double>(), Q = q.template cast<double>(),
                 R = r.template cast<double>(), S = s.template cast<double>(), P = p.template cast<double>();
  const MatrixXd G = B.transpose() * P * A + S.transpose();
  const MatrixXd res = A.transpose() * P * A - P - G.transpose() * (R + B.transpose() * P * B).inverse() * G + Q;
  return res.norm() / std::max(1.0, P.norm());
}

inline double spectral_radius(const MatrixXd& m) {
  Eigen::EigenSolver<MatrixXd> es(m, false);
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

inline double min_eig_sym(const MatrixXd& m) {
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(m, Eigen::EigenvaluesOnly);
  return es.eigenvalues().minCoeff();
}

struct RandomSystem {
  MatrixXd A, B, Q, R, S;
};

// A random (n, m) system with some unstable modes; B is dense Gaussian, so (A, B) is
// controllable with probability 1. Q = I + C'C / n, R = I + D'D / m are well conditioned.
inline RandomSystem random_system(int n, int m, unsigned seed, bool cross = false) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  auto randn = [&](int r, int c) {
    MatrixXd x(r, c);
    for (int j = 0; j < c; ++j)
      for (int i = 0; i < r; ++i) x(i, j) = nd(gen);
    return x;
  };
  RandomSystem s;
  s.A = 1.1 * randn(n, n) / std::sqrt(double(n));
  s.B = randn(n, m);
  const MatrixXd c = randn(n, n), d = randn(m, m);
  s.Q = MatrixXd::Identity(n, n) + c.transpose() * c / n;
  s.R = MatrixXd::Identity(m, m) + d.transpose() * d / m;
  s.S = MatrixXd::Zero(n, m);
  if (cross) s.S = 0.3 * randn(n, m) / std::sqrt(double(n));  // keeps [Q S; S' R] > 0
  return s;
}

}  // namespace rtoc_test
