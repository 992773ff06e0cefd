// LIGHTING.md, "The equation", line by line. Names follow the document:
// V (eye-space vertex), n (eye normal), VP_pli, h_i, att_i, spot_i, f_i.
#include "fflight/reference.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fflight/geometry.hpp"

namespace fflight {
namespace {

// u ⊙ v = max(u · v, 0): no light from behind.
float dot_clamped(const glm::vec3& u, const glm::vec3& v) { return std::max(glm::dot(u, v), 0.0f); }

// a · b where an unbounded attenuation (+inf) meets a zero factor: the term
// does not touch that channel, so the product is 0, never NaN.
float times(float a, float b) { return (a == 0.0f || b == 0.0f) ? 0.0f : a * b; }
glm::vec3 times(float a, const glm::vec3& v) { return {times(a, v.x), times(a, v.y), times(a, v.z)}; }

// The material of one face after color material: the vertex color replaces
// the property the mode names.
material effective_material(const scene& s, face f, const glm::vec4& vertex_color) {
    material m = f == face::front ? s.front : s.back;
    if (!s.color_material || !s.color_material->applies_to(f)) return m;
    switch (s.color_material->mode) {
        case color_material_mode::emission: m.emission = vertex_color; break;
        case color_material_mode::ambient: m.ambient = vertex_color; break;
        case color_material_mode::diffuse: m.diffuse = vertex_color; break;
        case color_material_mode::specular: m.specular = vertex_color; break;
        case color_material_mode::ambient_and_diffuse:
            m.ambient = vertex_color;
            m.diffuse = vertex_color;
            break;
    }
    return m;
}

struct face_color {
    glm::vec3 primary{0.0f};    // everything but the specular terms (all, with single color)
    glm::vec3 secondary{0.0f};  // the specular terms with separate specular color
};

// c = e_cm + a_cm·a_cs + Σ_i att_i · spot_i · [ a_cm·a_cli + (n ⊙ VP_pli)·d_cm·d_cli
//                                               + f_i·(n ⊙ ĥ_i)^s_rm · s_cm·s_cli ]
face_color light_face(const scene& s, const material& m, const glm::vec3& V, const glm::vec3& n) {
    const bool separate = s.has_secondary();
    face_color c;
    c.primary = glm::vec3(m.emission) + glm::vec3(m.ambient) * glm::vec3(s.light_model.ambient);

    for (const light& l : s.lights) {
        // VP_pli (unit vector from the vertex to the light) and att_i.
        glm::vec3 VP;
        float att = 1.0f;
        if (l.position.w != 0.0f) {
            const glm::vec3 to_light = glm::vec3(l.position) / l.position.w - V;
            const float d = std::sqrt(glm::dot(to_light, to_light));  // unnormalized distance
            VP = d > 0.0f ? to_light / d : glm::vec3(0.0f);            // at the light: VP = 0
            const glm::vec3 k = l.attenuation;
            const float denominator = k[0] + k[1] * d + k[2] * d * d;
            att = denominator > 0.0f ? 1.0f / denominator : std::numeric_limits<float>::infinity();
        } else {
            VP = safe_normalize(glm::vec3(l.position));  // directional: not attenuated
        }

        // spot_i, with x = P_pliV ⊙ ŝ_dli and the cone test on the unclamped cosine.
        float spot = 1.0f;
        if (l.spot_cutoff != 180.0f) {
            const glm::vec3 PV = -VP;  // from the light to the vertex (directional: -P̂)
            const float x = glm::dot(PV, safe_normalize(l.spot_direction));
            spot = x >= spot_cosine(l.spot_cutoff) ? power(std::max(x, 0.0f), l.spot_exponent) : 0.0f;
        }

        // f_i: no highlight on a surface facing away from the light.
        const float n_dot_VP = glm::dot(n, VP);
        const bool f = n_dot_VP > 0.0f;

        // ĥ_i: Blinn-Phong halfway vector, local or infinite viewer.
        const glm::vec3 VP_e = s.light_model.local_viewer ? safe_normalize(-V) : glm::vec3(0, 0, 1);
        const glm::vec3 h_hat = safe_normalize(VP + VP_e);

        const glm::vec3 ambient = glm::vec3(m.ambient) * glm::vec3(l.ambient);
        const glm::vec3 diffuse = std::max(n_dot_VP, 0.0f) * glm::vec3(m.diffuse) * glm::vec3(l.diffuse);
        const float highlight = f ? power(dot_clamped(n, h_hat), m.shininess) : 0.0f;
        const glm::vec3 specular = highlight * glm::vec3(m.specular) * glm::vec3(l.specular);

        const float att_spot = times(att, spot);
        if (separate) {
            c.primary += times(att_spot, ambient + diffuse);
            c.secondary += times(att_spot, specular);
        } else {
            c.primary += times(att_spot, ambient + diffuse + specular);
        }
    }
    return c;
}

// Clamping (or not), and the rule that output is never NaN: a channel where
// unbounded terms of both signs met is 0.
float finish(float c, bool clamp) {
    if (std::isnan(c)) c = 0.0f;
    return clamp ? std::clamp(c, 0.0f, 1.0f) : c;
}

glm::vec4 finish(const glm::vec3& rgb, float alpha, bool clamp) {
    return {finish(rgb.r, clamp), finish(rgb.g, clamp), finish(rgb.b, clamp), finish(alpha, clamp)};
}

void store(const glm::vec4& c, color_format format, host_buffer& out, std::size_t vertex) {
    if (format == color_format::float32) {
        float* dst = out.as<float>() + 4 * vertex;
        for (int k = 0; k < 4; ++k) dst[k] = c[k];
    } else {
        unsigned char* dst = out.as<unsigned char>() + 4 * vertex;
        for (int k = 0; k < 4; ++k) dst[k] = to_unorm8(c[k]);
    }
}

// The per-job part of the transform to eye coordinates.
struct eye_space {
    glm::mat4 modelview;
    glm::mat3 normal_matrix;  // n_e = n · M⁻¹
    float rescale;            // GL_RESCALE_NORMAL's factor, or 1
};

eye_space make_eye_space(const scene& s) {
    return {s.modelview, *normal_matrix(s.modelview), s.rescale_normal ? rescale_factor(s.modelview) : 1.0f};
}

vertex_colors light_vertex(const scene& s, const eye_space& eye, const glm::vec3& position,
                           const glm::vec3& normal, const glm::vec4& color) {
    // Eye coordinates: V_e = M · V (affine, so divide by its w); n_e = n · M⁻¹,
    // rescaled and normalized only when asked.
    const glm::vec4 V_h = eye.modelview * glm::vec4(position, 1.0f);
    const glm::vec3 V = glm::vec3(V_h) / V_h.w;
    glm::vec3 n = eye.normal_matrix * normal;
    if (s.rescale_normal) n *= eye.rescale;
    if (s.normalize) n = safe_normalize(n);

    const bool clamp = s.output.clamp;
    vertex_colors out;

    const material front = effective_material(s, face::front, color);
    const face_color f = light_face(s, front, V, n);
    out.front = finish(f.primary, front.diffuse.a, clamp);  // alpha: the diffuse material's
    if (s.has_secondary()) out.front_secondary = finish(f.secondary, 0.0f, clamp);

    if (s.has_back()) {
        const material back = effective_material(s, face::back, color);
        const face_color b = light_face(s, back, V, -n);
        out.back = finish(b.primary, back.diffuse.a, clamp);
        if (s.has_secondary()) out.back_secondary = finish(b.secondary, 0.0f, clamp);
    }
    return out;
}

}  // namespace

vertex_colors reference_light_vertex(const scene& s, const glm::vec3& position,
                                     const glm::vec3& normal, const glm::vec4& color) {
    return light_vertex(s, make_eye_space(s), position, normal, color);
}

void reference_light(const job& j, lit_colors& out) {
    const scene& s = j.scene;
    const eye_space eye = make_eye_space(s);
    const float* P = j.mesh.position_data();
    const float* N = j.mesh.normal_data();
    const float* C = j.mesh.color_data();
    for (std::size_t v = 0; v < j.mesh.vertex_count; ++v) {
        const glm::vec3 position(P[3 * v], P[3 * v + 1], P[3 * v + 2]);
        const glm::vec3 normal(N[3 * v], N[3 * v + 1], N[3 * v + 2]);
        const glm::vec4 color = C ? glm::vec4(C[4 * v], C[4 * v + 1], C[4 * v + 2], C[4 * v + 3])
                                  : glm::vec4(1.0f);
        const vertex_colors c = light_vertex(s, eye, position, normal, color);
        store(c.front, out.format, out.front, v);
        if (s.has_back()) store(c.back, out.format, out.back, v);
        if (s.has_secondary()) store(c.front_secondary, out.format, out.front_secondary, v);
        if (s.has_back() && s.has_secondary()) store(c.back_secondary, out.format, out.back_secondary, v);
    }
}

}  // namespace fflight
