// The texts of the OpenCL program, in its order: the embedded ones, or for
// kernel development those in FFLIGHT_KERNEL_DIR (read at each build, so
// they can be edited without rebuilding the host).
#pragma once

#include <string>
#include <vector>

namespace fflight {

// FFLIGHT_KERNEL_DIR, empty for the embedded sources.
std::string kernel_dir();

// One text per file of kernels/CMakeLists.txt's FFLIGHT_KERNEL_SOURCES.
std::vector<std::string> kernel_texts();

}  // namespace fflight
