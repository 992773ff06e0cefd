// The OpenCL engine: picks PoCL's CPU device(s) (opencl_devices), builds
// lighting.cl once per variant and caches it (program_cache), and lights
// batches of jobs with zero-copy buffers, one launch per batch and device.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "fflight/compute_backend.hpp"
#include "fflight/opencl.hpp"
#include "fflight/opencl_devices.hpp"
#include "fflight/opencl_options.hpp"
#include "fflight/program_cache.hpp"

namespace fflight {

class opencl_device;

class opencl_engine final : public compute_backend {
  public:
    // Throws cl::opencl_error (or std::runtime_error) when no usable device
    // exists; builds the generic kernel variants before returning.
    explicit opencl_engine(const opencl_options& options = opencl_options::from_environment());
    ~opencl_engine() override;

    std::size_t device_count() const override { return devices_.size(); }
    const device_description& device(std::size_t index) const override;
    unsigned batch_key(const job& j) const override;
    using compute_backend::run;
    void run(std::size_t device, std::span<const work_item> items) override;
    // Starts the background builds deferred by opencl_options::defer_builds.
    void ready() override;

    const std::string& platform_name() const { return selection_.platform_name(); }
    unsigned work_group() const { return selection_.work_group(); }
    // Kernel variants built or being built (for info and tests).
    std::size_t program_count() const { return programs_->size(); }
    std::size_t exponent_program_count() const { return programs_->exponent_variants(); }
    // Waits for the variants being built in the background.
    void wait_for_builds() const { programs_->wait(); }

    // For benchmarks: seconds per launch of the kernel alone on `device` for
    // job `j` (its own specialized variant), over `launches` launches. With
    // `copy` false the buffers are created once and stay resident; with
    // `copy` true each launch copies the inputs in and the outputs out
    // (clEnqueueWriteBuffer/ReadBuffer), as an engine without host
    // pointers would.
    double benchmark_kernel(std::size_t device, job& j, lit_colors& out, int launches, bool copy);

  private:
    // Declared in the order they are made, released in reverse: the
    // devices (kernels, buffers, queues, sub-devices), the programs, the
    // context. The destructor first waits for the background builds.
    opencl_devices selection_;
    cl::handle<cl_context> context_;
    std::unique_ptr<program_cache> programs_;
    std::vector<std::unique_ptr<opencl_device>> devices_;
};

}  // namespace fflight
