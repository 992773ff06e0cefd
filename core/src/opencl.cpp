#include "fflight/opencl.hpp"

#include <vector>

namespace fflight::cl {

const char* error_name(cl_int status) {
    switch (status) {
#define FFL_CASE(x) \
    case x:         \
        return #x;
        FFL_CASE(CL_SUCCESS)
        FFL_CASE(CL_DEVICE_NOT_FOUND)
        FFL_CASE(CL_DEVICE_NOT_AVAILABLE)
        FFL_CASE(CL_COMPILER_NOT_AVAILABLE)
        FFL_CASE(CL_MEM_OBJECT_ALLOCATION_FAILURE)
        FFL_CASE(CL_OUT_OF_RESOURCES)
        FFL_CASE(CL_OUT_OF_HOST_MEMORY)
        FFL_CASE(CL_BUILD_PROGRAM_FAILURE)
        FFL_CASE(CL_MAP_FAILURE)
        FFL_CASE(CL_MISALIGNED_SUB_BUFFER_OFFSET)
        FFL_CASE(CL_INVALID_VALUE)
        FFL_CASE(CL_INVALID_DEVICE_TYPE)
        FFL_CASE(CL_INVALID_PLATFORM)
        FFL_CASE(CL_INVALID_DEVICE)
        FFL_CASE(CL_INVALID_CONTEXT)
        FFL_CASE(CL_INVALID_QUEUE_PROPERTIES)
        FFL_CASE(CL_INVALID_COMMAND_QUEUE)
        FFL_CASE(CL_INVALID_HOST_PTR)
        FFL_CASE(CL_INVALID_MEM_OBJECT)
        FFL_CASE(CL_INVALID_BINARY)
        FFL_CASE(CL_INVALID_BUILD_OPTIONS)
        FFL_CASE(CL_INVALID_PROGRAM)
        FFL_CASE(CL_INVALID_PROGRAM_EXECUTABLE)
        FFL_CASE(CL_INVALID_KERNEL_NAME)
        FFL_CASE(CL_INVALID_KERNEL)
        FFL_CASE(CL_INVALID_ARG_INDEX)
        FFL_CASE(CL_INVALID_ARG_VALUE)
        FFL_CASE(CL_INVALID_ARG_SIZE)
        FFL_CASE(CL_INVALID_KERNEL_ARGS)
        FFL_CASE(CL_INVALID_WORK_DIMENSION)
        FFL_CASE(CL_INVALID_WORK_GROUP_SIZE)
        FFL_CASE(CL_INVALID_WORK_ITEM_SIZE)
        FFL_CASE(CL_INVALID_GLOBAL_OFFSET)
        FFL_CASE(CL_INVALID_EVENT_WAIT_LIST)
        FFL_CASE(CL_INVALID_EVENT)
        FFL_CASE(CL_INVALID_OPERATION)
        FFL_CASE(CL_INVALID_BUFFER_SIZE)
        FFL_CASE(CL_INVALID_GLOBAL_WORK_SIZE)
        FFL_CASE(CL_INVALID_PROPERTY)
        FFL_CASE(CL_INVALID_DEVICE_PARTITION_COUNT)
        FFL_CASE(CL_DEVICE_PARTITION_FAILED)
#undef FFL_CASE
        case -1001:
            return "CL_PLATFORM_NOT_FOUND_KHR (no OpenCL platform is installed)";
        default:
            return "unknown OpenCL error";
    }
}

std::string device_string(cl_device_id device, cl_device_info what) {
    std::size_t size = 0;
    check(clGetDeviceInfo(device, what, 0, nullptr, &size), "clGetDeviceInfo");
    std::vector<char> buf(size + 1, '\0');
    check(clGetDeviceInfo(device, what, size, buf.data(), nullptr), "clGetDeviceInfo");
    return std::string(buf.data());
}

std::string platform_string(cl_platform_id platform, cl_platform_info what) {
    std::size_t size = 0;
    check(clGetPlatformInfo(platform, what, 0, nullptr, &size), "clGetPlatformInfo");
    std::vector<char> buf(size + 1, '\0');
    check(clGetPlatformInfo(platform, what, size, buf.data(), nullptr), "clGetPlatformInfo");
    return std::string(buf.data());
}

}  // namespace fflight::cl
