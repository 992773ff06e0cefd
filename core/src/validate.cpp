// The rules of LIGHTING.md's "Decisions" section that make state invalid.
#include "fflight/validate.hpp"

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string_view>

#include "fflight/error.hpp"
#include "fflight/geometry.hpp"

namespace fflight {

std::string format_number(double value) {
    if (std::isnan(value)) return "NaN";
    if (std::isinf(value)) return value > 0 ? "infinity" : "-infinity";
    char buf[32];
    auto r = std::to_chars(buf, buf + sizeof buf, value);
    return std::string(buf, r.ptr);
}

std::string format_number(float value) {
    if (!std::isfinite(value)) return format_number(static_cast<double>(value));
    char buf[32];
    auto r = std::to_chars(buf, buf + sizeof buf, value);
    return std::string(buf, r.ptr);
}

namespace {

// `path.field`, spelt out only for an error: a valid scene builds no strings.
std::string join(std::string_view path, std::string_view field) {
    std::string s(path);
    if (!field.empty()) (s += '.') += field;
    return s;
}

void check_finite(float v, std::string_view path, std::string_view field = {}) {
    if (!std::isfinite(v)) fail(join(path, field), format_number(v) + " is not a finite number");
}

template <int N>
void check_finite(const glm::vec<N, float>& v, std::string_view path, std::string_view field = {}) {
    for (int i = 0; i < N; ++i) {
        if (!std::isfinite(v[i])) {
            fail(join(path, field),
                 "component " + std::to_string(i) + " is " + format_number(v[i]) + ", not a finite number");
        }
    }
}

void check_exponent(float v, std::string_view path, std::string_view field) {
    check_finite(v, path, field);
    if (v < 0.0f || v > 128.0f) fail(join(path, field), format_number(v) + " is outside [0,128]");
}

void validate_material(const material& m, std::string_view path) {
    check_finite(m.emission, path, "emission");
    check_finite(m.ambient, path, "ambient");
    check_finite(m.diffuse, path, "diffuse");
    check_finite(m.specular, path, "specular");
    check_exponent(m.shininess, path, "shininess");
}

void validate_light(const light& l, std::string_view path) {
    check_finite(l.ambient, path, "ambient");
    check_finite(l.diffuse, path, "diffuse");
    check_finite(l.specular, path, "specular");
    check_finite(l.position, path, "position");
    check_finite(l.spot_direction, path, "spot_direction");
    check_exponent(l.spot_exponent, path, "spot_exponent");
    check_finite(l.spot_cutoff, path, "spot_cutoff");
    if (l.spot_cutoff != 180.0f && (l.spot_cutoff < 0.0f || l.spot_cutoff > 90.0f)) {
        fail(join(path, "spot_cutoff"), format_number(l.spot_cutoff) + " is outside [0,90] and is not 180");
    }
    check_finite(l.attenuation, path, "attenuation");
    for (int i = 0; i < 3; ++i) {
        if (l.attenuation[i] < 0.0f) {
            fail(join(path, "attenuation"),
                 "coefficient " + std::to_string(i) + " is " + format_number(l.attenuation[i]) + ", below 0");
        }
    }
    if (l.attenuation == glm::vec3(0.0f)) {
        fail(join(path, "attenuation"), "all three coefficients are 0: the light is infinite everywhere");
    }
}

void validate_modelview(const glm::mat4& m) {
    for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 4; ++r) {
            if (!std::isfinite(m[c][r])) {
                fail("modelview", "element " + std::to_string(c * 4 + r) + " is " + format_number(m[c][r]) +
                                      ", not a finite number");
            }
        }
    }
    if (m[0][3] != 0.0f || m[1][3] != 0.0f || m[2][3] != 0.0f || m[3][3] == 0.0f) {
        fail("modelview",
             "the last row (elements 3, 7, 11, 15) must be 0, 0, 0, w with w != 0: projective "
             "modelviews are not supported");
    }
    if (!normal_matrix(m)) {
        fail("modelview", "the upper-left 3x3 is not invertible, so normals cannot be transformed");
    }
}

}  // namespace

void validate_finite(std::span<const float> values, const std::string& field) {
    // A branch-free pass first, the common case being all finite. A float is
    // not finite when its bits without the sign are at least infinity's
    // (0x7f800000), which is when adding 0x00800000 to them sets bit 31: an
    // and, an add and an or per value, four at a time in an SSE2-sized vector
    // (the compiler's own vectorizer leaves the plain loop scalar at -O2).
    using lanes = std::uint32_t __attribute__((vector_size(16)));
    static_assert(sizeof(lanes) == 4 * sizeof(float));
    constexpr std::uint32_t magnitude = 0x7fffffffu, carry = 0x00800000u;
    lanes seen = {};
    std::size_t i = 0;
    for (; i + 4 <= values.size(); i += 4) {
        lanes x;
        std::memcpy(&x, values.data() + i, sizeof x);
        seen |= (x & magnitude) + carry;
    }
    std::uint32_t part[4];
    std::memcpy(part, &seen, sizeof part);
    std::uint32_t any = part[0] | part[1] | part[2] | part[3];
    for (; i < values.size(); ++i) any |= (std::bit_cast<std::uint32_t>(values[i]) & magnitude) + carry;
    if ((any & 0x80000000u) == 0) return;
    for (std::size_t k = 0; k < values.size(); ++k) {
        if (!std::isfinite(values[k])) {
            fail(field + "[" + std::to_string(k) + "]", format_number(values[k]) + " is not a finite number");
        }
    }
}

void validate(const scene& s) {
    validate_modelview(s.modelview);
    validate_material(s.front, "material.front");
    validate_material(s.back, "material.back");
    for (std::size_t i = 0; i < s.lights.size(); ++i) {
        validate_light(s.lights[i], "lights[" + std::to_string(i) + "]");
    }
    check_finite(s.light_model.ambient, "light_model.ambient");
    if (s.output.format == color_format::unorm8 && !s.output.clamp) {
        fail("output.format", "unorm8 colors need clamped output (output.clamp true)");
    }
}

namespace {

// Object `k` of a scene job: its state and its vertices, with errors named
// `objects[k].…` (the rest of the path as a single job's).
void validate_object(const job& j, std::size_t k) {
    const scene_object& o = j.objects[k];
    try {
        validate(o.scene_of(j.scene, false));
        if (o.color_material && !o.has_colors) fail("mesh.colors", "required when color_material is present");
        if (!o.color_material && o.has_colors) {
            fail("mesh.colors", "given without color_material, which is the only thing that uses them");
        }
        validate_finite({j.mesh.position_data() + 3 * o.first, 3 * o.vertex_count}, "mesh.positions");
        validate_finite({j.mesh.normal_data() + 3 * o.first, 3 * o.vertex_count}, "mesh.normals");
        if (o.has_colors) validate_finite({j.mesh.color_data() + 4 * o.first, 4 * o.vertex_count}, "mesh.colors");
    } catch (const error& e) {
        throw error(e.code(), "objects[" + std::to_string(k) + "]." + e.field(), e.what());
    }
}

}  // namespace

void validate(const job& j) {
    validate(j.scene);
    if (j.is_scene()) {
        for (std::size_t k = 0; k < j.objects.size(); ++k) validate_object(j, k);
        return;
    }
    const std::size_t n = j.mesh.vertex_count;
    if (j.scene.color_material && !j.mesh.has_colors) {
        fail("mesh.colors", "required when color_material is present");
    }
    if (!j.scene.color_material && j.mesh.has_colors) {
        fail("mesh.colors", "given without color_material, which is the only thing that uses them");
    }
    validate_finite({j.mesh.position_data(), 3 * n}, "mesh.positions");
    validate_finite({j.mesh.normal_data(), 3 * n}, "mesh.normals");
    if (j.mesh.has_colors) validate_finite({j.mesh.color_data(), 4 * n}, "mesh.colors");
}

}  // namespace fflight
