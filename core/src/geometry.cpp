#include "fflight/geometry.hpp"

#include <numbers>

namespace fflight {

std::optional<glm::dmat3> normal_matrix(const glm::mat4& modelview) {
    const glm::dmat3 upper = glm::dmat3(glm::dmat4(modelview));
    const double det = glm::determinant(upper);
    if (det == 0.0 || !std::isfinite(det)) return std::nullopt;
    const glm::dmat3 inv = glm::inverse(upper);
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) {
            if (!std::isfinite(inv[c][r]) || std::fabs(inv[c][r]) > 3.4e38) return std::nullopt;
        }
    }
    return glm::transpose(inv);
}

double rescale_factor(const glm::mat4& modelview) {
    const glm::dmat3 inv = glm::inverse(glm::dmat3(glm::dmat4(modelview)));
    // glm is column-major: inv[c][r]; the third row is r = 2.
    const glm::dvec3 row3(inv[0][2], inv[1][2], inv[2][2]);
    const double len = std::sqrt(glm::dot(row3, row3));
    return len > 0.0 ? 1.0 / len : 1.0;
}

double spot_cosine(double cutoff_degrees) {
    if (cutoff_degrees == 90.0) return 0.0;
    return std::cos(cutoff_degrees * std::numbers::pi / 180.0);
}

}  // namespace fflight
