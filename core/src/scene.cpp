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

}  // namespace fflight
