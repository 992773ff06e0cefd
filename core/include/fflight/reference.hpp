// The CPU reference: LIGHTING.md's equation, term by term, in plain C++ and
// GLM. It is the oracle every other path is tested against, so it is written
// for clarity, not speed.
#pragma once

#include <glm/glm.hpp>

#include "fflight/scene.hpp"

namespace fflight {

// The colors of one vertex; back* only with two-sided lighting, *_secondary
// only with separate specular color (otherwise zero).
struct vertex_colors {
    glm::vec4 front{0.0f};
    glm::vec4 back{0.0f};
    glm::vec4 front_secondary{0.0f};
    glm::vec4 back_secondary{0.0f};
};

// Lights one vertex: object-space position and normal, and the vertex color
// (used only by color material). Clamped or not as s.output says; the
// unorm8 format does not apply here.
vertex_colors reference_light_vertex(const scene& s, const glm::vec3& position,
                                     const glm::vec3& normal, const glm::vec4& color);

// Lights every vertex of `j` into `out`, which must be allocated for it
// (lit_colors::allocate(j.scene, j.mesh.vertex_count)).
void reference_light(const job& j, lit_colors& out);

// GL's conversion of a clamped color component to 8 bits: round(c · 255).
inline unsigned char to_unorm8(float c) {
    const float scaled = glm::clamp(c, 0.0f, 1.0f) * 255.0f;
    return static_cast<unsigned char>(std::nearbyint(scaled));
}

}  // namespace fflight
