#pragma once
/// \file
/// \brief Infinite-horizon LQR gain: `u = -K x` with `K` from the stabilising DARE solution.
///
/// Convenience layer over `rtoc::solve_dare` (lqr/dare.hpp) for the common case of a
/// one-off gain computation, and `lqr_gain_from_p` for the gain of a known P:
/// ```
///   K = (R + B'PB)^-1 (B'PA + S')
/// ```

#include "rtoc/core/linalg.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/lqr/dare.hpp"

namespace rtoc {

/// \brief LQR gain of `x+ = A x + B u` with cost `sum x'Qx + 2x'Su + u'Ru`.
/// \param[in]  a A (nx x nx), \param[in] b B (nx x nu), \param[in] q Q (nx x nx, PSD),
/// \param[in]  r R (nu x nu, PSD), \param[in] s S (nx x nu)
/// \param[out] k gain K (nu x nx), written only on Success
/// \param[in]  settings DARE settings (default: Automatic method)
/// \return the status of `solve_dare` (Success, InvalidInput, NotPositiveDefinite,
///         NotStabilizable, MaxIterations, NumericalFailure)
template <typename Scalar, int NX, int NU>
Status lqr_gain(const SqMat<Scalar, NX>& a, const Mat<Scalar, NX, NU>& b, const SqMat<Scalar, NX>& q,
                const SqMat<Scalar, NU>& r, const Mat<Scalar, NX, NU>& s, Mat<Scalar, NU, NX>& k,
                const DareSettings<Scalar>& settings = DareSettings<Scalar>()) {
  const DareResult<Scalar, NX, NU> res = solve_dare(a, b, q, r, s, settings);
  if (res.status == Status::Success) k = res.K;
  return res.status;
}

/// \brief LQR gain without cross term (S = 0); see the overload with S.
template <typename Scalar, int NX, int NU>
Status lqr_gain(const SqMat<Scalar, NX>& a, const Mat<Scalar, NX, NU>& b, const SqMat<Scalar, NX>& q,
                const SqMat<Scalar, NU>& r, Mat<Scalar, NU, NX>& k,
                const DareSettings<Scalar>& settings = DareSettings<Scalar>()) {
  const DareResult<Scalar, NX, NU> res = solve_dare(a, b, q, r, settings);
  if (res.status == Status::Success) k = res.K;
  return res.status;
}

/// \brief Gain of a given value matrix: `K = (R + B'PB)^-1 (B'PA + S')`.
/// \param[in]  a A (nx x nx)
/// \param[in]  b B (nx x nu)
/// \param[in]  r R (nu x nu)
/// \param[in]  s S (nx x nu); zero for a cost without cross term
/// \param[in]  p P (nx x nx), symmetric
/// \param[out] k K (nu x nx), written only on Success
/// \return Success, InvalidInput (non-finite data) or NotPositiveDefinite (R + B'PB)
/// Allocates for Dynamic sizes (temporaries); use DareSolver on hot paths.
template <typename Scalar, int NX, int NU>
Status lqr_gain_from_p(const SqMat<Scalar, NX>& a, const Mat<Scalar, NX, NU>& b, const SqMat<Scalar, NU>& r,
                       const Mat<Scalar, NX, NU>& s, const SqMat<Scalar, NX>& p, Mat<Scalar, NU, NX>& k) {
  if (!all_finite(a) || !all_finite(b) || !all_finite(r) || !all_finite(s) || !all_finite(p))
    return Status::InvalidInput;
  SqMat<Scalar, NU> h = r;
  h.noalias() += b.transpose() * p * b;
  symmetrize(h);
  Mat<Scalar, NU, NX> g = s.transpose();
  g.noalias() += b.transpose() * p * a;
  Cholesky<Scalar, NU> chol(b.cols());
  const Status st = chol.compute(h);
  if (st != Status::Success) return st;
  chol.solve_in_place(g);
  k = g;
  return Status::Success;
}

}  // namespace rtoc
