// Building lighting.cl's variants, once each, and keeping them.
#include "fflight/program_cache.hpp"

#include <chrono>
#include <string>
#include <thread>

#include "kernel_sources.hpp"

namespace fflight {

namespace {

std::string exponent_options(const program_key& key) {
    std::string o;
    if (key.spot_exponent >= 0) o += " -DFFL_SPOT_EXPONENT=" + std::to_string(key.spot_exponent);
    if (key.shininess_front >= 0) o += " -DFFL_SHININESS_FRONT=" + std::to_string(key.shininess_front);
    if (key.shininess_back >= 0) o += " -DFFL_SHININESS_BACK=" + std::to_string(key.shininess_back);
    return o;
}

}  // namespace

program_cache::program_cache(cl_context context, std::vector<cl_device_id> devices, unsigned width, bool builds_open,
                             std::size_t max_exponent_variants)
    : context_(context),
      devices_(std::move(devices)),
      width_(width),
      builds_open_(builds_open),
      max_exponent_variants_(max_exponent_variants) {}

program_cache::~program_cache() { wait(); }

cl::handle<cl_program> program_cache::build(program_key key) const {
    const std::vector<std::string> texts = kernel_texts();
    std::vector<const char*> sources;
    std::vector<std::size_t> lengths;
    for (const std::string& t : texts) {
        sources.push_back(t.data());
        lengths.push_back(t.size());
    }
    cl_int status = CL_SUCCESS;
    cl::handle<cl_program> program(clCreateProgramWithSource(context_, static_cast<cl_uint>(sources.size()),
                                                             sources.data(), lengths.data(), &status));
    cl::check(status, "clCreateProgramWithSource");
    // Denormals flushed: high powers of small cosines land in float's
    // denormal range, where x86 arithmetic takes microcode assists; what is
    // flushed is below 1.2e-38.
    // -w for the embedded kernels: 16-wide vectors on a device without
    // AVX-512 make clang warn, once per inlined helper, that passing them
    // changes the ABI (over 200 warnings, and PoCL prints their count on
    // stderr at every build); every helper is inlined into the one kernel, so
    // no ABI is crossed. PoCL refuses -Wno-psabi, so all warnings go, but not
    // for kernels read from FFLIGHT_KERNEL_DIR (kernel development).
    const bool quiet = kernel_dir().empty();
    const std::string options = std::string(quiet ? "-w " : "") +
                                "-cl-std=CL1.2 -cl-denorms-are-zero -DFFL_WIDTH=" + std::to_string(width_) +
                                " -DFFL_FEATURES=" + std::to_string(key.features) +
                                " -DFFL_UNORM8=" + std::to_string(key.unorm8 ? 1 : 0) + exponent_options(key);
    status = clBuildProgram(program.get(), static_cast<cl_uint>(devices_.size()), devices_.data(), options.c_str(),
                            nullptr, nullptr);
    if (status != CL_SUCCESS) {
        std::size_t size = 0;
        clGetProgramBuildInfo(program.get(), devices_.front(), CL_PROGRAM_BUILD_LOG, 0, nullptr, &size);
        std::string log(size, '\0');
        clGetProgramBuildInfo(program.get(), devices_.front(), CL_PROGRAM_BUILD_LOG, size, log.data(), nullptr);
        throw cl::build_error(status, options, log);
    }
    return program;
}

cl_program program_cache::get(program_key key) {
    std::shared_future<program_ptr> entry;
    std::promise<program_ptr> promise;
    bool build_here = false;
    {
        std::lock_guard lock(mutex_);
        auto it = programs_.find(key);
        if (it == programs_.end()) {
            entry = promise.get_future().share();
            programs_.emplace(key, entry);
            if (key.has_exponents()) ++exponent_variants_;
            build_here = true;
        } else {
            entry = it->second;
        }
    }
    if (build_here) {
        try {
            promise.set_value(std::make_shared<cl::handle<cl_program>>(build(key)));
        } catch (...) {
            promise.set_exception(std::current_exception());
        }
    }
    return entry.get()->get();
}

bool program_cache::ready(program_key key) {
    std::lock_guard lock(mutex_);
    auto it = programs_.find(key);
    if (it == programs_.end()) {
        if (!builds_open_) return false;  // deferred: asked again once they are open
        if (key.has_exponents() && exponent_variants_ >= max_exponent_variants_) return false;
        if (key.has_exponents()) ++exponent_variants_;
        auto promise = std::make_shared<std::promise<program_ptr>>();
        programs_.emplace(key, promise->get_future().share());
        // Built off the dispatch path; the generic variant serves meanwhile.
        std::thread([this, key, promise] {
            try {
                promise->set_value(std::make_shared<cl::handle<cl_program>>(build(key)));
            } catch (...) {
                promise->set_exception(std::current_exception());
            }
        }).detach();
        return false;
    }
    if (it->second.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return false;
    try {
        it->second.get();
        return true;
    } catch (...) {
        return false;  // a variant that does not build is never used; the generic one is
    }
}

std::size_t program_cache::size() const {
    std::lock_guard lock(mutex_);
    return programs_.size();
}

std::size_t program_cache::exponent_variants() const {
    std::lock_guard lock(mutex_);
    return exponent_variants_;
}

void program_cache::wait() const {
    std::vector<std::shared_future<program_ptr>> pending;
    {
        std::lock_guard lock(mutex_);
        for (const auto& [key, entry] : programs_) pending.push_back(entry);
    }
    for (auto& f : pending) f.wait();
}

}  // namespace fflight
