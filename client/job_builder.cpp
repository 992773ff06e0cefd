#include "job_builder.hpp"

#include <stdexcept>

namespace fflight::client {

job make_job(const triangle_mesh& geometry, const scene& s) {
    job j;
    j.scene = s;
    const std::size_t n = geometry.positions.size();
    const bool colors = s.color_material.has_value();
    if (colors && geometry.colors.size() != n) {
        throw std::runtime_error("the scene asks for color_material but the mesh has no vertex colors");
    }
    j.mesh = mesh::allocate(n, colors);
    for (std::size_t v = 0; v < n; ++v) {
        for (int k = 0; k < 3; ++k) {
            j.mesh.position_data()[3 * v + k] = geometry.positions[v][k];
            j.mesh.normal_data()[3 * v + k] = geometry.normals[v][k];
        }
        if (colors) {
            for (int k = 0; k < 4; ++k) j.mesh.color_data()[4 * v + k] = geometry.colors[v][k];
        }
    }
    return j;
}

}  // namespace fflight::client
