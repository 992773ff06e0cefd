// LIGHTING.md, "The equation", line by line. Names follow the document:
// V (eye-space vertex), n (eye normal), VP_pli, h_i, att_i, spot_i, f_i.
//
// Computed in double from the float32 inputs and rounded once at the end, so
// that the oracle's own rounding is far below the tolerance it judges others
// by, even where shininess and spot exponents up to 128 amplify rounding.
#include "fflight/reference.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fflight/geometry.hpp"

namespace fflight {
namespace {

using dvec3 = glm::dvec3;
using dvec4 = glm::dvec4;

// u ⊙ v = max(u · v, 0): no light from behind.
double dot_clamped(const dvec3& u, const dvec3& v) { return std::max(glm::dot(u, v), 0.0); }

// a · b, where a zero factor makes the product 0 even when the other one is
// infinite (an unbounded attenuation): a term with a zero factor does not
// touch that channel, and is never NaN.
double times(double a, double b) { return (a == 0.0 || b == 0.0) ? 0.0 : a * b; }
dvec3 times(double a, const dvec3& v) { return {times(a, v.x), times(a, v.y), times(a, v.z)}; }
dvec3 times(const dvec3& u, const dvec3& v) { return {times(u.x, v.x), times(u.y, v.y), times(u.z, v.z)}; }

struct material_d {
    dvec4 emission, ambient, diffuse, specular;
    double shininess;
};

// The material of one face after color material: the vertex color replaces
// the property the mode names.
material_d effective_material(const scene& s, face f, const glm::vec4& vertex_color) {
    const material& m = f == face::front ? s.front : s.back;
    material_d d{dvec4(m.emission), dvec4(m.ambient), dvec4(m.diffuse), dvec4(m.specular), m.shininess};
    if (!s.color_material || !s.color_material->applies_to(f)) return d;
    const dvec4 c(vertex_color);
    switch (s.color_material->mode) {
        case color_material_mode::emission:
            d.emission = c;
            break;
        case color_material_mode::ambient:
            d.ambient = c;
            break;
        case color_material_mode::diffuse:
            d.diffuse = c;
            break;
        case color_material_mode::specular:
            d.specular = c;
            break;
        case color_material_mode::ambient_and_diffuse:
            d.ambient = c;
            d.diffuse = c;
            break;
    }
    return d;
}

struct face_color {
    dvec3 primary{0.0};    // everything but the specular terms (all, with single color)
    dvec3 secondary{0.0};  // the specular terms with separate specular color
};

// c = e_cm + a_cm·a_cs + Σ_i att_i · spot_i · [ a_cm·a_cli + (n ⊙ VP_pli)·d_cm·d_cli
//                                               + f_i·(n ⊙ ĥ_i)^s_rm · s_cm·s_cli ]
// `margin` gets the smallest distance of a decision of the equation (the cone
// test, f_i) to its threshold.
face_color light_face(const scene& s, const material_d& m, const dvec3& V, const dvec3& n, double& margin) {
    const bool separate = s.has_secondary();
    face_color c;
    c.primary = dvec3(m.emission) + dvec3(m.ambient) * dvec3(s.light_model.ambient);
    const dvec3 n_hat = safe_normalize(n);

    for (const light& l : s.lights) {
        const dvec4 P(l.position);

        // VP_pli (unit vector from the vertex to the light) and att_i.
        dvec3 VP;
        double att = 1.0;
        if (P.w != 0.0) {
            const dvec3 to_light = dvec3(P) / P.w - V;
            const double d = std::sqrt(glm::dot(to_light, to_light));  // unnormalized distance
            VP = d > 0.0 ? to_light / d : dvec3(0.0);                  // at the light: VP = 0
            const dvec3 k(l.attenuation);
            const double denominator = k[0] + k[1] * d + k[2] * d * d;
            att = denominator > 0.0 ? 1.0 / denominator : std::numeric_limits<double>::infinity();
        } else {
            VP = safe_normalize(dvec3(P));  // directional: not attenuated
        }

        // spot_i, with x = P_pliV ⊙ ŝ_dli and the cone test on the unclamped cosine.
        double spot = 1.0;
        if (l.spot_cutoff != 180.0f) {
            const dvec3 PV = -VP;  // from the light to the vertex (directional: -P̂)
            const double x = glm::dot(PV, safe_normalize(dvec3(l.spot_direction)));
            const double cutoff = spot_cosine(l.spot_cutoff);
            spot = x >= cutoff ? power(std::max(x, 0.0), l.spot_exponent) : 0.0;
            margin = std::min(margin, std::fabs(x - cutoff));
        }

        // f_i: no highlight on a surface facing away from the light.
        const double n_dot_VP = glm::dot(n, VP);
        const bool f = n_dot_VP > 0.0;
        if (glm::dvec3(l.specular) != dvec3(0.0)) margin = std::min(margin, std::fabs(glm::dot(n_hat, VP)));

        // ĥ_i: Blinn-Phong halfway vector, local or infinite viewer.
        const dvec3 VP_e = s.light_model.local_viewer ? safe_normalize(-V) : dvec3(0, 0, 1);
        const dvec3 h_hat = safe_normalize(VP + VP_e);

        const dvec3 ambient = times(dvec3(m.ambient), dvec3(l.ambient));
        const dvec3 diffuse = times(std::max(n_dot_VP, 0.0), times(dvec3(m.diffuse), dvec3(l.diffuse)));
        const double highlight = f ? power(dot_clamped(n, h_hat), m.shininess) : 0.0;
        const dvec3 specular = times(highlight, times(dvec3(m.specular), dvec3(l.specular)));

        const double att_spot = times(att, spot);
        if (separate) {
            c.primary += times(att_spot, ambient + diffuse);
            c.secondary += times(att_spot, specular);
        } else {
            c.primary += times(att_spot, ambient + diffuse + specular);
        }
    }
    return c;
}

// Rounding to float32, clamping (or not), and the rule that output is never
// NaN: a channel where unbounded terms of both signs met is 0.
float finish(double c, bool clamp) {
    if (std::isnan(c)) c = 0.0;
    if (clamp) c = std::clamp(c, 0.0, 1.0);
    if (std::fabs(c) > std::numeric_limits<float>::max()) {
        return c > 0 ? std::numeric_limits<float>::infinity() : -std::numeric_limits<float>::infinity();
    }
    return static_cast<float>(c);
}

glm::vec4 finish(const dvec3& rgb, double alpha, bool clamp) {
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
    glm::dmat4 modelview;
    glm::dmat3 normal_matrix;  // n_e = n · M⁻¹
    double rescale;            // GL_RESCALE_NORMAL's factor, or 1
};

eye_space make_eye_space(const scene& s) {
    return {glm::dmat4(s.modelview), *normal_matrix(s.modelview), s.rescale_normal ? rescale_factor(s.modelview) : 1.0};
}

vertex_colors light_vertex(const scene& s, const eye_space& eye, const glm::dvec3& position, const glm::dvec3& normal,
                           const glm::vec4& color) {
    // Eye coordinates: V_e = M · V (affine, so divide by its w); n_e = n · M⁻¹,
    // rescaled and normalized only when asked.
    const dvec4 V_h = eye.modelview * dvec4(position, 1.0);
    const dvec3 V = dvec3(V_h) / V_h.w;
    dvec3 n = eye.normal_matrix * normal;
    if (s.rescale_normal) n *= eye.rescale;
    if (s.normalize) n = safe_normalize(n);

    const bool clamp = s.output.clamp;
    vertex_colors out;
    double margin = std::numeric_limits<double>::infinity();

    const material_d front = effective_material(s, face::front, color);
    const face_color f = light_face(s, front, V, n, margin);
    out.front = finish(f.primary, front.diffuse.a, clamp);  // alpha: the diffuse material's
    if (s.has_secondary()) out.front_secondary = finish(f.secondary, 0.0, clamp);

    if (s.has_back()) {
        const material_d back = effective_material(s, face::back, color);
        const face_color b = light_face(s, back, V, -n, margin);
        out.back = finish(b.primary, back.diffuse.a, clamp);
        if (s.has_secondary()) out.back_secondary = finish(b.secondary, 0.0, clamp);
    }
    out.margin = static_cast<float>(std::min(margin, 1.0));
    return out;
}

}  // namespace

vertex_colors reference_light_vertex(const scene& s, const glm::vec3& position, const glm::vec3& normal,
                                     const glm::vec4& color) {
    return light_vertex(s, make_eye_space(s), glm::dvec3(position), glm::dvec3(normal), color);
}

namespace {

// The largest change of any channel between two results, relative above 1.
double change(const vertex_colors& a, const vertex_colors& b) {
    double worst = 0.0;
    const glm::vec4* pa[] = {&a.front, &a.back, &a.front_secondary, &a.back_secondary};
    const glm::vec4* pb[] = {&b.front, &b.back, &b.front_secondary, &b.back_secondary};
    for (int o = 0; o < 4; ++o) {
        for (int k = 0; k < 4; ++k) {
            const double x = (*pa[o])[k], y = (*pb[o])[k];
            if (x == y) continue;
            worst = std::max(worst, std::fabs(x - y) / std::max(1.0, std::fabs(x)));
        }
    }
    return worst;
}

// One unit in the last place of float32, relative.
constexpr double ulp = 1.0 / (1 << 23);

// Within a factor of 30 of float32's overflow, a rounding decides between a
// finite color and infinity.
bool near_overflow(const vertex_colors& c) {
    for (const glm::vec4* v : {&c.front, &c.back, &c.front_secondary, &c.back_secondary}) {
        for (int k = 0; k < 4; ++k) {
            if (std::fabs((*v)[k]) > 1e37f) return true;
        }
    }
    return false;
}

bool is_ill_conditioned(const scene& s, const eye_space& eye, const glm::vec3& p, const glm::vec3& n,
                        const glm::vec4& color, const vertex_colors& c) {
    if (c.margin < discontinuity_margin || near_overflow(c)) return true;
    // One coordinate of the position or the normal at a time, up and down by
    // one ulp (kept in double: an exact change).
    for (int input = 0; input < 2; ++input) {
        for (int axis = 0; axis < 3; ++axis) {
            for (const double sign : {1.0, -1.0}) {
                glm::dvec3 dp(p), dn(n);
                (input == 0 ? dp : dn)[axis] *= 1.0 + sign * ulp;
                if (change(c, light_vertex(s, eye, dp, dn, color)) > conditioning_limit) return true;
            }
        }
    }
    return false;
}

}  // namespace

void reference_light(const job& j, lit_colors& out, std::vector<std::uint8_t>* ill_conditioned) {
    if (ill_conditioned) ill_conditioned->assign(j.mesh.vertex_count, 0);
    reference_light_range(j, out, 0, j.mesh.vertex_count, ill_conditioned);
}

namespace {

// Vertices [first, first + count) of `j`'s mesh under scene `s`.
void light_range(const job& j, const scene& s, lit_colors& out, std::size_t first, std::size_t count,
                 std::vector<std::uint8_t>* ill_conditioned) {
    const eye_space eye = make_eye_space(s);
    const float* P = j.mesh.position_data();
    const float* N = j.mesh.normal_data();
    const float* C = j.mesh.color_data();
    for (std::size_t v = first; v < first + count; ++v) {
        const glm::vec3 position(P[3 * v], P[3 * v + 1], P[3 * v + 2]);
        const glm::vec3 normal(N[3 * v], N[3 * v + 1], N[3 * v + 2]);
        const glm::vec4 color = C ? glm::vec4(C[4 * v], C[4 * v + 1], C[4 * v + 2], C[4 * v + 3]) : glm::vec4(1.0f);
        const vertex_colors c = light_vertex(s, eye, position, normal, color);
        store(c.front, out.format, out.front, v);
        if (s.has_back()) store(c.back, out.format, out.back, v);
        if (s.has_secondary()) store(c.front_secondary, out.format, out.front_secondary, v);
        if (s.has_back() && s.has_secondary()) store(c.back_secondary, out.format, out.back_secondary, v);
        if (ill_conditioned) (*ill_conditioned)[v] = is_ill_conditioned(s, eye, position, normal, color, c);
    }
}

}  // namespace

bool reference_ill_conditioned(const job& j, std::size_t v) {
    const scene* s = &j.scene;
    scene object_scene;
    if (j.is_scene()) {
        const auto o = std::find_if(j.objects.begin(), j.objects.end(), [v](const scene_object& x) {
            return v >= x.first && v < x.first + x.vertex_count;
        });
        if (o == j.objects.end()) return false;
        object_scene = o->scene_of(j.scene);
        s = &object_scene;
    }
    const eye_space eye = make_eye_space(*s);
    const float* P = j.mesh.position_data();
    const float* N = j.mesh.normal_data();
    const float* C = j.mesh.color_data();
    const glm::vec3 position(P[3 * v], P[3 * v + 1], P[3 * v + 2]);
    const glm::vec3 normal(N[3 * v], N[3 * v + 1], N[3 * v + 2]);
    const glm::vec4 color = C ? glm::vec4(C[4 * v], C[4 * v + 1], C[4 * v + 2], C[4 * v + 3]) : glm::vec4(1.0f);
    return is_ill_conditioned(*s, eye, position, normal, color, light_vertex(*s, eye, position, normal, color));
}

void reference_light_range(const job& j, lit_colors& out, std::size_t first, std::size_t count,
                           std::vector<std::uint8_t>* ill_conditioned) {
    if (!j.is_scene()) return light_range(j, j.scene, out, first, count, ill_conditioned);
    // A scene: each object's part of the range under its own scene (the
    // padding between objects is not lit).
    const std::size_t end = first + count;
    for (const scene_object& o : j.objects) {
        const std::size_t a = std::max(first, o.first), b = std::min(end, o.first + o.vertex_count);
        if (a < b) light_range(j, o.scene_of(j.scene), out, a, b - a, ill_conditioned);
    }
}

}  // namespace fflight
