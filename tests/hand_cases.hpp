// One-vertex scenes whose colors are worked out by hand from LIGHTING.md,
// one or more per term of the equation and per rule. test_reference runs
// them through the CPU reference, test_opencl through every kernel width:
// both paths are held to the equation itself, not only to each other.
#pragma once

#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "fflight/scene.hpp"

namespace fflight::test {

struct hand_case {
    std::string name;
    scene s;
    glm::vec3 position{0.0f};
    glm::vec3 normal{0.0f, 0.0f, 1.0f};
    glm::vec4 color{1.0f};
    glm::vec4 front;
    std::optional<glm::vec4> back;
    std::optional<glm::vec4> front_secondary;
    std::optional<glm::vec4> back_secondary;
};

inline glm::vec4 grey(float v, float a = 1.0f) { return {v, v, v, a}; }

inline std::vector<hand_case> hand_cases() {
    const float inf = std::numeric_limits<float>::infinity();
    std::vector<hand_case> cases;
    auto add = [&](std::string name, auto setup, glm::vec4 front) {
        hand_case c;
        c.name = std::move(name);
        setup(c);
        c.front = front;
        cases.push_back(std::move(c));
        return &cases.back();
    };
    auto sun = [](glm::vec4 position = {0, 0, 1, 0}) {
        light l = light::gl_default(0);
        l.position = position;
        return l;
    };

    // c = e_cm + a_cm·a_cs with no lights: 0 + 0.2·0.2.
    add(
        "GL defaults, no lights: emission + ambient·scene ambient", [](hand_case&) {}, grey(0.04f));
    add("emission adds; alpha is the diffuse material's, not emission's",
        [](hand_case& c) {
            c.s.front.emission = {0.1f, 0.2f, 0.3f, 0.5f};
        },
        {0.14f, 0.24f, 0.34f, 1.0f});
    add("scene ambient times material ambient, per channel",
        [](hand_case& c) {
            c.s.light_model.ambient = {0.5f, 0.25f, 0.0f, 1.0f};
            c.s.front.ambient = {0.2f, 0.4f, 0.6f, 1.0f};
        },
        {0.1f, 0.1f, 0.0f, 1.0f});
    add(
        "light ambient counts even facing away: 0.04 + 0.2·0.5",
        [&](hand_case& c) {
            light l = light::gl_default(1);
            l.ambient = grey(0.5f);
            c.s.lights = {l};
            c.normal = {0, 0, -1};
        },
        grey(0.14f));
    add(
        "diffuse head-on: 0.04 + 0.8", [&](hand_case& c) { c.s.lights = {sun()}; }, grey(0.84f));
    add(
        "diffuse at an angle: 0.04 + 0.8·0.8",
        [&](hand_case& c) {
            c.s.lights = {sun()};
            c.normal = {0.0f, 0.6f, 0.8f};
        },
        grey(0.68f));
    add(
        "no light from behind",
        [&](hand_case& c) {
            c.s.lights = {sun()};
            c.normal = {0, 0, -1};
        },
        grey(0.04f));
    add(
        "Blinn-Phong, infinite viewer: ĥ = norm(VP + z), (n·ĥ)^10 = 0.9^5",
        [&](hand_case& c) {
            c.s.lights = {sun({0.6f, 0.0f, 0.8f, 0.0f})};
            c.s.front.specular = grey(0.5f);
            c.s.front.shininess = 10.0f;
        },
        grey(0.04f + 0.64f + 0.5f * 0.59049f));
    add(
        "Blinn-Phong, local viewer: VP_e = VP here, so ĥ = VP and (n·ĥ)^10 = 0.8^10",
        [&](hand_case& c) {
            c.s.lights = {sun({0.6f, 0.0f, 0.8f, 0.0f})};
            c.s.front.specular = grey(0.5f);
            c.s.front.shininess = 10.0f;
            c.s.light_model.local_viewer = true;
            c.position = {-3.0f, 0.0f, -4.0f};
        },
        grey(0.7336870912f));
    add(
        "f_i: no highlight when n·VP <= 0, even with shininess 0",
        [&](hand_case& c) {
            c.s.lights = {sun()};
            c.s.front.specular = grey(1.0f);
            c.normal = {0, 0, -1};
        },
        grey(0.04f));
    add(
        "0^0 = 1: shininess 0 gives the full highlight where n·VP > 0, even if n·ĥ <= 0",
        [&](hand_case& c) {
            c.s.lights = {sun({1, 0, 0, 0})};
            c.s.front.specular = grey(0.25f);
            c.normal = {0.6f, 0.0f, -0.8f};
        },
        grey(0.04f + 0.48f + 0.25f));
    add(
        "shininess 1 with n·ĥ < 0: no highlight",
        [&](hand_case& c) {
            c.s.lights = {sun({1, 0, 0, 0})};
            c.s.front.specular = grey(0.25f);
            c.s.front.shininess = 1.0f;
            c.normal = {0.6f, 0.0f, -0.8f};
        },
        grey(0.04f + 0.48f));
    add(
        "attenuation uses the distance: 1/(1 + 0.5·2 + 0.25·4)",
        [&](hand_case& c) {
            light l = sun({0, 0, 2, 1});
            l.attenuation = {1.0f, 0.5f, 0.25f};
            c.s.lights = {l};
        },
        grey(0.04f + 0.8f / 3.0f));
    add(
        "a positional light's w divides its position",
        [&](hand_case& c) {
            light l = sun({0, 0, 4, 2});
            l.attenuation = {1.0f, 0.5f, 0.25f};
            c.s.lights = {l};
        },
        grey(0.04f + 0.8f / 3.0f));
    add(
        "a directional light is not attenuated",
        [&](hand_case& c) {
            light l = sun();
            l.attenuation = {2.0f, 1.0f, 1.0f};
            c.s.lights = {l};
        },
        grey(0.84f));
    add(
        "the modelview moves the vertex into eye space",
        [&](hand_case& c) {
            light l = sun({0, 0, 1, 1});
            l.attenuation = {1.0f, 0.5f, 0.25f};
            c.s.lights = {l};
            c.s.modelview[3] = glm::vec4(0.0f, 0.0f, -1.0f, 1.0f);
        },
        grey(0.04f + 0.8f / 3.0f));
    add(
        "spotlight inside the cone: x = 2/√4.25, spot = x² = 16/17, on all three terms",
        [&](hand_case& c) {
            light l = sun({0, 0, 2, 1});
            l.spot_direction = {0, 0, -1};
            l.spot_cutoff = 45.0f;
            l.spot_exponent = 2.0f;
            l.ambient = grey(0.5f);
            c.s.lights = {l};
            c.position = {0.5f, 0.0f, 0.0f};
        },
        grey(0.8645778824623676f));
    add(
        "outside the cone the light gives nothing, ambient included",
        [&](hand_case& c) {
            light l = sun({0, 0, 2, 1});
            l.spot_direction = {0, 0, -1};
            l.spot_cutoff = 45.0f;
            l.ambient = grey(0.5f);
            c.s.lights = {l};
            c.position = {3.0f, 0.0f, 0.0f};
        },
        grey(0.04f));
    for (const auto& [x, expect] : {std::pair{-1e-8f, 0.04f}, std::pair{0.0f, 0.14f}, std::pair{-1.0f, 0.04f}}) {
        add(
            "cutoff 90 is exactly cos 0: x = " + std::to_string(x),
            [&, x = x](hand_case& c) {
                light l = light::gl_default(1);
                l.position = {0, 0, 0, 1};
                l.spot_direction = {1, 0, 0};
                l.spot_cutoff = 90.0f;
                l.ambient = grey(0.5f);
                c.s.lights = {l};
                c.position = {x, 1.0f, 0.0f};
            },
            grey(expect));
    }
    add(
        "directional spotlight inside: P_pliV = -P̂",
        [&](hand_case& c) {
            light l = sun();
            l.spot_direction = {0, 0, -1};
            l.spot_cutoff = 30.0f;
            c.s.lights = {l};
        },
        grey(0.84f));
    add(
        "directional spotlight with exponent: x = 0.8, spot = 0.64",
        [&](hand_case& c) {
            light l = sun();
            l.spot_direction = {0.6f, 0.0f, -0.8f};
            l.spot_cutoff = 45.0f;
            l.spot_exponent = 2.0f;
            c.s.lights = {l};
        },
        grey(0.04f + 0.64f * 0.8f));
    add(
        "directional spotlight outside: dark, ambient included",
        [&](hand_case& c) {
            light l = sun();
            l.spot_direction = {1, 0, 0};
            l.spot_cutoff = 45.0f;
            l.ambient = grey(0.5f);
            c.s.lights = {l};
        },
        grey(0.04f));
    add(
        "a vertex at a positional light: VP = 0, only its ambient, with att = 1/k0",
        [&](hand_case& c) {
            light l = sun({1, 2, 3, 1});
            l.ambient = grey(0.5f);
            l.attenuation = {2.0f, 0.0f, 0.0f};
            c.s.lights = {l};
            c.s.front.specular = grey(1.0f);
            c.position = {1, 2, 3};
        },
        grey(0.04f + 0.5f * 0.2f * 0.5f));
    add(
        "a zero normal stays zero under normalize: ambient and emission only",
        [&](hand_case& c) {
            c.s.lights = {sun()};
            c.s.normalize = true;
            c.s.front.specular = grey(1.0f);
            c.s.front.emission = grey(0.1f);
            c.normal = {0, 0, 0};
        },
        grey(0.14f));
    {
        hand_case* h = add(
            "zero-length halfway vector: ĥ = 0, and 0^0 gives the full highlight",
            [&](hand_case& c) {
                c.s.lights = {sun({0, 0, -1, 0})};
                c.s.front.specular = grey(0.5f);
                c.s.output.clamp = false;
                c.normal = {0, 0, -1};
            },
            grey(1.34f));
        (void)h;
    }
    add(
        "zero-length halfway vector with shininess 5: no highlight",
        [&](hand_case& c) {
            c.s.lights = {sun({0, 0, -1, 0})};
            c.s.front.specular = grey(0.5f);
            c.s.front.shininess = 5.0f;
            c.normal = {0, 0, -1};
        },
        grey(0.84f));
    add(
        "alpha is the diffuse material's alpha, not a sum",
        [&](hand_case& c) {
            c.s.lights = {sun()};
            c.s.front.diffuse = {0.8f, 0.8f, 0.8f, 0.3f};
            c.s.front.emission = {0.0f, 0.0f, 0.0f, 0.9f};
            c.s.front.ambient = {0.2f, 0.2f, 0.2f, 0.5f};
        },
        grey(0.84f, 0.3f));
    add(
        "clamped: 1.64 becomes 1",
        [&](hand_case& c) {
            light l = sun();
            l.diffuse = grey(2.0f);
            c.s.lights = {l};
        },
        grey(1.0f));
    add(
        "unclamped: 1.64 stays",
        [&](hand_case& c) {
            light l = sun();
            l.diffuse = grey(2.0f);
            c.s.lights = {l};
            c.s.output.clamp = false;
        },
        grey(1.64f));
    add("clamped below: a negative light color gives 0",
        [&](hand_case& c) {
            light l = sun();
            l.diffuse = grey(-1.0f);
            c.s.lights = {l};
        },
        {0.0f, 0.0f, 0.0f, 1.0f});
    add("unclamped below: -0.76 stays",
        [&](hand_case& c) {
            light l = sun();
            l.diffuse = grey(-1.0f);
            c.s.lights = {l};
            c.s.output.clamp = false;
        },
        {-0.76f, -0.76f, -0.76f, 1.0f});
    add("an attenuation denominator of 0 is unbounded: touched channels clamp to 1",
        [&](hand_case& c) {
            light l = light::gl_default(1);
            l.position = {0, 0, 0, 1};
            l.attenuation = {0.0f, 1.0f, 0.0f};
            l.ambient = {0.5f, 0.0f, 0.5f, 1.0f};
            c.s.lights = {l};
        },
        {1.0f, 0.04f, 1.0f, 1.0f});
    add("... and are +inf unclamped; untouched channels are finite",
        [&](hand_case& c) {
            light l = light::gl_default(1);
            l.position = {0, 0, 0, 1};
            l.attenuation = {0.0f, 1.0f, 0.0f};
            l.ambient = {0.5f, 0.0f, 0.5f, 1.0f};
            c.s.lights = {l};
            c.s.output.clamp = false;
        },
        {inf, 0.04f, inf, 1.0f});
    {
        hand_case* h = add(
            "two-sided: the back color uses the back material and -n",
            [&](hand_case& c) {
                c.s.lights = {sun()};
                c.s.light_model.two_side = true;
                c.s.back.diffuse = {0.2f, 0.9f, 0.3f, 0.7f};
                c.normal = {0, 0, -1};
            },
            grey(0.04f));
        h->back = glm::vec4(0.24f, 0.94f, 0.34f, 0.7f);
    }
    {
        hand_case* h = add(
            "two-sided, back highlight uses the back shininess and f with -n",
            [&](hand_case& c) {
                c.s.lights = {sun({0.6f, 0.0f, 0.8f, 0.0f})};
                c.s.light_model.two_side = true;
                c.s.back.specular = grey(0.5f);
                c.s.back.shininess = 10.0f;
                c.s.front.specular = grey(1.0f);
                c.normal = {0, 0, -1};
            },
            grey(0.04f));
        h->back = grey(0.04f + 0.64f + 0.5f * 0.59049f);
    }
    {
        hand_case* h = add(
            "separate specular color: primary without the highlight, secondary alpha 0",
            [&](hand_case& c) {
                c.s.lights = {sun()};
                c.s.front.specular = grey(0.1f);
                c.s.light_model.color_control = color_control::separate_specular_color;
            },
            grey(0.84f));
        h->front_secondary = grey(0.1f, 0.0f);
    }
    add(
        "single color: the highlight is in the one color",
        [&](hand_case& c) {
            c.s.lights = {sun()};
            c.s.front.specular = grey(0.1f);
        },
        grey(0.94f));

    const glm::vec4 vc(0.5f, 0.25f, 1.0f, 0.6f);
    auto with_cm = [&](color_material_mode mode, face f = face::front_and_back) {
        return [=](hand_case& c) {
            c.s.lights = {sun()};
            c.s.color_material = color_material{f, mode};
            c.color = vc;
        };
    };
    add("color material diffuse: d_cm = vertex color (alpha too)", with_cm(color_material_mode::diffuse),
        {0.54f, 0.29f, 1.0f, 0.6f});
    add("color material ambient: a_cm = vertex color", with_cm(color_material_mode::ambient),
        {0.9f, 0.85f, 1.0f, 1.0f});
    add("color material ambient_and_diffuse", with_cm(color_material_mode::ambient_and_diffuse),
        {0.6f, 0.3f, 1.0f, 0.6f});
    add("color material emission: e_cm = vertex color",
        [&](hand_case& c) {
            light l = sun();
            l.diffuse = grey(0.0f);
            c.s.lights = {l};
            c.s.color_material = color_material{face::front_and_back, color_material_mode::emission};
            c.color = vc;
        },
        {0.54f, 0.29f, 1.0f, 1.0f});
    add("color material specular: s_cm = vertex color",
        [&](hand_case& c) {
            c.s.lights = {sun()};
            c.s.front.diffuse = {0, 0, 0, 1};
            c.s.color_material = color_material{face::front_and_back, color_material_mode::specular};
            c.color = vc;
        },
        {0.54f, 0.29f, 1.0f, 1.0f});
    {
        hand_case* h = add("color material on the front face only leaves the back material alone",
                           [&](hand_case& c) {
                               with_cm(color_material_mode::diffuse, face::front)(c);
                               c.s.light_model.two_side = true;
                               c.s.back.diffuse = {0.1f, 0.2f, 0.3f, 0.4f};
                               c.normal = {0, 0, 1};
                           },
                           {0.54f, 0.29f, 1.0f, 0.6f});
        h->back = glm::vec4(0.04f, 0.04f, 0.04f, 0.4f);
    }
    {
        hand_case* h = add(
            "color material on the back face only",
            [&](hand_case& c) {
                with_cm(color_material_mode::diffuse, face::back)(c);
                c.s.light_model.two_side = true;
                c.normal = {0, 0, -1};
            },
            grey(0.04f));
        h->back = glm::vec4(0.54f, 0.29f, 1.0f, 0.6f);
    }
    add(
        "normals go through the inverse transpose (non-uniform modelview), unnormalized",
        [&](hand_case& c) {
            c.s.lights = {sun({0, 1, 0, 0})};
            c.s.modelview[0][0] = 2.0f;
            c.normal = {0.70710678f, 0.70710678f, 0.0f};
        },
        grey(0.6056854240f));
    add(
        "... and normalized when asked",
        [&](hand_case& c) {
            c.s.lights = {sun({0, 1, 0, 0})};
            c.s.modelview[0][0] = 2.0f;
            c.s.normalize = true;
            c.normal = {0.70710678f, 0.70710678f, 0.0f};
        },
        grey(0.7555417528f));
    add(
        "a uniform scale shrinks the eye normal without rescale_normal",
        [&](hand_case& c) {
            c.s.lights = {sun()};
            c.s.modelview = glm::mat4(2.0f);
            c.s.modelview[3][3] = 1.0f;
        },
        grey(0.44f));
    add(
        "rescale_normal restores it",
        [&](hand_case& c) {
            c.s.lights = {sun()};
            c.s.modelview = glm::mat4(2.0f);
            c.s.modelview[3][3] = 1.0f;
            c.s.rescale_normal = true;
        },
        grey(0.84f));
    add(
        "a long normal is not normalized unless asked",
        [&](hand_case& c) {
            c.s.lights = {sun()};
            c.s.output.clamp = false;
            c.normal = {0, 0, 2};
        },
        grey(1.64f));
    add(
        "several lights add; light 1's GL defaults are black",
        [&](hand_case& c) {
            light second = light::gl_default(1);
            second.position = {0, 0, 1, 0};
            c.s.lights = {sun(), second};
        },
        grey(0.84f));
    return cases;
}

}  // namespace fflight::test
