// The benchmark scene of the performance issue, so that every figure
// (kernel, reference, end to end) is measured on the same work: N vertices
// uniform in [-3,3]³ with random unit normals; positional spotlights around
// the origin aimed at it (cube corners for 8, a sphere otherwise), cutoff
// 45°, exponent 8, attenuation (1, 0.1, 0.01); a specular material with
// shininess 32; infinite viewer, one-sided, clamped.
#pragma once

#include <cstdint>

#include "fflight/scene.hpp"

namespace fflight {

scene benchmark_scene(std::size_t lights);
job benchmark_job(std::size_t vertices, std::size_t lights, std::uint64_t seed = 1);
// The benchmark job's mesh cut into `objects` objects of (nearly) equal
// size, under the same lights: object 0 as the benchmark job (the identity
// modelview and its material), each other turned about y by its own angle
// and moved a little, with its own diffuse color and shininess.
job benchmark_scene_job(std::size_t vertices, std::size_t lights, std::size_t objects, std::uint64_t seed = 1);

}  // namespace fflight
