// An HDR-style latency histogram, as wrk2 and HdrHistogram keep: buckets
// spaced logarithmically with 128 linear sub-buckets each, so any recorded
// value is reported within 1/128 (0.8%) of itself, from a nanosecond to
// hours, in a few kilobytes, with exact min and max.
#pragma once

#include <array>
#include <cstdint>
#include <limits>

namespace fflight::client {

class histogram {
  public:
    static constexpr int sub_bits = 7;  // 128 sub-buckets: 0.8% resolution

    void record(std::uint64_t value);
    void merge(const histogram& other);

    std::uint64_t count() const { return count_; }
    std::uint64_t min() const { return count_ ? min_ : 0; }
    std::uint64_t max() const { return max_; }
    double mean() const { return count_ ? static_cast<double>(sum_) / static_cast<double>(count_) : 0.0; }

    // The smallest recorded value v such that at least `percentile`% of the
    // values are <= v (within the bucket resolution; exact at 0 and 100).
    std::uint64_t percentile(double percentile) const;

  private:
    static constexpr int bucket_count = (64 - sub_bits + 1) << sub_bits;
    static std::size_t index_of(std::uint64_t value);
    static std::uint64_t highest_of(std::size_t index);  // the largest value in a bucket

    std::array<std::uint64_t, bucket_count> counts_{};
    std::uint64_t count_ = 0;
    std::uint64_t sum_ = 0;
    std::uint64_t min_ = std::numeric_limits<std::uint64_t>::max();
    std::uint64_t max_ = 0;
};

}  // namespace fflight::client
