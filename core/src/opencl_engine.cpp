// The engine: a context over the selected devices, the program cache, and
// each device's launches.
#include "fflight/opencl_engine.hpp"

#include "layout.h"
#include "opencl_device.hpp"

namespace fflight {

namespace {

cl::handle<cl_context> make_context(const opencl_devices& selection) {
    const cl_context_properties props[] = {CL_CONTEXT_PLATFORM,
                                           reinterpret_cast<cl_context_properties>(selection.platform()), 0};
    cl_int status = CL_SUCCESS;
    cl::handle<cl_context> context(clCreateContext(props, static_cast<cl_uint>(selection.ids().size()),
                                                   selection.ids().data(), nullptr, nullptr, &status));
    cl::check(status, "clCreateContext");
    return context;
}

}  // namespace

opencl_engine::opencl_engine(const opencl_options& options)
    : selection_(options),
      context_(make_context(selection_)),
      programs_(std::make_unique<program_cache>(context_.get(), selection_.ids(), selection_.width(),
                                                !options.defer_builds, options.exponent_variants)) {
    const launch_settings settings{selection_.width(), selection_.work_group(), options.specialize};
    for (opencl_devices::device& d : selection_.devices()) {
        devices_.push_back(std::make_unique<opencl_device>(context_.get(), std::move(d), settings));
    }
    // The generic variant serves every job; build it now so the first job
    // does not wait for the compiler, and the 8-bit one in the background
    // (once ready() opens the background builds, when they are deferred).
    programs_->get({FFL_FEATURE_ALL, false});
    programs_->ready({FFL_FEATURE_ALL, true});
}

opencl_engine::~opencl_engine() {
    // Background builds use the context and the devices: wait for them first.
    programs_->wait();
}

void opencl_engine::ready() {
    if (programs_->open_background_builds()) programs_->ready({FFL_FEATURE_ALL, true});
}

const device_description& opencl_engine::device(std::size_t index) const { return devices_.at(index)->info(); }

unsigned opencl_engine::batch_key(const job& j) const {
    return j.scene.output.format == color_format::unorm8 ? 1u : 0u;
}

void opencl_engine::run(std::size_t device, std::span<const work_item> items) {
    devices_.at(device)->run(items, *programs_);
}

double opencl_engine::benchmark_kernel(std::size_t device, job& j, lit_colors& out, int launches, bool copy) {
    return devices_.at(device)->benchmark(j, out, launches, copy, *programs_);
}

}  // namespace fflight
