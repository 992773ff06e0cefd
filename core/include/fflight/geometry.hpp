// Small pieces of LIGHTING.md shared by the reference and the OpenCL engine's
// per-job preparation: the normal matrix, the rescale factor, the exact spot
// cosine, 0^0 = 1, normalizing zero vectors. In double, so that what the
// host derives for the kernel carries no more than float32's last rounding.
#pragma once

#include <cmath>
#include <optional>

#include <glm/glm.hpp>

namespace fflight {

// The matrix taking object normals to eye normals, n_e = n · M⁻¹ (that is,
// the inverse transpose of M's upper-left 3x3); none when it is singular.
std::optional<glm::dmat3> normal_matrix(const glm::mat4& modelview);

// GL_RESCALE_NORMAL's factor: 1 / length of the third row of M⁻¹.
double rescale_factor(const glm::mat4& modelview);

// cos(cutoff°), with cos(90°) exactly 0 (float's cos(π/2) is −4.4e-8).
double spot_cosine(double cutoff_degrees);

// x^e for x >= 0, with LIGHTING.md's rule 0^0 = 1.
inline double power(double x, double e) {
    if (e == 0.0) return 1.0;
    if (x <= 0.0) return 0.0;
    return std::pow(x, e);
}

// v / |v|, and the zero vector for a zero-length v (a zero normal stays zero;
// a zero halfway vector gives ĥ = 0).
inline glm::dvec3 safe_normalize(const glm::dvec3& v) {
    const double len2 = glm::dot(v, v);
    return len2 > 0.0 ? v / std::sqrt(len2) : glm::dvec3(0.0);
}

}  // namespace fflight
