// Choosing the platform, the devices and sub-devices, the vector width and
// the work-group size.
#include "fflight/opencl_devices.hpp"

#include <algorithm>
#include <cctype>
#include <stdexcept>

namespace fflight {

namespace {

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
    return s;
}

bool contains(const std::string& haystack, const std::string& needle) {
    return lower(haystack).find(lower(needle)) != std::string::npos;
}

cl_platform_id choose_platform(const std::string& wanted) {
    cl_uint count = 0;
    const cl_int status = clGetPlatformIDs(0, nullptr, &count);
    if (status == -1001 || (status == CL_SUCCESS && count == 0)) {
        throw std::runtime_error("no OpenCL platform is installed (Debian: apt-get install pocl-opencl-icd)");
    }
    cl::check(status, "clGetPlatformIDs");
    std::vector<cl_platform_id> platforms(count);
    cl::check(clGetPlatformIDs(count, platforms.data(), nullptr), "clGetPlatformIDs");
    const std::string pattern = wanted.empty() ? "Portable Computing Language" : wanted;
    for (cl_platform_id p : platforms) {
        if (contains(cl::platform_string(p, CL_PLATFORM_NAME), pattern)) return p;
    }
    if (!wanted.empty()) {
        std::string names;
        for (cl_platform_id p : platforms) names += " '" + cl::platform_string(p, CL_PLATFORM_NAME) + "'";
        throw std::runtime_error("no OpenCL platform matches '" + wanted + "'; there are:" + names);
    }
    return platforms.front();
}

// Splits "spec[:split[=K]]" into the selection and the sub-device size (0: none).
std::pair<std::string, unsigned> parse_device_spec(const std::string& spec) {
    const auto colon = spec.find(":split");
    if (colon == std::string::npos) return {spec.empty() ? "auto" : spec, 0};
    std::string rest = spec.substr(colon + 6);
    unsigned units = 1;
    if (!rest.empty()) {
        if (rest[0] != '=' || rest.size() < 2)
            throw std::runtime_error("devices: expected ':split' or ':split=K' in '" + spec + "'");
        units = static_cast<unsigned>(std::stoul(rest.substr(1)));
        if (units == 0) throw std::runtime_error("devices: ':split=0' is not a size");
    }
    const std::string head = spec.substr(0, colon);
    return {head.empty() ? "auto" : head, units};
}

// The devices of a comma-separated index list ("0,2").
std::vector<cl_device_id> devices_by_index(const std::vector<cl_device_id>& all, const std::string& selection) {
    std::vector<cl_device_id> chosen;
    std::size_t pos = 0;
    while (pos < selection.size()) {
        const auto comma = selection.find(',', pos);
        const std::string item = selection.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
        if (!item.empty()) {
            const unsigned long index = std::stoul(item);
            if (index >= all.size()) {
                throw std::runtime_error("devices: index " + item + " is out of range: the platform has " +
                                         std::to_string(all.size()) + " device(s)");
            }
            chosen.push_back(all[index]);
        }
        if (comma == std::string::npos) break;
        pos = comma + 1;
    }
    return chosen;
}

std::vector<cl_device_id> select_devices(cl_platform_id platform, const std::string& selection) {
    cl_uint count = 0;
    cl_int status = clGetDeviceIDs(platform, CL_DEVICE_TYPE_ALL, 0, nullptr, &count);
    if (status == CL_DEVICE_NOT_FOUND || count == 0) throw std::runtime_error("the OpenCL platform has no devices");
    cl::check(status, "clGetDeviceIDs");
    std::vector<cl_device_id> all(count);
    cl::check(clGetDeviceIDs(platform, CL_DEVICE_TYPE_ALL, count, all.data(), nullptr), "clGetDeviceIDs");

    std::vector<cl_device_id> chosen;
    if (selection == "auto") {
        for (cl_device_id d : all) {
            if (cl::device_value<cl_device_type>(d, CL_DEVICE_TYPE) & CL_DEVICE_TYPE_CPU) chosen.push_back(d);
        }
        if (chosen.empty()) chosen.push_back(all.front());
    } else if (selection == "all") {
        chosen = all;
    } else if (std::all_of(selection.begin(), selection.end(), [](char c) { return std::isdigit(c) || c == ','; })) {
        chosen = devices_by_index(all, selection);
    } else {
        for (cl_device_id d : all) {
            if (contains(cl::device_string(d, CL_DEVICE_NAME), selection)) chosen.push_back(d);
        }
    }
    if (chosen.empty()) throw std::runtime_error("devices: no OpenCL device matches '" + selection + "'");
    return chosen;
}

// `root` itself, or its sub-devices of `split` compute units each.
void add_device(std::vector<opencl_devices::device>& out, cl_device_id root, std::string name, unsigned split) {
    if (split == 0) {
        out.push_back({root, nullptr, std::move(name)});
        return;
    }
    const cl_device_partition_property props[] = {CL_DEVICE_PARTITION_EQUALLY,
                                                  static_cast<cl_device_partition_property>(split), 0};
    cl_uint count = 0;
    cl::check(clCreateSubDevices(root, props, 0, nullptr, &count), "clCreateSubDevices");
    std::vector<cl_device_id> subs(count);
    cl::check(clCreateSubDevices(root, props, count, subs.data(), nullptr), "clCreateSubDevices");
    for (cl_uint s = 0; s < count; ++s) {
        out.push_back({subs[s], cl::handle<cl_device_id>(subs[s]),
                       name + " [" + std::to_string(split) + " CU #" + std::to_string(s) + "]"});
    }
}

unsigned choose_width(unsigned wanted, const std::vector<cl_device_id>& devices) {
    unsigned w = wanted;
    if (w == 0) {
        unsigned preferred = 16;
        for (cl_device_id d : devices) {
            preferred = std::min(preferred, cl::device_value<cl_uint>(d, CL_DEVICE_PREFERRED_VECTOR_WIDTH_FLOAT));
        }
        w = default_vector_width(preferred);
    }
    if (w != 1 && w != 4 && w != 8 && w != 16) {
        throw std::runtime_error("vector width " + std::to_string(w) + " is not one of 1, 4, 8, 16");
    }
    return w;
}

constexpr unsigned default_work_group = 16;

}  // namespace

opencl_devices::opencl_devices(const opencl_options& options) {
    platform_ = choose_platform(options.platform);
    platform_name_ = cl::platform_string(platform_, CL_PLATFORM_NAME);
    const auto [selection, split] = parse_device_spec(options.devices);
    const std::vector<cl_device_id> roots = select_devices(platform_, selection);
    for (std::size_t r = 0; r < roots.size(); ++r) {
        const std::string root_name = cl::device_string(roots[r], CL_DEVICE_NAME);
        const bool numbered = split == 0 && roots.size() > 1;
        add_device(devices_, roots[r], numbered ? root_name + " #" + std::to_string(r) : root_name, split);
    }
    for (const device& d : devices_) ids_.push_back(d.id);

    width_ = choose_width(options.vector_width, ids_);
    work_group_ = options.work_group != 0 ? options.work_group : default_work_group;
    for (cl_device_id id : ids_) {
        const auto max_wg = cl::device_value<std::size_t>(id, CL_DEVICE_MAX_WORK_GROUP_SIZE);
        if (work_group_ > max_wg) {
            throw std::runtime_error("work group " + std::to_string(work_group_) + " is over the device's maximum " +
                                     std::to_string(max_wg));
        }
    }
}

}  // namespace fflight
