// assimp's types as GLM's, for the two readers of assimp scenes (mesh_io.cpp:
// one merged mesh; scene_file.cpp: one object per node's mesh).
#pragma once

#include <assimp/types.h>
#include <glm/glm.hpp>

namespace fflight::client {

inline glm::mat4 to_glm(const aiMatrix4x4& m) {
    // assimp's matrices are row-major, GLM's column-major.
    glm::mat4 out;
    for (int row = 0; row < 4; ++row)
        for (int col = 0; col < 4; ++col) out[col][row] = static_cast<float>(m[row][col]);
    return out;
}

inline glm::vec3 to_glm(const aiVector3D& v) {
    return {static_cast<float>(v.x), static_cast<float>(v.y), static_cast<float>(v.z)};
}

inline glm::vec4 to_glm(const aiColor4D& c) {
    return {static_cast<float>(c.r), static_cast<float>(c.g), static_cast<float>(c.b), static_cast<float>(c.a)};
}

// A zero normal (degenerate geometry) stays zero instead of becoming NaN.
inline glm::vec3 safe_normalize(const glm::vec3& v) {
    const float len = glm::length(v);
    return len > 0.0f ? v / len : glm::vec3(0.0f);
}

}  // namespace fflight::client
