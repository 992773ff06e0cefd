// The plain scalar loop (issue 19's baseline "a plain scalar loop"): the
// fixed-function lighting of ../shared/LIGHTING.md the way a developer
// would write it without SIMD: one thread, float and glm::vec3, a loop over
// the vertices with a loop over the lights inside, std::pow for the spot
// and specular exponents, no intrinsics, no OpenMP, the compiler's normal
// flags. What the lights and the material give per light (the color
// products, the normalized spot direction, the cutoff's cosine) is worked
// out once before the loop, as such a developer would.
//
// It covers what the benchmark scene uses: positional and directional
// lights, attenuation, spotlights, specular, infinite or local viewer, an
// affine modelview (normals by its inverse transpose, not normalized),
// one-sided lighting, clamping, float32 colors. Anything else (two-sided,
// color material, separate specular color, normalize/rescale, unclamped
// or unorm8 output) throws std::invalid_argument.
#pragma once

#include "fflight/scene.hpp"

namespace fflight::bench {

// Lights `j`'s vertices into `out` (j.mesh.vertex_count RGBA float32
// colors: 4 floats per vertex).
void scalar_light(const job& j, float* out);

}  // namespace fflight::bench
