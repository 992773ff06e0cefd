#include "mesa_bench.hpp"

#include "gl_fixed_function.hpp"

#include <GL/gl.h>
#include <GL/osmesa.h>

#include <algorithm>
#include <limits>
#include <stdexcept>

namespace fflight::bench {

namespace {

constexpr int buffer_size = 64;  // the OSMesa color buffer and viewport, in pixels

struct context {
    OSMesaContext handle = nullptr;
    std::vector<unsigned char> pixels;
};

context& the_context() {
    static context c = [] {
        context made;
        made.handle = OSMesaCreateContextExt(OSMESA_RGBA, 16, 0, 0, nullptr);
        if (!made.handle) throw std::runtime_error("OSMesaCreateContextExt failed");
        made.pixels.assign(4 * buffer_size * buffer_size, 0);
        if (!OSMesaMakeCurrent(made.handle, made.pixels.data(), GL_UNSIGNED_BYTE, buffer_size, buffer_size)) {
            throw std::runtime_error("OSMesaMakeCurrent failed");
        }
        glViewport(0, 0, buffer_size, buffer_size);
        return made;
    }();
    return c;
}

}  // namespace

mesa_lighting::mesa_lighting() { the_context(); }

mesa_lighting::~mesa_lighting() = default;

std::string mesa_lighting::renderer() const {
    const auto* r = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    return r ? r : "?";
}

void mesa_lighting::set_job(const job& j) {
    const scene& s = j.scene;
    if (j.is_scene() || s.light_model.two_side || s.color_material || !s.output.clamp) {
        throw std::invalid_argument("mesa_lighting: only one-sided, clamped lighting without color material");
    }
    GLint max_lights = 0;
    glGetIntegerv(GL_MAX_LIGHTS, &max_lights);
    if (s.lights.size() > static_cast<std::size_t>(max_lights)) {
        throw std::invalid_argument("mesa_lighting: more lights than GL_MAX_LIGHTS");
    }
    gl::set_lights(s, max_lights);
    gl::set_material(GL_FRONT_AND_BACK, s.front);
    glLightModelfv(GL_LIGHT_MODEL_AMBIENT, &s.light_model.ambient[0]);
    glLightModeli(GL_LIGHT_MODEL_LOCAL_VIEWER, s.light_model.local_viewer ? GL_TRUE : GL_FALSE);
    glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, GL_FALSE);
    glLightModeli(GL_LIGHT_MODEL_COLOR_CONTROL, s.has_secondary() ? GL_SEPARATE_SPECULAR_COLOR : GL_SINGLE_COLOR);
    s.normalize ? glEnable(GL_NORMALIZE) : glDisable(GL_NORMALIZE);
    s.rescale_normal ? glEnable(GL_RESCALE_NORMAL) : glDisable(GL_RESCALE_NORMAL);
    glDisable(GL_COLOR_MATERIAL);
    glEnable(GL_LIGHTING);

    // An orthographic box around the eye-space vertices, with margin.
    glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
    const glm::dmat4 M(s.modelview);
    const float* P = j.mesh.position_data();
    for (std::size_t v = 0; v < j.mesh.vertex_count; ++v) {
        const glm::dvec4 e = M * glm::dvec4(P[3 * v], P[3 * v + 1], P[3 * v + 2], 1.0);
        lo = glm::min(lo, glm::dvec3(e) / e.w);
        hi = glm::max(hi, glm::dvec3(e) / e.w);
    }
    if (j.mesh.vertex_count == 0) lo = hi = glm::dvec3(0.0);
    const glm::dvec3 margin = 0.1 * (hi - lo) + glm::dvec3(1.0);
    lo -= margin;
    hi += margin;
    glMatrixMode(GL_PROJECTION);
    glLoadIdentity();
    glOrtho(lo.x, hi.x, lo.y, hi.y, -hi.z, -lo.z);
    glMatrixMode(GL_MODELVIEW);
    glLoadMatrixf(&s.modelview[0][0]);

    glEnableClientState(GL_VERTEX_ARRAY);
    glEnableClientState(GL_NORMAL_ARRAY);
    glVertexPointer(3, GL_FLOAT, 0, j.mesh.position_data());
    glNormalPointer(GL_FLOAT, 0, j.mesh.normal_data());
    if (glGetError() != GL_NO_ERROR) throw std::runtime_error("mesa_lighting: a GL error while setting the state");
}

long mesa_lighting::feedback(const job& j, std::vector<float>& buffer, bool arrays) {
    const std::size_t n = j.mesh.vertex_count;
    const std::size_t need = n * mesa_floats_per_point + 64;
    if (buffer.size() < need) buffer.resize(need);
    glFeedbackBuffer(static_cast<GLsizei>(std::min<std::size_t>(buffer.size(), std::numeric_limits<GLsizei>::max())),
                     GL_3D_COLOR, buffer.data());
    glRenderMode(GL_FEEDBACK);
    if (arrays) {
        glDrawArrays(GL_POINTS, 0, static_cast<GLsizei>(n));
    } else {
        const float* P = j.mesh.position_data();
        const float* N = j.mesh.normal_data();
        glBegin(GL_POINTS);
        for (std::size_t v = 0; v < n; ++v) {
            glNormal3fv(N + 3 * v);
            glVertex3fv(P + 3 * v);
        }
        glEnd();
    }
    const GLint used = glRenderMode(GL_RENDER);
    if (glGetError() != GL_NO_ERROR) throw std::runtime_error("mesa_lighting: a GL error in feedback mode");
    return used;
}

void mesa_point_colors(const std::vector<float>& buffer, long floats, std::vector<float>& colors) {
    if (floats < 0) throw std::runtime_error("mesa feedback: the buffer overflowed");
    const auto end = static_cast<std::size_t>(floats);
    for (std::size_t at = 0; at < end; at += mesa_floats_per_point) {
        if (static_cast<GLenum>(buffer[at]) != GL_POINT_TOKEN || at + mesa_floats_per_point > end) {
            throw std::runtime_error("mesa feedback: a token other than a point");
        }
        colors.insert(colors.end(), buffer.begin() + static_cast<long>(at + 4),
                      buffer.begin() + static_cast<long>(at + 8));
    }
}

}  // namespace fflight::bench
