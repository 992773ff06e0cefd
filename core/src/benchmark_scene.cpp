#include "fflight/benchmark_scene.hpp"

#include <algorithm>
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

job coherent_benchmark_job(std::size_t vertices, std::size_t lights, std::uint64_t seed) {
    job j;
    j.scene = benchmark_scene(lights);
    j.mesh = mesh::allocate(vertices, false);
    if (vertices == 0) return j;
    const std::size_t rows = std::max<std::size_t>(
        1, static_cast<std::size_t>(std::llround(std::sqrt(static_cast<double>(vertices) / 2.0))));
    const std::size_t columns = (vertices + rows - 1) / rows;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi), noise(-0.002, 0.002);
    const double p0 = phase(rng), p1 = phase(rng), p2 = phase(rng), p3 = phase(rng);
    // The smooth surface at latitude t (0 at +y, pi at -y) and longitude f.
    const auto surface = [&](double t, double f) {
        const double bumps = 0.6 * std::sin(6.0 * t + p0) * std::cos(5.0 * f + p1) +
                             0.4 * std::sin(11.0 * t + p2) * std::sin(9.0 * f + p3);
        const double r = 1.0 + 0.03 * bumps;
        return glm::dvec3(2.0 * std::sin(t) * std::cos(f), 1.8 * std::cos(t), 1.92 * std::sin(t) * std::sin(f)) * r;
    };
    const double h = 1e-5;
    for (std::size_t v = 0; v < vertices; ++v) {
        const std::size_t row = v / columns, column = v % columns;
        const double t = std::numbers::pi * (static_cast<double>(row) + 0.5) / static_cast<double>(rows);
        const double f = 2.0 * std::numbers::pi * static_cast<double>(column) / static_cast<double>(columns);
        const glm::dvec3 p = surface(t, f);
        const glm::dvec3 dt = surface(t + h, f) - surface(t - h, f);
        const glm::dvec3 df = surface(t, f + h) - surface(t, f - h);
        glm::dvec3 n = glm::normalize(glm::cross(dt, df));
        if (glm::dot(n, p) < 0) n = -n;
        const glm::dvec3 q = p + n * noise(rng);
        for (int k = 0; k < 3; ++k) {
            j.mesh.position_data()[3 * v + k] = static_cast<float>(q[k]);
            j.mesh.normal_data()[3 * v + k] = static_cast<float>(n[k]);
        }
    }
    return j;
}

job benchmark_scene_job(std::size_t vertices, std::size_t lights, std::size_t objects, std::uint64_t seed) {
    const job whole = benchmark_job(vertices, lights, seed);
    objects = std::max<std::size_t>(objects, 1);
    std::vector<job> parts(objects);
    std::size_t at = 0;
    for (std::size_t k = 0; k < objects; ++k) {
        const std::size_t n = vertices / objects + (k < vertices % objects ? 1 : 0);
        job& p = parts[k];
        p.scene = whole.scene;
        if (k > 0) {
            const double angle = 2.399963229728653 * static_cast<double>(k);  // the golden angle
            const auto c = static_cast<float>(std::cos(angle)), s = static_cast<float>(std::sin(angle));
            p.scene.modelview = glm::mat4(glm::vec4(c, 0, -s, 0), glm::vec4(0, 1, 0, 0), glm::vec4(s, 0, c, 0),
                                          glm::vec4(0.1f * s, 0.05f * c, 0.1f * c, 1));
            const float t = static_cast<float>(k % 16) / 16.0f;
            p.scene.front.diffuse = {0.4f + 0.5f * t, 0.7f - 0.4f * t, 0.3f + 0.2f * t, 0.8f};
            p.scene.front.shininess = 8.0f + static_cast<float>(k % 5) * 12.0f;
        }
        p.mesh = mesh::allocate(n, false);
        std::copy_n(whole.mesh.position_data() + 3 * at, 3 * n, p.mesh.position_data());
        std::copy_n(whole.mesh.normal_data() + 3 * at, 3 * n, p.mesh.normal_data());
        at += n;
    }
    std::vector<const job*> ptrs;
    for (const job& p : parts) ptrs.push_back(&p);
    return make_scene(whole.scene, ptrs);
}

}  // namespace fflight
