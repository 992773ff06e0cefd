// GL's per-light defaults and the allocation of padded vertex arrays.
#include "fflight/scene.hpp"

#include <algorithm>
#include <cstring>

namespace fflight {

light light::gl_default(std::size_t index) {
    light l;
    if (index == 0) {
        l.diffuse = glm::vec4(1.0f);
        l.specular = glm::vec4(1.0f);
    }
    return l;
}

namespace {
// The padding past the last vertex must be zeros: kernels compute on it.
host_buffer padded_array(std::size_t vertices, std::size_t floats_per_vertex) {
    const std::size_t used = vertices * floats_per_vertex * sizeof(float);
    const std::size_t total = mesh::padded(vertices) * floats_per_vertex * sizeof(float);
    host_buffer b(total);
    if (total > used) std::memset(b.data() + used, 0, total - used);
    return b;
}
}  // namespace

mesh mesh::allocate(std::size_t vertices, bool with_colors) {
    mesh m;
    m.vertex_count = vertices;
    m.has_colors = with_colors;
    m.positions = padded_array(vertices, 3);
    m.normals = padded_array(vertices, 3);
    if (with_colors) m.colors = padded_array(vertices, 4);
    return m;
}

mesh mesh::allocate_parts(const std::vector<part>& parts) {
    std::size_t total = 0;
    bool colors = false;
    for (const part& p : parts) {
        total += padded(p.vertices);
        colors |= p.colors;
    }
    mesh m = allocate(total, colors);
    m.parts = parts;
    // Zeros between objects (and in the colors of objects without), as a
    // scene read from JSON has: the sections fill the rest.
    std::size_t at = 0;
    for (const part& p : parts) {
        const std::size_t end = at + padded(p.vertices);
        std::fill(m.position_data() + 3 * (at + p.vertices), m.position_data() + 3 * end, 0.0f);
        std::fill(m.normal_data() + 3 * (at + p.vertices), m.normal_data() + 3 * end, 0.0f);
        if (colors) std::fill(m.color_data() + 4 * (p.colors ? at + p.vertices : at), m.color_data() + 4 * end, 0.0f);
        at = end;
    }
    return m;
}

host_buffer lit_colors::output_buffer(color_format f, std::size_t vertices) {
    return host_buffer(mesh::padded(std::max<std::size_t>(vertices, 1)) * bytes_per_vertex(f));
}

lit_colors lit_colors::allocate(const scene& s, std::size_t vertices) {
    lit_colors c;
    c.format = s.output.format;
    c.vertex_count = vertices;
    c.front = output_buffer(c.format, vertices);
    if (s.has_back()) c.back = output_buffer(c.format, vertices);
    if (s.has_secondary()) c.front_secondary = output_buffer(c.format, vertices);
    if (s.has_back() && s.has_secondary()) c.back_secondary = output_buffer(c.format, vertices);
    return c;
}

scene scene_object::scene_of(const scene& shared, bool with_lights) const {
    scene s;
    if (with_lights) s.lights = shared.lights;
    s.light_model = shared.light_model;
    s.output = shared.output;
    s.modelview = modelview;
    s.normalize = normalize;
    s.rescale_normal = rescale_normal;
    s.front = front;
    s.back = back;
    s.color_material = color_material;
    return s;
}

scene_object scene_object::from(const scene& s) {
    scene_object o;
    o.modelview = s.modelview;
    o.normalize = s.normalize;
    o.rescale_normal = s.rescale_normal;
    o.front = s.front;
    o.back = s.back;
    o.color_material = s.color_material;
    return o;
}

job make_scene(const scene& shared, const std::vector<const job*>& objects) {
    job j;
    j.scene.lights = shared.lights;
    j.scene.light_model = shared.light_model;
    j.scene.output = shared.output;
    bool colors = false;
    for (const job* o : objects) {
        scene_object x = scene_object::from(o->scene);
        x.vertex_count = o->mesh.vertex_count;
        x.has_colors = o->mesh.has_colors;
        colors |= x.has_colors;
        j.objects.push_back(x);
    }
    j.mesh = mesh::allocate(job::place_objects(j.objects), colors);
    for (std::size_t k = 0; k < objects.size(); ++k) {
        const scene_object& x = j.objects[k];
        const mesh& m = objects[k]->mesh;
        const std::size_t n = mesh::padded(x.vertex_count);
        if (n == 0) continue;
        std::memcpy(j.mesh.position_data() + 3 * x.first, m.position_data(), 3 * n * sizeof(float));
        std::memcpy(j.mesh.normal_data() + 3 * x.first, m.normal_data(), 3 * n * sizeof(float));
        if (!colors) continue;
        if (m.has_colors)
            std::memcpy(j.mesh.color_data() + 4 * x.first, m.color_data(), 4 * n * sizeof(float));
        else
            std::fill_n(j.mesh.color_data() + 4 * x.first, 4 * n, 0.0f);
    }
    return j;
}

job object_job(const job& j, std::size_t k) {
    const scene_object& o = j.objects[k];
    job out;
    out.scene = o.scene_of(j.scene);
    out.mesh = mesh::allocate(o.vertex_count, o.has_colors);
    const std::size_t n = o.vertex_count;
    if (n == 0) return out;
    std::memcpy(out.mesh.position_data(), j.mesh.position_data() + 3 * o.first, 3 * n * sizeof(float));
    std::memcpy(out.mesh.normal_data(), j.mesh.normal_data() + 3 * o.first, 3 * n * sizeof(float));
    if (o.has_colors) std::memcpy(out.mesh.color_data(), j.mesh.color_data() + 4 * o.first, 4 * n * sizeof(float));
    return out;
}

std::size_t job::object_vertices() const {
    if (objects.empty()) return mesh.vertex_count;
    std::size_t n = 0;
    for (const scene_object& o : objects) n += o.vertex_count;
    return n;
}

std::size_t job::place_objects(std::vector<scene_object>& objects) {
    std::size_t at = 0;
    for (scene_object& o : objects) {
        o.first = at;
        at += mesh::padded(o.vertex_count);
    }
    return at;
}

}  // namespace fflight
