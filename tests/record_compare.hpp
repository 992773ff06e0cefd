// The tests' whole-record comparison: two scene records (or anything built of
// them: jobs, requests, lit colors) compared bit for bit, every field of an
// aggregate visited by Boost.PFR, so that a field added to a record is
// compared without anyone listing it. It names the first difference:
// "lights[2].spot_direction[1]: 1 (0x3f800000) vs -0 (0x80000000)".
// Catch2-free, for the codec's tests and the fuzz targets alike.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

#include <boost/pfr.hpp>
#include <glm/glm.hpp>

#include "fflight/host_buffer.hpp"
#include "fflight/scene.hpp"

namespace fflight::record_compare {

// ---- the names of a record's fields -------------------------------------------
// Boost 1.81's PFR has no field names (get_name came with 1.84). They are read
// as 1.84 reads them: from the signature of a function whose template argument
// is the field's address in an object that is declared but never defined
// (which Clang refuses for a type without linkage: none in an anonymous
// namespace).

namespace detail {

template <class T>
extern const T fake_object;

// Clang names a bare pointer argument by its value's type; one held in a class
// it names by the member: "{&fake_object.ambient}".
template <class T>
struct field_address {
    const T* address;
};
template <class T>
field_address(const T*) -> field_address<T>;

constexpr bool identifier_char(char c) {
    return c == '_' || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
}

// The member in GCC's "(& fake_object<fflight::light>.fflight::light::ambient))}"
// (a ')' ends it: the type may hold a '}', as "{anonymous}" does) or Clang's
// "{&fake_object.ambient}]"; empty if neither.
constexpr std::string_view name_in_signature(std::string_view signature) {
    const std::size_t object = signature.find("fake_object");
    if (object == std::string_view::npos) return {};
    std::size_t end = signature.find(')', object);
    if (end == std::string_view::npos) end = signature.find('}', object);
    if (end == std::string_view::npos) return {};
    std::size_t begin = end;
    while (begin > object && identifier_char(signature[begin - 1])) --begin;
    return signature.substr(begin, end - begin);
}

template <auto Field>
consteval auto name_of() {
    constexpr std::string_view name = name_in_signature(__PRETTY_FUNCTION__);
    static_assert(!name.empty(), "this compiler's __PRETTY_FUNCTION__ is not read by name_in_signature");
    std::array<char, name.size()> chars{};
    std::copy(name.begin(), name.end(), chars.begin());
    return chars;
}

#if defined(__clang__)
#pragma clang diagnostic push
#pragma clang diagnostic ignored "-Wundefined-var-template"  // fake_object is never defined, by design
#endif
template <class T, std::size_t I>
inline constexpr auto field_name_chars = name_of<field_address{&boost::pfr::get<I>(fake_object<T>)}>();
#if defined(__clang__)
#pragma clang diagnostic pop
#endif

}  // namespace detail

// The name of field I of the aggregate T ("spot_direction").
template <class T, std::size_t I>
std::string_view field_name() {
    return {detail::field_name_chars<T, I>.data(), detail::field_name_chars<T, I>.size()};
}

// ---- which bytes of a buffer hold values --------------------------------------------

// The bytes of `record`'s buffer `b` that are compared: all of them, padding
// included (mesh::allocate zeroes it, and kernels compute on it)...
template <class R>
std::size_t bytes_compared(const R&, const host_buffer& b) {
    return b.size();
}
// ...except lit_colors' outputs, whose padding past the last vertex nobody
// writes (output_buffer leaves it as allocated, kernels may scribble on it).
inline std::size_t bytes_compared(const lit_colors& c, const host_buffer& b) {
    return std::min(b.size(), c.vertex_count * lit_colors::bytes_per_vertex(c.format));
}

// ---- the comparison ---------------------------------------------------------------

namespace detail {

template <class T>
struct is_glm_vec : std::false_type {};
template <glm::length_t L, class T, glm::qualifier Q>
struct is_glm_vec<glm::vec<L, T, Q>> : std::true_type {};

template <class T>
struct is_glm_mat : std::false_type {};
template <glm::length_t C, glm::length_t R, class T, glm::qualifier Q>
struct is_glm_mat<glm::mat<C, R, T, Q>> : std::true_type {};

template <class T>
struct is_optional : std::false_type {};
template <class T>
struct is_optional<std::optional<T>> : std::true_type {};

template <class T>
struct is_unique_ptr : std::false_type {};
template <class T, class D>
struct is_unique_ptr<std::unique_ptr<T, D>> : std::true_type {};

// std::chrono's durations and time points: compared by their tick counts.
template <class T>
struct is_chrono : std::false_type {};
template <class R, class P>
struct is_chrono<std::chrono::duration<R, P>> : std::true_type {};
template <class C, class D>
struct is_chrono<std::chrono::time_point<C, D>> : std::true_type {};

template <class T>
auto ticks(const T& t) {
    if constexpr (requires { t.time_since_epoch(); })
        return t.time_since_epoch().count();
    else
        return t.count();
}

// std::vector, std::array, std::span: compared element by element.
template <class T>
concept sequence = requires(const T& t) {
    t.size();
    t[0];
    t.begin();
};

// Records the first difference: "path: what".
inline bool differ(const std::string& path, const std::string& what, std::string& out) {
    out = path.empty() ? what : path + ": " + what;
    return false;
}

template <class F>
std::string float_text(F x) {
    using bits = std::conditional_t<sizeof(F) == 4, std::uint32_t, std::uint64_t>;
    char text[64];
    std::snprintf(text, sizeof text, "%.*g (0x%0*llx)", sizeof(F) == 4 ? 9 : 17, static_cast<double>(x),
                  static_cast<int>(2 * sizeof(F)), static_cast<unsigned long long>(std::bit_cast<bits>(x)));
    return text;
}

inline const char* presence(bool present) { return present ? "present" : "absent"; }

inline bool same_buffer(const host_buffer& a, const host_buffer& b, std::size_t compared, const std::string& path,
                        std::string& out) {
    if (a.size() != b.size()) {
        return differ(path, std::to_string(a.size()) + " vs " + std::to_string(b.size()) + " bytes", out);
    }
    const std::size_t n = std::min(compared, a.size());
    if (n == 0 || std::memcmp(a.data(), b.data(), n) == 0) return true;
    std::size_t first = n, count = 0;
    for (std::size_t i = 0; i < n; ++i) {
        if (a.data()[i] != b.data()[i] && count++ == 0) first = i;
    }
    char bytes[32];
    std::snprintf(bytes, sizeof bytes, "0x%02x vs 0x%02x", static_cast<unsigned>(a.data()[first]),
                  static_cast<unsigned>(b.data()[first]));
    return differ(path,
                  std::to_string(count) + " of " + std::to_string(n) + " bytes differ, the first at byte " +
                      std::to_string(first) + ": " + bytes,
                  out);
}

template <class T>
bool same(const T& a, const T& b, std::string& path, std::string& out);

// `step` appended to the path while `compare` runs.
template <class F>
bool under(std::string& path, std::string_view step, F&& compare) {
    const std::size_t length = path.size();
    path += step;
    const bool result = compare();
    path.resize(length);
    return result;
}

template <class T, class Index>
bool same_elements(const T& a, const T& b, Index n, std::string& path, std::string& out) {
    for (Index i = 0; i < n; ++i) {
        if (!under(path, "[" + std::to_string(i) + "]", [&] { return same(a[i], b[i], path, out); })) return false;
    }
    return true;
}

// Every field of the aggregate R, in order; a buffer as much as R says it holds.
template <class R>
bool same_fields(const R& a, const R& b, std::string& path, std::string& out) {
    static_assert(std::is_aggregate_v<R> && !std::is_polymorphic_v<R>,
                  "record_compare: not an aggregate PFR can read; compare this type explicitly");
    bool result = true;
    boost::pfr::for_each_field(a, [&](const auto& x, auto index) {
        constexpr std::size_t i = decltype(index)::value;
        if (!result) return;
        const auto& y = boost::pfr::get<i>(b);
        const std::string step = (path.empty() ? "" : ".") + std::string(field_name<R, i>());
        result = under(path, step, [&] {
            if constexpr (std::is_same_v<std::remove_cvref_t<decltype(x)>, host_buffer>) {
                return same_buffer(x, y, bytes_compared(a, x), path, out);
            } else {
                return same(x, y, path, out);
            }
        });
    });
    return result;
}

template <class T>
bool same(const T& a, const T& b, std::string& path, std::string& out) {
    if constexpr (std::is_floating_point_v<T>) {
        using bits = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
        return std::bit_cast<bits>(a) == std::bit_cast<bits>(b) ||
               differ(path, float_text(a) + " vs " + float_text(b), out);
    } else if constexpr (std::is_same_v<T, bool>) {
        return a == b || differ(path, std::string(a ? "true" : "false") + " vs " + (b ? "true" : "false"), out);
    } else if constexpr (std::is_enum_v<T>) {
        using U = std::underlying_type_t<T>;
        return a == b ||
               differ(path, "enum " + std::to_string(static_cast<U>(a)) + " vs " + std::to_string(static_cast<U>(b)),
                      out);
    } else if constexpr (std::is_integral_v<T>) {
        return a == b || differ(path, std::to_string(a) + " vs " + std::to_string(b), out);
    } else if constexpr (is_chrono<T>::value) {
        return a == b || differ(path, std::to_string(ticks(a)) + " vs " + std::to_string(ticks(b)) + " ticks", out);
    } else if constexpr (std::is_same_v<T, std::string>) {
        return a == b || differ(path, "\"" + a + "\" vs \"" + b + "\"", out);
    } else if constexpr (is_glm_vec<T>::value || is_glm_mat<T>::value) {
        // glm's types have constructors, so PFR cannot read them: element by element (a matrix's are its columns).
        return same_elements(a, b, T::length(), path, out);
    } else if constexpr (std::is_same_v<T, host_buffer>) {
        return same_buffer(a, b, a.size(), path, out);
    } else if constexpr (is_optional<T>::value || is_unique_ptr<T>::value || std::is_pointer_v<T>) {
        if (static_cast<bool>(a) != static_cast<bool>(b)) {
            return differ(path, std::string(presence(static_cast<bool>(a))) + " vs " + presence(static_cast<bool>(b)),
                          out);
        }
        return !a || same(*a, *b, path, out);
    } else if constexpr (sequence<T>) {
        if (a.size() != b.size()) {
            return differ(path, std::to_string(a.size()) + " vs " + std::to_string(b.size()) + " elements", out);
        }
        return same_elements(a, b, a.size(), path, out);
    } else {
        return same_fields(a, b, path, out);
    }
}

}  // namespace detail

// "" when `a` and `b` are the same bit for bit (floats by their bits: -0 is
// not 0, and NaNs differ by their payloads), else where they first differ and
// how, the path starting at `name`.
template <class T>
std::string difference(const T& a, const T& b, std::string name = {}) {
    std::string out;
    detail::same(a, b, name, out);
    return out;
}

// Calls each(name, a's field, b's field) on every field of the aggregate R in
// order, as difference() visits them, until it returns false; false then.
template <class R, class F>
bool each_field(const R& a, const R& b, F&& each) {
    bool result = true;
    boost::pfr::for_each_field(a, [&](const auto& x, auto index) {
        constexpr std::size_t i = decltype(index)::value;
        if (result) result = each(field_name<R, i>(), x, boost::pfr::get<i>(b));
    });
    return result;
}

}  // namespace fflight::record_compare
