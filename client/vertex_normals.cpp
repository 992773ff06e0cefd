// Angle-weighted vertex normals over the triangles that share a position, with an optional crease
// angle.
#include "vertex_normals.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <tuple>

namespace fflight::client {

namespace {

using dvec3 = glm::dvec3;

struct corner_weight {
    dvec3 face_normal{0.0};  // unit, or zero for a degenerate triangle
    double angle = 0.0;      // the triangle's angle at this corner
};

double angle_between(const dvec3& a, const dvec3& b) {
    const double la = glm::length(a), lb = glm::length(b);
    if (la == 0.0 || lb == 0.0) return 0.0;
    return std::acos(std::clamp(glm::dot(a, b) / (la * lb), -1.0, 1.0));
}

// Per corner (3 per triangle): its triangle's unit normal and its angle there.
std::vector<corner_weight> corner_weights(const triangle_mesh& mesh) {
    std::vector<corner_weight> out(mesh.indices.size());
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        const dvec3 p[3] = {dvec3(mesh.positions[mesh.indices[3 * t]]), dvec3(mesh.positions[mesh.indices[3 * t + 1]]),
                            dvec3(mesh.positions[mesh.indices[3 * t + 2]])};
        const dvec3 n = glm::cross(p[1] - p[0], p[2] - p[0]);
        const double len = glm::length(n);
        if (!(len > 0.0) || !std::isfinite(len)) continue;
        for (int k = 0; k < 3; ++k) {
            out[3 * t + k].face_normal = n / len;
            out[3 * t + k].angle = angle_between(p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
        }
    }
    return out;
}

glm::vec3 normalized(const dvec3& v) {
    const double len = glm::length(v);
    return len > 0.0 ? glm::vec3(v / len) : glm::vec3(0.0f);
}

// The corners of the triangles grouped by their vertex's exact position (-0 and +0 alike).
std::vector<std::vector<std::size_t>> corners_by_position(const triangle_mesh& mesh, const std::vector<bool>& missing) {
    const auto less = [](const glm::vec3& a, const glm::vec3& b) {
        return std::tie(a.x, a.y, a.z) < std::tie(b.x, b.y, b.z);
    };
    std::map<glm::vec3, std::size_t, decltype(less)> group_of(less);
    std::vector<std::vector<std::size_t>> groups;
    // Every triangle's corners count, those of vertices with normals too: they share the surface.
    for (std::size_t c = 0; c < mesh.indices.size(); ++c) {
        const auto [it, added] = group_of.try_emplace(mesh.positions[mesh.indices[c]], groups.size());
        if (added) groups.emplace_back();
        groups[it->second].push_back(c);
    }
    // Only the groups with a corner whose vertex needs a normal are worked on.
    std::erase_if(groups, [&](const std::vector<std::size_t>& g) {
        return std::none_of(g.begin(), g.end(), [&](std::size_t c) { return missing[mesh.indices[c]]; });
    });
    return groups;
}

// Gives corner `c` the vertex with normal `n`: its own vertex if that has no normal yet or the
// same one, else a copy of it with `n` (found again for the corners that follow).
void assign(triangle_mesh& mesh, std::size_t c, const glm::vec3& n, std::vector<bool>& set,
            std::multimap<std::uint32_t, std::uint32_t>& copies) {
    const std::uint32_t v = mesh.indices[c];
    if (!set[v]) {
        mesh.normals[v] = n;
        set[v] = true;
        return;
    }
    if (mesh.normals[v] == n) return;
    const auto [first, last] = copies.equal_range(v);
    for (auto it = first; it != last; ++it) {
        if (mesh.normals[it->second] == n) {
            mesh.indices[c] = it->second;
            return;
        }
    }
    const auto copy = static_cast<std::uint32_t>(mesh.positions.size());
    mesh.positions.push_back(mesh.positions[v]);
    mesh.normals.push_back(n);
    if (!mesh.colors.empty()) mesh.colors.push_back(mesh.colors[v]);
    set.push_back(true);
    copies.emplace(v, copy);
    mesh.indices[c] = copy;
}

}  // namespace

void compute_vertex_normals(triangle_mesh& mesh, const std::vector<bool>& missing, double crease_deg) {
    const std::vector<corner_weight> w = corner_weights(mesh);
    const bool creased = crease_deg < 180.0;
    const double cos_crease = std::cos(crease_deg * 3.14159265358979323846 / 180.0);
    std::vector<bool> set(mesh.positions.size(), false);
    for (std::size_t v = 0; v < missing.size(); ++v)
        if (missing[v]) mesh.normals[v] = glm::vec3(0.0f);
    std::multimap<std::uint32_t, std::uint32_t> copies;
    for (const std::vector<std::size_t>& group : corners_by_position(mesh, missing)) {
        dvec3 smooth(0.0);
        for (const std::size_t c : group) smooth += w[c].angle * w[c].face_normal;
        for (const std::size_t c : group) {
            const std::uint32_t v = mesh.indices[c];
            if (v >= missing.size() || !missing[v]) continue;
            dvec3 n = smooth;
            // A degenerate triangle's corner has no face normal to compare with: it takes the smooth one.
            if (creased && w[c].angle > 0.0) {
                n = dvec3(0.0);
                for (const std::size_t other : group) {
                    if (glm::dot(w[other].face_normal, w[c].face_normal) >= cos_crease)
                        n += w[other].angle * w[other].face_normal;
                }
            }
            assign(mesh, c, normalized(n), set, copies);
        }
    }
}

}  // namespace fflight::client
