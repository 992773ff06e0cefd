// The version of fflightd and fflight: what --version prints, `info`
// reports and fflight_build_info labels. FFLIGHT_VERSION is CMake's
// project(VERSION), defined for every target that links fflight_core.
#pragma once

#include <string_view>

namespace fflight {

inline constexpr std::string_view build_version = FFLIGHT_VERSION;

}  // namespace fflight
