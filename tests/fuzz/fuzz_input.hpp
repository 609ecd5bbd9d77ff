#pragma once
// Byte decoder shared by the libFuzzer targets of tests/fuzz.
//
// FuzzInput reads the fuzzer's bytes front to back and turns them into bounded
// integers, flags and doubles. Past the end of the input every read returns 0
// (integer(lo, hi) then gives lo, number(lo, hi) gives lo), so every input, also
// the empty one, decodes to a well-defined problem.
//
// number(lo, hi) reads one selector byte and then:
//   selector   0.. 23  (9 %)   a "round" value: lo + (hi - lo) * j / 8, j = 0..8
//   selector  24..175 (59 %)   lo + (hi - lo) * f, f = 16-bit fraction in [0, 1]
//   selector 176..223 (19 %)   a special value (kSpecials: NaN, +-Inf, +-DBL_MAX, +-1e300,
//                              +-1e150, denormals, DBL_MIN, 0, -0, eps, 1e8, ...)
//   selector 224..255 (13 %)   the raw IEEE-754 bit pattern of the next 8 bytes
// nice(lo, hi) only takes the first two branches (always finite, in [lo, hi]).
// Targets use nice() for the values that decide the problem's structure (sizes,
// iteration caps) and number() wherever the library must cope with any double.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#include <Eigen/Core>

namespace rtoc_fuzz {

/// Special doubles drawn by FuzzInput::number (index = next byte modulo the count).
inline constexpr double kSpecials[] = {
    std::numeric_limits<double>::quiet_NaN(),
    std::numeric_limits<double>::infinity(),
    -std::numeric_limits<double>::infinity(),
    std::numeric_limits<double>::max(),
    -std::numeric_limits<double>::max(),
    1e300,
    -1e300,
    1e150,
    -1e150,
    std::numeric_limits<double>::denorm_min(),
    -std::numeric_limits<double>::denorm_min(),
    4.9e-320,
    std::numeric_limits<double>::min(),
    1e-300,
    1e-150,
    0.0,
    -0.0,
    std::numeric_limits<double>::epsilon(),
    1.0 + std::numeric_limits<double>::epsilon(),
    1e8,
    -1e8,
    1e-8,
    1e16,
    -1e16,
};
inline constexpr std::size_t kSpecialCount = sizeof(kSpecials) / sizeof(kSpecials[0]);

/// Sequential decoder of the fuzzer's bytes (see the file comment).
class FuzzInput {
 public:
  FuzzInput(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  /// True once every byte has been consumed.
  bool empty() const { return pos_ >= size_; }
  /// Bytes not yet consumed.
  std::size_t remaining() const { return pos_ < size_ ? size_ - pos_ : 0; }

  /// Next byte, 0 past the end.
  std::uint8_t byte() { return pos_ < size_ ? data_[pos_++] : std::uint8_t(0); }
  /// Next two bytes, little endian.
  std::uint16_t u16() {
    const std::uint16_t lo = byte();
    return std::uint16_t(lo | (std::uint16_t(byte()) << 8));
  }
  /// Next eight bytes, little endian.
  std::uint64_t u64() {
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= std::uint64_t(byte()) << (8 * i);
    return v;
  }

  /// Integer in [lo, hi] (lo <= hi, hi - lo < 65536).
  int integer(int lo, int hi) {
    const unsigned span = unsigned(hi - lo) + 1u;
    const unsigned v = span <= 256u ? byte() : u16();
    return lo + int(v % span);
  }
  /// True with probability about percent / 100.
  bool flag(int percent = 50) { return int(byte()) * 100 < percent * 256; }

  /// Finite value in [lo, hi] (the first two branches of number()).
  double nice(double lo, double hi) {
    const std::uint8_t s = byte();
    return s < 24 ? round_value(lo, hi, s) : uniform(lo, hi);
  }

  /// Any double: a value in [lo, hi], a special value or a raw bit pattern (file comment).
  double number(double lo, double hi) {
    const std::uint8_t s = byte();
    if (s < 24) return round_value(lo, hi, s);
    if (s < 176) return uniform(lo, hi);
    if (s < 224) return kSpecials[byte() % kSpecialCount];
    const std::uint64_t bits = u64();
    double v;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }

  /// Fill every entry of m with number(lo, hi).
  template <typename Derived>
  void fill(Eigen::DenseBase<Derived>& m, double lo, double hi) {
    for (Eigen::Index j = 0; j < m.cols(); ++j)
      for (Eigen::Index i = 0; i < m.rows(); ++i) m(i, j) = number(lo, hi);
  }
  /// Fill every entry of m with nice(lo, hi).
  template <typename Derived>
  void fill_nice(Eigen::DenseBase<Derived>& m, double lo, double hi) {
    for (Eigen::Index j = 0; j < m.cols(); ++j)
      for (Eigen::Index i = 0; i < m.rows(); ++i) m(i, j) = nice(lo, hi);
  }

 private:
  static double round_value(double lo, double hi, std::uint8_t s) {
    return lo + (hi - lo) * double(s % 9) / 8.0;
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * (double(u16()) / 65535.0); }

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

}  // namespace rtoc_fuzz
