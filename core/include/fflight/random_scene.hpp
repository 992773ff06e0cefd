// Random jobs that cover every feature of LIGHTING.md, from a seed: for the
// tests (OpenCL against the reference, the reference against Mesa) and for
// `fflight verify`.
#pragma once

#include <cstdint>
#include <random>

#include "fflight/scene.hpp"

namespace fflight {

struct random_scene_options {
    std::size_t vertices = 1000;
    std::size_t min_lights = 0;
    std::size_t max_lights = 8;
    // Stay outside Mesa's known-wrong cases (LIGHTING.md, "Mesa as an
    // independent check") and inside what its feedback mode returns:
    // clamped, no shininess 0 with attenuated or spot lights, no color
    // material with two-sided lighting.
    bool mesa_safe = false;
    bool allow_unclamped = true;
    bool allow_unorm8 = false;
};

job random_job(std::mt19937_64& rng, const random_scene_options& options);

// A scene job of `objects` random jobs' objects (options.vertices shared
// among them at random, so some may be empty), each with its own modelview,
// material, flags and color material; the lights, light model and output
// those of the first.
job random_scene_job(std::mt19937_64& rng, const random_scene_options& options, std::size_t objects);

}  // namespace fflight
