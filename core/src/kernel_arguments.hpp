// The arguments of light_vertices by layout.h's FFL_ARG_* names, bound by one
// helper for every launch (the engine's and the benchmark's).
#pragma once

#include <array>

#include "fflight/opencl.hpp"
#include "fflight/scene.hpp"
#include "layout.h"

namespace fflight {

static_assert(FFL_ARG_FRONT + FFL_ARG_OUTPUTS == FFL_ARG_BUFFERS && FFL_ARG_CHUNK_COUNT == FFL_ARG_BUFFERS &&
                  FFL_ARG_COUNT == FFL_ARG_CHUNK_COUNT + 1,
              "layout.h: the buffers come first, the outputs last among them, then the chunk count");

struct kernel_arguments {
    cl_mem buffers[FFL_ARG_BUFFERS] = {};  // by FFL_ARG_*; output k at FFL_ARG_FRONT + k
    cl_int chunk_count = 0;

    // Sets every argument of `kernel`.
    void bind(cl_kernel kernel) const;
};

// The outputs of `o` in the kernel's order (FFL_ARG_FRONT + k).
inline std::array<host_buffer*, FFL_ARG_OUTPUTS> output_buffers(lit_colors& o) {
    return {&o.front, &o.back, &o.front_secondary, &o.back_secondary};
}

}  // namespace fflight
