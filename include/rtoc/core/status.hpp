#pragma once
/// \file
/// \brief `rtoc::Status`, the one result code shared by every solver.
///
/// Rules (see docs/conventions.md): every solve returns a Status in its Info;
/// on any status other than `Success` the previous valid solution is kept, so a
/// caller can always fall back. Bad *data* is a Status; misuse of the API (wrong
/// sizes) is an `assert`.

#include <cstdint>

namespace rtoc {

/// \brief Outcome of a solver call or of a checked helper.
enum class Status : std::uint8_t {
  Success = 0,          ///< converged / computed to the requested tolerance
  MaxIterations,        ///< iteration cap reached before the tolerance
  MinStepReached,       ///< line search or step length fell below its minimum
  NotPositiveDefinite,  ///< a matrix that must be positive definite is not
  Infeasible,           ///< the constraints admit no solution
  InvalidInput,         ///< NaN/Inf, asymmetric or indefinite weights, lb > ub, ...
  NotStabilizable,      ///< (A, B) has an uncontrollable mode with |lambda| >= 1
  NumericalFailure,     ///< breakdown in finite precision (non-finite iterate, ...)
  PermissionDenied,     ///< an OS request was refused (real-time helpers)
  Unbounded,            ///< the objective is unbounded below on the feasible set (LP)
};

/// \brief Stable, human-readable name of a status (never null).
constexpr const char* to_string(Status s) noexcept {
  switch (s) {
    case Status::Success: return "Success";
    case Status::MaxIterations: return "MaxIterations";
    case Status::MinStepReached: return "MinStepReached";
    case Status::NotPositiveDefinite: return "NotPositiveDefinite";
    case Status::Infeasible: return "Infeasible";
    case Status::InvalidInput: return "InvalidInput";
    case Status::NotStabilizable: return "NotStabilizable";
    case Status::NumericalFailure: return "NumericalFailure";
    case Status::PermissionDenied: return "PermissionDenied";
    case Status::Unbounded: return "Unbounded";
  }
  return "Unknown";
}

/// \brief True only for `Status::Success`.
constexpr bool ok(Status s) noexcept { return s == Status::Success; }

}  // namespace rtoc
