// Device selection: the OpenCL platform, the devices (or sub-devices) an
// engine runs on, and the vector width and work-group size for them, as
// opencl_options asks.
#pragma once

#include <string>
#include <vector>

#include "fflight/opencl.hpp"
#include "fflight/opencl_options.hpp"

namespace fflight {

class opencl_devices {
  public:
    struct device {
        cl_device_id id = nullptr;
        cl::handle<cl_device_id> sub_device;  // owns `id` when it is a sub-device
        std::string name;                     // "<device>", "<device> #k", or "<device> [K CU #s]"
    };

    // Throws std::runtime_error (or cl::opencl_error) when nothing matches.
    explicit opencl_devices(const opencl_options& options);

    cl_platform_id platform() const { return platform_; }
    const std::string& platform_name() const { return platform_name_; }
    // The engine moves each into its opencl_device (which then owns a
    // sub-device's handle); ids() stays as it was.
    std::vector<device>& devices() { return devices_; }
    const std::vector<cl_device_id>& ids() const { return ids_; }
    unsigned width() const { return width_; }
    unsigned work_group() const { return work_group_; }

  private:
    cl_platform_id platform_ = nullptr;
    std::string platform_name_;
    std::vector<device> devices_;
    std::vector<cl_device_id> ids_;
    unsigned width_ = 16;
    unsigned work_group_ = 16;
};

}  // namespace fflight
