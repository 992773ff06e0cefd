// What the codec's tests share: values that survive a careless round trip
// only by luck, jobs and answers built of them, their checks as whole records
// compared bit for bit, the errors' checks, and binary frames taken apart.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cfloat>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fflight/binary_frame.hpp"
#include "fflight/job_codec.hpp"
#include "fflight/json_bulk.hpp"
#include "fflight/reference.hpp"
#include "record_compare.hpp"
#include "test_support.hpp"

namespace fflight::codec_test {

using Catch::Matchers::Contains;

// Values that survive a careless text round trip only by luck.
inline const float tricky[] = {0.1f,     1e-30f,      -0.0f,       3.4e38f,     -3.4e38f, FLT_MAX,
                               -FLT_MAX, 1.0f / 3.0f, 1.4e-45f,    1e-40f,      FLT_MIN,  0.0f,
                               -1.5f,    16777217.0f, 2.71828182f, 123456.789f, -7e-20f,  0.999999940f};
inline constexpr std::size_t tricky_count = sizeof tricky / sizeof tricky[0];

inline float tricky_at(std::size_t i) { return tricky[i % tricky_count]; }

inline bool same_bits(float a, float b) { return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b); }

// Records compared whole and bit for bit (record_compare.hpp): every field,
// also one added later, and the first difference named.
template <class T>
void check_same_record(const T& a, const T& b) {
    const std::string d = record_compare::difference(a, b);
    INFO("first difference: " << d);
    CHECK(d.empty());
}

inline void check_same_scene(const scene& a, const scene& b) { check_same_record(a, b); }
// The vertex arrays with their padding, and has_colors.
inline void check_same_mesh(const mesh& a, const mesh& b) { check_same_record(a, b); }

// A valid scene with no field at its default, and awkward floats.
inline scene busy_scene() {
    scene s;
    s.modelview = glm::mat4(0.1f, 1e-30f, -0.0f, 0.0f,        // column 0
                            0.0f, 3.4e3f, 1.0f / 3.0f, 0.0f,  // column 1
                            -2.5f, 0.0f, 0.7071f, 0.0f,       // column 2
                            1e-20f, -3.4e38f, 42.0f, 1.0f);   // column 3
    s.normalize = true;
    s.rescale_normal = true;
    s.front = {{0.1f, 1e-30f, -0.0f, 1.0f},
               {3.4e38f, 0.2f, 0.3f, 0.4f},
               {0.5f, 0.6f, 0.7f, 0.8f},
               {0.9f, 1.0f, 1.4e-45f, 0.123456789f},
               0.1f};
    s.back = {{0.01f, 0.02f, 0.03f, 0.04f}, {1, 1, 1, 1}, {0.2f, 0.9f, 0.3f, 1}, {1e-10f, 0, 0, 1}, 127.99999f};
    for (std::size_t i = 0; i < 3; ++i) {
        light l = light::gl_default(i);
        const float f = static_cast<float>(i);
        l.ambient = {0.1f * f, 1e-30f, -0.0f, 1.0f};
        l.diffuse = {0.3f, 0.6f + f, 0.9f, 1.0f};
        l.specular = {3.4e38f, 0.0f, 0.5f, 0.25f};
        l.position = {1.0f + f, -2.0f, 0.1f, i == 1 ? 0.0f : 1.0f};
        l.spot_direction = {0.1f, -0.0f, -1.0f};
        l.spot_exponent = 0.1f + f;
        l.spot_cutoff = i == 0 ? 180.0f : i == 1 ? 90.0f : 12.345f;
        l.attenuation = {0.1f, 1e-30f, i == 2 ? 0.0f : 0.3f};
        s.lights.push_back(l);
    }
    s.light_model.ambient = {0.05f, 0.1f, 0.15f, 0.999999940f};
    s.light_model.local_viewer = true;
    s.light_model.two_side = true;
    s.light_model.color_control = color_control::separate_specular_color;
    s.color_material = color_material{face::back, color_material_mode::specular};
    s.output.clamp = true;
    s.output.format = color_format::unorm8;
    return s;
}

inline job make_job(const scene& s, std::size_t vertices) {
    job j;
    j.scene = s;
    j.mesh = mesh::allocate(vertices, s.color_material.has_value());
    for (std::size_t i = 0; i < 3 * vertices; ++i) {
        j.mesh.position_data()[i] = tricky_at(i);
        j.mesh.normal_data()[i] = tricky_at(i + 5);
    }
    if (s.color_material) {
        for (std::size_t i = 0; i < 4 * vertices; ++i) j.mesh.color_data()[i] = tricky_at(i + 11);
    }
    return j;
}

inline request decode(std::string_view text, const decode_limits& limits = {}) {
    std::string id = "null";
    return decode_json_request(text, false, limits, id);
}

template <class F>
std::optional<error> error_of(F&& f) {
    try {
        f();
    } catch (const error& e) {
        return e;
    }
    return std::nullopt;
}

#define CHECK_ERROR(expr, code_, field_, contains_)                            \
    do {                                                                       \
        const std::optional<error> e_ = error_of([&] { (void)(expr); });       \
        INFO(#expr);                                                           \
        REQUIRE(e_.has_value());                                               \
        INFO("message: " << e_->what());                                       \
        CHECK(to_string(e_->code()) == to_string(code_));                      \
        CHECK(e_->field() == std::string(field_));                             \
        CHECK_THAT(std::string(e_->what()), Contains(std::string(contains_))); \
    } while (0)

// ---- binary frames ---------------------------------------------------------

struct parsed_frame {
    binary::header header;
    std::vector<binary::section> sections;
    std::string envelope;
};

inline parsed_frame parse_head(const std::string& head) {
    REQUIRE(head.size() >= binary::header_bytes);
    parsed_frame f;
    const auto* bytes = reinterpret_cast<const unsigned char*>(head.data());
    f.header = binary::parse_header(std::span<const unsigned char, binary::header_bytes>(bytes, binary::header_bytes));
    const std::size_t table = f.header.section_count * binary::section_entry_bytes;
    REQUIRE(head.size() == binary::header_bytes + table + f.header.envelope_bytes);
    f.sections = binary::parse_sections(std::span<const unsigned char>(bytes + binary::header_bytes, table),
                                        f.header.section_count);
    f.envelope = head.substr(binary::header_bytes + table);
    return f;
}

// A 16-byte header with the given fields.
inline std::array<unsigned char, binary::header_bytes> header_bytes(const char* magic, std::uint16_t version,
                                                                    std::uint16_t sections, std::uint32_t envelope,
                                                                    std::uint32_t flags) {
    std::array<unsigned char, binary::header_bytes> h{};
    std::memcpy(h.data(), magic, 4);
    h[4] = static_cast<unsigned char>(version & 0xff);
    h[5] = static_cast<unsigned char>(version >> 8);
    h[6] = static_cast<unsigned char>(sections & 0xff);
    h[7] = static_cast<unsigned char>(sections >> 8);
    for (int i = 0; i < 4; ++i) {
        h[8 + i] = static_cast<unsigned char>(envelope >> (8 * i));
        h[12 + i] = static_cast<unsigned char>(flags >> (8 * i));
    }
    return h;
}

inline binary::header parse(const std::array<unsigned char, binary::header_bytes>& h) {
    return binary::parse_header(std::span<const unsigned char, binary::header_bytes>(h));
}

// What a server does with a binary request: check the table, receive the
// sections into a mesh, decode the envelope.
inline request receive_binary(const binary_message& m, const decode_limits& limits = {}) {
    const parsed_frame f = parse_head(m.head);
    const binary_layout layout = check_binary_request(f.sections, limits);
    mesh received = mesh::allocate(layout.vertices, layout.colors);
    REQUIRE(m.sections.size() == f.sections.size());
    for (std::size_t i = 0; i < f.sections.size(); ++i) {
        REQUIRE(m.sections[i].size() == f.sections[i].bytes);
        std::byte* dst = f.sections[i].kind == binary::section_kind::positions ? received.positions.data()
                         : f.sections[i].kind == binary::section_kind::normals ? received.normals.data()
                                                                               : received.colors.data();
        if (!m.sections[i].empty()) std::memcpy(dst, m.sections[i].data(), m.sections[i].size());
    }
    std::string id = "null";
    return decode_binary_request(f.envelope, std::move(received), limits, id);
}

inline binary::section sec(binary::section_kind k, std::uint64_t bytes,
                           binary::section_format f = binary::section_format::float32) {
    return {k, f, bytes};
}

// ---- responses --------------------------------------------------------------

inline response light_response(const scene& s, std::size_t vertices) {
    response r;
    r.id = "\"r-1\"";
    r.op = op_kind::light;
    r.vertices = vertices;
    r.stats = {12, 85, 3, "opencl:some device"};
    lit_colors c = lit_colors::allocate(s, vertices);
    host_buffer* outs[] = {&c.front, &c.back, &c.front_secondary, &c.back_secondary};
    for (std::size_t k = 0; k < 4; ++k) {
        if (outs[k]->empty()) continue;
        for (std::size_t i = 0; i < 4 * vertices; ++i) {
            if (c.format == color_format::float32) {
                outs[k]->as<float>()[i] = tricky_at(i + 3 * k);
            } else {
                outs[k]->as<unsigned char>()[i] = static_cast<unsigned char>((i * 37 + k * 101) % 256);
            }
        }
    }
    r.colors = std::move(c);
    return r;
}

// The outputs' vertices (their padding is not written: record_compare's bytes_compared).
inline void check_same_colors(const lit_colors& a, const lit_colors& b) { check_same_record(a, b); }

}  // namespace fflight::codec_test
