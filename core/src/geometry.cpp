#include "fflight/geometry.hpp"

#include <cmath>
#include <numbers>

namespace fflight {

std::optional<glm::mat3> normal_matrix(const glm::mat4& modelview) {
    const glm::mat3 upper(modelview);
    const float det = glm::determinant(upper);
    if (det == 0.0f || !std::isfinite(det)) return std::nullopt;
    const glm::mat3 inv = glm::inverse(upper);
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) {
            if (!std::isfinite(inv[c][r])) return std::nullopt;
        }
    }
    return glm::transpose(inv);
}

float rescale_factor(const glm::mat4& modelview) {
    const glm::mat3 inv = glm::inverse(glm::mat3(modelview));
    // glm is column-major: inv[c][r]; the third row is r = 2.
    const glm::vec3 row3(inv[0][2], inv[1][2], inv[2][2]);
    const float len = std::sqrt(glm::dot(row3, row3));
    return len > 0.0f ? 1.0f / len : 1.0f;
}

float spot_cosine(float cutoff_degrees) {
    if (cutoff_degrees == 90.0f) return 0.0f;
    return static_cast<float>(std::cos(static_cast<double>(cutoff_degrees) * std::numbers::pi / 180.0));
}

}  // namespace fflight
