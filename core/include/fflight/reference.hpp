// The CPU reference: LIGHTING.md's equation, term by term, in plain C++ and
// GLM. It is the oracle every other path is tested against, so it is written
// for clarity, not speed, and computes in double: its own rounding stays far
// below the tolerance it judges the float32 paths by.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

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
    // How close the vertex is to a discontinuity of the equation: the
    // smallest |x − cos(cutoff)| of a spotlight's cone test and |n̂ · VP| of
    // f_i over its lights (at most 1).
    float margin = 1.0f;
};

// Lights one vertex: object-space position and normal, and the vertex color
// (used only by color material). Clamped or not as s.output says; the
// unorm8 format does not apply here.
vertex_colors reference_light_vertex(const scene& s, const glm::vec3& position, const glm::vec3& normal,
                                     const glm::vec4& color);

// Lights every vertex of `j` into `out`, which must be allocated for it
// (lit_colors::allocate(j.scene, j.mesh.vertex_count)).
//
// With `ill_conditioned`, also marks (1) the vertices where float32 cannot
// be expected to agree with this oracle: those within discontinuity_margin
// of a discontinuity (a cone edge, n·VP = 0), and those whose colors move by
// more than conditioning_limit when their position and normal change by one
// unit in the last place of float32 (where the halfway vector nearly
// cancels, say). Comparisons skip and count them.
void reference_light(const job& j, lit_colors& out, std::vector<std::uint8_t>* ill_conditioned = nullptr);
// Lights vertices [first, first + count) of `j` into the same vertices of
// `out` (allocated for the whole job); `ill_conditioned`, when given, must
// hold j.mesh.vertex_count entries.
void reference_light_range(const job& j, lit_colors& out, std::size_t first, std::size_t count,
                           std::vector<std::uint8_t>* ill_conditioned = nullptr);

// Whether reference_light would mark vertex `v` of `j` ill-conditioned (the
// padding between a scene's objects is not: it is not lit). It relights the
// vertex thirteen times; compare_to_reference (compare.hpp) asks it only of
// the vertices that are off.
bool reference_ill_conditioned(const job& j, std::size_t v);

inline constexpr float discontinuity_margin = 1e-5f;
inline constexpr float conditioning_limit = 2e-6f;

// GL's conversion of a clamped color component to 8 bits: round(c · 255).
inline unsigned char to_unorm8(float c) {
    const float scaled = glm::clamp(c, 0.0f, 1.0f) * 255.0f;
    return static_cast<unsigned char>(std::nearbyint(scaled));
}

}  // namespace fflight
