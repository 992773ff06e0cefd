#include "fflight/benchmark_scene.hpp"

#include <cmath>
#include <numbers>
#include <random>

namespace fflight {

namespace {

// Where light i of n sits: the cube corners (±1.5)³ for up to 8 lights, else
// a Fibonacci sphere of the same radius.
glm::vec3 light_place(std::size_t i, std::size_t n) {
    if (n <= 8) {
        return {i & 1 ? 1.5f : -1.5f, i & 2 ? 1.5f : -1.5f, i & 4 ? 1.5f : -1.5f};
    }
    const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
    const double y = 1.0 - 2.0 * (static_cast<double>(i) + 0.5) / static_cast<double>(n);
    const double r = std::sqrt(1.0 - y * y), phi = golden * static_cast<double>(i);
    const double radius = 1.5 * std::sqrt(3.0);
    return glm::vec3(glm::dvec3(r * std::cos(phi), y, r * std::sin(phi)) * radius);
}

}  // namespace

scene benchmark_scene(std::size_t lights) {
    scene s;
    s.front.emission = {0.05f, 0.02f, 0.0f, 1.0f};
    s.front.ambient = {0.2f, 0.2f, 0.2f, 1.0f};
    s.front.diffuse = {0.7f, 0.6f, 0.5f, 0.8f};
    s.front.specular = {0.8f, 0.8f, 0.8f, 1.0f};
    s.front.shininess = 32.0f;
    for (std::size_t i = 0; i < lights; ++i) {
        light l = light::gl_default(i);
        const glm::vec3 p = light_place(i, lights);
        l.position = glm::vec4(p, 1.0f);
        l.spot_direction = -p;
        l.spot_cutoff = 45.0f;
        l.spot_exponent = 8.0f;
        l.attenuation = {1.0f, 0.1f, 0.01f};
        l.ambient = {0.05f, 0.05f, 0.05f, 1.0f};
        l.diffuse = {0.5f, 0.5f, 0.5f, 1.0f};
        l.specular = {0.6f, 0.6f, 0.6f, 1.0f};
        s.lights.push_back(l);
    }
    return s;
}

job benchmark_job(std::size_t vertices, std::size_t lights, std::uint64_t seed) {
    job j;
    j.scene = benchmark_scene(lights);
    j.mesh = mesh::allocate(vertices, false);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> position(-3.0f, 3.0f), unit(-1.0f, 1.0f);
    for (std::size_t v = 0; v < vertices; ++v) {
        glm::vec3 n;
        float len;
        do {
            n = {unit(rng), unit(rng), unit(rng)};
            len = glm::length(n);
        } while (len > 1.0f || len < 0.1f);
        n /= len;
        for (int k = 0; k < 3; ++k) {
            j.mesh.position_data()[3 * v + k] = position(rng);
            j.mesh.normal_data()[3 * v + k] = n[k];
        }
    }
    return j;
}

}  // namespace fflight
