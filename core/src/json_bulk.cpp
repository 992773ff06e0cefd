// The fast path of json_bulk.hpp: a big text's number arrays found by their
// brackets and read, 8 digits at a time, straight into their buffers.
#include "fflight/json_bulk.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <span>

namespace fflight::json_bulk {
namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
bool is_digit(char c) { return static_cast<unsigned char>(c - '0') < 10; }

const char* skip_space(const char* p, const char* end) {
    while (p < end && is_space(*p)) ++p;
    return p;
}

// Past the string starting at the '"' at p; nullptr when it does not end.
// Its contents are checked later, by simdjson, in the envelope.
const char* skip_string(const char* p, const char* end) {
    for (++p; p < end; ++p) {
        if (*p == '\\') {
            if (++p == end) return nullptr;
        } else if (*p == '"') {
            return p + 1;
        }
    }
    return nullptr;
}

// Past the JSON value starting at p, found by its brackets and strings only;
// nullptr when it does not end. simdjson checks it in the envelope.
const char* skip_value(const char* p, const char* end) {
    if (p >= end) return nullptr;
    if (*p == '"') return skip_string(p, end);
    if (*p == '{' || *p == '[') {
        std::size_t depth = 0;
        while (p < end) {
            const char c = *p;
            if (c == '"') {
                p = skip_string(p, end);
                if (!p) return nullptr;
                continue;
            }
            if (c == '{' || c == '[')
                ++depth;
            else if (c == '}' || c == ']') {
                if (--depth == 0) return p + 1;
            }
            ++p;
        }
        return nullptr;
    }
    while (p < end && !is_space(*p) && *p != ',' && *p != '}' && *p != ']') ++p;
    return p;
}

// A plain key (no escapes) at the '"' at p: its text, and p past it.
bool read_key(const char*& p, const char* end, std::string_view& key) {
    if (p >= end || *p != '"') return false;
    const char* q = p + 1;
    while (q < end && *q != '"' && *q != '\\') ++q;
    if (q >= end || *q != '"') return false;
    key = std::string_view(p + 1, static_cast<std::size_t>(q - p - 1));
    p = q + 1;
    return true;
}

// The commas in [p, q), 16 bytes at a time.
std::size_t count_commas(const char* p, const char* q) {
    using bytes16 = unsigned char __attribute__((vector_size(16)));  // counts to 255, wrapping nothing
    const bytes16 comma = bytes16{} + ',';
    std::size_t n = 0;
    while (q - p >= 16) {
        // Up to 255 blocks counted in the lanes of one vector, then summed.
        const std::size_t blocks = std::min<std::size_t>(static_cast<std::size_t>(q - p) / 16, 255);
        bytes16 lanes{};
        for (std::size_t i = 0; i < blocks; ++i, p += 16) {
            bytes16 b;
            std::memcpy(&b, p, sizeof b);
            lanes -= (bytes16)(b == comma);  // all ones (-1) where a comma is
        }
        unsigned char sums[16];
        std::memcpy(sums, &lanes, sizeof sums);
        for (unsigned char s : sums) n += s;
    }
    for (; p < q; ++p) n += *p == ',';
    return n;
}

// The numbers of an array of numbers starting at the '[' at p: commas before
// the first ']', plus one (0 for "[]"); `close` at that ']'. Elements that
// are not numbers are found when the array is read.
bool count_elements(const char* p, const char* end, std::size_t& count, const char*& close) {
    const char* q = static_cast<const char*>(std::memchr(p, ']', static_cast<std::size_t>(end - p)));
    if (!q) return false;
    const char* first = skip_space(p + 1, q);
    count = first == q ? 0 : count_commas(first, q) + 1;
    close = q;
    return true;
}

constexpr double exact_powers_of_10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                         1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

// Eight bytes from p as a little-endian word (the first byte lowest); past
// `end`, zero bytes (not digits).
std::uint64_t load8(const char* p, const char* end) {
    std::uint64_t w = 0;
    std::memcpy(&w, p, end - p >= 8 ? 8 : static_cast<std::size_t>(end - p));
    return w;
}

// How many of the word's bytes, from the first, are ASCII digits (0 to 8): a
// byte's top bit is set by +0x46 above '9' and by -0x30 below '0' (carries and
// borrows only run upwards from a byte that is not a digit, after the first).
int leading_digits(std::uint64_t w) {
    const std::uint64_t not_digit = ((w + 0x4646464646464646) | (w - 0x3030303030303030)) & 0x8080808080808080;
    return not_digit ? __builtin_ctzll(not_digit) / 8 : 8;
}

// The value of the word's first n digits (0 to 8), in three multiplies.
std::uint64_t digits_value(std::uint64_t w, int n) {
    // The digits to the top, zeros (leading) below; two shifts, for n = 0.
    const int half_shift = 4 * (8 - n);
    w = ((w - 0x3030303030303030) << half_shift) << half_shift;
    w = w * 10 + (w >> 8);
    constexpr std::uint64_t mask = 0x000000FF000000FF;
    constexpr std::uint64_t mul1 = 100 + (1000000ULL << 32);
    constexpr std::uint64_t mul2 = 1 + (10000ULL << 32);
    return (((w & mask) * mul1) + (((w >> 16) & mask) * mul2)) >> 32;
}

constexpr auto powers_of_10 = [] {
    struct table {
        std::uint64_t v[20];
    } t{};
    t.v[0] = 1;
    for (int i = 1; i < 20; ++i) t.v[i] = t.v[i - 1] * 10;
    return t;
}();

constexpr std::uint64_t exact_integers = std::uint64_t{1} << 53;

// The shape of nearly every number of a vertex array, without a branch that
// depends on its digits: -?D{1,7}.F{1,15} with no exponent, starting at
// least 25 bytes before `end` (it reads three words). False (p unmoved) for
// anything else.
[[gnu::always_inline]] inline bool parse_plain_decimal(const char*& p, const char* end, double& value) {
    if (end - p < 25) return false;
    const char* q = p;
    const bool negative = *q == '-';
    q += negative;
    std::uint64_t w0;
    std::memcpy(&w0, q, 8);
    const int ni = leading_digits(w0);
    if (ni == 0 || ni == 8 || q[ni] != '.' || (*q == '0' && ni > 1)) return false;
    const char* const f = q + ni + 1;
    std::uint64_t w1, w2;
    std::memcpy(&w1, f, 8);
    std::memcpy(&w2, f + 8, 8);
    const int n1 = leading_digits(w1);
    const int n2 = n1 == 8 ? leading_digits(w2) : 0;
    const int fraction_digits = n1 + n2;
    const int integer_digits = *q == '0' ? 0 : ni;
    const char* const after = f + fraction_digits;
    if (n1 == 0 || n2 == 8 || (*after | 0x20) == 'e' || integer_digits + fraction_digits > 19) return false;
    const std::uint64_t mantissa = digits_value(w0, ni) * powers_of_10.v[fraction_digits] +
                                   digits_value(w1, n1) * powers_of_10.v[n2] + digits_value(w2, n2);
    if (mantissa > exact_integers) return false;
    // Both exact, so the quotient is rounded once (Clinger).
    double d = static_cast<double>(mantissa) / exact_powers_of_10[fraction_digits];
    std::uint64_t bits;
    std::memcpy(&bits, &d, sizeof bits);
    bits |= static_cast<std::uint64_t>(negative) << 63;
    std::memcpy(&d, &bits, sizeof d);
    value = d;
    p = after;
    return true;
}

// The digits of a number read so far.
struct decimal {
    std::uint64_t mantissa = 0;
    int digits = 0;     // digits read into mantissa, bar a lone leading "0": at most 19 fit
    int exponent = 0;   // of the last digit read into mantissa
    bool exact = true;  // false once a digit did not fit in mantissa (the rest are skipped)
};

// The integer part, 8 digits at a time: w the word at q, its n leading
// digits (1 to 8) known; q past the last digit.
[[gnu::always_inline]] inline void read_integer_part(const char*& q, const char* end, std::uint64_t w, int n,
                                                     decimal& d) {
    for (;;) {
        d.mantissa = d.mantissa * powers_of_10.v[n] + digits_value(w, n);
        d.digits += n;
        q += n;
        if (n < 8) break;
        w = load8(q, end);
        n = leading_digits(w);
        if (n == 0) break;
        if (d.digits + n > 19) {
            d.exact = false;
            break;
        }
    }
    if (!d.exact) {
        while (q < end && is_digit(*q)) ++q;
    }
    if (d.digits == 1 && d.mantissa == 0) d.digits = 0;
}

// The fraction's digits, as the integer part's (w and n at the first).
[[gnu::always_inline]] inline void read_fraction(const char*& q, const char* end, std::uint64_t w, int n, decimal& d) {
    for (;;) {
        if (!d.exact || d.digits + n > 19) {
            d.exact = false;
            break;
        }
        d.mantissa = d.mantissa * powers_of_10.v[n] + digits_value(w, n);
        d.digits += n;
        d.exponent -= n;
        q += n;
        if (n < 8) break;
        w = load8(q, end);
        n = leading_digits(w);
        if (n == 0) break;
    }
    if (!d.exact) {
        while (q < end && is_digit(*q)) ++q;
    }
}

// The exponent's sign and digits, q past its 'e' or 'E'; false without a digit.
[[gnu::always_inline]] inline bool read_exponent(const char*& q, const char* end, decimal& d) {
    bool negative_exponent = false;
    if (q < end && (*q == '+' || *q == '-')) negative_exponent = *q++ == '-';
    if (q >= end || !is_digit(*q)) return false;
    int e = 0;
    while (q < end && is_digit(*q)) {
        if (e < 100000) e = e * 10 + (*q - '0');
        ++q;
    }
    d.exponent += negative_exponent ? -e : e;
    return true;
}

// The double of the number [start, q) read into d.
bool value_of(const char* start, const char* q, bool negative, bool integer, const decimal& d, double& value) {
    if (integer) {
        // simdjson reads an integer literal as int64 (uint64 past it), then
        // as a double: exact up to 2^53; "-0" is the integer 0.
        if (!d.exact || d.mantissa > exact_integers) return false;
        const double x = static_cast<double>(d.mantissa);
        value = negative && d.mantissa != 0 ? -x : x;
        return true;
    }
    if (d.exact && d.mantissa <= exact_integers && d.exponent >= -22 && d.exponent <= 22) {
        // Both exact: one division or product, rounded once (Clinger).
        const double m = static_cast<double>(d.mantissa);
        const double x = d.exponent < 0 ? m / exact_powers_of_10[-d.exponent] : m * exact_powers_of_10[d.exponent];
        value = negative ? -x : x;
        return true;
    }
    // The rest: correctly rounded too; out of range is left to simdjson.
    double x;
    const auto [ptr, ec] = std::from_chars(start, q, x);
    if (ec != std::errc() || ptr != q) return false;
    value = x;
    return true;
}

// Any JSON number, 8 digits at a time.
bool parse_any_number(const char*& p, const char* end, double& value) {
    const char* const start = p;
    const char* q = p;
    const bool negative = q < end && *q == '-';
    q += negative;
    std::uint64_t w = load8(q, end);
    int n = leading_digits(w);
    if (n == 0) return false;
    if (*q == '0' && n > 1) return false;  // "01"
    decimal d;
    bool integer = true;
    read_integer_part(q, end, w, n, d);
    if (q < end && *q == '.') {
        integer = false;
        ++q;
        w = load8(q, end);
        n = leading_digits(w);
        if (n == 0) return false;
        read_fraction(q, end, w, n, d);
    }
    if (q < end && (*q == 'e' || *q == 'E')) {
        integer = false;
        ++q;
        if (!read_exponent(q, end, d)) return false;
    }
    p = q;
    return value_of(start, q, negative, integer, d, value);
}

// Reads the array of numbers [p, close] into dst (count floats).
bool read_array(const char* p, const char* close, std::size_t count, float* dst) {
    ++p;  // '['
    for (std::size_t i = 0; i < count; ++i) {
        p = skip_space(p, close);
        double d;
        if (!parse_plain_decimal(p, close, d) && !parse_any_number(p, close, d)) return false;
        const float f = static_cast<float>(d);
        if (!std::isfinite(f)) return false;
        dst[i] = f;
        p = skip_space(p, close);
        if (i + 1 < count) {
            if (p >= close || *p != ',') return false;
            ++p;
        }
    }
    return skip_space(p, close) == close;
}

}  // namespace

bool parse_number(const char*& p, const char* end, double& value) {
    return parse_plain_decimal(p, end, value) || parse_any_number(p, end, value);
}

namespace {

// Where one of the named arrays is in the text.
struct array_text {
    const char* open = nullptr;   // its '[', nullptr when absent
    const char* close = nullptr;  // its ']'
    std::size_t count = 0;
};

// The member `key`'s value, which `read` takes from p (at its first byte) to
// past its end, false when it is not as wanted.
struct nested_member {
    std::string_view key;
    std::function<bool(const char*&)> read;
};

// The members of the object at p (its '{' passed) named in `names`, arrays
// each, at most once, into `found`; p past its '}'. With `only_names`, any
// other member fails; otherwise `nested.key`'s value goes to `nested.read`
// and the others (key and value, as written) are appended to `rest`,
// comma-separated.
bool split_members(const char*& p, const char* end, std::span<const std::string_view> names,
                   std::span<array_text> found, bool only_names, std::string* rest, const nested_member* nested) {
    p = skip_space(p, end);
    if (p < end && *p == '}') {
        ++p;
        return !only_names;
    }
    for (;;) {
        const char* const member = p;
        std::string_view key;
        if (!read_key(p, end, key)) return false;
        p = skip_space(p, end);
        if (p >= end || *p != ':') return false;
        p = skip_space(p + 1, end);
        std::size_t which = 0;
        while (which < names.size() && names[which] != key) ++which;
        if (which < names.size()) {
            array_text& a = found[which];
            if (a.open || p >= end || *p != '[') return false;
            a.open = p;
            if (!count_elements(p, end, a.count, a.close)) return false;
            p = a.close + 1;
        } else if (only_names) {
            return false;
        } else if (nested && key == nested->key) {
            if (!nested->read(p)) return false;
        } else {
            const char* const value_end = skip_value(p, end);
            if (!value_end) return false;
            if (!rest->empty()) *rest += ',';
            rest->append(member, static_cast<std::size_t>(value_end - member));
            p = value_end;
        }
        p = skip_space(p, end);
        if (p < end && *p == ',') {
            p = skip_space(p + 1, end);
            continue;
        }
        if (p < end && *p == '}') {
            ++p;
            return true;
        }
        return false;
    }
}

// A whole text: one object, split as above, nothing after it but spaces.
// The envelope: "{" + the other members + "}".
bool split_top(std::string_view text, std::span<const std::string_view> names, std::span<array_text> found,
               std::string& envelope, const nested_member* nested) {
    const char* p = text.data();
    const char* const end = p + text.size();
    p = skip_space(p, end);
    if (p >= end || *p != '{') return false;
    ++p;
    std::string rest;
    if (!split_members(p, end, names, found, false, &rest, nested)) return false;
    if (skip_space(p, end) != end) return false;
    envelope = "{" + rest + "}";
    return true;
}

}  // namespace

std::optional<split_request> split_mesh(std::string_view text, std::size_t max_vertices) {
    static constexpr std::string_view mesh_names[] = {"positions", "normals", "colors"};
    array_text arrays[3];  // positions, normals, colors
    bool seen_mesh = false;
    const char* const end = text.data() + text.size();
    const nested_member mesh_member{"mesh", [&](const char*& p) {
                                        if (seen_mesh || p >= end || *p != '{') return false;
                                        seen_mesh = true;
                                        ++p;
                                        return split_members(p, end, mesh_names, arrays, true, nullptr, nullptr);
                                    }};
    std::string envelope;
    if (!split_top(text, {}, {}, envelope, &mesh_member)) return std::nullopt;

    const array_text &positions = arrays[0], &normals = arrays[1], &colors = arrays[2];
    if (!seen_mesh || !positions.open || !normals.open) return std::nullopt;
    const std::size_t n = positions.count / 3;
    if (positions.count % 3 != 0 || n > max_vertices || normals.count != positions.count) return std::nullopt;
    if (colors.open && colors.count != 4 * n) return std::nullopt;

    split_request r{std::move(envelope), mesh::allocate(n, colors.open != nullptr)};
    if (!read_array(positions.open, positions.close, positions.count, r.vertices.position_data()) ||
        !read_array(normals.open, normals.close, normals.count, r.vertices.normal_data()) ||
        (colors.open && !read_array(colors.open, colors.close, colors.count, r.vertices.color_data()))) {
        return std::nullopt;
    }
    return r;
}

std::optional<split_response> split_colors(std::string_view text) {
    static constexpr std::string_view names[] = {"front", "back", "front_secondary", "back_secondary"};
    array_text arrays[4];
    std::string envelope;
    if (!split_top(text, names, arrays, envelope, nullptr) || !arrays[0].open) return std::nullopt;
    split_response r;
    r.envelope = std::move(envelope);
    r.colors.format = color_format::float32;
    host_buffer* const outputs[] = {&r.colors.front, &r.colors.back, &r.colors.front_secondary,
                                    &r.colors.back_secondary};
    for (std::size_t i = 0; i < 4; ++i) {
        const array_text& a = arrays[i];
        if (!a.open) continue;
        if (a.count % 4 != 0) return std::nullopt;
        r.colors.vertex_count = a.count / 4;  // as the DOM path: the last array's
        *outputs[i] = lit_colors::output_buffer(color_format::float32, a.count / 4);
        if (!read_array(a.open, a.close, a.count, outputs[i]->as<float>())) return std::nullopt;
    }
    return r;
}

}  // namespace fflight::json_bulk
