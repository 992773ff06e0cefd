// The typed reading of codec_json_read.hpp, and the thread's parser.
#include "codec_json_read.hpp"

#include <cmath>

#include "fflight/job_codec.hpp"
#include "fflight/validate.hpp"

namespace fflight::codec {

static_assert(json_padding >= simdjson::SIMDJSON_PADDING);

const char* type_name(element_type t) {
    switch (t) {
        case element_type::ARRAY:
            return "an array";
        case element_type::OBJECT:
            return "an object";
        case element_type::INT64:
        case element_type::UINT64:
        case element_type::DOUBLE:
            return "a number";
        case element_type::STRING:
            return "a string";
        case element_type::BOOL:
            return "true or false";
        case element_type::NULL_VALUE:
            return "null";
    }
    return "something else";
}

[[noreturn]] void wrong_type(const field_path& path, const char* expected, element e) {
    fail(path.str(), std::string("expected ") + expected + ", got " + type_name(e.type()));
}

[[noreturn]] void unknown_field(const field_path& path) {
    fail(path.str(), "unknown field (a typo would otherwise silently become a default)");
}

float to_float(double d, const field_path& path) {
    const float f = static_cast<float>(d);
    if (!std::isfinite(f)) fail(path.str(), format_number(d) + " is beyond float32's finite range");
    return f;
}

float read_number(element e, const field_path& path) {
    double d;
    if (e.get_double().get(d)) wrong_type(path, "a number", e);
    return to_float(d, path);
}

bool read_bool(element e, const field_path& path) {
    bool b;
    if (e.get_bool().get(b)) wrong_type(path, "true or false", e);
    return b;
}

std::string_view read_string(element e, const field_path& path) {
    std::string_view s;
    if (e.get_string().get(s)) wrong_type(path, "a string", e);
    return s;
}

object read_object(element e, const field_path& path) {
    object o;
    if (e.get_object().get(o)) wrong_type(path, "an object", e);
    return o;
}

array read_array(element e, const field_path& path) {
    array a;
    if (e.get_array().get(a)) wrong_type(path, "an array", e);
    return a;
}

std::size_t count(array a) {
    std::size_t n = a.size();
    if (n == 0xFFFFFF) {
        n = 0;
        for ([[maybe_unused]] element v : a) ++n;
    }
    return n;
}

void read_floats(array a, const char* path, float* dst) {
    std::size_t i = 0;
    for (element v : a) {
        double d;
        if (v.get_double().get(d)) [[unlikely]]
            wrong_type(field_path(path).at(i), "a number", v);
        const float f = static_cast<float>(d);
        if (!std::isfinite(f)) [[unlikely]]
            fail(field_path(path).at(i).str(), format_number(d) + " is beyond float32's finite range");
        dst[i++] = f;
    }
}

namespace {

// The parser keeps its buffers between messages (they are about twice the
// document: fresh, they cost more to touch than the parse itself); one grown
// past 1 GiB, beyond the server's default message limit, is let go.
simdjson::dom::parser& thread_parser() {
    thread_local simdjson::dom::parser parser;
    constexpr std::size_t keep = std::size_t{1} << 30;
    if (parser.capacity() > keep) parser = simdjson::dom::parser();
    return parser;
}

}  // namespace

element parse(std::string_view text, bool padded) {
    element root;
    const auto err = thread_parser().parse(text.data(), text.size(), !padded).get(root);
    if (err) {
        std::string what = simdjson::error_message(err);
        if (err == simdjson::NUMBER_ERROR) {
            what += " (beyond double's range, or an integer literal beyond 64 bits: write it with an exponent)";
        }
        throw error(error_code::parse_error, "", "invalid JSON: " + what);
    }
    return root;
}

bool parse_envelope(const std::string& text, element& root, object& o) {
    return !thread_parser().parse(text).get(root) && !root.get_object().get(o);
}

}  // namespace fflight::codec
