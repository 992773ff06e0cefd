// What the dispatcher runs jobs on: a set of devices, each lighting a batch
// of jobs at a time. Implemented by the OpenCL engine and the CPU reference.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "fflight/scene.hpp"

namespace fflight {

struct device_description {
    std::string name;  // e.g. "pthread-skylake-avx512-AMD EPYC"
    std::string path;  // stats.device: "opencl:<name>" or "reference"
    unsigned compute_units = 1;
    unsigned vector_width = 1;  // vertices per work-item (OpenCL)
};

// A range of one job's vertices to light, and the job's output.
struct work_item {
    job* j = nullptr;
    lit_colors* out = nullptr;
    std::size_t first = 0;  // the first vertex
    std::size_t count = 0;  // vertices from `first`

    static work_item whole(job& j, lit_colors& out) { return {&j, &out, 0, j.mesh.vertex_count}; }
    bool is_whole() const { return first == 0 && count == j->mesh.vertex_count; }
};

class compute_backend {
  public:
    virtual ~compute_backend() = default;

    virtual std::size_t device_count() const = 0;
    virtual const device_description& device(std::size_t index) const = 0;

    // Jobs with equal keys may share one launch.
    virtual unsigned batch_key(const job& j) const = 0;

    // Lights each item's vertices [first, first + count) of its job into the
    // same vertices of its output (allocated with lit_colors::allocate for the
    // whole job), leaving the output's other vertices as they are: a large
    // job's slices land in its own arrays, and a slice's colors are those of
    // the same vertices lit unsliced, bit for bit. Blocking; thread-safe; one
    // call at a time per device is the intended use (the dispatcher has one
    // worker per device). Items of one call share a batch_key.
    virtual void run(std::size_t device, std::span<const work_item> items) = 0;

    // Lights jobs[i] whole into outputs[i].
    void run(std::size_t device, std::span<job* const> jobs, std::span<lit_colors* const> outputs) {
        std::vector<work_item> items(jobs.size());
        for (std::size_t i = 0; i < jobs.size(); ++i) items[i] = work_item::whole(*jobs[i], *outputs[i]);
        run(device, items);
    }

    // Called once the backend has proven itself (the server's warm-up job):
    // background work it deferred may start.
    virtual void ready() {}
};

}  // namespace fflight
