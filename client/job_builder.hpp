// A lighting job from a client-side mesh and scene: the mesh's arrays copied
// into the padded buffers the protocol sends.
#pragma once

#include "fflight/scene.hpp"
#include "mesh_io.hpp"

namespace fflight::client {

job make_job(const triangle_mesh& mesh, const scene& s);

}  // namespace fflight::client
