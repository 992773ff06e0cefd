// Binding light_vertices' arguments.
#include "kernel_arguments.hpp"

namespace fflight {

void kernel_arguments::bind(cl_kernel kernel) const {
    for (cl_uint a = 0; a < FFL_ARG_BUFFERS; ++a) {
        cl::check(clSetKernelArg(kernel, a, sizeof(cl_mem), &buffers[a]), "clSetKernelArg");
    }
    cl::check(clSetKernelArg(kernel, FFL_ARG_CHUNK_COUNT, sizeof chunk_count, &chunk_count),
              "clSetKernelArg(chunk_count)");
}

}  // namespace fflight
