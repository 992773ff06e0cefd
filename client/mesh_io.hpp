// The client's triangle mesh and its loading from model files (OBJ, PLY,
// glTF 2.0) through assimp.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace fflight::client {

// A triangle mesh as the client handles it.
struct triangle_mesh {
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;      // one per position
    std::vector<glm::vec4> colors;       // empty, or one per position (RGBA in [0,1])
    std::vector<std::uint32_t> indices;  // 3 per triangle; empty for a point cloud

    std::size_t vertex_count() const { return positions.size(); }
    std::size_t triangle_count() const { return indices.size() / 3; }
};

// OBJ, PLY, glTF 2.0 (.gltf and .glb) through assimp: all meshes of the scene merged, node
// transforms applied (normals with the inverse transpose), triangulated; vertex colors kept when
// present (white for the meshes without them). Normals a file lacks are computed from its
// triangles by compute_vertex_normals (vertex_normals.hpp: smooth, angle-weighted over all
// triangles that share a position; crease_angle_deg below 180 keeps sharper edges hard). A file
// without triangles is a point cloud: its points (indices empty), which must all have normals.
// Throws std::runtime_error naming the file and the problem (missing file, unreadable format,
// nothing to light, a point cloud without normals).
triangle_mesh load_mesh(const std::string& path, double crease_angle_deg = 180.0);

// Throws std::runtime_error("<context>: <problem>") unless the arrays agree: one normal (and
// none or one color) per position, whole triangles, indices in range.
void check_mesh(const triangle_mesh& mesh, const std::string& context);

}  // namespace fflight::client
