// The demo mesh: a cube's six gridded faces blown up onto a sphere (no poles, so no degenerate
// triangles) and displaced radially by a smooth bump function.
#include "demo_mesh.hpp"

#include <cmath>
#include <numbers>

namespace fflight::client {

namespace {

constexpr int grid = 160;           // quads along each cube face's edge
constexpr double amplitude = 0.12;  // of the bumps, relative to radius 1
constexpr double frequency = 5.0;

// The radius in unit direction d is 1 + amplitude * bump(d); bump and its gradient are given on
// all of R³ so that the normal can be derived exactly.
double bump(const glm::dvec3& d) {
    return std::sin(frequency * d.x) * std::sin(frequency * d.y) * std::sin(frequency * d.z);
}

glm::dvec3 bump_gradient(const glm::dvec3& d) {
    const glm::dvec3 s = glm::sin(frequency * d), c = glm::cos(frequency * d);
    return frequency * glm::dvec3(c.x * s.y * s.z, s.x * c.y * s.z, s.x * s.y * c.z);
}

// The surface x = r(d)·d is the zero set of |x| − r(x/|x|), whose gradient there is
// d − ∇ₛr / r, with ∇ₛr the part of ∇r tangent to the sphere.
void add_vertex(triangle_mesh& mesh, const glm::dvec3& d) {
    const double r = 1.0 + amplitude * bump(d);
    const glm::dvec3 grad = amplitude * bump_gradient(d);
    const glm::dvec3 tangential = grad - glm::dot(grad, d) * d;
    mesh.positions.push_back(glm::vec3(r * d));
    mesh.normals.push_back(glm::vec3(glm::normalize(d - tangential / r)));
}

// One cube face, the one with outward axis `n` and in-face axes s × t = n, so that the quads
// run counter-clockwise seen from outside.
void add_face(triangle_mesh& mesh, const glm::dvec3& n, const glm::dvec3& s, const glm::dvec3& t) {
    const auto base = static_cast<std::uint32_t>(mesh.positions.size());
    for (int j = 0; j <= grid; ++j) {
        for (int i = 0; i <= grid; ++i) {
            // tan spreads the grid evenly over the sphere instead of bunching it at the corners.
            const double u = std::tan((2.0 * i / grid - 1.0) * std::numbers::pi / 4.0);
            const double v = std::tan((2.0 * j / grid - 1.0) * std::numbers::pi / 4.0);
            add_vertex(mesh, glm::normalize(n + u * s + v * t));
        }
    }
    const auto at = [&](int i, int j) { return base + static_cast<std::uint32_t>(j * (grid + 1) + i); };
    for (int j = 0; j < grid; ++j) {
        for (int i = 0; i < grid; ++i) {
            mesh.indices.insert(mesh.indices.end(), {at(i, j), at(i + 1, j), at(i + 1, j + 1)});
            mesh.indices.insert(mesh.indices.end(), {at(i, j), at(i + 1, j + 1), at(i, j + 1)});
        }
    }
}

}  // namespace

triangle_mesh demo_mesh() {
    triangle_mesh mesh;
    const std::size_t face_vertices = (grid + 1) * (grid + 1);
    mesh.positions.reserve(6 * face_vertices);
    mesh.normals.reserve(6 * face_vertices);
    mesh.indices.reserve(6 * 6 * grid * grid);
    const glm::dvec3 x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
    add_face(mesh, x, y, z);
    add_face(mesh, -x, z, y);
    add_face(mesh, y, z, x);
    add_face(mesh, -y, x, z);
    add_face(mesh, z, x, y);
    add_face(mesh, -z, y, x);
    return mesh;
}

}  // namespace fflight::client
