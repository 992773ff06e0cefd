// Loading model files through assimp into one merged, world-space triangle mesh.
#include "mesh_io.hpp"

#include <filesystem>
#include <stdexcept>

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>
#include <glm/gtc/matrix_inverse.hpp>

namespace fflight::client {

namespace {

glm::mat4 to_glm(const aiMatrix4x4& m) {
    // assimp's matrices are row-major, GLM's column-major.
    glm::mat4 out;
    for (int row = 0; row < 4; ++row)
        for (int col = 0; col < 4; ++col) out[col][row] = static_cast<float>(m[row][col]);
    return out;
}

glm::vec3 to_glm(const aiVector3D& v) {
    return {static_cast<float>(v.x), static_cast<float>(v.y), static_cast<float>(v.z)};
}

glm::vec4 to_glm(const aiColor4D& c) {
    return {static_cast<float>(c.r), static_cast<float>(c.g), static_cast<float>(c.b), static_cast<float>(c.a)};
}

// A zero normal (degenerate geometry) stays zero instead of becoming NaN.
glm::vec3 safe_normalize(const glm::vec3& v) {
    const float len = glm::length(v);
    return len > 0.0f ? v / len : glm::vec3(0.0f);
}

bool has_triangles(const aiMesh& m) { return (m.mPrimitiveTypes & aiPrimitiveType_TRIANGLE) != 0; }

void append_mesh(triangle_mesh& out, const aiMesh& in, const glm::mat4& world, bool with_colors) {
    if (!in.HasNormals()) throw std::runtime_error("mesh '" + std::string(in.mName.C_Str()) + "' has no normals");
    const glm::mat3 normal_matrix = glm::inverseTranspose(glm::mat3(world));
    // A mirroring transform turns counter-clockwise triangles clockwise: swap two corners so
    // the front faces stay the ones the normals point out of.
    const bool mirrored = glm::determinant(glm::mat3(world)) < 0.0f;
    const auto base = static_cast<std::uint32_t>(out.positions.size());
    for (unsigned i = 0; i < in.mNumVertices; ++i) {
        out.positions.push_back(glm::vec3(world * glm::vec4(to_glm(in.mVertices[i]), 1.0f)));
        out.normals.push_back(safe_normalize(normal_matrix * to_glm(in.mNormals[i])));
        if (with_colors) out.colors.push_back(in.HasVertexColors(0) ? to_glm(in.mColors[0][i]) : glm::vec4(1.0f));
    }
    for (unsigned f = 0; f < in.mNumFaces; ++f) {
        const aiFace& face = in.mFaces[f];
        if (face.mNumIndices != 3) continue;
        out.indices.push_back(base + face.mIndices[0]);
        out.indices.push_back(base + face.mIndices[mirrored ? 2 : 1]);
        out.indices.push_back(base + face.mIndices[mirrored ? 1 : 2]);
    }
}

void append_node(triangle_mesh& out, const aiScene& scene, const aiNode& node, const glm::mat4& parent,
                 bool with_colors) {
    const glm::mat4 world = parent * to_glm(node.mTransformation);
    for (unsigned i = 0; i < node.mNumMeshes; ++i) {
        const aiMesh& m = *scene.mMeshes[node.mMeshes[i]];
        if (has_triangles(m)) append_mesh(out, m, world, with_colors);
    }
    for (unsigned i = 0; i < node.mNumChildren; ++i) append_node(out, scene, *node.mChildren[i], world, with_colors);
}

bool any_colors(const aiScene& scene) {
    for (unsigned i = 0; i < scene.mNumMeshes; ++i)
        if (has_triangles(*scene.mMeshes[i]) && scene.mMeshes[i]->HasVertexColors(0)) return true;
    return false;
}

}  // namespace

triangle_mesh load_mesh(const std::string& path) {
    const std::string context = "cannot read " + path;
    // Checked first: assimp's own message for a missing file is vaguer.
    if (!std::filesystem::exists(path)) throw std::runtime_error(context + ": no such file");
    if (std::filesystem::is_directory(path)) throw std::runtime_error(context + ": a directory");
    Assimp::Importer importer;
    // SortByPType splits off points and lines, which append_node then leaves out: they have no
    // surface to light. GenSmoothNormals only fills in meshes without normals. JoinIdentical-
    // Vertices merges the per-corner copies that OBJ and friends produce: each vertex is lit once.
    const unsigned flags =
        aiProcess_Triangulate | aiProcess_SortByPType | aiProcess_GenSmoothNormals | aiProcess_JoinIdenticalVertices;
    const aiScene* scene = importer.ReadFile(path, flags);
    if (scene == nullptr || scene->mRootNode == nullptr)
        throw std::runtime_error(context + ": " + importer.GetErrorString());

    triangle_mesh mesh;
    try {
        append_node(mesh, *scene, *scene->mRootNode, glm::mat4(1.0f), any_colors(*scene));
    } catch (const std::runtime_error& e) {
        throw std::runtime_error(context + ": " + e.what());
    }
    if (mesh.indices.empty()) throw std::runtime_error(context + ": no triangles");
    check_mesh(mesh, context);
    return mesh;
}

void check_mesh(const triangle_mesh& mesh, const std::string& context) {
    const std::size_t n = mesh.positions.size();
    const auto fail = [&](const std::string& problem) { throw std::runtime_error(context + ": " + problem); };
    if (mesh.normals.size() != n)
        fail(std::to_string(mesh.normals.size()) + " normals for " + std::to_string(n) + " positions");
    if (!mesh.colors.empty() && mesh.colors.size() != n)
        fail(std::to_string(mesh.colors.size()) + " colors for " + std::to_string(n) + " positions");
    if (mesh.indices.size() % 3 != 0) fail(std::to_string(mesh.indices.size()) + " indices, not whole triangles");
    for (const std::uint32_t i : mesh.indices)
        if (i >= n) fail("index " + std::to_string(i) + " out of range");
}

}  // namespace fflight::client
