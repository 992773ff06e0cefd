// A quick look at a lit mesh without OpenGL: a small software rasterizer writing a PNG.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "mesh_io.hpp"

namespace fflight::client {

// A picture of the lit mesh as the lighting's viewer sees it: `modelview` (the scene's) takes the
// mesh to eye coordinates and the camera is GL's eye, at the origin looking down -z, with a
// perspective just wide enough for the mesh. Its triangles are rasterized with the per-vertex
// colors (Gouraud interpolation, z-buffer, both faces drawn, no further lighting) on a dark
// background and written as an RGB PNG; a point cloud (no triangles) is drawn as its points, small
// discs. rgba: 4 floats per vertex in [0,1] (alpha ignored), or nullptr for the mesh's own colors
// (mid grey when it has none).
void write_png(const std::string& path, const triangle_mesh& mesh, const float* rgba, const glm::mat4& modelview,
               int width = 1024, int height = 768);

// Writes 8-bit RGB pixels (`rgb`: width x height x 3, rows from the top) as a PNG with libpng;
// throws std::runtime_error "cannot write PATH: <reason>" (errno's text when there is one).
void save_png(const std::string& path, int width, int height, const std::vector<std::uint8_t>& rgb);

}  // namespace fflight::client
