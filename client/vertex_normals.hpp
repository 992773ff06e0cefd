// Vertex normals computed from a mesh's faces, for the files that have none.
#pragma once

#include <vector>

#include "mesh_io.hpp"

namespace fflight::client {

// Sets mesh.normals[v] for every vertex v with missing[v] (missing has one entry per position;
// mesh.normals must have one per position too) from the triangles that use it: smooth normals,
// ANGLE-weighted (each triangle adds its unit normal times its corner angle, Thürmer and Wüthrich
// 1998; this does not depend on how a polygon was split into triangles) over every triangle that
// has a corner at the vertex's position. Vertices are merged by exact position for this, so a
// file that splits a surface's vertices (per face, per material, per mesh) still gets one
// normal per point of the surface.
//
// With a crease angle below 180 degrees, a triangle contributes to a corner's normal only if its
// normal is within crease_deg of that corner's own triangle's normal: edges sharper than that
// stay hard. A vertex whose corners then get different normals is split into one vertex per
// normal (position and color copied, the triangles' indices moved to the copies), so the mesh
// may grow. Degenerate (zero-area) triangles contribute nothing; a vertex with missing[v] that
// no triangle uses, or only degenerate ones, keeps a zero normal.
void compute_vertex_normals(triangle_mesh& mesh, const std::vector<bool>& missing, double crease_deg = 180.0);

}  // namespace fflight::client
