// An HDR-style latency histogram, as wrk2 and HdrHistogram keep: buckets
// spaced logarithmically with 128 linear sub-buckets each, so any recorded
// value is reported within 1/128 (0.8%) of itself, from a nanosecond to
// hours, in a few kilobytes, with exact min and max. The bucket layout is
// HdrHistogram's at 2 significant digits (subBucketCount 256, half 128,
// lowest discernible value 1): index i here is its counts index i, so the
// interval log (hdr_log.hpp) writes and reads the counts as they are.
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

    static constexpr std::size_t bucket_count = std::size_t{64 - sub_bits + 1} << sub_bits;
    static std::size_t index_of(std::uint64_t value);
    static std::uint64_t lowest_of(std::size_t index);   // the smallest value in a bucket
    static std::uint64_t highest_of(std::size_t index);  // the largest value in a bucket
    std::uint64_t count_at(std::size_t index) const { return counts_[index]; }
    std::uint64_t sum() const { return sum_; }
    // Adds n values to a bucket (as a decoded encoding has them): the min, max and sum
    // become the bucket's lowest, highest and middle value's, until set_exact says better.
    void add_at(std::size_t index, std::uint64_t n);
    void set_exact(std::uint64_t min, std::uint64_t max, std::uint64_t sum);

  private:
    std::array<std::uint64_t, bucket_count> counts_{};
    std::uint64_t count_ = 0;
    std::uint64_t sum_ = 0;
    std::uint64_t min_ = std::numeric_limits<std::uint64_t>::max();
    std::uint64_t max_ = 0;
};

}  // namespace fflight::client
