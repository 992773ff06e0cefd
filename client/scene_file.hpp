// A model file as a scene of objects (issue 16): each node's mesh in its own coordinates, its
// world transform (node transforms composed parent to child) and its material mapped from the
// file's, for `fflight light` to send as a scene job's objects.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "fflight/scene.hpp"
#include "mesh_io.hpp"

namespace fflight::client {

// One mesh of one node.
struct file_object {
    std::string name;            // the node's name (and the mesh's when the node has several)
    triangle_mesh mesh;          // in the mesh's own coordinates; colors: the vertex colors times the base color
    glm::mat4 world{1.0f};       // root to node, composed parent * child
    material mat;                // front and back alike
    bool vertex_colors = false;  // lit through color_material (ambient_and_diffuse)
};

struct file_scene {
    std::vector<file_object> objects;
    std::size_t vertex_count() const;
};

// The file's triangle meshes, one object per mesh of each node (depth first, in the file's order).
// Materials: glTF's baseColorFactor is the diffuse and the ambient color, emissiveFactor the
// emission, specular black; an OBJ's .mtl Ka, Kd, Ks, Ns (clamped to [0,128]) and Ke the ambient,
// diffuse, specular, shininess and emission. Vertex colors (glTF COLOR_0, times the base color)
// are lit through color_material ambient_and_diffuse. Missing normals are computed per object as
// load_mesh computes them. Throws as load_mesh does.
file_scene load_scene_file(const std::string& path, double crease_angle_deg = 180.0);

// All objects in world coordinates, one after another (as load_mesh merges them; colors dropped).
triangle_mesh merged_world_mesh(const file_scene& s);

// The mesh of one object in world coordinates (normals with the inverse transpose, mirrored
// triangles turned), as written to its PLY.
triangle_mesh world_mesh(const file_object& o);

// The objects' state in a scene job under `view` (the camera's modelview): modelview view * world,
// normalize on (node scales would change the normals' lengths), the file's material front and back.
scene_object object_state(const file_object& o, const glm::mat4& view);

}  // namespace fflight::client
