// Writing meshes with their lit colors as PLY files for viewers (MeshLab, Blender), and reading
// them back.
#pragma once

#include <string>

#include "mesh_io.hpp"

namespace fflight::client {

// Binary little-endian PLY: vertex x y z nx ny nz (float) red green blue alpha (uchar), face
// list (uchar count, int indices). `rgba` is 4 floats per vertex in [0,1] (clamped and rounded to
// 8 bits), or nullptr to write the mesh's own colors (or none when it has none).
void write_ply(const std::string& path, const triangle_mesh& mesh, const float* rgba);

// Reads back what write_ply writes, and any binary_little_endian or ascii PLY whose vertices have
// x y z nx ny nz (and optionally red green blue [alpha], as 8-bit integers or floats); polygons
// are split into triangle fans. For tests and tools.
triangle_mesh read_ply(const std::string& path);

}  // namespace fflight::client
