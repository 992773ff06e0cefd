// The CPU reference against hand-computed colors: each term of the
// equation and each rule of LIGHTING.md.
#include <cmath>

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
