// Sizes and durations as both programs read them from the command line and
// the environment, so that `64k` or `1.5` means the same to fflightd and
// fflight: k, M and G are 2^10, 2^20 and 2^30 for counts and bytes alike; a
// duration without a unit is in seconds.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>

namespace fflight {

// "4096", "64k" (or "64K"), "512M", "2G". Throws std::invalid_argument
// naming `option` for anything else (a sign, a fraction, another suffix, a
// value past 2^64).
std::uint64_t parse_size(std::string_view text, std::string_view option);

// "1.5" or "30s" (seconds), "500ms", "250us", "2m" (minutes). Throws
// std::invalid_argument naming `option` for anything else, negative values
// included; rounds to the nearest microsecond.
std::chrono::microseconds parse_duration(std::string_view text, std::string_view option);

// What parse_size reads back as `n`: with the largest suffix that divides it
// exactly from 64k up (so 65536 is "64k", 4096 stays "4096").
std::string format_size(std::uint64_t n);

// What parse_duration reads back as `d`, in the largest unit of s, ms and us
// that holds it whole ("30s", "1500ms", "100us").
std::string format_duration(std::chrono::microseconds d);

// The rules above, for --help texts.
inline constexpr std::string_view units_help =
    "Sizes and counts take the suffixes k, M and G (2^10, 2^20, 2^30: 64k is 65536). Durations take\n"
    "us, ms, s or m (minutes); a bare number is seconds (1.5 is 1500ms).\n";

}  // namespace fflight
