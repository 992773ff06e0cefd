// The one reader of sizes and durations (fflight/units.hpp).
#include "fflight/units.hpp"

#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace fflight {

namespace {

std::invalid_argument bad(std::string_view option, std::string_view text, std::string_view what) {
    return std::invalid_argument(std::string(option) + ": '" + std::string(text) + "' " + std::string(what));
}

}  // namespace

std::uint64_t parse_size(std::string_view text, std::string_view option) {
    constexpr std::string_view expected = "is not a size (digits, optionally k, M or G: 2^10, 2^20, 2^30)";
    std::uint64_t n = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), n);
    if (ec == std::errc::result_out_of_range) throw bad(option, text, "is too large");
    if (ec != std::errc{}) throw bad(option, text, expected);
    const std::string_view suffix(end, static_cast<std::size_t>(text.data() + text.size() - end));
    unsigned shift = 0;
    if (suffix == "k" || suffix == "K")
        shift = 10;
    else if (suffix == "M")
        shift = 20;
    else if (suffix == "G")
        shift = 30;
    else if (!suffix.empty())
        throw bad(option, text, expected);
    if (n > (std::numeric_limits<std::uint64_t>::max() >> shift)) throw bad(option, text, "is too large");
    return n << shift;
}

std::chrono::microseconds parse_duration(std::string_view text, std::string_view option) {
    constexpr std::string_view expected = "is not a duration (a number of seconds, or with us, ms, s or m: 500ms)";
    if (text.empty() || !(std::isdigit(static_cast<unsigned char>(text[0])) || text[0] == '.')) {
        throw bad(option, text, text.starts_with('-') ? "is negative" : expected);
    }
    double value = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value, std::chars_format::fixed);
    if (ec != std::errc{}) throw bad(option, text, expected);
    const std::string_view unit(end, static_cast<std::size_t>(text.data() + text.size() - end));
    double us_per_unit = 0;
    if (unit.empty() || unit == "s")
        us_per_unit = 1e6;
    else if (unit == "ms")
        us_per_unit = 1e3;
    else if (unit == "us")
        us_per_unit = 1;
    else if (unit == "m")
        us_per_unit = 60e6;
    else
        throw bad(option, text, expected);
    const double us = std::round(value * us_per_unit);
    // A year is far past any timeout, and far inside the 64-bit range.
    if (!(us <= 365.0 * 86400e6)) throw bad(option, text, "is too long");
    return std::chrono::microseconds(static_cast<std::int64_t>(us));
}

std::string format_size(std::uint64_t n) {
    static constexpr struct {
        unsigned shift;
        char suffix;
    } suffixes[] = {{30, 'G'}, {20, 'M'}, {10, 'k'}};
    for (const auto& s : suffixes) {
        const std::uint64_t unit = std::uint64_t{1} << s.shift;
        if (n >= 64 * 1024 && n % unit == 0) return std::to_string(n >> s.shift) + s.suffix;
    }
    return std::to_string(n);
}

std::string format_duration(std::chrono::microseconds d) {
    const auto us = d.count();
    if (us == 0) return "0s";
    if (us % 1000000 == 0) return std::to_string(us / 1000000) + "s";
    if (us % 1000 == 0) return std::to_string(us / 1000) + "ms";
    return std::to_string(us) + "us";
}

}  // namespace fflight
