// Reading a parsed JSON document (simdjson's DOM) into typed values, every
// error naming its field's path: what the request, scene-file and response
// decoders share. Private to the codec (core/src).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <utility>

#include <simdjson.h>

#include "fflight/error.hpp"
#include "fflight/scene.hpp"
#include "field_path.hpp"

namespace fflight::codec {

using simdjson::dom::array;
using simdjson::dom::element;
using simdjson::dom::element_type;
using simdjson::dom::object;

// Texts from this size up may take json_bulk's fast path for their arrays.
inline constexpr std::size_t bulk_bytes = 16384;

const char* type_name(element_type t);
[[noreturn]] void wrong_type(const field_path& path, const char* expected, element e);
[[noreturn]] void unknown_field(const field_path& path);

float to_float(double d, const field_path& path);
float read_number(element e, const field_path& path);
bool read_bool(element e, const field_path& path);
std::string_view read_string(element e, const field_path& path);
object read_object(element e, const field_path& path);
array read_array(element e, const field_path& path);

// An array's size (simdjson saturates it at 0xFFFFFF; counted past that).
std::size_t count(array a);

// The bulk arrays: one pass, straight into the padded mesh buffers.
void read_floats(array a, const char* path, float* dst);

template <int N>
glm::vec<N, float> read_vec(element e, const field_path& path) {
    const array a = read_array(e, path);
    const std::size_t n = count(a);
    if (n != N) fail(path.str(), "expected " + std::to_string(N) + " numbers, got " + std::to_string(n));
    glm::vec<N, float> v;
    int i = 0;
    for (element x : a) {
        v[i] = read_number(x, path.at(static_cast<std::size_t>(i)));
        ++i;
    }
    return v;
}

template <class Enum, std::size_t N>
Enum read_enum(element e, const field_path& path, const std::pair<std::string_view, Enum> (&names)[N]) {
    const std::string_view s = read_string(e, path);
    for (const auto& [name, value] : names) {
        if (s == name) return value;
    }
    std::string allowed;
    for (const auto& [name, value] : names) allowed += (allowed.empty() ? "\"" : ", \"") + std::string(name) + "\"";
    fail(path.str(), "\"" + std::string(s) + "\" is not one of " + allowed);
}

// The whole text as a document of this thread's parser (valid until its
// next parse); `padded`: json_padding readable bytes follow the text.
// Throws parse_error.
element parse(std::string_view text, bool padded);

// What json_bulk left of a big text: an object, or false (the caller then
// reads the whole text, which names whatever is wrong).
bool parse_envelope(const std::string& text, element& root, object& o);

}  // namespace fflight::codec
