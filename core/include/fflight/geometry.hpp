// Small pieces of LIGHTING.md shared by the reference and the OpenCL engine's
// per-job preparation: the normal matrix, rescale factor, and the exact spot
// cosine. Kept here so both paths derive them the same way.
#pragma once

#include <cmath>
#include <optional>

#include <glm/glm.hpp>

namespace fflight {

// The matrix taking object normals to eye normals, n_e = n · M⁻¹ (that is,
// the inverse transpose of M's upper-left 3x3); none when it is singular.
std::optional<glm::mat3> normal_matrix(const glm::mat4& modelview);

// GL_RESCALE_NORMAL's factor: 1 / length of the third row of M⁻¹.
float rescale_factor(const glm::mat4& modelview);

// cos(cutoff°), computed in double so that cos(90°) is exactly 0.
float spot_cosine(float cutoff_degrees);

// x^e for x >= 0, with LIGHTING.md's rule 0^0 = 1.
inline float power(float x, float e) {
    if (e == 0.0f) return 1.0f;
    if (x <= 0.0f) return 0.0f;
    return std::pow(x, e);
}

// v / |v|, and the zero vector for a zero-length v (LIGHTING.md: a zero
// normal stays zero; a zero halfway vector gives ĥ = 0).
inline glm::vec3 safe_normalize(const glm::vec3& v) {
    const float len2 = glm::dot(v, v);
    return len2 > 0.0f ? v * (1.0f / std::sqrt(len2)) : glm::vec3(0.0f);
}

}  // namespace fflight
