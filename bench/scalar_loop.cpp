#include "scalar_loop.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace fflight::bench {

namespace {

// What one light contributes that does not depend on the vertex.
struct light_terms {
    glm::vec3 position;        // xyz of P_pli (a direction when !positional)
    bool positional = false;   // P_pli.w != 0
    glm::vec3 direction;       // for a directional light: normalize(P_pli.xyz)
    glm::vec3 spot_direction;  // normalized s_dli
    bool spot = false;         // cutoff != 180
    float spot_cos = -1.0f;    // cos(c_rli), exactly 0 at 90°
    float spot_exponent = 0.0f;
    glm::vec3 attenuation;
    glm::vec3 ambient, diffuse, specular;  // a_cm·a_cli, d_cm·d_cli, s_cm·s_cli
};

}  // namespace

void scalar_light(const job& j, float* out) {
    const scene& s = j.scene;
    if (j.is_scene() || s.light_model.two_side || s.color_material || s.has_secondary() || s.normalize ||
        s.rescale_normal || !s.output.clamp || s.output.format != color_format::float32) {
        throw std::invalid_argument("scalar_light: only one-sided, clamped float32 lighting without color material");
    }
    const material& m = s.front;
    std::vector<light_terms> lights;
    for (const light& l : s.lights) {
        light_terms t;
        t.positional = l.position.w != 0.0f;
        t.position = glm::vec3(l.position) / (t.positional ? l.position.w : 1.0f);
        t.direction = t.positional ? glm::vec3(0.0f) : glm::normalize(glm::vec3(l.position));
        t.spot = l.spot_cutoff != 180.0f;
        t.spot_direction = glm::normalize(l.spot_direction);
        t.spot_cos = l.spot_cutoff == 90.0f ? 0.0f : std::cos(l.spot_cutoff * 3.14159265358979f / 180.0f);
        t.spot_exponent = l.spot_exponent;
        t.attenuation = l.attenuation;
        t.ambient = glm::vec3(m.ambient) * glm::vec3(l.ambient);
        t.diffuse = glm::vec3(m.diffuse) * glm::vec3(l.diffuse);
        t.specular = glm::vec3(m.specular) * glm::vec3(l.specular);
        lights.push_back(t);
    }
    const glm::vec3 base = glm::vec3(m.emission) + glm::vec3(m.ambient) * glm::vec3(s.light_model.ambient);
    const float alpha = std::clamp(m.diffuse.a, 0.0f, 1.0f);
    const glm::mat4 M = s.modelview;
    const glm::mat3 normal_matrix = glm::transpose(glm::inverse(glm::mat3(M)));
    const bool local_viewer = s.light_model.local_viewer;

    const float* P = j.mesh.position_data();
    const float* N = j.mesh.normal_data();
    for (std::size_t v = 0; v < j.mesh.vertex_count; ++v) {
        const glm::vec4 e = M * glm::vec4(P[3 * v], P[3 * v + 1], P[3 * v + 2], 1.0f);
        const glm::vec3 V = glm::vec3(e) / e.w;
        const glm::vec3 n = normal_matrix * glm::vec3(N[3 * v], N[3 * v + 1], N[3 * v + 2]);
        const glm::vec3 eye = local_viewer ? glm::normalize(-V) : glm::vec3(0.0f, 0.0f, 1.0f);
        glm::vec3 c = base;
        for (const light_terms& l : lights) {
            glm::vec3 VP;
            float att = 1.0f;
            if (l.positional) {
                const glm::vec3 d = l.position - V;
                const float dist = glm::length(d);
                VP = dist > 0.0f ? d / dist : glm::vec3(0.0f);
                att = 1.0f / (l.attenuation.x + l.attenuation.y * dist + l.attenuation.z * dist * dist);
            } else {
                VP = l.direction;
            }
            float spot = 1.0f;
            if (l.spot) {
                const float x = glm::dot(l.positional ? -VP : -l.direction, l.spot_direction);
                if (x < l.spot_cos) continue;  // outside the cone: nothing, ambient included
                spot = std::pow(std::max(x, 0.0f), l.spot_exponent);
            }
            const float factor = att * spot;
            const float n_dot_vp = glm::dot(n, VP);
            glm::vec3 lit = l.ambient;
            if (n_dot_vp > 0.0f) {
                lit += n_dot_vp * l.diffuse;
                const glm::vec3 h = VP + eye;
                const float h_length = glm::length(h);
                const float n_dot_h = h_length > 0.0f ? glm::dot(n, h) / h_length : 0.0f;
                lit += std::pow(std::max(n_dot_h, 0.0f), m.shininess) * l.specular;
            }
            c += factor * lit;
        }
        out[4 * v + 0] = std::clamp(c.r, 0.0f, 1.0f);
        out[4 * v + 1] = std::clamp(c.g, 0.0f, 1.0f);
        out[4 * v + 2] = std::clamp(c.b, 0.0f, 1.0f);
        out[4 * v + 3] = alpha;
    }
}

}  // namespace fflight::bench
