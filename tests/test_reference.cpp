// The CPU reference against hand-computed colors: each term of the
// equation and each rule of LIGHTING.md.
#include <algorithm>
#include <cmath>
#include <random>

#include "fflight/compare.hpp"
#include "fflight/random_scene.hpp"
#include "fflight/reference.hpp"
#include "hand_cases.hpp"
#include "test_support.hpp"

using namespace fflight;
using namespace fflight::test;

TEST_CASE("the reference computes each hand-worked case", "[reference]") {
    for (const hand_case& c : hand_cases()) {
        SECTION(c.name) {
            const vertex_colors got = reference_light_vertex(c.s, c.position, c.normal, c.color);
            CHECK_COLOR(got.front, c.front);
            if (c.back) CHECK_COLOR(got.back, *c.back);
            if (c.front_secondary) CHECK_COLOR(got.front_secondary, *c.front_secondary);
            if (c.back_secondary) CHECK_COLOR(got.back_secondary, *c.back_secondary);
        }
    }
}

TEST_CASE("reference_light writes the outputs the scene asks for", "[reference]") {
    scene s;
    s.lights = {light::gl_default(0)};
    SECTION("single-sided, single color: front only") {
        job j = one_vertex(s, {0, 0, 0}, {0, 0, 1});
        const lit_colors c = run_reference(j);
        CHECK(!c.front.empty());
        CHECK(c.back.empty());
        CHECK(c.front_secondary.empty());
        CHECK(c.back_secondary.empty());
        CHECK_COLOR(front_of(c), grey(0.84f));
    }
    SECTION("two-sided with separate specular: all four") {
        s.light_model.two_side = true;
        s.light_model.color_control = color_control::separate_specular_color;
        job j = one_vertex(s, {0, 0, 0}, {0, 0, 1});
        const lit_colors c = run_reference(j);
        CHECK(!c.back.empty());
        CHECK(!c.front_secondary.empty());
        CHECK(!c.back_secondary.empty());
    }
    SECTION("unorm8 rounds c·255 to nearest") {
        s.output.format = color_format::unorm8;
        job j = one_vertex(s, {0, 0, 0}, {0, 0, 1});
        const lit_colors c = run_reference(j);
        const unsigned char* b = c.front.as<unsigned char>();
        CHECK(int(b[0]) == 214);  // 0.84 · 255 = 214.2
        CHECK(int(b[3]) == 255);
    }
    SECTION("an empty mesh gives empty outputs") {
        job j;
        j.scene = s;
        j.mesh = mesh::allocate(0, false);
        const lit_colors c = run_reference(j);
        CHECK(c.vertex_count == 0);
    }
}

TEST_CASE("output is never NaN, even where infinities of both signs meet", "[reference]") {
    scene s;
    s.output.clamp = false;
    light plus = light::gl_default(1), minus = light::gl_default(2);
    plus.position = minus.position = {0, 0, 0, 1};
    plus.attenuation = minus.attenuation = {0.0f, 1.0f, 0.0f};
    plus.ambient = grey(1.0f);
    minus.ambient = grey(-1.0f);
    s.lights = {plus, minus};
    const vertex_colors c = reference_light_vertex(s, {0, 0, 0}, {0, 0, 1}, glm::vec4(1.0f));
    for (int k = 0; k < 4; ++k) CHECK(!std::isnan(c.front[k]));
    CHECK(c.front.r == 0.0f);
}

// compare_to_reference computes the conditioning only of the vertices that
// are off; it must decide as compare() with reference_light's
// ill_conditioned does.
TEST_CASE("compare_to_reference leaves out exactly the ill-conditioned vertices that are off", "[reference]") {
    random_scene_options o;
    o.vertices = 400;
    std::size_t ill_seen = 0, well_seen = 0;
    for (std::uint64_t seed = 20261218; seed < 20261218 + 24; ++seed) {
        std::mt19937_64 rng(seed);
        const job j = seed % 3 == 0 ? random_scene_job(rng, o, 5) : random_job(rng, o);
        std::vector<std::uint8_t> ill;
        const lit_colors expected = run_reference(j, &ill);
        INFO("seed " << seed);
        // The per-vertex answer agrees with the whole job's, padding included.
        for (std::size_t v = 0; v < j.mesh.vertex_count; ++v) REQUIRE(reference_ill_conditioned(j, v) == (ill[v] != 0));
        lit_colors actual = colors_part(expected, 0, expected.vertex_count);
        CHECK(compare_to_reference(j, actual, color_tolerance).within(color_tolerance));
        // One channel of one vertex off by ten times the tolerance: a failure
        // where the vertex is well-conditioned, left out (and counted) where
        // it is not.
        for (std::size_t v = 0; v < j.mesh.vertex_count; v += 37) {
            const bool lit =
                !j.is_scene() || std::any_of(j.objects.begin(), j.objects.end(), [v](const scene_object& x) {
                    return v >= x.first && v < x.first + x.vertex_count;
                });
            if (!lit) continue;  // a scene's padding: not compared
            float& c = actual.front.as<float>()[4 * v + 1];
            const float before = c;
            c += 10 * color_tolerance * std::max(1.0f, std::fabs(c));
            const color_difference d = compare_to_reference(j, actual, color_tolerance);
            if (ill[v]) {
                CHECK(d.within(color_tolerance));
                CHECK(d.skipped == 1);
                ++ill_seen;
            } else {
                CHECK_FALSE(d.within(color_tolerance));
                CHECK(d.vertex == v);
                CHECK(d.skipped == 0);
                ++well_seen;
            }
            CHECK(d.within(color_tolerance) == compare(expected, actual, &ill).within(color_tolerance));
            c = before;
        }
    }
    // Both kinds were tried.
    CHECK(well_seen > 100);
    CHECK(ill_seen > 0);
}
