#include "fflight/kernel_records.hpp"

#include <bit>
#include <cmath>
#include <cstdint>

#include "fflight/geometry.hpp"
#include "layout.h"

namespace fflight {
namespace {

float bits(std::int32_t v) { return std::bit_cast<float>(v); }

// Below this k0 the attenuation 1/(k0 + k1·d + k2·d²) may overflow to +inf,
// and the kernel must use its guarded products (LIGHTING.md: an attenuation
// denominator that reaches 0 makes the contribution unbounded).
constexpr float unbounded_k0 = 1e-30f;

bool is_positional(const light& l) { return l.position.w != 0.0f; }
bool is_attenuated(const light& l) { return l.attenuation != glm::vec3(1.0f, 0.0f, 0.0f); }

int light_flags(const light& l) {
    int f = 0;
    if (is_positional(l)) {
        f |= FFL_LIGHT_POSITIONAL;
        if (l.spot_cutoff != 180.0f) f |= FFL_LIGHT_SPOT;
        if (is_attenuated(l)) f |= FFL_LIGHT_ATTENUATED;
        if (l.attenuation[0] < unbounded_k0) f |= FFL_LIGHT_UNBOUNDED;
    }
    if (glm::vec3(l.specular) != glm::vec3(0.0f)) f |= FFL_LIGHT_SPECULAR;
    return f;
}

// Per-light constants, derived in double and rounded once.
void append_light(std::vector<glm::vec4>& out, const light& l) {
    const std::size_t base = out.size();
    out.resize(base + FFL_LIGHT_FLOAT4S, glm::vec4(0.0f));
    glm::vec4* L = out.data() + base;
    const glm::vec3 s_hat(safe_normalize(glm::dvec3(l.spot_direction)));
    const double s2 = glm::dot(glm::dvec3(s_hat), glm::dvec3(s_hat));
    L[FFL_L_SPOT] = glm::vec4(s_hat, static_cast<float>(spot_cosine(l.spot_cutoff)));
    L[FFL_L_SPOT_NORM] = glm::vec4(s2 > 0.0 ? static_cast<float>(1.0 / s2) : 0.0f, 0.0f, 0.0f, 0.0f);
    L[FFL_L_PARAMS] = glm::vec4(l.spot_exponent, l.attenuation);
    L[FFL_L_AMBIENT] = glm::vec4(glm::vec3(l.ambient), 1.0f);
    L[FFL_L_DIFFUSE] = glm::vec4(glm::vec3(l.diffuse), 0.0f);
    L[FFL_L_SPECULAR] = glm::vec4(glm::vec3(l.specular), 0.0f);
    const float flags = bits(light_flags(l));
    const glm::dvec4 P(l.position);
    if (is_positional(l)) {
        L[FFL_L_POSITION] = glm::vec4(glm::vec3(glm::dvec3(P) / P.w), flags);
    } else {
        // Directional: VP, the spot factor and (infinite viewer) ĥ are the
        // same for every vertex.
        const glm::dvec3 VP = safe_normalize(glm::dvec3(P));
        L[FFL_L_POSITION] = glm::vec4(glm::vec3(VP), flags);
        double spot = 1.0;
        if (l.spot_cutoff != 180.0f) {
            const double x = glm::dot(-VP, safe_normalize(glm::dvec3(l.spot_direction)));
            spot = x >= spot_cosine(l.spot_cutoff) ? power(std::max(x, 0.0), l.spot_exponent) : 0.0;
        }
        L[FFL_L_AMBIENT].w = static_cast<float>(spot);
        const glm::vec3 h_hat(safe_normalize(VP + glm::dvec3(0.0, 0.0, 1.0)));
        const double h2 = glm::dot(glm::dvec3(h_hat), glm::dvec3(h_hat));
        L[FFL_L_HALFWAY] = glm::vec4(h_hat, h2 > 0.0 ? static_cast<float>(1.0 / h2) : 0.0f);
    }
}

void put_material(glm::vec4* at, const material& m) {
    at[0] = m.emission;
    at[1] = m.ambient;
    at[2] = m.diffuse;
    at[3] = m.specular;
}

int color_material_code(color_material_mode m) {
    switch (m) {
        case color_material_mode::emission:
            return FFL_CM_EMISSION;
        case color_material_mode::ambient:
            return FFL_CM_AMBIENT;
        case color_material_mode::diffuse:
            return FFL_CM_DIFFUSE;
        case color_material_mode::specular:
            return FFL_CM_SPECULAR;
        case color_material_mode::ambient_and_diffuse:
            return FFL_CM_AMBIENT_AND_DIFFUSE;
    }
    return FFL_CM_EMISSION;
}

}  // namespace

unsigned kernel_features(const scene& s) {
    unsigned f = 0;
    if (s.light_model.two_side) f |= FFL_FEATURE_TWO_SIDE;
    if (s.has_secondary()) f |= FFL_FEATURE_SEPARATE_SPECULAR;
    if (s.light_model.local_viewer) f |= FFL_FEATURE_LOCAL_VIEWER;
    if (s.color_material) f |= FFL_FEATURE_COLOR_MATERIAL;
    // GL's default: eye coordinates are the object's, exactly (what the
    // transform computes for the identity, without computing it).
    if (s.modelview != glm::mat4(1.0f)) f |= FFL_FEATURE_MODELVIEW;
    for (const light& l : s.lights) {
        const int lf = light_flags(l);
        if (lf & FFL_LIGHT_SPOT) f |= FFL_FEATURE_SPOT;
        if (lf & FFL_LIGHT_ATTENUATED) f |= FFL_FEATURE_ATTENUATION;
        if (lf & FFL_LIGHT_UNBOUNDED) f |= FFL_FEATURE_UNBOUNDED;
    }
    return f;
}

namespace {

// One more record's exponent into what the records share.
void share_exponent(int& common, float e) {
    if (common == kernel_records::exponent_mixed) return;
    const bool integer = e == std::rint(e) && e >= 0.0f && e <= 128.0f;
    const int value = integer ? static_cast<int>(e) : kernel_records::exponent_mixed;
    if (common == kernel_records::exponent_unused) {
        common = value;
    } else if (common != value) {
        common = kernel_records::exponent_mixed;
    }
}

}  // namespace

void kernel_records::note_lights(const scene& s) {
    for (const light& l : s.lights) {
        const int lf = light_flags(l);  // the kernel reads e only for positional spotlights
        if ((lf & FFL_LIGHT_SPOT) && (lf & FFL_LIGHT_POSITIONAL)) share_exponent(spot_exponent, l.spot_exponent);
    }
}

void kernel_records::append(const scene& s) {
    const std::size_t first_light = lights.size() / FFL_LIGHT_FLOAT4S;
    for (const light& l : s.lights) append_light(lights, l);
    note_lights(s);
    append_record(s, first_light, s.lights.size());  // its features, the lights' included
}

std::size_t kernel_records::append_lights(const scene& shared) {
    const std::size_t first_light = lights.size() / FFL_LIGHT_FLOAT4S;
    for (const light& l : shared.lights) append_light(lights, l);
    note_lights(shared);
    features |= kernel_features(shared);  // the lights' (the objects' records carry none)
    return first_light;
}

void kernel_records::append_object(const scene& shared, const scene_object& o, std::size_t first_light) {
    append_record(o.scene_of(shared, false), first_light, shared.lights.size());
}

void kernel_records::append_record(const scene& s, std::size_t first_light, std::size_t light_count) {
    const std::size_t base = jobs.size();
    jobs.resize(base + FFL_JOB_FLOAT4S, glm::vec4(0.0f));
    glm::vec4* J = jobs.data() + base;

    // Rows of the affine modelview, divided by its w so V = M·V_object / w.
    const glm::dmat4 M(s.modelview);
    for (int r = 0; r < 3; ++r) {
        J[FFL_J_MODELVIEW + r] = glm::vec4(glm::dvec4(M[0][r], M[1][r], M[2][r], M[3][r]) / M[3][3]);
    }
    // Rows of the normal matrix, GL_RESCALE_NORMAL's factor folded in.
    glm::dmat3 N = *normal_matrix(s.modelview);
    if (s.rescale_normal) N *= rescale_factor(s.modelview);
    for (int r = 0; r < 3; ++r) {
        const glm::dvec4 row(N[0][r], N[1][r], N[2][r], 0.0);
        J[FFL_J_NORMAL + r] = glm::vec4(row);
        J[FFL_J_NORMAL_LO + r] = glm::vec4(row - glm::dvec4(J[FFL_J_NORMAL + r]));
    }

    J[FFL_J_SCENE_AMBIENT] = s.light_model.ambient;
    put_material(J + FFL_J_FRONT, s.front);
    put_material(J + FFL_J_BACK, s.back);
    J[FFL_J_SHININESS] = glm::vec4(s.front.shininess, s.back.shininess, 0.0f, 0.0f);
    share_exponent(shininess_front, s.front.shininess);
    if (s.light_model.two_side) share_exponent(shininess_back, s.back.shininess);

    int flags = 0;
    if (s.light_model.two_side) flags |= FFL_JOB_TWO_SIDE;
    if (s.has_secondary()) flags |= FFL_JOB_SEPARATE_SPECULAR;
    if (s.light_model.local_viewer) flags |= FFL_JOB_LOCAL_VIEWER;
    if (s.normalize) flags |= FFL_JOB_NORMALIZE;
    if (s.output.clamp) flags |= FFL_JOB_CLAMP;
    int cm_mode = 0;
    if (s.color_material) {
        if (s.color_material->applies_to(face::front)) flags |= FFL_JOB_CM_FRONT;
        if (s.color_material->applies_to(face::back)) flags |= FFL_JOB_CM_BACK;
        cm_mode = color_material_code(s.color_material->mode);
    }
    J[FFL_J_CONTROL] = glm::vec4(bits(flags), bits(static_cast<std::int32_t>(first_light)),
                                 bits(static_cast<std::int32_t>(light_count)), bits(cm_mode));
    features |= kernel_features(s);
}

std::size_t kernel_records::job_count() const { return jobs.size() / FFL_JOB_FLOAT4S; }

void kernel_records::clear() {
    jobs.clear();
    lights.clear();
    features = 0;
    spot_exponent = shininess_front = shininess_back = exponent_unused;
}

}  // namespace fflight
