// One device of an OpenCL engine and its launches: the queue, the kernels of
// the variants it has run, and the host memory and buffer objects it reuses
// from launch to launch; it lights one batch of jobs per launch.
#pragma once

#include <map>
#include <mutex>
#include <span>
#include <vector>

#include "fflight/compute_backend.hpp"
#include "fflight/host_buffer.hpp"
#include "fflight/kernel_records.hpp"
#include "fflight/opencl_devices.hpp"
#include "fflight/program_cache.hpp"
#include "kernel_arguments.hpp"

namespace fflight {

// How the engine launches: shared by its devices.
struct launch_settings {
    unsigned width;       // vertices per work-item (FFL_WIDTH)
    unsigned work_group;  // work-items per work-group
    bool specialize;      // the batch's own variant once built (else the generic one only)
};

class opencl_device {
  public:
    opencl_device(cl_context context, opencl_devices::device&& device, const launch_settings& settings);

    const device_description& info() const { return info_; }

    // Lights `items` (one output format) in one launch: a lone item on
    // vector-width boundaries (a whole job, or a slice of a large one) in
    // its job's own arrays, others staged side by side. Thread-safe; the
    // dispatcher never contends it.
    void run(std::span<const work_item> items, program_cache& programs);

    // Seconds per launch of the kernel alone for `j` on its own variant,
    // over `launches` launches; see opencl_engine::benchmark_kernel.
    double benchmark(job& j, lit_colors& out, int launches, bool copy, program_cache& programs);

  private:
    struct batch;
    struct staged;

    cl_kernel kernel_for(program_key key, program_cache& programs);
    // The batch's variant once built, the generic one until then.
    cl_kernel kernel_for_batch(bool unorm8, program_cache& programs);
    batch stage_records(std::span<const work_item> items, std::span<const work_item> batch_items);
    void stage_tables(std::span<const work_item> items, const batch& b);
    staged stage_vertices(std::span<const work_item> items, const batch& b);
    void wrap_buffers(const batch& b, staged& s);
    void enqueue(cl_kernel kernel, const kernel_arguments& args, std::size_t first_chunk, const std::byte* const* out,
                 std::size_t out_bytes);
    cl::handle<cl_mem> create_buffer(void* host, std::size_t bytes, cl_mem_flags flags) const;

    cl_context context_;
    launch_settings settings_;
    device_description info_;
    opencl_devices::device device_;
    cl::handle<cl_command_queue> queue_;
    std::map<program_key, cl::handle<cl_kernel>> kernels_;
    std::mutex mutex_;

    // Grow-only host memory reused across launches.
    // A scene's items cut at its objects' bounds, one record each (the
    // object of each piece in piece_objects_; single jobs' pieces: npos).
    std::span<const work_item> split_objects(std::span<const work_item> items);
    std::vector<work_item> pieces_;
    std::vector<std::size_t> piece_objects_;

    kernel_records records_;
    host_buffer zeros_table_, chunk_table_, job_table_, light_table_, dummy_;
    host_buffer in_positions_, in_normals_, in_colors_;
    host_buffer out_[FFL_ARG_OUTPUTS];

    // Buffer objects over the host memory above, kept from launch to launch
    // while it stays where it is (creating and releasing ten per launch cost
    // small batches more than their kernel). After the memory they wrap, so
    // they are released first.
    struct wrapped {
        const void* host = nullptr;
        std::size_t bytes = 0;
        cl::handle<cl_mem> mem;
    };
    wrapped wrapped_[FFL_ARG_BUFFERS];
};

}  // namespace fflight
