// LIGHTING.md's rules for valid state: a job that breaks one is refused whole,
// with the path of the offending field (`lights[3].spot_cutoff`).
#pragma once

#include <cstddef>
#include <span>
#include <string>

#include "fflight/scene.hpp"

namespace fflight {

// Throws fflight::error (invalid_argument) at the first broken rule.
void validate(const scene& s);
void validate(const job& j);

// Every value finite and within float32's range; `field` names the array,
// the error names the element (`mesh.normals[7]`).
void validate_finite(std::span<const float> values, const std::string& field);

// "12 is outside [0,128]"-style wording shared by the codec and validation.
std::string format_number(double value);
// A float32 as its shortest text: "179.9", not its double 179.89999389648438.
std::string format_number(float value);

}  // namespace fflight
