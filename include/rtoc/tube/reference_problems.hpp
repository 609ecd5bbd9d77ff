#pragma once
/// \file
/// \brief The tube-MPC reference problem shared by tests, benchmarks and the example: the
/// double integrator of Mayne, Seron & Raković, Automatica 41 (2005), Sec. 5.
///
/// ```
///   x+ = [1 1; 0 1] x + [0.5; 1] u + w,   |w|_inf <= 0.1,   |u| <= 1,   x2 <= 2,
///   Q = I, R = 0.01, N = 9, x0 = (-5, -2);  K = -K_dare (u = ub + K e), P = P_dare
/// ```
/// Offline (allocates: the DARE solve and the polytopes).

#include <Eigen/Core>

#include "rtoc/core/types.hpp"
#include "rtoc/lqr/dare.hpp"
#include "rtoc/tube/sets.hpp"

namespace rtoc::reference {

/// \brief Data of the Mayne–Seron–Raković double-integrator example (see the file comment).
template <typename S = double>
struct DoubleIntegratorTube {
  ///@{
  /// `A = [1 1; 0 1]`, `Q = I`, and `P` the DARE solution of (A, B, Q, R).
  SqMat<S, 2> A, Q, P;
  ///@}
  Vec<S, 2> B;                    ///< `[0.5; 1]`
  SqMat<S, 1> R;                  ///< 0.01
  Mat<S, 1, 2> K;                 ///< ancillary gain, u = ub + K (x - xb)
  HPolytope<S, 2, 1> X{2, 1};     ///< x2 <= 2
  HPolytope<S, 1, 2> U{1, 2};     ///< |u| <= 1
  Box<S, 2> W{Vec<S, 2>::Zero(), Vec<S, 2>::Constant(S(0.1))};  ///< |w|_inf <= 0.1
  Vec<S, 2> x0{S(-5), S(-2)};     ///< initial state of the paper's figure

  DoubleIntegratorTube() {
    A << 1, 1, 0, 1;
    B << S(0.5), 1;
    Q.setIdentity();
    R(0, 0) = S(0.01);
    const auto dare = solve_dare<S, 2, 1>(A, B, Q, R);
    K = -dare.K;
    P = dare.P;
    X.F << 0, 1;
    X.g << 2;
    U.F << 1, -1;
    U.g << 1, 1;
  }
  /// \brief A + B K.
  SqMat<S, 2> closed_loop() const { return A + B * K; }
};

}  // namespace rtoc::reference
