// Device selection, the program cache, and one batch launch of lighting.cl.
#include "fflight/opencl_engine.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <future>
#include <stdexcept>
#include <thread>

#include "layout.h"

namespace fflight {

namespace kernel_sources {
extern const std::string_view layout;
extern const std::string_view lighting;
}  // namespace kernel_sources

namespace {

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
    return s;
}

bool contains(const std::string& haystack, const std::string& needle) {
    return lower(haystack).find(lower(needle)) != std::string::npos;
}

std::string env_or(const char* name, std::string fallback) {
    const char* v = std::getenv(name);
    return v && *v ? std::string(v) : fallback;
}

unsigned env_unsigned(const char* name, unsigned fallback) {
    const char* v = std::getenv(name);
    if (!v || !*v) return fallback;
    char* end = nullptr;
    const unsigned long value = std::strtoul(v, &end, 10);
    if (*end != '\0') throw std::runtime_error(std::string(name) + ": '" + v + "' is not a whole number");
    return static_cast<unsigned>(value);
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
        std::size_t pos = 0;
        while (pos < selection.size()) {
            const auto comma = selection.find(',', pos);
            const std::string item =
                selection.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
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
    } else {
        for (cl_device_id d : all) {
            if (contains(cl::device_string(d, CL_DEVICE_NAME), selection)) chosen.push_back(d);
        }
    }
    if (chosen.empty()) throw std::runtime_error("devices: no OpenCL device matches '" + selection + "'");
    return chosen;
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

// The kernel sources: embedded at build time, or (kernel development)
// read from FFLIGHT_KERNEL_DIR (kernel_dir(), empty for the embedded ones) so
// they can be edited without a rebuild.
std::string kernel_dir() { return env_or("FFLIGHT_KERNEL_DIR", ""); }

std::pair<std::string, std::string> kernel_texts() {
    const std::string dir = kernel_dir();
    if (dir.empty()) return {std::string(kernel_sources::layout), std::string(kernel_sources::lighting)};
    auto read = [&](const char* name) {
        const std::string path = dir + "/" + name;
        std::FILE* f = std::fopen(path.c_str(), "rb");
        if (!f) throw std::runtime_error("FFLIGHT_KERNEL_DIR: cannot read " + path);
        std::string text;
        char buf[65536];
        for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) text.append(buf, n);
        std::fclose(f);
        return text;
    };
    return {read("layout.h"), read("lighting.cl")};
}

}  // namespace

opencl_options opencl_options::from_environment() {
    opencl_options o;
    o.platform = env_or("FFLIGHT_OPENCL_PLATFORM", "");
    o.devices = env_or("FFLIGHT_OPENCL_DEVICES", "auto");
    o.vector_width = env_unsigned("FFLIGHT_VECTOR_WIDTH", 0);
    o.work_group = env_unsigned("FFLIGHT_WORK_GROUP", 0);
    o.specialize = env_unsigned("FFLIGHT_SPECIALIZE", 1) != 0;
    return o;
}

// What one device keeps between launches; only its worker touches it.
struct opencl_engine::device_state {
    device_description info;
    cl_device_id id = nullptr;
    cl::handle<cl_device_id> sub_device;  // owns `id` when it is a sub-device
    cl::handle<cl_command_queue> queue;
    std::map<program_key, cl::handle<cl_kernel>> kernels;
    std::mutex mutex;  // run() is thread-safe; the dispatcher never contends it

    // Grow-only host memory reused across launches.
    kernel_records records;
    host_buffer zeros_table, chunk_table, job_table, light_table, dummy;
    host_buffer in_positions, in_normals, in_colors;
    host_buffer out[4];

    // Buffer objects over the host memory above, kept from launch to launch
    // while it stays where it is (creating and releasing ten per launch cost
    // small batches more than their kernel). After the memory they wrap, so
    // they are released first.
    struct wrapped {
        const void* host = nullptr;
        std::size_t bytes = 0;
        cl::handle<cl_mem> mem;
    };
    wrapped wrapped_args[10];
};

opencl_engine::opencl_engine(const opencl_options& options) {
    const cl_platform_id platform = choose_platform(options.platform);
    platform_name_ = cl::platform_string(platform, CL_PLATFORM_NAME);
    const auto [selection, split] = parse_device_spec(options.devices);
    std::vector<cl_device_id> roots = select_devices(platform, selection);

    for (std::size_t r = 0; r < roots.size(); ++r) {
        const std::string root_name = cl::device_string(roots[r], CL_DEVICE_NAME);
        if (split == 0) {
            auto d = std::make_unique<device_state>();
            d->id = roots[r];
            d->info.name = roots.size() > 1 ? root_name + " #" + std::to_string(r) : root_name;
            devices_.push_back(std::move(d));
            continue;
        }
        const cl_device_partition_property props[] = {CL_DEVICE_PARTITION_EQUALLY,
                                                      static_cast<cl_device_partition_property>(split), 0};
        cl_uint count = 0;
        cl::check(clCreateSubDevices(roots[r], props, 0, nullptr, &count), "clCreateSubDevices");
        std::vector<cl_device_id> subs(count);
        cl::check(clCreateSubDevices(roots[r], props, count, subs.data(), nullptr), "clCreateSubDevices");
        for (cl_uint s = 0; s < count; ++s) {
            auto d = std::make_unique<device_state>();
            d->id = subs[s];
            d->sub_device.reset(subs[s]);
            d->info.name = root_name + " [" + std::to_string(split) + " CU #" + std::to_string(s) + "]";
            devices_.push_back(std::move(d));
        }
    }
    for (auto& d : devices_) device_ids_.push_back(d->id);

    width_ = choose_width(options.vector_width, device_ids_);
    specialize_ = options.specialize;
    work_group_ = options.work_group != 0 ? options.work_group : default_work_group;
    for (cl_device_id id : device_ids_) {
        const auto max_wg = cl::device_value<std::size_t>(id, CL_DEVICE_MAX_WORK_GROUP_SIZE);
        if (work_group_ > max_wg) {
            throw std::runtime_error("work group " + std::to_string(work_group_) + " is over the device's maximum " +
                                     std::to_string(max_wg));
        }
    }

    const cl_context_properties props[] = {CL_CONTEXT_PLATFORM, reinterpret_cast<cl_context_properties>(platform), 0};
    cl_int status = CL_SUCCESS;
    context_.reset(clCreateContext(props, static_cast<cl_uint>(device_ids_.size()), device_ids_.data(), nullptr,
                                   nullptr, &status));
    cl::check(status, "clCreateContext");

    for (auto& d : devices_) {
        d->queue.reset(clCreateCommandQueueWithProperties(context_.get(), d->id, nullptr, &status));
        cl::check(status, "clCreateCommandQueueWithProperties");
        d->info.path = "opencl:" + d->info.name;
        d->info.compute_units = cl::device_value<cl_uint>(d->id, CL_DEVICE_MAX_COMPUTE_UNITS);
        d->info.vector_width = width_;
        d->dummy = host_buffer::zeroed(host_buffer::alignment);
    }

    // The generic variant serves every job; build it now so the first job
    // does not wait for the compiler, and the 8-bit one in the background
    // (once ready() opens the background builds, when they are deferred).
    builds_open_ = !options.defer_builds;
    program_for({FFL_FEATURE_ALL, false});
    if (builds_open_) program_ready({FFL_FEATURE_ALL, true});
}

void opencl_engine::ready() {
    if (builds_open_.exchange(true)) return;
    program_ready({FFL_FEATURE_ALL, true});
}

// Twice the preferred width, up to 16: the kernel is bound by the latency of
// its dependent chains (a light's terms follow one another), and two
// registers per value give the core two independent chains. On AVX2
// (preferred 8), 16 ran 1.25-1.3x faster than 8 at 8 and 64 lights
// (docs/PERFORMANCE.md); on AVX-512 the preference is 16 already.
unsigned default_vector_width(unsigned preferred_float_width) {
    const unsigned w = 2 * std::min(preferred_float_width, 8u);
    return w >= 16 ? 16 : w >= 8 ? 8 : w >= 4 ? 4 : 1;  // only the widths lighting.cl is written for
}

opencl_engine::~opencl_engine() {
    // Background builds use the context: wait for them before it goes.
    wait_for_builds();
}

const device_description& opencl_engine::device(std::size_t index) const { return devices_.at(index)->info; }

unsigned opencl_engine::batch_key(const job& j) const {
    return j.scene.output.format == color_format::unorm8 ? 1u : 0u;
}

std::size_t opencl_engine::program_count() const {
    std::lock_guard lock(programs_mutex_);
    return programs_.size();
}

cl::handle<cl_program> opencl_engine::build_program(program_key key) const {
    const auto [layout_text, lighting_text] = kernel_texts();
    const char* sources[] = {layout_text.data(), lighting_text.data()};
    const std::size_t lengths[] = {layout_text.size(), lighting_text.size()};
    cl_int status = CL_SUCCESS;
    cl::handle<cl_program> program(clCreateProgramWithSource(context_.get(), 2, sources, lengths, &status));
    cl::check(status, "clCreateProgramWithSource");
    // Denormals flushed: high powers of small cosines land in float's
    // denormal range, where x86 arithmetic takes microcode assists (the
    // benchmark ran 1.65x slower); what is flushed is below 1.2e-38.
    // -w for the embedded kernels: 16-wide vectors on a device without
    // AVX-512 make clang warn, once per inlined helper, that passing them
    // changes the ABI (over 200 warnings, and PoCL prints their count on
    // stderr at every build); every helper is inlined into the one kernel, so
    // no ABI is crossed. PoCL refuses -Wno-psabi, so all warnings go, but not
    // for kernels read from FFLIGHT_KERNEL_DIR (kernel development).
    const bool quiet = kernel_dir().empty();
    const std::string options =
        std::string(quiet ? "-w " : "") + "-cl-std=CL1.2 -cl-denorms-are-zero -DFFL_WIDTH=" + std::to_string(width_) +
        " -DFFL_FEATURES=" + std::to_string(key.features) + " -DFFL_UNORM8=" + std::to_string(key.unorm8 ? 1 : 0);
    status = clBuildProgram(program.get(), static_cast<cl_uint>(device_ids_.size()), device_ids_.data(),
                            options.c_str(), nullptr, nullptr);
    if (status != CL_SUCCESS) {
        std::size_t size = 0;
        clGetProgramBuildInfo(program.get(), device_ids_.front(), CL_PROGRAM_BUILD_LOG, 0, nullptr, &size);
        std::string log(size, '\0');
        clGetProgramBuildInfo(program.get(), device_ids_.front(), CL_PROGRAM_BUILD_LOG, size, log.data(), nullptr);
        throw cl::build_error(status, options, log);
    }
    return program;
}

cl_program opencl_engine::program_for(program_key key) {
    std::shared_future<program_ptr> entry;
    std::promise<program_ptr> promise;
    bool build = false;
    {
        std::lock_guard lock(programs_mutex_);
        auto it = programs_.find(key);
        if (it == programs_.end()) {
            entry = promise.get_future().share();
            programs_.emplace(key, entry);
            build = true;
        } else {
            entry = it->second;
        }
    }
    if (build) {
        try {
            promise.set_value(std::make_shared<cl::handle<cl_program>>(build_program(key)));
        } catch (...) {
            promise.set_exception(std::current_exception());
        }
    }
    return entry.get()->get();
}

bool opencl_engine::program_ready(program_key key) {
    std::lock_guard lock(programs_mutex_);
    auto it = programs_.find(key);
    if (it == programs_.end()) {
        if (!builds_open_) return false;  // deferred: asked again after ready()
        auto promise = std::make_shared<std::promise<program_ptr>>();
        programs_.emplace(key, promise->get_future().share());
        // Built off the dispatch path; the generic variant serves meanwhile.
        std::thread([this, key, promise] {
            try {
                promise->set_value(std::make_shared<cl::handle<cl_program>>(build_program(key)));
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

void opencl_engine::wait_for_builds() const {
    std::vector<std::shared_future<program_ptr>> pending;
    {
        std::lock_guard lock(programs_mutex_);
        for (const auto& [key, entry] : programs_) pending.push_back(entry);
    }
    for (auto& f : pending) f.wait();
}

cl_kernel opencl_engine::kernel_for(device_state& d, program_key key) {
    auto it = d.kernels.find(key);
    if (it != d.kernels.end()) return it->second.get();
    cl_int status = CL_SUCCESS;
    cl::handle<cl_kernel> k(clCreateKernel(program_for(key), "light_vertices", &status));
    cl::check(status, "clCreateKernel(light_vertices)");
    return d.kernels.emplace(key, std::move(k)).first->second.get();
}

namespace {

// Grows `b` to at least `bytes` (contents not kept).
void reserve(host_buffer& b, std::size_t bytes) {
    if (b.size() < bytes) b = host_buffer(std::max(bytes, b.size() * 2));
}

}  // namespace

void opencl_engine::run(std::size_t device, std::span<job* const> jobs, std::span<lit_colors* const> outputs) {
    device_state& d = *devices_.at(device);
    std::lock_guard lock(d.mutex);
    const std::size_t W = width_;

    // Records and the chunk -> job table.
    d.records.clear();
    std::size_t chunks = 0;
    std::vector<std::size_t> first_chunk(jobs.size());
    for (std::size_t j = 0; j < jobs.size(); ++j) {
        d.records.append(jobs[j]->scene);
        first_chunk[j] = chunks;
        chunks += (jobs[j]->mesh.vertex_count + W - 1) / W;
    }
    if (chunks == 0) return;
    if (chunks > static_cast<std::size_t>(INT32_MAX)) throw std::runtime_error("batch too large for one launch");

    const bool single = jobs.size() == 1;
    const bool unorm8 = jobs.front()->scene.output.format == color_format::unorm8;
    const std::size_t out_bpv = lit_colors::bytes_per_vertex(jobs.front()->scene.output.format);
    bool any_colors = false, any_back = false, any_secondary = false;
    for (job* j : jobs) {
        any_colors |= j->mesh.has_colors;
        any_back |= j->scene.has_back();
        any_secondary |= j->scene.has_secondary();
    }

    // The chunk table: one job index per chunk of W vertices.
    int* table = nullptr;
    if (single) {
        if (d.zeros_table.size() < chunks * sizeof(int)) d.zeros_table = host_buffer::zeroed(chunks * sizeof(int) * 2);
        table = d.zeros_table.as<int>();
    } else {
        reserve(d.chunk_table, chunks * sizeof(int));
        table = d.chunk_table.as<int>();
        for (std::size_t j = 0; j < jobs.size(); ++j) {
            const std::size_t n = (jobs[j]->mesh.vertex_count + W - 1) / W;
            std::fill_n(table + first_chunk[j], n, static_cast<int>(j));
        }
    }
    reserve(d.job_table, d.records.jobs.size() * sizeof(glm::vec4));
    std::memcpy(d.job_table.data(), d.records.jobs.data(), d.records.jobs.size() * sizeof(glm::vec4));
    const std::size_t light_bytes = d.records.lights.size() * sizeof(glm::vec4);
    if (light_bytes != 0) {
        reserve(d.light_table, light_bytes);
        std::memcpy(d.light_table.data(), d.records.lights.data(), light_bytes);
    }

    // Vertex data: the job's own arrays when alone, else staged side by side.
    const std::size_t vertices = chunks * W;
    float *positions, *normals, *colors = nullptr;
    std::byte* out[4] = {};
    host_buffer* job_out[4] = {};
    if (single) {
        job* j = jobs.front();
        positions = j->mesh.position_data();
        normals = j->mesh.normal_data();
        if (any_colors) colors = j->mesh.color_data();
        lit_colors& o = *outputs.front();
        job_out[0] = &o.front;
        job_out[1] = &o.back;
        job_out[2] = &o.front_secondary;
        job_out[3] = &o.back_secondary;
        for (int k = 0; k < 4; ++k) out[k] = job_out[k]->empty() ? nullptr : job_out[k]->data();
    } else {
        reserve(d.in_positions, vertices * 3 * sizeof(float));
        reserve(d.in_normals, vertices * 3 * sizeof(float));
        positions = d.in_positions.as<float>();
        normals = d.in_normals.as<float>();
        if (any_colors) {
            reserve(d.in_colors, vertices * 4 * sizeof(float));
            colors = d.in_colors.as<float>();
        }
        for (std::size_t j = 0; j < jobs.size(); ++j) {
            const mesh& m = jobs[j]->mesh;
            const std::size_t at = first_chunk[j] * W;
            const std::size_t n = (m.vertex_count + W - 1) / W * W;  // within the mesh's zero padding
            if (n == 0) continue;  // a mesh of no vertices has no buffers: memcpy from null is undefined
            std::memcpy(positions + 3 * at, m.position_data(), n * 3 * sizeof(float));
            std::memcpy(normals + 3 * at, m.normal_data(), n * 3 * sizeof(float));
            if (m.has_colors) std::memcpy(colors + 4 * at, m.color_data(), n * 4 * sizeof(float));
        }
        const bool wanted[4] = {true, any_back, any_secondary, any_back && any_secondary};
        for (int k = 0; k < 4; ++k) {
            if (!wanted[k]) continue;
            reserve(d.out[k], vertices * out_bpv);
            out[k] = d.out[k].data();
        }
    }

    // Wrap host memory in buffers (no copies: CL_MEM_USE_HOST_PTR, page-aligned):
    // the device's own memory in the buffers it keeps (over all of it, whatever
    // this launch uses: the kernel stays within chunk_count), a lone job's in
    // buffers for this launch.
    cl_int status = CL_SUCCESS;
    auto create = [&](void* ptr, std::size_t bytes, cl_mem_flags flags) {
        cl::handle<cl_mem> m(clCreateBuffer(context_.get(), flags | CL_MEM_USE_HOST_PTR, bytes, ptr, &status));
        cl::check(status, "clCreateBuffer(CL_MEM_USE_HOST_PTR)");
        return m;
    };
    cl::handle<cl_mem> this_launch[10];
    cl_mem mem[10] = {};
    auto wrap_own = [&](int arg, host_buffer* b, cl_mem_flags flags) {
        if (b == nullptr) b = &d.dummy;  // an argument the batch does not use
        device_state::wrapped& w = d.wrapped_args[arg];
        if (w.host != b->data() || w.bytes != b->size() || !w.mem) {
            w.mem = create(b->data(), b->size(), flags);
            w.host = b->data();
            w.bytes = b->size();
        }
        mem[arg] = w.mem.get();
    };
    auto wrap_job = [&](int arg, void* ptr, std::size_t bytes, cl_mem_flags flags) {
        if (ptr == nullptr) return wrap_own(arg, nullptr, flags);
        this_launch[arg] = create(ptr, bytes, flags);
        mem[arg] = this_launch[arg].get();
    };
    if (single) {
        wrap_job(0, positions, vertices * 3 * sizeof(float), CL_MEM_READ_ONLY);
        wrap_job(1, normals, vertices * 3 * sizeof(float), CL_MEM_READ_ONLY);
        wrap_job(2, colors, vertices * 4 * sizeof(float), CL_MEM_READ_ONLY);
        wrap_own(3, &d.zeros_table, CL_MEM_READ_ONLY);
        for (int k = 0; k < 4; ++k) wrap_job(6 + k, out[k], vertices * out_bpv, CL_MEM_WRITE_ONLY);
    } else {
        wrap_own(0, &d.in_positions, CL_MEM_READ_ONLY);
        wrap_own(1, &d.in_normals, CL_MEM_READ_ONLY);
        wrap_own(2, any_colors ? &d.in_colors : nullptr, CL_MEM_READ_ONLY);
        wrap_own(3, &d.chunk_table, CL_MEM_READ_ONLY);
        for (int k = 0; k < 4; ++k) wrap_own(6 + k, out[k] ? &d.out[k] : nullptr, CL_MEM_WRITE_ONLY);
    }
    wrap_own(4, &d.job_table, CL_MEM_READ_ONLY);
    wrap_own(5, light_bytes ? &d.light_table : nullptr, CL_MEM_READ_ONLY);

    // The batch's own variant once built; the generic one until then.
    const program_key exact{d.records.features, unorm8};
    const bool use_exact = specialize_ && program_ready(exact);
    const cl_kernel kernel = kernel_for(d, use_exact ? exact : program_key{FFL_FEATURE_ALL, unorm8});
    for (cl_uint a = 0; a < 10; ++a) {
        cl::check(clSetKernelArg(kernel, a, sizeof(cl_mem), &mem[a]), "clSetKernelArg");
    }
    const cl_int chunk_count = static_cast<cl_int>(chunks);
    cl::check(clSetKernelArg(kernel, 10, sizeof chunk_count, &chunk_count), "clSetKernelArg");

    const std::size_t local = work_group_;
    const std::size_t global = (chunks + local - 1) / local * local;
    cl::check(clEnqueueNDRangeKernel(d.queue.get(), kernel, 1, nullptr, &global, &local, 0, nullptr, nullptr),
              "clEnqueueNDRangeKernel");
    // Map the outputs for the host (a no-op copy-wise with host pointers).
    // Not blocking: the in-order queue runs the maps after the kernel, and the
    // one clFinish below waits for all of it (a blocking map would put this
    // thread to sleep and wake it once more per launch).
    for (int k = 0; k < 4; ++k) {
        if (out[k] == nullptr) continue;
        void* p = clEnqueueMapBuffer(d.queue.get(), mem[6 + k], CL_FALSE, CL_MAP_READ, 0, vertices * out_bpv, 0,
                                     nullptr, nullptr, &status);
        cl::check(status, "clEnqueueMapBuffer");
        cl::check(clEnqueueUnmapMemObject(d.queue.get(), mem[6 + k], p, 0, nullptr, nullptr),
                  "clEnqueueUnmapMemObject");
    }
    cl::check(clFinish(d.queue.get()), "clFinish");

    if (!single) {
        for (std::size_t j = 0; j < jobs.size(); ++j) {
            lit_colors& o = *outputs[j];
            host_buffer* dst[4] = {&o.front, &o.back, &o.front_secondary, &o.back_secondary};
            const std::size_t at = first_chunk[j] * W * out_bpv;
            const std::size_t bytes = jobs[j]->mesh.vertex_count * out_bpv;
            for (int k = 0; k < 4; ++k) {
                if (!dst[k]->empty() && bytes != 0) std::memcpy(dst[k]->data(), out[k] + at, bytes);
            }
        }
    }
}

double opencl_engine::benchmark_kernel(std::size_t device, job& j, lit_colors& out, int launches, bool copy) {
    device_state& d = *devices_.at(device);
    std::lock_guard lock(d.mutex);
    kernel_records records;
    records.append(j.scene);
    const std::size_t W = width_;
    const std::size_t chunks = (j.mesh.vertex_count + W - 1) / W, vertices = chunks * W;
    if (chunks == 0) return 0.0;
    const bool unorm8 = j.scene.output.format == color_format::unorm8;
    const program_key exact{records.features, unorm8};
    if (specialize_) {
        program_ready(exact);
        wait_for_builds();
    }
    const cl_kernel kernel = kernel_for(d, specialize_ ? exact : program_key{FFL_FEATURE_ALL, unorm8});

    host_buffer table = host_buffer::zeroed(chunks * sizeof(int));
    const std::size_t out_bytes = vertices * lit_colors::bytes_per_vertex(out.format);
    struct array {
        void* host;
        std::size_t bytes;
        bool output;
    };
    const array arrays[10] = {
        {j.mesh.position_data(), vertices * 3 * sizeof(float), false},
        {j.mesh.normal_data(), vertices * 3 * sizeof(float), false},
        {j.mesh.has_colors && j.mesh.vertex_count ? static_cast<void*>(j.mesh.color_data()) : d.dummy.data(),
         j.mesh.has_colors && j.mesh.vertex_count ? vertices * 4 * sizeof(float) : d.dummy.size(), false},
        {table.data(), chunks * sizeof(int), false},
        {records.jobs.data(), records.jobs.size() * sizeof(glm::vec4), false},
        {records.lights.empty() ? static_cast<void*>(d.dummy.data()) : records.lights.data(),
         records.lights.empty() ? d.dummy.size() : records.lights.size() * sizeof(glm::vec4), false},
        {out.front.data(), out_bytes, true},
        {out.back.empty() ? d.dummy.data() : out.back.data(), out.back.empty() ? d.dummy.size() : out_bytes, true},
        {out.front_secondary.empty() ? d.dummy.data() : out.front_secondary.data(),
         out.front_secondary.empty() ? d.dummy.size() : out_bytes, true},
        {out.back_secondary.empty() ? d.dummy.data() : out.back_secondary.data(),
         out.back_secondary.empty() ? d.dummy.size() : out_bytes, true}};
    cl_int status = CL_SUCCESS;
    auto make_buffers = [&](cl::handle<cl_mem>* mem) {
        for (int a = 0; a < 10; ++a) {
            const cl_mem_flags flags = copy ? CL_MEM_READ_WRITE : (CL_MEM_READ_WRITE | CL_MEM_USE_HOST_PTR);
            mem[a].reset(
                clCreateBuffer(context_.get(), flags, arrays[a].bytes, copy ? nullptr : arrays[a].host, &status));
            cl::check(status, "clCreateBuffer");
            cl_mem m = mem[a].get();
            cl::check(clSetKernelArg(kernel, static_cast<cl_uint>(a), sizeof(cl_mem), &m), "clSetKernelArg");
        }
        const cl_int n = static_cast<cl_int>(chunks);
        cl::check(clSetKernelArg(kernel, 10, sizeof n, &n), "clSetKernelArg");
    };
    const std::size_t local = work_group_, global = (chunks + local - 1) / local * local;
    cl::handle<cl_mem> mem[10];
    make_buffers(mem);
    auto launch = [&] {
        if (copy) {
            for (int a = 0; a < 10; ++a) {
                if (arrays[a].output) continue;
                cl::check(clEnqueueWriteBuffer(d.queue.get(), mem[a].get(), CL_FALSE, 0, arrays[a].bytes,
                                               arrays[a].host, 0, nullptr, nullptr),
                          "clEnqueueWriteBuffer");
            }
        }
        cl::check(clEnqueueNDRangeKernel(d.queue.get(), kernel, 1, nullptr, &global, &local, 0, nullptr, nullptr),
                  "clEnqueueNDRangeKernel");
        if (copy) {
            for (int a = 6; a < 10; ++a) {
                cl::check(clEnqueueReadBuffer(d.queue.get(), mem[a].get(), CL_FALSE, 0, arrays[a].bytes, arrays[a].host,
                                              0, nullptr, nullptr),
                          "clEnqueueReadBuffer");
            }
        }
        cl::check(clFinish(d.queue.get()), "clFinish");
    };
    launch();  // warm: the work-group function is compiled at the first launch
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < launches; ++i) launch();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / launches;
}

}  // namespace fflight
