// A thin layer over the OpenCL C API: every call checked, errors as typed
// exceptions that keep the cl_int and the failing call, and RAII handles.
#pragma once

#ifndef CL_TARGET_OPENCL_VERSION
#define CL_TARGET_OPENCL_VERSION 300
#endif
#include <CL/cl.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace fflight::cl {

const char* error_name(cl_int status);

class opencl_error : public std::runtime_error {
  public:
    opencl_error(cl_int status, const std::string& call)
        : std::runtime_error(call + " failed: " + error_name(status) + " (" + std::to_string(status) + ")"),
          status_(status) {}
    cl_int status() const { return status_; }

  private:
    cl_int status_;
};

// A program that did not compile, with the compiler's log.
class build_error : public opencl_error {
  public:
    build_error(cl_int status, const std::string& options, std::string log)
        : opencl_error(status, "clBuildProgram(" + options + ")"), log_(std::move(log)) {}
    const std::string& log() const { return log_; }

  private:
    std::string log_;
};

inline void check(cl_int status, const char* call) {
    if (status != CL_SUCCESS) throw opencl_error(status, call);
}

template <class T>
struct releaser;
template <>
struct releaser<cl_context> {
    void operator()(cl_context h) const { clReleaseContext(h); }
};
template <>
struct releaser<cl_command_queue> {
    void operator()(cl_command_queue h) const { clReleaseCommandQueue(h); }
};
template <>
struct releaser<cl_program> {
    void operator()(cl_program h) const { clReleaseProgram(h); }
};
template <>
struct releaser<cl_kernel> {
    void operator()(cl_kernel h) const { clReleaseKernel(h); }
};
template <>
struct releaser<cl_mem> {
    void operator()(cl_mem h) const { clReleaseMemObject(h); }
};
template <>
struct releaser<cl_device_id> {
    void operator()(cl_device_id h) const { clReleaseDevice(h); }
};

// Owns one reference to an OpenCL object.
template <class T>
using handle = std::unique_ptr<std::remove_pointer_t<T>, releaser<T>>;

std::string device_string(cl_device_id device, cl_device_info what);
std::string platform_string(cl_platform_id platform, cl_platform_info what);

template <class T>
T device_value(cl_device_id device, cl_device_info what) {
    T value{};
    check(clGetDeviceInfo(device, what, sizeof value, &value, nullptr), "clGetDeviceInfo");
    return value;
}

}  // namespace fflight::cl
