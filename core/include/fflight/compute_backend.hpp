// What the dispatcher runs jobs on: a set of devices, each lighting a batch
// of jobs at a time. Implemented by the OpenCL engine and the CPU reference.
#pragma once

#include <cstddef>
#include <span>
#include <string>

#include "fflight/scene.hpp"

namespace fflight {

struct device_description {
    std::string name;  // e.g. "pthread-skylake-avx512-AMD EPYC"
    std::string path;  // stats.device: "opencl:<name>" or "reference"
    unsigned compute_units = 1;
    unsigned vector_width = 1;  // vertices per work-item (OpenCL)
};

class compute_backend {
  public:
    virtual ~compute_backend() = default;

    virtual std::size_t device_count() const = 0;
    virtual const device_description& device(std::size_t index) const = 0;

    // Jobs with equal keys may share one launch.
    virtual unsigned batch_key(const job& j) const = 0;

    // Lights jobs[i] into outputs[i] (allocated with lit_colors::allocate) on
    // `device`. Blocking; thread-safe; one call at a time per device is the
    // intended use (the dispatcher has one worker per device).
    virtual void run(std::size_t device, std::span<job* const> jobs, std::span<lit_colors* const> outputs) = 0;

    // Called once the backend has proven itself (the server's warm-up job):
    // background work it deferred may start.
    virtual void ready() {}
};

}  // namespace fflight
