// The OpenCL engine: picks PoCL's CPU device(s), builds lighting.cl once per
// variant and caches it, and lights batches of jobs with zero-copy buffers
// (CL_MEM_USE_HOST_PTR over page-aligned host memory).
#pragma once

#include <atomic>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "fflight/compute_backend.hpp"
#include "fflight/kernel_records.hpp"
#include "fflight/opencl.hpp"

namespace fflight {

struct opencl_options {
    // Platform: a case-insensitive substring of its name; empty prefers PoCL.
    std::string platform;
    // Devices: "auto", "all", a comma-separated index list ("0,2"), or a
    // case-insensitive substring of the device name; ":split" or ":split=K"
    // after any of them partitions each device into sub-devices of K
    // compute units (default 1).
    std::string devices = "auto";
    unsigned vector_width = 0;  // vertices per work-item (1, 4, 8, 16); 0: twice the device's preferred width, up to 16
    unsigned work_group = 0;    // work-items per work-group; 0: default
    bool specialize = true;     // compile variants for the features batches use (else generic only)
    // Background builds (the 8-bit generic variant, specialized ones) wait
    // for ready(): a server's start then compiles only what its first job
    // needs, without them competing for the cores.
    bool defer_builds = false;

    // FFLIGHT_OPENCL_PLATFORM, FFLIGHT_OPENCL_DEVICES, FFLIGHT_VECTOR_WIDTH,
    // FFLIGHT_WORK_GROUP, FFLIGHT_SPECIALIZE (0 or 1) override the defaults.
    static opencl_options from_environment();
};

// The vertices per work-item an engine takes when opencl_options leaves it
// to the devices: twice their smallest preferred float vector width, up to
// 16, rounded down to a width lighting.cl is written for (1, 4, 8, 16).
unsigned default_vector_width(unsigned preferred_float_width);

class opencl_engine final : public compute_backend {
  public:
    // Throws cl::opencl_error (or std::runtime_error) when no usable device
    // exists; builds the generic kernel variants before returning.
    explicit opencl_engine(const opencl_options& options = opencl_options::from_environment());
    ~opencl_engine() override;

    std::size_t device_count() const override { return devices_.size(); }
    const device_description& device(std::size_t index) const override;
    unsigned batch_key(const job& j) const override;
    void run(std::size_t device, std::span<job* const> jobs, std::span<lit_colors* const> outputs) override;
    // Starts the background builds deferred by opencl_options::defer_builds.
    void ready() override;

    const std::string& platform_name() const { return platform_name_; }
    unsigned work_group() const { return work_group_; }
    // Kernel variants built or being built (for info and tests).
    std::size_t program_count() const;
    // Waits for the variants being built in the background.
    void wait_for_builds() const;

    // For benchmarks: seconds per launch of the kernel alone on `device` for
    // job `j` (its own specialized variant), over `launches` launches. With
    // `copy` false the buffers are created once and stay resident; with
    // `copy` true each launch copies the inputs in and the outputs out
    // (clEnqueueWriteBuffer/ReadBuffer), as an engine without host
    // pointers would.
    double benchmark_kernel(std::size_t device, job& j, lit_colors& out, int launches, bool copy);

  private:
    struct device_state;
    struct program_key {
        unsigned features;
        bool unorm8;
        auto operator<=>(const program_key&) const = default;
    };

    // The program for `key`, building it now if needed (blocking).
    cl_program program_for(program_key key);
    // Whether `key`'s program is built; if it is not even started, starts
    // building it in the background.
    bool program_ready(program_key key);
    cl::handle<cl_program> build_program(program_key key) const;
    cl_kernel kernel_for(device_state& d, program_key key);

    std::string platform_name_;
    cl::handle<cl_context> context_;
    std::vector<std::unique_ptr<device_state>> devices_;
    std::vector<cl_device_id> device_ids_;
    unsigned width_ = 16;
    unsigned work_group_ = 16;
    bool specialize_ = true;
    std::atomic<bool> builds_open_{true};  // background builds may start

    mutable std::mutex programs_mutex_;
    using program_ptr = std::shared_ptr<cl::handle<cl_program>>;
    std::map<program_key, std::shared_future<program_ptr>> programs_;
};

}  // namespace fflight
