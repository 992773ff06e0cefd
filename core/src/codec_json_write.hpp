// Writing JSON numbers: arrays of floats (shortest round-trip text) and of
// bytes into a buffer sized by the caller, shared by the response and the
// request encoders. Private to the codec (core/src).
#pragma once

#include <cstddef>
#include <cstring>
#include <span>
#include <string>
#include <string_view>

#include "fflight/host_buffer.hpp"

namespace fflight::codec {

// `count` floats as a JSON array at p; returns the end. At most 16 bytes a
// value; ±FLT_MAX for infinities, "-0.0" for -0.
char* write_json_floats(char* p, const float* values, std::size_t count);

// `count` bytes as a JSON array of integers at p; at most 4 bytes a value.
char* write_json_bytes(char* p, const unsigned char* values, std::size_t count);

// The same appended to a string.
void append_json_bytes(std::string& out, const unsigned char* values, std::size_t count);

inline char* write_text(char* p, std::string_view text) {
    std::memcpy(p, text.data(), text.size());
    return p + text.size();
}

inline std::span<const std::byte> bytes_of(const host_buffer& b, std::size_t n) { return {b.data(), n}; }

}  // namespace fflight::codec
