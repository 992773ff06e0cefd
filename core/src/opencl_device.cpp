// One launch of lighting.cl over a batch: records and tables staged, vertex
// data staged (or a lone job's own arrays), host memory wrapped in buffers
// without copies (CL_MEM_USE_HOST_PTR, page-aligned), the kernel run, and
// the outputs handed back.
#include "opencl_device.hpp"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <stdexcept>

namespace fflight {

namespace {

// Grows `b` to at least `bytes` (contents not kept).
void reserve(host_buffer& b, std::size_t bytes) {
    if (b.size() < bytes) b = host_buffer(std::max(bytes, b.size() * 2));
}

std::size_t chunks_of(std::size_t vertices, std::size_t width) { return (vertices + width - 1) / width; }

}  // namespace

// Where each item's chunks start, and what the batch needs. Staged, the
// items' chunks are side by side from chunk 0; in place (`single`), the
// launch covers chunks [begin, chunks) of the item's own arrays.
struct opencl_device::batch {
    std::vector<std::size_t> first_chunk;
    std::size_t begin = 0, chunks = 0, vertices = 0, out_bpv = 0;
    bool single = false, scene = false, unorm8 = false, any_colors = false, any_back = false, any_secondary = false;
};

// The launch's vertex data and outputs, and the buffers over them.
struct opencl_device::staged {
    float *positions = nullptr, *normals = nullptr, *colors = nullptr;
    std::byte* out[FFL_ARG_OUTPUTS] = {};
    cl::handle<cl_mem> this_launch[FFL_ARG_BUFFERS];  // over a lone job's own arrays
    kernel_arguments args;
};

opencl_device::opencl_device(cl_context context, opencl_devices::device&& device, const launch_settings& settings)
    : context_(context), settings_(settings), device_(std::move(device)) {
    cl_int status = CL_SUCCESS;
    queue_.reset(clCreateCommandQueueWithProperties(context_, device_.id, nullptr, &status));
    cl::check(status, "clCreateCommandQueueWithProperties");
    info_.name = device_.name;
    info_.path = "opencl:" + info_.name;
    info_.compute_units = cl::device_value<cl_uint>(device_.id, CL_DEVICE_MAX_COMPUTE_UNITS);
    info_.vector_width = settings_.width;
    dummy_ = host_buffer::zeroed(host_buffer::alignment);
}

cl_kernel opencl_device::kernel_for(program_key key, program_cache& programs) {
    auto it = kernels_.find(key);
    if (it != kernels_.end()) return it->second.get();
    cl_int status = CL_SUCCESS;
    cl::handle<cl_kernel> k(clCreateKernel(programs.get(key), "light_vertices", &status));
    cl::check(status, "clCreateKernel(light_vertices)");
    const auto arguments = [&] {
        cl_uint n = 0;
        cl::check(clGetKernelInfo(k.get(), CL_KERNEL_NUM_ARGS, sizeof n, &n, nullptr), "clGetKernelInfo");
        return n;
    }();
    if (arguments != FFL_ARG_COUNT) {
        throw std::runtime_error("light_vertices takes " + std::to_string(arguments) + " arguments, layout.h names " +
                                 std::to_string(FFL_ARG_COUNT));
    }
    return kernels_.emplace(key, std::move(k)).first->second.get();
}

namespace {

// The variant made for `records`: their features, and the exponents they all
// share as constants.
program_key exact_key(const kernel_records& records, bool unorm8) {
    program_key k{records.features, unorm8};
    const auto constant = [](int e) { return e >= 0 ? e : -1; };
    k.spot_exponent = constant(records.spot_exponent);
    k.shininess_front = constant(records.shininess_front);
    k.shininess_back = constant(records.shininess_back);
    return k;
}

}  // namespace

// The variant with the batch's exponents, else the one with its features
// (each built in the background when first asked for), else the generic one.
cl_kernel opencl_device::kernel_for_batch(bool unorm8, program_cache& programs) {
    const program_key generic{FFL_FEATURE_ALL, unorm8};
    if (!settings_.specialize) return kernel_for(generic, programs);
    const program_key exact = exact_key(records_, unorm8), features{records_.features, unorm8};
    if (exact.has_exponents() && programs.ready(exact)) return kernel_for(exact, programs);
    return kernel_for(programs.ready(features) ? features : generic, programs);
}

// Items of scene jobs become one piece per object they overlap (each piece
// a work item of its own, with its object's record); single jobs' items stay
// as they are. Objects start on multiples of mesh::pad_vertices, so every
// piece but an item's first starts on a chunk boundary.
std::span<const work_item> opencl_device::split_objects(std::span<const work_item> items) {
    pieces_.clear();
    piece_objects_.clear();
    for (const work_item& w : items) {
        if (!w.j->is_scene()) {
            pieces_.push_back(w);
            piece_objects_.push_back(SIZE_MAX);
            continue;
        }
        const std::size_t end = w.first + w.count;
        const auto& objects = w.j->objects;
        // The first object that ends after w.first (objects are in mesh order).
        auto it = std::upper_bound(objects.begin(), objects.end(), w.first,
                                   [](std::size_t v, const scene_object& o) { return v < o.first + o.vertex_count; });
        for (; it != objects.end() && it->first < end; ++it) {
            const std::size_t a = std::max(w.first, it->first), z = std::min(end, it->first + it->vertex_count);
            if (a >= z) continue;  // an empty object
            pieces_.push_back({w.j, w.out, a, z - a});
            piece_objects_.push_back(static_cast<std::size_t>(it - objects.begin()));
        }
    }
    return pieces_;
}

opencl_device::batch opencl_device::stage_records(std::span<const work_item> items,
                                                  std::span<const work_item> batch_items) {
    const std::size_t W = settings_.width;
    batch b;
    records_.clear();
    b.first_chunk.resize(items.size());
    std::size_t first_light = 0;
    for (std::size_t i = 0; i < items.size(); ++i) {
        const job& j = *items[i].j;
        if (!j.is_scene()) {
            records_.append(j.scene);
        } else {
            b.scene = true;
            // A scene's lights once per launch, shared by its objects' records.
            if (i == 0 || items[i - 1].j != &j) first_light = records_.append_lights(j.scene);
            records_.append_object(j.scene, j.objects[piece_objects_[i]], first_light);
        }
        b.first_chunk[i] = b.chunks;
        b.chunks += chunks_of(items[i].count, W);
    }
    if (b.chunks == 0) return b;
    // A lone item on chunk boundaries (its end may be the job's) is lit in
    // place: the kernel writes whole chunks, and none of them is another's.
    // So is a lone scene item's pieces (a table maps chunks to objects).
    const work_item& lone = items.front();
    const work_item& whole = batch_items.front();  // a lone scene item's pieces: the item's end
    const std::size_t end = b.scene ? whole.first + whole.count : lone.first + lone.count;
    b.single = batch_items.size() == 1 && lone.first % W == 0 && (end % W == 0 || end == lone.j->mesh.vertex_count);
    if (b.single) {
        b.begin = lone.first / W;
        b.chunks = chunks_of(end, W);
    }
    if (b.chunks > static_cast<std::size_t>(INT32_MAX)) throw std::runtime_error("batch too large for one launch");
    b.vertices = b.chunks * W;
    b.unorm8 = lone.j->scene.output.format == color_format::unorm8;
    b.out_bpv = lit_colors::bytes_per_vertex(lone.j->scene.output.format);
    for (const work_item& w : items) {
        b.any_colors |= w.j->mesh.has_colors;
        b.any_back |= w.j->scene.has_back();
        b.any_secondary |= w.j->scene.has_secondary();
    }
    return b;
}

// The chunk table (one item index per chunk of W vertices) and the records.
void opencl_device::stage_tables(std::span<const work_item> items, const batch& b) {
    if (b.single && b.scene) {
        // In place: chunk c of the job's own arrays is lit by its object's
        // record; the chunks of padding between objects by none.
        reserve(chunk_table_, b.chunks * sizeof(int));
        int* table = chunk_table_.as<int>();
        std::fill(table + b.begin, table + b.chunks, -1);
        for (std::size_t i = 0; i < items.size(); ++i) {
            const std::size_t W = settings_.width, c = items[i].first / W;
            std::fill(table + c, table + chunks_of(items[i].first + items[i].count, W), static_cast<int>(i));
        }
    } else if (b.single) {
        if (zeros_table_.size() < b.chunks * sizeof(int))
            zeros_table_ = host_buffer::zeroed(b.chunks * sizeof(int) * 2);
    } else {
        reserve(chunk_table_, b.chunks * sizeof(int));
        int* table = chunk_table_.as<int>();
        for (std::size_t i = 0; i < items.size(); ++i) {
            const std::size_t n = chunks_of(items[i].count, settings_.width);
            std::fill_n(table + b.first_chunk[i], n, static_cast<int>(i));
        }
    }
    reserve(job_table_, records_.jobs.size() * sizeof(glm::vec4));
    std::memcpy(job_table_.data(), records_.jobs.data(), records_.jobs.size() * sizeof(glm::vec4));
    const std::size_t light_bytes = records_.lights.size() * sizeof(glm::vec4);
    if (light_bytes != 0) {
        reserve(light_table_, light_bytes);
        std::memcpy(light_table_.data(), records_.lights.data(), light_bytes);
    }
}

namespace {

// `count` vertices of `components` floats from `from`, then zeros up to `padded`.
void stage_array(float* to, const float* from, std::size_t count, std::size_t padded, std::size_t components) {
    std::memcpy(to, from, count * components * sizeof(float));
    std::fill(to + count * components, to + padded * components, 0.0f);
}

}  // namespace

// Vertex data and outputs: the job's own arrays in place, else staged side by side.
opencl_device::staged opencl_device::stage_vertices(std::span<const work_item> items, const batch& b) {
    staged s;
    if (b.single) {
        job* j = items.front().j;
        s.positions = j->mesh.position_data();
        s.normals = j->mesh.normal_data();
        if (b.any_colors) s.colors = j->mesh.color_data();
        const auto outs = output_buffers(*items.front().out);
        for (int k = 0; k < FFL_ARG_OUTPUTS; ++k) s.out[k] = outs[k]->empty() ? nullptr : outs[k]->data();
        return s;
    }
    const std::size_t W = settings_.width;
    reserve(in_positions_, b.vertices * 3 * sizeof(float));
    reserve(in_normals_, b.vertices * 3 * sizeof(float));
    s.positions = in_positions_.as<float>();
    s.normals = in_normals_.as<float>();
    if (b.any_colors) {
        reserve(in_colors_, b.vertices * 4 * sizeof(float));
        s.colors = in_colors_.as<float>();
    }
    for (std::size_t i = 0; i < items.size(); ++i) {
        const work_item& w = items[i];
        const mesh& m = w.j->mesh;
        const std::size_t at = b.first_chunk[i] * W;
        const std::size_t n = chunks_of(w.count, W) * W;
        if (w.count == 0) continue;  // a mesh of no vertices has no buffers: memcpy from null is undefined
        stage_array(s.positions + 3 * at, m.position_data() + 3 * w.first, w.count, n, 3);
        stage_array(s.normals + 3 * at, m.normal_data() + 3 * w.first, w.count, n, 3);
        if (m.has_colors) stage_array(s.colors + 4 * at, m.color_data() + 4 * w.first, w.count, n, 4);
    }
    const bool wanted[FFL_ARG_OUTPUTS] = {true, b.any_back, b.any_secondary, b.any_back && b.any_secondary};
    for (int k = 0; k < FFL_ARG_OUTPUTS; ++k) {
        if (!wanted[k]) continue;
        reserve(out_[k], b.vertices * b.out_bpv);
        s.out[k] = out_[k].data();
    }
    return s;
}

cl::handle<cl_mem> opencl_device::create_buffer(void* host, std::size_t bytes, cl_mem_flags flags) const {
    cl_int status = CL_SUCCESS;
    cl::handle<cl_mem> m(clCreateBuffer(context_, flags | CL_MEM_USE_HOST_PTR, bytes, host, &status));
    cl::check(status, "clCreateBuffer(CL_MEM_USE_HOST_PTR)");
    return m;
}

// Host memory wrapped in buffers (no copies): the device's own memory in the
// buffers it keeps (over all of it, whatever this launch uses: the kernel
// stays within chunk_count), a lone job's in buffers for this launch.
void opencl_device::wrap_buffers(const batch& b, staged& s) {
    auto wrap_own = [&](int arg, host_buffer* h, cl_mem_flags flags) {
        if (h == nullptr) h = &dummy_;  // an argument the batch does not use
        wrapped& w = wrapped_[arg];
        if (w.host != h->data() || w.bytes != h->size() || !w.mem) {
            w.mem = create_buffer(h->data(), h->size(), flags);
            w.host = h->data();
            w.bytes = h->size();
        }
        s.args.buffers[arg] = w.mem.get();
    };
    auto wrap_job = [&](int arg, void* ptr, std::size_t bytes, cl_mem_flags flags) {
        if (ptr == nullptr) return wrap_own(arg, nullptr, flags);
        s.this_launch[arg] = create_buffer(ptr, bytes, flags);
        s.args.buffers[arg] = s.this_launch[arg].get();
    };
    const std::size_t V = b.vertices;
    if (b.single) {
        wrap_job(FFL_ARG_POSITIONS, s.positions, V * 3 * sizeof(float), CL_MEM_READ_ONLY);
        wrap_job(FFL_ARG_NORMALS, s.normals, V * 3 * sizeof(float), CL_MEM_READ_ONLY);
        wrap_job(FFL_ARG_COLORS, s.colors, V * 4 * sizeof(float), CL_MEM_READ_ONLY);
        wrap_own(FFL_ARG_CHUNK_JOBS, b.scene ? &chunk_table_ : &zeros_table_, CL_MEM_READ_ONLY);
        for (int k = 0; k < FFL_ARG_OUTPUTS; ++k) {
            wrap_job(FFL_ARG_FRONT + k, s.out[k], V * b.out_bpv, CL_MEM_WRITE_ONLY);
        }
    } else {
        wrap_own(FFL_ARG_POSITIONS, &in_positions_, CL_MEM_READ_ONLY);
        wrap_own(FFL_ARG_NORMALS, &in_normals_, CL_MEM_READ_ONLY);
        wrap_own(FFL_ARG_COLORS, b.any_colors ? &in_colors_ : nullptr, CL_MEM_READ_ONLY);
        wrap_own(FFL_ARG_CHUNK_JOBS, &chunk_table_, CL_MEM_READ_ONLY);
        for (int k = 0; k < FFL_ARG_OUTPUTS; ++k) {
            wrap_own(FFL_ARG_FRONT + k, s.out[k] ? &out_[k] : nullptr, CL_MEM_WRITE_ONLY);
        }
    }
    wrap_own(FFL_ARG_JOBS, &job_table_, CL_MEM_READ_ONLY);
    wrap_own(FFL_ARG_LIGHTS, records_.lights.empty() ? nullptr : &light_table_, CL_MEM_READ_ONLY);
    s.args.chunk_count = static_cast<cl_int>(b.chunks);
}

// The launch, and the outputs mapped for the host (a no-op copy-wise with
// host pointers). Not blocking: the in-order queue runs the maps after the
// kernel, and the one clFinish waits for all of it (a blocking map would put
// this thread to sleep and wake it once more per launch).
void opencl_device::enqueue(cl_kernel kernel, const kernel_arguments& args, std::size_t first_chunk,
                            const std::byte* const* out, std::size_t out_bytes) {
    args.bind(kernel);
    const std::size_t local = settings_.work_group;
    const std::size_t chunks = static_cast<std::size_t>(args.chunk_count) - first_chunk;
    const std::size_t global = (chunks + local - 1) / local * local;
    // The global offset starts the launch at the slice's first chunk (the
    // kernel's chunk index is get_global_id: offset included).
    cl::check(clEnqueueNDRangeKernel(queue_.get(), kernel, 1, &first_chunk, &global, &local, 0, nullptr, nullptr),
              "clEnqueueNDRangeKernel");
    for (int k = 0; k < FFL_ARG_OUTPUTS; ++k) {
        if (out[k] == nullptr) continue;
        const cl_mem m = args.buffers[FFL_ARG_FRONT + k];
        cl_int status = CL_SUCCESS;
        void* p =
            clEnqueueMapBuffer(queue_.get(), m, CL_FALSE, CL_MAP_READ, 0, out_bytes, 0, nullptr, nullptr, &status);
        cl::check(status, "clEnqueueMapBuffer");
        cl::check(clEnqueueUnmapMemObject(queue_.get(), m, p, 0, nullptr, nullptr), "clEnqueueUnmapMemObject");
    }
    cl::check(clFinish(queue_.get()), "clFinish");
}

void opencl_device::run(std::span<const work_item> batch_items, program_cache& programs) {
    std::lock_guard lock(mutex_);
    const bool any_scene =
        std::any_of(batch_items.begin(), batch_items.end(), [](const work_item& w) { return w.j->is_scene(); });
    const std::span<const work_item> items = any_scene ? split_objects(batch_items) : batch_items;
    if (items.empty()) return;  // a scene of empty objects
    const batch b = stage_records(items, batch_items);
    if (b.chunks == 0) return;
    stage_tables(items, b);
    staged s = stage_vertices(items, b);
    wrap_buffers(b, s);
    enqueue(kernel_for_batch(b.unorm8, programs), s.args, b.begin, s.out, b.vertices * b.out_bpv);
    if (b.single) return;
    for (std::size_t i = 0; i < items.size(); ++i) {  // a batch's outputs from the staging memory
        const work_item& w = items[i];
        const auto dst = output_buffers(*w.out);
        const std::size_t at = b.first_chunk[i] * settings_.width * b.out_bpv;
        const std::size_t bytes = w.count * b.out_bpv;
        for (int k = 0; k < FFL_ARG_OUTPUTS; ++k) {
            if (!dst[k]->empty() && bytes != 0) std::memcpy(dst[k]->data() + w.first * b.out_bpv, s.out[k] + at, bytes);
        }
    }
}

double opencl_device::benchmark(job& j, lit_colors& out, int launches, bool copy, program_cache& programs) {
    std::lock_guard lock(mutex_);
    kernel_records records;
    records.append(j.scene);
    const std::size_t chunks = chunks_of(j.mesh.vertex_count, settings_.width), vertices = chunks * settings_.width;
    if (chunks == 0) return 0.0;
    const bool unorm8 = j.scene.output.format == color_format::unorm8;
    const program_key exact = exact_key(records, unorm8);
    if (settings_.specialize) {
        programs.ready(exact);
        programs.wait();
    }
    const cl_kernel kernel = kernel_for(settings_.specialize ? exact : program_key{FFL_FEATURE_ALL, unorm8}, programs);

    host_buffer table = host_buffer::zeroed(chunks * sizeof(int));
    struct array {
        void* host;
        std::size_t bytes;
    };
    auto or_dummy = [&](void* host, std::size_t bytes, bool present) {
        return present ? array{host, bytes} : array{dummy_.data(), dummy_.size()};
    };
    const bool colors = j.mesh.has_colors && j.mesh.vertex_count;
    array arrays[FFL_ARG_BUFFERS];
    arrays[FFL_ARG_POSITIONS] = {j.mesh.position_data(), vertices * 3 * sizeof(float)};
    arrays[FFL_ARG_NORMALS] = {j.mesh.normal_data(), vertices * 3 * sizeof(float)};
    arrays[FFL_ARG_COLORS] = or_dummy(colors ? j.mesh.color_data() : nullptr, vertices * 4 * sizeof(float), colors);
    arrays[FFL_ARG_CHUNK_JOBS] = {table.data(), chunks * sizeof(int)};
    arrays[FFL_ARG_JOBS] = {records.jobs.data(), records.jobs.size() * sizeof(glm::vec4)};
    arrays[FFL_ARG_LIGHTS] =
        or_dummy(records.lights.data(), records.lights.size() * sizeof(glm::vec4), !records.lights.empty());
    const auto outs = output_buffers(out);
    const std::size_t out_bytes = vertices * lit_colors::bytes_per_vertex(out.format);
    for (int k = 0; k < FFL_ARG_OUTPUTS; ++k) {
        arrays[FFL_ARG_FRONT + k] = or_dummy(outs[k]->data(), out_bytes, !outs[k]->empty());
    }

    cl::handle<cl_mem> mem[FFL_ARG_BUFFERS];
    kernel_arguments args;
    for (int a = 0; a < FFL_ARG_BUFFERS; ++a) {
        const cl_mem_flags flags = copy ? CL_MEM_READ_WRITE : (CL_MEM_READ_WRITE | CL_MEM_USE_HOST_PTR);
        cl_int status = CL_SUCCESS;
        mem[a].reset(clCreateBuffer(context_, flags, arrays[a].bytes, copy ? nullptr : arrays[a].host, &status));
        cl::check(status, "clCreateBuffer");
        args.buffers[a] = mem[a].get();
    }
    args.chunk_count = static_cast<cl_int>(chunks);
    args.bind(kernel);
    const std::size_t local = settings_.work_group, global = (chunks + local - 1) / local * local;
    auto launch = [&] {
        for (int a = 0; copy && a < FFL_ARG_FRONT; ++a) {
            cl::check(clEnqueueWriteBuffer(queue_.get(), mem[a].get(), CL_FALSE, 0, arrays[a].bytes, arrays[a].host, 0,
                                           nullptr, nullptr),
                      "clEnqueueWriteBuffer");
        }
        cl::check(clEnqueueNDRangeKernel(queue_.get(), kernel, 1, nullptr, &global, &local, 0, nullptr, nullptr),
                  "clEnqueueNDRangeKernel");
        for (int a = FFL_ARG_FRONT; copy && a < FFL_ARG_BUFFERS; ++a) {
            cl::check(clEnqueueReadBuffer(queue_.get(), mem[a].get(), CL_FALSE, 0, arrays[a].bytes, arrays[a].host, 0,
                                          nullptr, nullptr),
                      "clEnqueueReadBuffer");
        }
        cl::check(clFinish(queue_.get()), "clFinish");
    };
    launch();  // warm: the work-group function is compiled at the first launch
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < launches; ++i) launch();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / launches;
}

}  // namespace fflight
