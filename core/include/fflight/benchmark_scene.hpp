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

}  // namespace fflight
