#pragma once
/// \file
/// \brief Fixed-memory log-linear latency histogram (HdrHistogram-style), 1 ns .. 10 s.
///
/// Layout (math-to-code map): a value `v` in nanoseconds goes to
/// - bucket `v` exactly, when `v < 2^S` (S = `kSubBucketBits` = 11: 0 .. 2047 ns exact);
/// - otherwise, with `e = floor(log2 v) - (S - 1)` (so `v >> e` lies in [2^(S-1), 2^S)),
///   to index `2^S + (e - 1) 2^(S-1) + ((v >> e) - 2^(S-1))`.
/// Every bucket above 2 us spans `2^e` ns, i.e. at most 1/1024 of its lower bound:
/// three significant decimal digits everywhere. Values above `kMaxValue` (10 s) are
/// clamped into the last bucket and counted in `overflows()`.
///
/// `record()` is O(1) (one count-leading-zeros), allocation-free and never fails.
/// Memory: 25,600 counters (200 KiB), allocated once in the constructor.
/// Percentiles walk the buckets (O(buckets)): call them off the hot path.
/// Not thread-safe: one histogram per recording thread (merge them with `add`).
/// Reference for the scheme: G. Tene, HdrHistogram (hdrhistogram.github.io).

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>

namespace rtoc {

namespace detail {
/// floor(log2(v)) for v >= 1, usable in constant expressions.
constexpr int floor_log2(std::uint64_t v) noexcept {
  int r = 0;
  while (v >>= 1) ++r;
  return r;
}
}  // namespace detail

/// \brief Log-linear histogram of durations in nanoseconds (see file comment).
class LatencyHistogram {
 public:
  /// S: values below 2^S ns have their own bucket; above, 2^(S-1) buckets per power of two.
  static constexpr int kSubBucketBits = 11;
  /// 2^S = 2048: the exact buckets 0 .. 2047 ns.
  static constexpr std::uint64_t kSubBucketCount = std::uint64_t(1) << kSubBucketBits;  // 2048
  /// 2^(S-1) = 1024: buckets per power of two above the exact range.
  static constexpr std::uint64_t kHalf = kSubBucketCount / 2;                         // 1024
  /// Largest value stored [ns] (10 s); larger ones are clamped to it and counted in overflows().
  static constexpr std::uint64_t kMaxValue = 10'000'000'000ull;                        // 10 s in ns

  /// \brief Empty histogram; allocates the counters (the only allocation).
  LatencyHistogram() : counts_(new std::uint64_t[kBucketTotal]()) { reset(); }
  /// \brief Deep copy (allocates its own counters).
  LatencyHistogram(const LatencyHistogram& o) : counts_(new std::uint64_t[kBucketTotal]) { *this = o; }
  /// \brief Copy the samples of `o` into this histogram's counters (no allocation).
  LatencyHistogram& operator=(const LatencyHistogram& o) {
    if (this != &o) {
      std::copy(o.counts_.get(), o.counts_.get() + kBucketTotal, counts_.get());
      total_ = o.total_; min_ = o.min_; max_ = o.max_; sum_ = o.sum_; overflows_ = o.overflows_;
    }
    return *this;
  }
  /// \brief Take over the counters; the moved-from histogram has none and may only be
  /// destroyed or move-assigned to.
  LatencyHistogram(LatencyHistogram&&) noexcept = default;
  /// \brief Take over the counters (same rule for the moved-from histogram).
  LatencyHistogram& operator=(LatencyHistogram&&) noexcept = default;

  /// \brief Record one duration `ns` (nanoseconds). O(1), no allocation.
  void record(std::uint64_t ns) noexcept {
    if (ns > kMaxValue) {
      ++overflows_;
      ns = kMaxValue;
    }
    ++counts_[index_of(ns)];
    ++total_;
    sum_ += ns;
    min_ = std::min(min_, ns);
    max_ = std::max(max_, ns);
  }
  /// \brief Record a `std::chrono` duration (negative durations count as 0).
  template <class Rep, class Period>
  void record(std::chrono::duration<Rep, Period> d) noexcept {
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(d).count();
    record(ns < 0 ? std::uint64_t(0) : std::uint64_t(ns));
  }

  /// \brief Forget all samples.
  void reset() noexcept {
    std::fill(counts_.get(), counts_.get() + kBucketTotal, std::uint64_t(0));
    total_ = 0;
    sum_ = 0;
    overflows_ = 0;
    min_ = std::numeric_limits<std::uint64_t>::max();
    max_ = 0;
  }

  /// \brief Merge another histogram's samples into this one.
  void add(const LatencyHistogram& o) noexcept {
    for (std::size_t i = 0; i < kBucketTotal; ++i) counts_[i] += o.counts_[i];
    total_ += o.total_;
    sum_ += o.sum_;
    overflows_ += o.overflows_;
    min_ = std::min(min_, o.min_);
    max_ = std::max(max_, o.max_);
  }

  /// Number of samples recorded.
  std::uint64_t count() const noexcept { return total_; }
  /// Samples above kMaxValue (clamped).
  std::uint64_t overflows() const noexcept { return overflows_; }
  /// Exact minimum and maximum recorded (0 when empty).
  std::uint64_t min() const noexcept { return total_ ? min_ : 0; }
  std::uint64_t max() const noexcept { return max_; }  ///< exact maximum (0 when empty)
  /// Mean of the recorded values [ns] (overflows counted as kMaxValue; 0 when empty).
  double mean() const noexcept { return total_ ? double(sum_) / double(total_) : 0.0; }

  /// \brief Value at percentile `p` in [0, 100]: the highest value equivalent to the
  /// bucket holding the ceil(p/100 * count)-th smallest sample, capped by the exact max.
  /// Its relative error is at most 1/1024 (0 below 2048 ns). 0 when empty.
  std::uint64_t percentile(double p) const noexcept {
    if (total_ == 0) return 0;
    p = std::clamp(p, 0.0, 100.0);
    std::uint64_t rank = static_cast<std::uint64_t>(p / 100.0 * double(total_) + 0.5);
    rank = std::clamp<std::uint64_t>(rank, 1, total_);
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < kBucketTotal; ++i) {
      seen += counts_[i];
      if (seen >= rank) return std::min(highest_equivalent(i), max_);
    }
    return max_;
  }

  /// \brief Write a one-line report "n=... p50=... p99=... p99.9=... max=..." (microseconds).
  /// \param[out] buf  destination; truncated to `size` including the terminating NUL
  /// \param[in]  size capacity of `buf` in bytes
  /// \return the number of characters that the full report has (snprintf semantics)
  int report(char* buf, std::size_t size) const noexcept {
    return std::snprintf(buf, size,
                         "n=%llu p50=%.2fus p90=%.2fus p99=%.2fus p99.9=%.2fus max=%.2fus mean=%.2fus",
                         static_cast<unsigned long long>(total_), percentile(50) * 1e-3,
                         percentile(90) * 1e-3, percentile(99) * 1e-3, percentile(99.9) * 1e-3,
                         double(max()) * 1e-3, mean() * 1e-3);
  }

  /// \brief Bucket index of a value (exposed for tests).
  static std::size_t index_of(std::uint64_t v) noexcept {
    if (v < kSubBucketCount) return std::size_t(v);
    const int log2v = 63 - __builtin_clzll(v);
    const int e = log2v - (kSubBucketBits - 1);  // >= 1
    return std::size_t(kSubBucketCount + std::uint64_t(e - 1) * kHalf + ((v >> e) - kHalf));
  }
  /// \brief Smallest and largest value mapped to bucket `i`.
  static std::uint64_t lowest_equivalent(std::size_t i) noexcept {
    if (i < kSubBucketCount) return i;
    const std::uint64_t j = i - kSubBucketCount;
    const int e = int(j / kHalf) + 1;
    return (kHalf + j % kHalf) << e;
  }
  /// \brief Largest value mapped to bucket `i`.
  static std::uint64_t highest_equivalent(std::size_t i) noexcept {
    if (i < kSubBucketCount) return i;
    const int e = int((i - kSubBucketCount) / kHalf) + 1;
    return lowest_equivalent(i) + ((std::uint64_t(1) << e) - 1);
  }

 private:
  // Buckets: 2^S exact ones plus 2^(S-1) per magnitude e = 1 .. floor(log2 max) - (S-1).
  static constexpr std::size_t kBucketTotal = std::size_t(
      kSubBucketCount + std::uint64_t(detail::floor_log2(kMaxValue) - (kSubBucketBits - 1)) * kHalf);

  std::unique_ptr<std::uint64_t[]> counts_;
  std::uint64_t total_ = 0, sum_ = 0, overflows_ = 0;
  std::uint64_t min_ = std::numeric_limits<std::uint64_t>::max(), max_ = 0;
};

}  // namespace rtoc
