// Loading model files through assimp into one merged, world-space triangle mesh.
#include "mesh_io.hpp"

#include "assimp_glm.hpp"
#include "file_io.hpp"
#include "vertex_normals.hpp"

#include <cctype>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>
#include <glm/gtc/matrix_inverse.hpp>

namespace fflight::client {

namespace {

bool has_triangles(const aiMesh& m) { return (m.mPrimitiveTypes & aiPrimitiveType_TRIANGLE) != 0; }
bool only_points(const aiMesh& m) { return m.mPrimitiveTypes == aiPrimitiveType_POINT; }

// What the file's meshes are taken as: its triangles, or, when it has none, its points.
enum class taking { triangles, points };

bool taken(const aiMesh& m, taking what) { return what == taking::triangles ? has_triangles(m) : only_points(m); }

// The merged mesh and which of its vertices came without a normal.
struct loaded {
    triangle_mesh mesh;
    std::vector<bool> missing_normal;
};

void append_mesh(loaded& out, const aiMesh& in, const glm::mat4& world, bool with_colors) {
    const glm::mat3 normal_matrix = glm::inverseTranspose(glm::mat3(world));
    // A mirroring transform turns counter-clockwise triangles clockwise: swap two corners so
    // the front faces stay the ones the normals point out of.
    const bool mirrored = glm::determinant(glm::mat3(world)) < 0.0f;
    triangle_mesh& mesh = out.mesh;
    const auto base = static_cast<std::uint32_t>(mesh.positions.size());
    for (unsigned i = 0; i < in.mNumVertices; ++i) {
        mesh.positions.push_back(glm::vec3(world * glm::vec4(to_glm(in.mVertices[i]), 1.0f)));
        mesh.normals.push_back(in.HasNormals() ? safe_normalize(normal_matrix * to_glm(in.mNormals[i])) : glm::vec3(0));
        out.missing_normal.push_back(!in.HasNormals());
        if (with_colors) mesh.colors.push_back(in.HasVertexColors(0) ? to_glm(in.mColors[0][i]) : glm::vec4(1.0f));
    }
    for (unsigned f = 0; f < in.mNumFaces; ++f) {
        const aiFace& face = in.mFaces[f];
        if (face.mNumIndices != 3) continue;
        mesh.indices.push_back(base + face.mIndices[0]);
        mesh.indices.push_back(base + face.mIndices[mirrored ? 2 : 1]);
        mesh.indices.push_back(base + face.mIndices[mirrored ? 1 : 2]);
    }
}

void append_node(loaded& out, const aiScene& scene, const aiNode& node, const glm::mat4& parent, bool with_colors,
                 taking what) {
    const glm::mat4 world = parent * to_glm(node.mTransformation);
    for (unsigned i = 0; i < node.mNumMeshes; ++i) {
        const aiMesh& m = *scene.mMeshes[node.mMeshes[i]];
        if (taken(m, what)) append_mesh(out, m, world, with_colors);
    }
    for (unsigned i = 0; i < node.mNumChildren; ++i)
        append_node(out, scene, *node.mChildren[i], world, with_colors, what);
}

bool any(const aiScene& scene, taking what, bool (*test)(const aiMesh&)) {
    for (unsigned i = 0; i < scene.mNumMeshes; ++i)
        if (taken(*scene.mMeshes[i], what) && test(*scene.mMeshes[i])) return true;
    return false;
}

// What is wrong with a file assimp could not read, from its extension and first bytes: the
// glTF binary's header (magic "glTF", version 2, the total length) checked against the file.
std::string why_unreadable(const std::string& path) {
    std::string head;
    std::uintmax_t size = 0;
    try {
        size = std::filesystem::file_size(path);
        std::ifstream in(path, std::ios::binary);
        head.resize(12);
        in.read(head.data(), 12);
        head.resize(static_cast<std::size_t>(in.gcount()));
    } catch (const std::exception&) {
        return "unreadable";
    }
    if (size == 0) return "an empty file";
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const bool glb_magic = head.rfind("glTF", 0) == 0;
    if (ext == ".glb" || glb_magic) {
        if (!glb_magic) return "not a glTF binary (its first bytes are not \"glTF\")";
        if (head.size() < 12)
            return "truncated: a glTF binary of " + std::to_string(size) + " bytes, short of its header";
        const auto u32 = [&](std::size_t at) {
            std::uint32_t v = 0;
            for (int k = 3; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(head[at + k]);
            return v;
        };
        if (u32(4) != 2) return "a glTF binary of version " + std::to_string(u32(4)) + ", not 2";
        if (u32(8) > size)
            return "truncated: its glTF header says " + std::to_string(u32(8)) + " bytes, the file has " +
                   std::to_string(size);
        return "a glTF binary assimp cannot read";
    }
    if (ext == ".obj" || ext == ".ply" || ext == ".gltf") return "not a valid " + ext.substr(1) + " file";
    return "not a mesh file assimp can read (OBJ, PLY, glTF 2.0)";
}

}  // namespace

triangle_mesh load_mesh(const std::string& path, double crease_angle_deg) {
    const std::string context = "cannot read " + path;
    // Checked first: assimp's own message for a missing file is vaguer.
    check_readable(path);
    Assimp::Importer importer;
    // SortByPType splits off points and lines: lines are left out, points too unless the file has
    // no triangles (a point cloud). JoinIdenticalVertices merges the per-corner copies that OBJ and
    // friends produce: each vertex is lit once. Missing normals are computed here, not by assimp
    // (whose GenSmoothNormals averages only over the faces that share a vertex *index*).
    const unsigned flags = aiProcess_Triangulate | aiProcess_SortByPType | aiProcess_JoinIdenticalVertices;
    const aiScene* scene = importer.ReadFile(path, flags);
    if (scene == nullptr || scene->mRootNode == nullptr)
        throw std::runtime_error(context + ": " + why_unreadable(path) + " (assimp: " + importer.GetErrorString() +
                                 ")");

    const auto has_colors = [](const aiMesh& m) { return m.HasVertexColors(0); };
    const auto no_normals = [](const aiMesh& m) { return !m.HasNormals(); };
    const taking what =
        any(*scene, taking::triangles, [](const aiMesh&) { return true; }) ? taking::triangles : taking::points;
    if (what == taking::points && !any(*scene, what, [](const aiMesh&) { return true; }))
        throw std::runtime_error(context + ": no triangles and no points");
    if (what == taking::points && any(*scene, what, no_normals))
        throw std::runtime_error(context + ": a point cloud without normals (with no faces to compute them " +
                                 "from, every point needs its normal in the file)");
    loaded l;
    append_node(l, *scene, *scene->mRootNode, glm::mat4(1.0f), any(*scene, what, has_colors), what);
    if (what == taking::triangles) compute_vertex_normals(l.mesh, l.missing_normal, crease_angle_deg);
    check_mesh(l.mesh, context);
    return std::move(l.mesh);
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
