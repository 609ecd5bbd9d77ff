#pragma once
/// \file
/// \brief Fallback chain: primary controller (MPC) -> LQR about the reference -> safe stop.
///
/// Every tick `step(x, primary, state_valid, safe_stop, u)` produces an input that
/// is finite and inside `[u_min, u_max]`, whatever the primary controller does:
///
/// | condition (checked in this order)                        | level used | reason |
/// |----------------------------------------------------------|------------|--------|
/// | `x` not finite, or `state_valid(x)` false                | SafeStop   | StateInvalid |
/// | primary returned a non-Success Status                    | Lqr        | PrimaryStatus |
/// | primary output not finite                                | Lqr        | NonFinite |
/// | primary took longer than `time_budget_ns`                | Lqr        | TimeBudget |
/// | primary healthy, but fewer than `recovery_ticks` in a row since a fallback | Lqr | Recovering |
/// | LQR output `u_ref - K (x ⊖ x_ref)` not finite            | SafeStop   | LqrFailure |
/// | safe-stop output not finite                              | `u_last_resort` | SafeStopFailure |
///
/// The primary always runs when the state is valid (so that an MPC keeps its warm
/// start and its health is observed), but after a fallback its output is used again
/// only after `recovery_ticks` consecutive healthy ticks (hysteresis against
/// chattering between levels). The time budget is checked after the fact: the
/// chain cannot pre-empt a late solver, it refuses to apply a late answer (run the
/// primary with its own iteration/time caps). All outputs are clamped to the
/// input box; counters per level and per reason are kept for diagnostics.
/// No allocation; the callables are template parameters (no std::function).
///
/// \tparam Scalar   float or double
/// \tparam Manifold state manifold (for `x ⊖ x_ref`), e.g. EuclideanManifold<S, NX>
/// \tparam NU       input size (fixed or Dynamic)

#include <array>
#include <chrono>
#include <cstdint>

#include "rtoc/core/checks.hpp"
#include "rtoc/core/manifold.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"

namespace rtoc {

/// \brief Which controller produced the applied input.
///
/// `Primary`: the primary controller (MPC); `Lqr`: the LQR about the reference;
/// `SafeStop`: the user's safe stop; `LastResort`: the clamped `u_last_resort` (zeros
/// when it or the input bounds are not finite and ordered).
enum class FallbackLevel : std::uint8_t { Primary = 0, Lqr = 1, SafeStop = 2, LastResort = 3 };

/// \brief Why the chain left the primary controller on a tick.
///
/// `None` when the primary's input was applied; the other values as in the file
/// comment's table (`SafeStopFailure` also when the settings are invalid).
enum class FallbackReason : std::uint8_t {
  None = 0, PrimaryStatus, NonFinite, TimeBudget, Recovering, StateInvalid, LqrFailure, SafeStopFailure
};
/// \brief Number of FallbackReason values (size of `FallbackInfo::reason_count`).
inline constexpr int kFallbackReasonCount = 8;
/// \brief Number of FallbackLevel values (size of `FallbackInfo::level_count`).
inline constexpr int kFallbackLevelCount = 4;

/// \brief Name of a FallbackLevel (never null).
constexpr const char* to_string(FallbackLevel l) noexcept {
  switch (l) {
    case FallbackLevel::Primary: return "Primary";
    case FallbackLevel::Lqr: return "Lqr";
    case FallbackLevel::SafeStop: return "SafeStop";
    case FallbackLevel::LastResort: return "LastResort";
  }
  return "Unknown";
}
/// \brief Name of a FallbackReason (never null).
constexpr const char* to_string(FallbackReason r) noexcept {
  switch (r) {
    case FallbackReason::None: return "None";
    case FallbackReason::PrimaryStatus: return "PrimaryStatus";
    case FallbackReason::NonFinite: return "NonFinite";
    case FallbackReason::TimeBudget: return "TimeBudget";
    case FallbackReason::Recovering: return "Recovering";
    case FallbackReason::StateInvalid: return "StateInvalid";
    case FallbackReason::LqrFailure: return "LqrFailure";
    case FallbackReason::SafeStopFailure: return "SafeStopFailure";
  }
  return "Unknown";
}

/// \brief Settings of the fallback chain.
template <typename Scalar, int NU>
struct FallbackSettings {
  Vec<Scalar, NU> u_min;          ///< input lower bounds (finite), size nu
  Vec<Scalar, NU> u_max;          ///< input upper bounds (finite, >= u_min)
  Vec<Scalar, NU> u_last_resort;  ///< applied when even the safe stop fails (clamped)
  std::int64_t time_budget_ns = 0;  ///< primary compute budget [ns]; 0 = unlimited
  int recovery_ticks = 10;          ///< healthy primary ticks needed to leave a fallback (>= 1)

  /// InvalidInput for non-finite or unordered bounds, negative budget, recovery_ticks < 1.
  Status validate() const {
    if (!all_finite(u_min) || !all_finite(u_max) || !all_finite(u_last_resort) ||
        !bounds_ordered(u_min, u_max) || u_last_resort.size() != u_min.size() ||
        time_budget_ns < 0 || recovery_ticks < 1)
      return Status::InvalidInput;
    return Status::Success;
  }
};

/// \brief What happened on the last tick, and counters since construction/reset.
template <typename Scalar>
struct FallbackInfo {
  FallbackLevel level = FallbackLevel::Primary;     ///< level that produced the input
  FallbackReason reason = FallbackReason::None;     ///< why the primary was not used
  Status primary_status = Status::Success;          ///< status the primary returned
  std::int64_t primary_ns = 0;                      ///< primary compute time this tick
  int healthy_streak = 0;                           ///< consecutive healthy primary ticks
  std::uint64_t ticks = 0;                          ///< ticks since construction / reset_counters()
  std::array<std::uint64_t, kFallbackLevelCount> level_count{};    ///< ticks per level
  std::array<std::uint64_t, kFallbackReasonCount> reason_count{};  ///< ticks per reason
  std::uint64_t transitions = 0;                    ///< level changes
};

/// \brief MPC -> LQR -> safe-stop chain (see file comment).
template <typename Scalar, typename Manifold, int NU>
class FallbackChain {
 public:
  static constexpr int NX = Manifold::nx;            ///< ambient state size
  static constexpr int NDX = Manifold::ndx;          ///< tangent state size
  using State = Vec<Scalar, NX>;                     ///< nx
  using Input = Vec<Scalar, NU>;                     ///< nu
  using Gain = Mat<Scalar, NU, NDX>;                 ///< LQR gain (nu x ndx)
  using Settings = FallbackSettings<Scalar, NU>;     ///< chain settings

  /// \param[in] settings chain settings (validated; on InvalidInput the chain
  ///                     applies `clamp(u_last_resort)` or zeros — see status())
  /// \param[in] k        LQR gain (nu x ndx), `u = u_ref - K (x ⊖ x_ref)`
  /// \param[in] x_ref    reference state the LQR stabilises (nx)
  /// \param[in] u_ref    reference input (nu)
  FallbackChain(const Settings& settings, const Gain& k, const State& x_ref, const Input& u_ref)
      : s_(settings), k_(k), x_ref_(x_ref), u_ref_(u_ref), dx_(k.cols()), u_try_(u_ref.size()) {
    status_ = s_.validate();
    if (status_ == Status::Success && (!all_finite(k_) || !all_finite(x_ref_) || !all_finite(u_ref_)))
      status_ = Status::InvalidInput;
    dx_.setZero();
    u_try_.setZero();
  }

  /// \brief Configuration status (InvalidInput: every tick applies the last-resort input).
  Status status() const noexcept { return status_; }

  /// \brief Replace the LQR linearisation point and gain (e.g. a new setpoint).
  /// \return InvalidInput (nothing changed) for non-finite data
  Status set_lqr(const Gain& k, const State& x_ref, const Input& u_ref) {
    if (!all_finite(k) || !all_finite(x_ref) || !all_finite(u_ref)) return Status::InvalidInput;
    k_ = k;
    x_ref_ = x_ref;
    u_ref_ = u_ref;
    return Status::Success;
  }

  /// \brief One tick.
  /// \param[in]  x           measured state (nx)
  /// \param[in]  primary     callable `Status(const State&, Input&)`: the MPC feedback
  /// \param[in]  state_valid callable `bool(const State&)`: the model's valid set
  /// \param[in]  safe_stop   callable `void(const State&, Input&)`: user safe stop
  /// \param[out] u           applied input (nu): finite and inside [u_min, u_max]
  template <class Primary, class StateValid, class SafeStop>
  const FallbackInfo<Scalar>& step(const State& x, Primary&& primary, StateValid&& state_valid,
                                   SafeStop&& safe_stop, Input& u) {
    FallbackLevel level = FallbackLevel::Primary;
    FallbackReason reason = FallbackReason::None;
    if (status_ != Status::Success) {
      level = FallbackLevel::LastResort;
      reason = FallbackReason::SafeStopFailure;
      last_resort(u);
      return record(level, reason);
    }
    if (!all_finite(x) || !state_valid(x)) {
      info_.healthy_streak = 0;
      info_.primary_ns = 0;
      return record(run_safe_stop(x, safe_stop, u), FallbackReason::StateInvalid);
    }
    const auto t0 = std::chrono::steady_clock::now();
    info_.primary_status = primary(x, u_try_);
    info_.primary_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                           std::chrono::steady_clock::now() - t0).count();
    if (info_.primary_status != Status::Success) reason = FallbackReason::PrimaryStatus;
    else if (!all_finite(u_try_)) reason = FallbackReason::NonFinite;
    else if (s_.time_budget_ns > 0 && info_.primary_ns > s_.time_budget_ns) reason = FallbackReason::TimeBudget;

    if (reason == FallbackReason::None) {
      ++info_.healthy_streak;
      if (info_.level != FallbackLevel::Primary && info_.healthy_streak < s_.recovery_ticks)
        reason = FallbackReason::Recovering;
    } else {
      info_.healthy_streak = 0;
    }
    if (reason == FallbackReason::None) {
      clamp(u_try_, u);
      return record(FallbackLevel::Primary, reason);
    }
    // LQR about the reference.
    Manifold::difference(x_ref_, x, dx_);
    u_try_ = u_ref_;
    u_try_.noalias() -= k_ * dx_;
    if (all_finite(u_try_)) {
      clamp(u_try_, u);
      return record(FallbackLevel::Lqr, reason);
    }
    level = run_safe_stop(x, safe_stop, u);
    return record(level, level == FallbackLevel::LastResort ? FallbackReason::SafeStopFailure
                                                            : FallbackReason::LqrFailure);
  }

  /// \brief Info of the last tick and the counters.
  const FallbackInfo<Scalar>& info() const noexcept { return info_; }
  /// \brief Zero the counters (the current level is kept).
  void reset_counters() noexcept {
    info_.ticks = 0;
    info_.transitions = 0;
    info_.level_count.fill(0);
    info_.reason_count.fill(0);
  }
  /// \brief Settings given to the constructor.
  const Settings& settings() const noexcept { return s_; }

 private:
  template <class SafeStop>
  FallbackLevel run_safe_stop(const State& x, SafeStop& safe_stop, Input& u) {
    safe_stop(x, u_try_);
    if (all_finite(u_try_)) {
      clamp(u_try_, u);
      return FallbackLevel::SafeStop;
    }
    last_resort(u);
    return FallbackLevel::LastResort;
  }

  void clamp(const Input& in, Input& out) const { out = in.cwiseMax(s_.u_min).cwiseMin(s_.u_max); }

  void last_resort(Input& u) const {
    if (status_ == Status::Success) {
      clamp(s_.u_last_resort, u);
    } else if (all_finite(s_.u_last_resort) && all_finite(s_.u_min) && all_finite(s_.u_max) &&
               bounds_ordered(s_.u_min, s_.u_max)) {
      clamp(s_.u_last_resort, u);
    } else {
      u.setZero();
    }
  }

  const FallbackInfo<Scalar>& record(FallbackLevel level, FallbackReason reason) {
    if (info_.ticks > 0 && level != info_.level) ++info_.transitions;
    info_.level = level;
    info_.reason = level == FallbackLevel::Primary ? FallbackReason::None : reason;
    ++info_.ticks;
    ++info_.level_count[static_cast<int>(level)];
    ++info_.reason_count[static_cast<int>(info_.reason)];
    return info_;
  }

  Settings s_;
  Gain k_;
  State x_ref_;
  Input u_ref_;
  Vec<Scalar, NDX> dx_;
  Input u_try_;
  Status status_ = Status::Success;
  FallbackInfo<Scalar> info_;
};

}  // namespace rtoc
