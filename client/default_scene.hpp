// The scene `fflight light` uses when no --scene is given: a warm key
// spotlight, a cool fill and a rim light around a mesh framed in front of
// the eye, so a mesh looks good without any configuration.
#pragma once

#include "fflight/scene.hpp"
#include "mesh_io.hpp"

namespace fflight::client {

// The mesh is scaled and moved by the modelview to sit 4 units in front of
// the eye with a radius of about 1.
scene default_scene(const triangle_mesh& mesh);

}  // namespace fflight::client
