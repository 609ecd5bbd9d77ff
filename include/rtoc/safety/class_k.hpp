#pragma once
/// \file
/// \brief Extended class-K functions `alpha(h)` for CBF conditions.
///
/// - Linear: `alpha(h) = k h`,   `alpha'(h) = k`
/// - Cubic:  `alpha(h) = k h^3`, `alpha'(h) = 3 k h^2`
/// Both are odd, strictly increasing for k > 0 and defined on all of R (extended
/// class-K), so the CBF condition also pulls a slightly violated state back
/// (Ames et al., "Control barrier functions: theory and applications", ECC 2019, Sec. II).
/// Choosing k: a linear `k` is a rate, `h` may decay no faster than `exp(-k t)`;
/// larger k lets the system approach the boundary later and brake harder. The cubic
/// form is gentle far from the boundary (`h^3` large keeps the constraint inactive)
/// and flat near it, at the price of less robustness for small h (docs/safety.md).

#include <cmath>

#include "rtoc/core/status.hpp"

namespace rtoc {

/// \brief Shape of a class-K function.
enum class ClassKShape : unsigned char { Linear, Cubic };

/// \brief Extended class-K function `alpha(h)` (see file comment).
/// \tparam Scalar float or double
template <typename Scalar>
struct ClassK {
  ClassKShape shape = ClassKShape::Linear;  ///< Linear or Cubic
  Scalar gain = Scalar(1);                  ///< k > 0 [1/s for Linear, 1/(s unit(h)^2) for Cubic]

  /// \brief `alpha(h)`.
  Scalar operator()(Scalar h) const noexcept {
    return shape == ClassKShape::Linear ? gain * h : gain * h * h * h;
  }
  /// \brief `d alpha / d h`.
  Scalar derivative(Scalar h) const noexcept {
    return shape == ClassKShape::Linear ? gain : Scalar(3) * gain * h * h;
  }
  /// \brief Success, or InvalidInput unless the gain is finite and > 0.
  Status validate() const noexcept {
    return (gain > Scalar(0) && std::isfinite(gain)) ? Status::Success : Status::InvalidInput;
  }

  /// \brief `alpha(h) = k h`.
  static ClassK linear(Scalar k) noexcept { return {ClassKShape::Linear, k}; }
  /// \brief `alpha(h) = k h^3`.
  static ClassK cubic(Scalar k) noexcept { return {ClassKShape::Cubic, k}; }
};

}  // namespace rtoc
