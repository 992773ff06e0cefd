#include "histogram.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace fflight::client {

// Values below 2^sub_bits have a bucket each; above, bucket b covers the
// values whose top sub_bits + 1 bits are fixed.
std::size_t histogram::index_of(std::uint64_t value) {
    if (value < (std::uint64_t{1} << sub_bits)) return static_cast<std::size_t>(value);
    const int msb = 63 - std::countl_zero(value);  // >= sub_bits
    const int shift = msb - sub_bits;
    const std::uint64_t sub = (value >> shift) & ((std::uint64_t{1} << sub_bits) - 1);
    return (static_cast<std::size_t>(shift + 1) << sub_bits) + static_cast<std::size_t>(sub);
}

std::uint64_t histogram::lowest_of(std::size_t index) {
    if (index < (std::size_t{1} << sub_bits)) return index;
    const int shift = static_cast<int>(index >> sub_bits) - 1;
    const std::uint64_t sub = index & ((std::size_t{1} << sub_bits) - 1);
    return ((std::uint64_t{1} << sub_bits) | sub) << shift;
}

std::uint64_t histogram::highest_of(std::size_t index) {
    if (index < (std::size_t{1} << sub_bits)) return index;
    const int shift = static_cast<int>(index >> sub_bits) - 1;
    return lowest_of(index) + ((std::uint64_t{1} << shift) - 1);
}

void histogram::add_at(std::size_t index, std::uint64_t n) {
    if (n == 0) return;
    counts_.at(index) += n;
    count_ += n;
    const std::uint64_t low = lowest_of(index), high = highest_of(index);
    sum_ += n * (low + (high - low) / 2);
    min_ = std::min(min_, low);
    max_ = std::max(max_, high);
}

void histogram::set_exact(std::uint64_t min, std::uint64_t max, std::uint64_t sum) {
    min_ = min;
    max_ = max;
    sum_ = sum;
}

void histogram::record(std::uint64_t value) {
    ++counts_[index_of(value)];
    ++count_;
    sum_ += value;
    min_ = std::min(min_, value);
    max_ = std::max(max_, value);
}

void histogram::merge(const histogram& other) {
    for (std::size_t i = 0; i < counts_.size(); ++i) counts_[i] += other.counts_[i];
    count_ += other.count_;
    sum_ += other.sum_;
    min_ = std::min(min_, other.min_);
    max_ = std::max(max_, other.max_);
}

std::uint64_t histogram::percentile(double p) const {
    if (count_ == 0) return 0;
    if (p <= 0.0) return min_;
    if (p >= 100.0) return max_;
    // Less a rounding error's worth: 0.07 * 100 is 7.000000000000001, and its ceiling 8.
    const double exact = p / 100.0 * static_cast<double>(count_);
    const auto rank = static_cast<std::uint64_t>(std::ceil(exact - exact * 1e-12));
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < counts_.size(); ++i) {
        seen += counts_[i];
        if (seen >= rank) return std::clamp(highest_of(i), min_, max_);
    }
    return max_;
}

}  // namespace fflight::client
