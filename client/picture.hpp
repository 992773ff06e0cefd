// A quick look at a lit mesh without OpenGL: a small software rasterizer writing a PNG.
#pragma once

#include <string>

#include "mesh_io.hpp"

namespace fflight::client {

// A picture of the lit mesh: its triangles rasterized with the per-vertex colors (Gouraud
// interpolation, z-buffer, both faces drawn, no further lighting) from a perspective camera
// looking from front-above (+z, +y) that frames the bounding box, on a dark background, written
// as an RGB PNG; a point cloud (no triangles) is drawn as its points, small discs. rgba: 4 floats per vertex in [0,1]
// (alpha ignored), or nullptr for the mesh's own colors (mid grey when it has none).
void write_png(const std::string& path, const triangle_mesh& mesh, const float* rgba, int width = 1024,
               int height = 768);

}  // namespace fflight::client
