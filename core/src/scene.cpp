// GL's per-light defaults and the allocation of padded vertex arrays.
#include "fflight/scene.hpp"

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
    m.positions = padded_array(vertices, 3);
    m.normals = padded_array(vertices, 3);
    if (with_colors) m.colors = padded_array(vertices, 4);
    return m;
}

lit_colors lit_colors::allocate(const scene& s, std::size_t vertices) {
    lit_colors c;
    c.format = s.output.format;
    c.vertex_count = vertices;
    const std::size_t bytes = mesh::padded(vertices) * bytes_per_vertex(c.format);
    c.front = host_buffer(bytes);
    if (s.has_back()) c.back = host_buffer(bytes);
    if (s.has_secondary()) c.front_secondary = host_buffer(bytes);
    if (s.has_back() && s.has_secondary()) c.back_secondary = host_buffer(bytes);
    return c;
}

}  // namespace fflight
