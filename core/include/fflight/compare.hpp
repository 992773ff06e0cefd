// Comparing two sets of lit colors channel by channel: the measure every
// correctness check uses (tests, `fflight verify`, the server's warm-up).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "fflight/scene.hpp"

namespace fflight {

// The tolerance between the OpenCL path and the reference: 1e-5 absolute,
// relative for channels above 1 (unclamped output).
inline constexpr float color_tolerance = 1e-5f;

struct color_difference {
    float worst = 0.0f;  // |a − e| / max(1, |e|), or 8-bit steps for unorm8
    std::string output;  // "front", "back", "front_secondary", "back_secondary"
    std::size_t vertex = 0;
    int channel = 0;
    float expected = 0.0f, actual = 0.0f;
    std::string mismatch;     // set when the two do not even have the same outputs
    std::size_t skipped = 0;  // ill-conditioned vertices left out

    bool within(float tolerance) const { return mismatch.empty() && worst <= tolerance; }
    std::string describe() const;
};

// `ill_conditioned` (from reference_light) leaves out the vertices float32
// cannot decide to the tolerance; they are counted in `skipped`.
color_difference compare(const lit_colors& expected, const lit_colors& actual,
                         const std::vector<std::uint8_t>* ill_conditioned = nullptr);

// `actual` against the reference's colors of `j` (`expected`, from
// reference_light without ill_conditioned, or computed here): the vertices
// off by more than `tolerance` that are ill-conditioned are left out and
// counted in `skipped`. within(tolerance) decides exactly as compare() with
// reference_light's ill_conditioned does, but the conditioning (twelve more
// evaluations of a vertex) is computed only for the vertices that are off,
// not for every vertex: the tests' oracle checks cost a thirteenth.
color_difference compare_to_reference(const job& j, const lit_colors& actual, float tolerance);
color_difference compare_to_reference(const job& j, const lit_colors& expected, const lit_colors& actual,
                                      float tolerance);

// Vertices [first, first + count) of `c` as colors of their own (one object
// of a scene's colors).
lit_colors colors_part(const lit_colors& c, std::size_t first, std::size_t count);

}  // namespace fflight
