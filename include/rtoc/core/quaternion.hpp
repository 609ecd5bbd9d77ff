#pragma once
/// \file
/// \brief Unit-quaternion algebra on plain 4-vectors `q = (w, x, y, z)`, Hamilton
/// convention (`i j = k`), as used by the quadrotor model and its state manifold.
///
/// Math-to-code map (all functions allocation-free):
/// | math                                   | function                 |
/// |----------------------------------------|--------------------------|
/// | `a ⊗ b`                                | `quat_multiply(a, b)`    |
/// | `a ⊗ b = L(a) b`                       | `quat_left(a)`           |
/// | `a ⊗ b = R(b) a`                       | `quat_right(b)`          |
/// | `q* = (w, -v)`                         | `quat_conjugate(q)`      |
/// | `R(q)`, rotation body -> world         | `quat_to_rotation(q)`    |
/// | `Exp(phi) = (cos|phi|/2, sin(|phi|/2) phi/|phi|)` | `quat_exp(phi)` |
/// | `dExp/dphi` (4 x 3)                    | `quat_exp_jacobian(phi)` |
/// | `Log(q) = 2 atan2(|v|, w) v/|v|` (shortest arc) | `quat_log(q)`   |
/// | `dLog/dq` (3 x 4, ambient)             | `quat_log_jacobian(q)`   |
///
/// `Exp` is the map for a rotation vector `phi` expressed in the local (body)
/// frame: `q ⊗ Exp(phi)` rotates by `|phi|` about `phi` after `q`.

#include <Eigen/Core>
#include <cmath>
#include <limits>

#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief Quaternion `(w, x, y, z)` stored as a plain 4-vector.
template <typename S> using Quat = Vec<S, 4>;

/// \brief Hamilton product `a ⊗ b`.
template <typename S>
Quat<S> quat_multiply(const Quat<S>& a, const Quat<S>& b) noexcept {
  Quat<S> r;
  r(0) = a(0) * b(0) - a(1) * b(1) - a(2) * b(2) - a(3) * b(3);
  r(1) = a(0) * b(1) + a(1) * b(0) + a(2) * b(3) - a(3) * b(2);
  r(2) = a(0) * b(2) - a(1) * b(3) + a(2) * b(0) + a(3) * b(1);
  r(3) = a(0) * b(3) + a(1) * b(2) - a(2) * b(1) + a(3) * b(0);
  return r;
}

/// \brief Left-multiplication matrix: `a ⊗ b = quat_left(a) * b`.
template <typename S>
SqMat<S, 4> quat_left(const Quat<S>& a) noexcept {
  SqMat<S, 4> m;
  m << a(0), -a(1), -a(2), -a(3),
       a(1),  a(0), -a(3),  a(2),
       a(2),  a(3),  a(0), -a(1),
       a(3), -a(2),  a(1),  a(0);
  return m;
}

/// \brief Right-multiplication matrix: `a ⊗ b = quat_right(b) * a`.
template <typename S>
SqMat<S, 4> quat_right(const Quat<S>& b) noexcept {
  SqMat<S, 4> m;
  m << b(0), -b(1), -b(2), -b(3),
       b(1),  b(0),  b(3), -b(2),
       b(2), -b(3),  b(0),  b(1),
       b(3),  b(2), -b(1),  b(0);
  return m;
}

/// \brief Conjugate `(w, -x, -y, -z)` (the inverse of a unit quaternion).
template <typename S>
Quat<S> quat_conjugate(const Quat<S>& q) noexcept {
  return Quat<S>(q(0), -q(1), -q(2), -q(3));
}

/// \brief Rotation matrix (body -> world) of a unit quaternion,
/// `R = I + 2 w [v]x + 2 [v]x^2` written entrywise.
template <typename S>
SqMat<S, 3> quat_to_rotation(const Quat<S>& q) noexcept {
  const S w = q(0), x = q(1), y = q(2), z = q(3);
  SqMat<S, 3> r;
  r << S(1) - S(2) * (y * y + z * z), S(2) * (x * y - w * z), S(2) * (x * z + w * y),
       S(2) * (x * y + w * z), S(1) - S(2) * (x * x + z * z), S(2) * (y * z - w * x),
       S(2) * (x * z - w * y), S(2) * (y * z + w * x), S(1) - S(2) * (x * x + y * y);
  return r;
}

/// \brief Skew-symmetric cross-product matrix: `skew(a) b = a × b`.
template <typename S>
SqMat<S, 3> skew(const Vec<S, 3>& a) noexcept {
  SqMat<S, 3> m;
  m << S(0), -a(2), a(1),
       a(2), S(0), -a(0),
       -a(1), a(0), S(0);
  return m;
}

/// \brief Quaternion exponential of a rotation vector `phi` (radians).
template <typename S>
Quat<S> quat_exp(const Vec<S, 3>& phi) noexcept {
  const S t = phi.norm();
  const S h = S(0.5) * t;
  // sin(h)/t = 0.5 sinc(h); Taylor below the threshold where the ratio is exact.
  const S c = t < S(1e-4) ? S(0.5) - t * t / S(48) : std::sin(h) / t;
  Quat<S> q;
  q(0) = std::cos(h);
  q.template tail<3>() = c * phi;
  return q;
}

/// \brief Jacobian `d quat_exp(phi) / d phi` (4 x 3).
template <typename S>
Mat<S, 4, 3> quat_exp_jacobian(const Vec<S, 3>& phi) noexcept {
  const S t2 = phi.squaredNorm();
  const S t = std::sqrt(t2);
  const S h = S(0.5) * t;
  S c, dc_over_t;  // c(t) = sin(t/2)/t, dc_over_t = c'(t)/t
  if (t < S(1e-4)) {
    c = S(0.5) - t2 / S(48);
    dc_over_t = -S(1) / S(24) + t2 / S(960);
  } else {
    c = std::sin(h) / t;
    dc_over_t = (S(0.5) * std::cos(h) * t - std::sin(h)) / (t2 * t);
  }
  Mat<S, 4, 3> j;
  // d cos(t/2)/dphi = -sin(t/2)/2 * phi/t = -c/2 * phi'
  j.row(0) = -S(0.5) * c * phi.transpose();
  j.template bottomRows<3>() = c * SqMat<S, 3>::Identity() + dc_over_t * phi * phi.transpose();
  return j;
}

/// \brief Quaternion logarithm, the rotation vector of `q` (shortest arc, `|Log| <= pi`).
/// `q` need not be normalised (the result is scale invariant).
template <typename S>
Vec<S, 3> quat_log(const Quat<S>& q) noexcept {
  // q and -q are the same rotation: take w >= 0 for the shortest arc.
  const S sgn = q(0) < S(0) ? S(-1) : S(1);
  const S w = sgn * q(0);
  const Vec<S, 3> v = sgn * q.template tail<3>();
  const S n = v.norm();
  // Log = 2 atan2(n, w) / n * v; near n = 0, 2 atan2(n,w)/n -> 2/w (1 - n^2/(3 w^2)).
  S k;
  if (n < S(1e-4) * w) {
    const S r2 = (n * n) / (w * w);
    k = S(2) / w * (S(1) - r2 / S(3));
  } else {
    k = S(2) * std::atan2(n, w) / n;
  }
  return k * v;
}

/// \brief Jacobian `d quat_log(q) / d q` (3 x 4) in ambient coordinates.
/// It annihilates `q` itself (Log is invariant to the scale of q).
template <typename S>
Mat<S, 3, 4> quat_log_jacobian(const Quat<S>& q) noexcept {
  const S sgn = q(0) < S(0) ? S(-1) : S(1);
  const S w = sgn * q(0);
  const Vec<S, 3> v = sgn * q.template tail<3>();
  const S n2 = v.squaredNorm();
  const S n = std::sqrt(n2);
  const S m2 = n2 + w * w;
  // Log = k(n, w) v with k = 2 atan2(n, w) / n.
  // dk/dw = -2 / (n^2 + w^2);  dk/dn = (2 w / (n^2 + w^2) - k) / n.
  S k, dk_dw, dkdn_over_n;
  if (n < S(1e-4) * w) {
    const S w2 = w * w;
    k = S(2) / w * (S(1) - n2 / (S(3) * w2));
    dk_dw = -S(2) / m2;
    // k = (2/w)(1 - r^2/3 + r^4/5 - ...), r = n/w  =>  k'(n)/n = -4/(3w^3) + 8n^2/(5w^5)
    dkdn_over_n = -S(4) / (S(3) * w2 * w) + S(8) * n2 / (S(5) * w2 * w2 * w);
  } else {
    k = S(2) * std::atan2(n, w) / n;
    dk_dw = -S(2) / m2;
    dkdn_over_n = (S(2) * w / m2 - k) / n2;
  }
  Mat<S, 3, 4> j;
  j.col(0) = dk_dw * v;
  j.template rightCols<3>() = k * SqMat<S, 3>::Identity() + dkdn_over_n * v * v.transpose();
  return sgn * j;  // chain rule through (w, v) = sgn * q
}

}  // namespace rtoc
