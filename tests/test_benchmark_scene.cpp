// fflight::coherent_benchmark_job (benchmark_scene.hpp): the scanned-like
// mesh the coherent-mesh benchmarks light. Its promises: the vertex count
// asked, deterministic per seed, inside [-2.1,2.1]³, unit outward normals of
// the surface the vertices lie on, consecutive vertices close together, the
// benchmark scene's lights.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstddef>
#include <cstring>

#include "fflight/benchmark_scene.hpp"

using namespace fflight;

namespace {

glm::vec3 at(const float* f, std::size_t v) { return {f[3 * v], f[3 * v + 1], f[3 * v + 2]}; }

bool same_mesh(const job& a, const job& b) {
    const std::size_t n = 3 * a.mesh.vertex_count;
    return a.mesh.vertex_count == b.mesh.vertex_count &&
           std::memcmp(a.mesh.position_data(), b.mesh.position_data(), n * sizeof(float)) == 0 &&
           std::memcmp(a.mesh.normal_data(), b.mesh.normal_data(), n * sizeof(float)) == 0;
}

}  // namespace

TEST_CASE("coherent_benchmark_job: a coherent closed surface under the benchmark scene's lights", "[bench_scene]") {
    const std::size_t n = std::size_t{1} << 18;
    const job j = coherent_benchmark_job(n, 8);
    REQUIRE(j.mesh.vertex_count == n);
    const scene expected = benchmark_scene(8);
    REQUIRE(j.scene.lights.size() == expected.lights.size());
    for (std::size_t i = 0; i < expected.lights.size(); ++i) {
        CHECK(j.scene.lights[i].position == expected.lights[i].position);
        CHECK(j.scene.lights[i].spot_direction == expected.lights[i].spot_direction);
    }
    CHECK(j.scene.front.shininess == expected.front.shininess);

    const float* P = j.mesh.position_data();
    const float* N = j.mesh.normal_data();
    double worst_extent = 0, worst_length = 0, step_sum = 0, random_step_sum = 0;
    std::size_t inward = 0, steps = 0, off_surface = 0;
    const job random = benchmark_job(n, 8);
    for (std::size_t v = 0; v < n; ++v) {
        const glm::vec3 p = at(P, v), normal = at(N, v);
        for (int k = 0; k < 3; ++k) worst_extent = std::max(worst_extent, double(std::fabs(p[k])));
        worst_length = std::max(worst_length, std::fabs(double(glm::length(normal)) - 1.0));
        if (glm::dot(normal, p) <= 0) ++inward;
        if (v + 1 < n) {
            const glm::vec3 d = at(P, v + 1) - p;
            const double len = glm::length(d);
            random_step_sum += glm::length(at(random.mesh.position_data(), v + 1) - at(random.mesh.position_data(), v));
            if (len < 0.5) {  // along a row (not the jump back to the next row's start)
                step_sum += len;
                // The normal is the smooth surface's: a step along it leaves
                // the tangent plane by the noise (each vertex moved at most
                // 0.002 along its normal) and the curvature's len²·κ/2 (κ
                // well under 4 here), no more.
                if (std::fabs(glm::dot(d, normal)) > 0.004 + 2.0 * len * len + 1e-5) ++off_surface;
                ++steps;
            }
        }
    }
    CHECK(worst_extent <= 2.1);
    CHECK(worst_length <= 1e-6);
    CHECK(inward == 0);
    // Almost every step is along a row (one jump per row of ~360 vertices).
    REQUIRE(steps >= n - n / 100);
    // Consecutive vertices close together: far closer than the random
    // benchmark mesh's (about 3 apart in [-3,3]³).
    const double mean_step = step_sum / double(steps);
    CHECK(mean_step < 0.05);
    CHECK(mean_step < random_step_sum / double(n - 1) / 50);
    CHECK(off_surface == 0);
}

// What the mesh is for: under the benchmark scene's 8 lights, part of it
// lit (the header's ~11% of vertex-lights inside the cone and facing the
// light), and whole runs of 16 consecutive vertices outside a light's cone.
TEST_CASE("coherent_benchmark_job: the lights light part of it, and whole vectors are dark", "[bench_scene]") {
    const std::size_t n = std::size_t{1} << 18, lanes = 16;
    const job j = coherent_benchmark_job(n, 8);
    std::size_t lit = 0, outside_vectors = 0, vectors = 0;
    for (const light& l : j.scene.lights) {
        const glm::vec3 p(l.position), s = glm::normalize(l.spot_direction);
        const float cutoff = std::cos(glm::radians(l.spot_cutoff));
        for (std::size_t v0 = 0; v0 < n; v0 += lanes) {
            bool any_inside = false;
            for (std::size_t v = v0; v < v0 + lanes; ++v) {
                const glm::vec3 to_light = glm::normalize(p - at(j.mesh.position_data(), v));
                const bool inside = glm::dot(-to_light, s) >= cutoff;
                any_inside |= inside;
                lit += inside && glm::dot(at(j.mesh.normal_data(), v), to_light) > 0;
            }
            ++vectors;
            outside_vectors += !any_inside;
        }
    }
    const double lit_fraction = double(lit) / double(8 * n),
                 outside_fraction = double(outside_vectors) / double(vectors);
    INFO("lit " << lit_fraction << ", vectors wholly outside a cone " << outside_fraction);
    CHECK(lit_fraction > 0.08);
    CHECK(lit_fraction < 0.15);
    CHECK(outside_fraction > 0.05);
    CHECK(outside_fraction < 0.5);
}

TEST_CASE("coherent_benchmark_job: deterministic per seed, any vertex count", "[bench_scene]") {
    CHECK(same_mesh(coherent_benchmark_job(5000, 8, 3), coherent_benchmark_job(5000, 8, 3)));
    CHECK_FALSE(same_mesh(coherent_benchmark_job(5000, 8, 3), coherent_benchmark_job(5000, 8, 4)));
    for (std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{2}, std::size_t{7}, std::size_t{1001}}) {
        INFO(n << " vertices");
        const job j = coherent_benchmark_job(n, 1);
        REQUIRE(j.mesh.vertex_count == n);
        for (std::size_t v = 0; v < n; ++v) {
            const glm::vec3 p = at(j.mesh.position_data(), v), normal = at(j.mesh.normal_data(), v);
            CHECK(std::isfinite(p.x + p.y + p.z));
            CHECK(std::fabs(glm::length(normal) - 1.0f) <= 1e-6f);
            CHECK(glm::dot(normal, p) > 0);
        }
    }
}
