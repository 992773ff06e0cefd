// The number writing of codec_json_write.hpp, and append_json_floats.
#include "codec_json_write.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>

#include "fflight/job_codec.hpp"

namespace fflight {
namespace codec {
namespace {

void append_float(char*& p, float v) {
    if (!std::isfinite(v)) [[unlikely]]
        v = v > 0 ? std::numeric_limits<float>::max() : v < 0 ? -std::numeric_limits<float>::max() : 0.0f;
    if (v == 0.0f && std::signbit(v)) [[unlikely]] {
        // "-0" would read back as the integer 0: keep the sign with a fraction.
        std::memcpy(p, "-0.0", 4);
        p += 4;
        return;
    }
    p = std::to_chars(p, p + 24, v).ptr;
}

}  // namespace

// `count` floats as a JSON array at p; returns the end. At most 16 bytes a
// value. Colors come as RGBA: the text of each lane's last value is kept, and
// a value that repeats its lane's last (alpha, for one, is the same for every
// vertex of most jobs) is copied, not written again.
char* write_json_floats(char* p, const float* values, std::size_t count) {
    struct last_text {
        std::uint32_t bits = 0;  // +0, written "0"
        std::uint8_t length = 1;
        char text[16] = {'0'};
    };
    last_text lanes[4];
    *p++ = '[';
    for (std::size_t i = 0; i < count; ++i) {
        if (i) *p++ = ',';
        std::uint32_t bits;
        std::memcpy(&bits, &values[i], sizeof bits);
        last_text& last = lanes[i & 3];
        if (bits == last.bits) {
            std::memcpy(p, last.text, sizeof last.text);  // the buffer has 16 bytes a value
            p += last.length;
            continue;
        }
        char* const start = p;
        append_float(p, values[i]);
        last.bits = bits;
        last.length = static_cast<std::uint8_t>(p - start);
        std::memcpy(last.text, start, sizeof last.text);  // whole: a call for a length that varies costs more
    }
    *p++ = ']';
    return p;
}

char* write_json_bytes(char* p, const unsigned char* values, std::size_t count) {
    *p++ = '[';
    for (std::size_t i = 0; i < count; ++i) {
        if (i) *p++ = ',';
        p = std::to_chars(p, p + 3, values[i]).ptr;
    }
    *p++ = ']';
    return p;
}

void append_json_bytes(std::string& out, const unsigned char* values, std::size_t count) {
    const std::size_t start = out.size();
    out.resize(start + 2 + count * 4);
    char* p = out.data() + start;
    *p++ = '[';
    for (std::size_t i = 0; i < count; ++i) {
        if (i) *p++ = ',';
        p = std::to_chars(p, p + 3, values[i]).ptr;
    }
    *p++ = ']';
    out.resize(static_cast<std::size_t>(p - out.data()));
}

}  // namespace codec

void append_json_floats(std::string& out, const float* values, std::size_t count) {
    const std::size_t start = out.size();
    out.resize(start + 2 + count * 16);
    char* p = codec::write_json_floats(out.data() + start, values, count);
    out.resize(static_cast<std::size_t>(p - out.data()));
}

}  // namespace fflight
