// The built-in demo mesh, for trying the service without a model file.
#pragma once

#include "mesh_io.hpp"

namespace fflight::client {

// A bumpy sphere, finely tessellated so per-vertex lighting shows well: about 155k vertices and
// 307k triangles, analytic unit normals, centered at the origin, radius 1 ± 0.12. No colors.
triangle_mesh demo_mesh();

}  // namespace fflight::client
