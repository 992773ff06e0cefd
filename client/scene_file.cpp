// Model files as scenes of objects through assimp: per node mesh, world transform and material.
#include "scene_file.hpp"

#include "assimp_glm.hpp"
#include "vertex_normals.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <stdexcept>
#include <utility>

#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>
#include <glm/gtc/matrix_inverse.hpp>

namespace fflight::client {

namespace {

bool is_gltf(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return ext == ".gltf" || ext == ".glb";
}

// A color property of `m` as RGBA (alpha 1 unless the file gives one), or `fallback`.
glm::vec4 color_of(const aiMaterial& m, const char* key, unsigned type, unsigned index, glm::vec4 fallback) {
    aiColor4D c;
    if (m.Get(key, type, index, c) != AI_SUCCESS) return fallback;
    return to_glm(c);
}

glm::vec4 opaque(glm::vec4 c) { return {c.r, c.g, c.b, 1.0f}; }

material material_of(const aiMaterial& m, bool gltf) {
    material out;
    if (gltf) {
        // baseColorFactor (assimp also gives it as the diffuse color); GL's specular stays black.
        glm::vec4 base = color_of(m, AI_MATKEY_BASE_COLOR, glm::vec4(-1.0f));
        if (base.r < 0.0f) base = color_of(m, AI_MATKEY_COLOR_DIFFUSE, glm::vec4(1.0f));
        out.diffuse = base;
        out.ambient = base;
        out.emission = opaque(color_of(m, AI_MATKEY_COLOR_EMISSIVE, glm::vec4(0.0f, 0.0f, 0.0f, 1.0f)));
        out.specular = {0.0f, 0.0f, 0.0f, 1.0f};
        out.shininess = 0.0f;
        return out;
    }
    float opacity = 1.0f;
    m.Get(AI_MATKEY_OPACITY, opacity);
    out.ambient = opaque(color_of(m, AI_MATKEY_COLOR_AMBIENT, out.ambient));
    out.diffuse = opaque(color_of(m, AI_MATKEY_COLOR_DIFFUSE, out.diffuse));
    out.diffuse.a = std::clamp(opacity, 0.0f, 1.0f);
    out.specular = opaque(color_of(m, AI_MATKEY_COLOR_SPECULAR, out.specular));
    out.emission = opaque(color_of(m, AI_MATKEY_COLOR_EMISSIVE, out.emission));
    float shininess = 0.0f;
    if (m.Get(AI_MATKEY_SHININESS, shininess) == AI_SUCCESS) out.shininess = std::clamp(shininess, 0.0f, 128.0f);
    return out;
}

file_object object_of(const aiScene& scene, const aiMesh& in, const glm::mat4& world, const std::string& name,
                      bool gltf, double crease) {
    file_object o;
    o.name = name;
    o.world = world;
    const material mat =
        in.mMaterialIndex < scene.mNumMaterials ? material_of(*scene.mMaterials[in.mMaterialIndex], gltf) : material{};
    o.mat = mat;
    o.vertex_colors = in.HasVertexColors(0);
    triangle_mesh& mesh = o.mesh;
    std::vector<bool> missing;
    for (unsigned i = 0; i < in.mNumVertices; ++i) {
        mesh.positions.push_back(to_glm(in.mVertices[i]));
        mesh.normals.push_back(in.HasNormals() ? safe_normalize(to_glm(in.mNormals[i])) : glm::vec3(0.0f));
        missing.push_back(!in.HasNormals());
        // glTF multiplies COLOR_0 by the base color; GL's color material replaces the material's.
        if (o.vertex_colors) mesh.colors.push_back(to_glm(in.mColors[0][i]) * (gltf ? mat.diffuse : glm::vec4(1.0f)));
    }
    for (unsigned f = 0; f < in.mNumFaces; ++f) {
        const aiFace& face = in.mFaces[f];
        if (face.mNumIndices != 3) continue;
        for (int k = 0; k < 3; ++k) mesh.indices.push_back(face.mIndices[k]);
    }
    compute_vertex_normals(mesh, missing, crease);
    return o;
}

void add_node(file_scene& out, const aiScene& scene, const aiNode& node, const glm::mat4& parent, bool gltf,
              double crease) {
    const glm::mat4 world = parent * to_glm(node.mTransformation);
    for (unsigned i = 0; i < node.mNumMeshes; ++i) {
        const aiMesh& m = *scene.mMeshes[node.mMeshes[i]];
        if ((m.mPrimitiveTypes & aiPrimitiveType_TRIANGLE) == 0) continue;
        std::string name = node.mName.length ? node.mName.C_Str() : "object";
        if (node.mNumMeshes > 1) name += "." + std::to_string(i);
        out.objects.push_back(object_of(scene, m, world, name, gltf, crease));
    }
    for (unsigned i = 0; i < node.mNumChildren; ++i) add_node(out, scene, *node.mChildren[i], world, gltf, crease);
}

}  // namespace

std::size_t file_scene::vertex_count() const {
    std::size_t n = 0;
    for (const file_object& o : objects) n += o.mesh.vertex_count();
    return n;
}

file_scene load_scene_file(const std::string& path, double crease_angle_deg) {
    Assimp::Importer importer;
    const unsigned flags = aiProcess_Triangulate | aiProcess_SortByPType | aiProcess_JoinIdenticalVertices;
    const aiScene* scene = importer.ReadFile(path, flags);
    // load_mesh says what is wrong with a file assimp cannot read.
    if (scene == nullptr || scene->mRootNode == nullptr) {
        load_mesh(path, crease_angle_deg);
        throw std::runtime_error("cannot read " + path);
    }
    file_scene out;
    add_node(out, *scene, *scene->mRootNode, glm::mat4(1.0f), is_gltf(path), crease_angle_deg);
    for (const file_object& o : out.objects) check_mesh(o.mesh, "cannot read " + path + ": " + o.name);
    return out;
}

triangle_mesh world_mesh(const file_object& o) {
    triangle_mesh out;
    const glm::mat3 normal_matrix = glm::inverseTranspose(glm::mat3(o.world));
    const bool mirrored = glm::determinant(glm::mat3(o.world)) < 0.0f;
    for (std::size_t i = 0; i < o.mesh.vertex_count(); ++i) {
        out.positions.push_back(glm::vec3(o.world * glm::vec4(o.mesh.positions[i], 1.0f)));
        out.normals.push_back(safe_normalize(normal_matrix * o.mesh.normals[i]));
    }
    for (std::size_t t = 0; t + 2 < o.mesh.indices.size(); t += 3) {
        out.indices.push_back(o.mesh.indices[t]);
        out.indices.push_back(o.mesh.indices[t + (mirrored ? 2 : 1)]);
        out.indices.push_back(o.mesh.indices[t + (mirrored ? 1 : 2)]);
    }
    return out;
}

triangle_mesh merged_world_mesh(const file_scene& s) {
    triangle_mesh out;
    for (const file_object& o : s.objects) {
        const triangle_mesh w = world_mesh(o);
        const auto base = static_cast<std::uint32_t>(out.positions.size());
        out.positions.insert(out.positions.end(), w.positions.begin(), w.positions.end());
        out.normals.insert(out.normals.end(), w.normals.begin(), w.normals.end());
        for (const std::uint32_t i : w.indices) out.indices.push_back(base + i);
    }
    return out;
}

scene_object object_state(const file_object& o, const glm::mat4& view) {
    scene_object x;
    x.modelview = view * o.world;
    x.normalize = true;
    x.front = o.mat;
    x.back = o.mat;
    if (o.vertex_colors)
        x.color_material = color_material{face::front_and_back, color_material_mode::ambient_and_diffuse};
    return x;
}

}  // namespace fflight::client
