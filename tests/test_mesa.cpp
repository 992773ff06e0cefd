// The CPU reference against Mesa's OpenGL (OSMesa, llvmpipe): an independent
// implementation of the same fixed-function lighting, read back in feedback
// mode (glRenderMode(GL_FEEDBACK), GL_3D_COLOR), which returns the lit,
// clamped color of every vertex. GL_POINTS give the front colors; in
// two-sided scenes GL_TRIANGLES give the color of the face each triangle
// shows. Random scenes stay outside Mesa's known-wrong cases (LIGHTING.md,
// "Mesa as an independent check"); hand-made scenes exercise one feature
// each. Tolerance: fflight::color_tolerance (1e-5 absolute per channel).
// Two adjustments for Mesa, explained where they are made: a modelview with
// w ≠ 1 is given to Mesa as M/w (mesa_input), and vertices where Mesa's
// float32 rounding of a cosine raised to a high exponent can reach the
// tolerance are left out and counted (float32_limited).
#include <GL/gl.h>
#include <GL/osmesa.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "fflight/compare.hpp"
#include "fflight/random_scene.hpp"
#include "fflight/reference.hpp"
#include "gl_fixed_function.hpp"
#include "test_support.hpp"

using namespace fflight;
using namespace fflight::test;

namespace {

constexpr std::uint64_t base_seed = 20270415;
constexpr int buffer_size = 64;  // the OSMesa color buffer and viewport, in pixels

// One OSMesa context for the whole process.
struct mesa_context {
    OSMesaContext context = nullptr;
    std::vector<unsigned char> pixels;
    GLint max_lights = 0;
};

mesa_context& mesa() {
    static mesa_context m = [] {
        mesa_context c;
        c.context = OSMesaCreateContextExt(OSMESA_RGBA, 16, 0, 0, nullptr);
        REQUIRE(c.context != nullptr);
        c.pixels.assign(4 * buffer_size * buffer_size, 0);
        REQUIRE(OSMesaMakeCurrent(c.context, c.pixels.data(), GL_UNSIGNED_BYTE, buffer_size, buffer_size));
        glGetIntegerv(GL_MAX_LIGHTS, &c.max_lights);
        REQUIRE(c.max_lights >= 8);
        glViewport(0, 0, buffer_size, buffer_size);
        return c;
    }();
    return m;
}

GLenum gl_face(face f) {
    switch (f) {
        case face::front:
            return GL_FRONT;
        case face::back:
            return GL_BACK;
        case face::front_and_back:
            return GL_FRONT_AND_BACK;
    }
    return GL_FRONT_AND_BACK;
}

GLenum gl_mode(color_material_mode m) {
    switch (m) {
        case color_material_mode::emission:
            return GL_EMISSION;
        case color_material_mode::ambient:
            return GL_AMBIENT;
        case color_material_mode::diffuse:
            return GL_DIFFUSE;
        case color_material_mode::specular:
            return GL_SPECULAR;
        case color_material_mode::ambient_and_diffuse:
            return GL_AMBIENT_AND_DIFFUSE;
    }
    return GL_AMBIENT_AND_DIFFUSE;
}

// The eye-space position of vertex v (M · V, divided by its w).
glm::dvec3 eye_position(const job& j, std::size_t v) {
    const float* p = j.mesh.position_data() + 3 * v;
    const glm::dvec4 e = glm::dmat4(j.scene.modelview) * glm::dvec4(p[0], p[1], p[2], 1.0);
    return glm::dvec3(e) / e.w;
}

// An orthographic box around every eye-space vertex, with margin, so that
// nothing is clipped; window coordinates predicted from it.
struct projection {
    glm::dvec3 lo{0.0}, hi{0.0};  // eye-space box: x, y, and z (near at hi.z)

    static projection enclosing(const job& j) {
        projection p;
        p.lo = glm::dvec3(std::numeric_limits<double>::infinity());
        p.hi = -p.lo;
        for (std::size_t v = 0; v < j.mesh.vertex_count; ++v) {
            const glm::dvec3 e = eye_position(j, v);
            p.lo = glm::min(p.lo, e);
            p.hi = glm::max(p.hi, e);
        }
        if (j.mesh.vertex_count == 0) p.lo = p.hi = glm::dvec3(0.0);
        const glm::dvec3 margin = 0.1 * (p.hi - p.lo) + glm::dvec3(1.0);
        p.lo -= margin;
        p.hi += margin;
        return p;
    }
    void load() const {
        glMatrixMode(GL_PROJECTION);
        glLoadIdentity();
        glOrtho(lo.x, hi.x, lo.y, hi.y, -hi.z, -lo.z);  // near = -z_max, far = -z_min
        glMatrixMode(GL_MODELVIEW);
    }
    // Window coordinates (viewport 0..buffer_size, depth range 0..1).
    glm::dvec3 window(const glm::dvec3& e) const {
        return {(e.x - lo.x) / (hi.x - lo.x) * buffer_size, (e.y - lo.y) / (hi.y - lo.y) * buffer_size,
                (hi.z - e.z) / (hi.z - lo.z)};
    }
};

// What Mesa is given for the scene's modelview. Mesa lights with the
// undivided xyz of M·V as the eye position (it ignores the eye-space w), so a
// modelview whose last row is (0,0,0,w), w ≠ 1, is passed as the same
// projective transform M/w; n·(M/w)⁻¹ = w·n·M⁻¹, so the normals are divided
// by w to match, except under GL_RESCALE_NORMAL, whose factor for M/w is
// already 1/w of M's (and GL_NORMALIZE does not care).
struct mesa_input {
    glm::mat4 modelview;
    float normal_scale = 1.0f;

    static mesa_input of(const scene& s) {
        const float w = s.modelview[3][3];
        if (w == 1.0f) return {s.modelview, 1.0f};
        return {s.modelview / w, s.rescale_normal ? 1.0f : 1.0f / w};
    }
};

// GL state from an fflight::scene.
void set_state(const scene& s, const mesa_input& in) {
    const mesa_context& m = mesa();
    REQUIRE(s.lights.size() <= static_cast<std::size_t>(m.max_lights));

    glDisable(GL_COLOR_MATERIAL);
    gl::set_lights(s, m.max_lights);
    gl::set_material(GL_FRONT, s.front);
    gl::set_material(GL_BACK, s.back);

    glLightModelfv(GL_LIGHT_MODEL_AMBIENT, &s.light_model.ambient[0]);
    glLightModeli(GL_LIGHT_MODEL_LOCAL_VIEWER, s.light_model.local_viewer ? GL_TRUE : GL_FALSE);
    glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, s.light_model.two_side ? GL_TRUE : GL_FALSE);
    glLightModeli(GL_LIGHT_MODEL_COLOR_CONTROL, s.has_secondary() ? GL_SEPARATE_SPECULAR_COLOR : GL_SINGLE_COLOR);

    if (s.normalize) {
        glEnable(GL_NORMALIZE);
    } else {
        glDisable(GL_NORMALIZE);
    }
    if (s.rescale_normal) {
        glEnable(GL_RESCALE_NORMAL);
    } else {
        glDisable(GL_RESCALE_NORMAL);
    }
    if (s.color_material) {
        glColorMaterial(gl_face(s.color_material->face), gl_mode(s.color_material->mode));
        glEnable(GL_COLOR_MATERIAL);
    }

    glLoadMatrixf(&in.modelview[0][0]);
    glEnable(GL_LIGHTING);
    REQUIRE(glGetError() == GL_NO_ERROR);
}

struct feedback_vertex {
    glm::dvec3 window;
    glm::vec4 color;
};

struct feedback_primitive {
    GLenum token;
    std::vector<feedback_vertex> vertices;
};

// Draws the first `count` vertices of the mesh as `mode` in feedback mode and
// parses what comes back.
std::vector<feedback_primitive> feedback(const job& j, const mesa_input& in, GLenum mode, std::size_t count) {
    // Per vertex: x y z r g b a; per primitive a token, and for polygons
    // their vertex count.
    std::vector<GLfloat> buffer(count * 9 + 64);
    glFeedbackBuffer(static_cast<GLsizei>(buffer.size()), GL_3D_COLOR, buffer.data());
    glRenderMode(GL_FEEDBACK);
    const float* P = j.mesh.position_data();
    const float* N = j.mesh.normal_data();
    const float* C = j.mesh.color_data();
    glBegin(mode);
    for (std::size_t v = 0; v < count; ++v) {
        if (j.scene.color_material) glColor4fv(C + 4 * v);
        const float* n = N + 3 * v;
        glNormal3f(n[0] * in.normal_scale, n[1] * in.normal_scale, n[2] * in.normal_scale);
        glVertex3fv(P + 3 * v);
    }
    glEnd();
    const GLint used = glRenderMode(GL_RENDER);
    REQUIRE(used >= 0);  // negative: the buffer overflowed
    REQUIRE(glGetError() == GL_NO_ERROR);

    std::vector<feedback_primitive> out;
    std::size_t at = 0;
    const std::size_t end = static_cast<std::size_t>(used);
    auto next = [&]() {
        REQUIRE(at < end);
        return buffer[at++];
    };
    while (at < end) {
        feedback_primitive p;
        p.token = static_cast<GLenum>(next());
        std::size_t n = 0;
        if (p.token == GL_POINT_TOKEN) {
            n = 1;
        } else if (p.token == GL_POLYGON_TOKEN) {
            n = static_cast<std::size_t>(next());
        } else {
            FAIL("unexpected feedback token " << p.token);
        }
        for (std::size_t k = 0; k < n; ++k) {
            feedback_vertex fv;
            for (int c = 0; c < 3; ++c) fv.window[c] = next();
            for (int c = 0; c < 4; ++c) fv.color[c] = next();
            p.vertices.push_back(fv);
        }
        out.push_back(std::move(p));
    }
    return out;
}

// The outcome of comparing one job (or many, merged).
struct mesa_result {
    std::size_t compared = 0;  // vertex colors compared
    std::size_t skipped = 0;   // ill-conditioned vertex colors left out
    std::size_t limited = 0;   // left out for Mesa's float32 rounding of a powered cosine
    std::size_t edge_on = 0;   // triangles left out as nearly edge-on
    float worst = 0.0f;
    std::string where;  // the worst channel: which vertex, expected, Mesa

    void merge(const mesa_result& r) {
        compared += r.compared;
        skipped += r.skipped;
        limited += r.limited;
        edge_on += r.edge_on;
        if (r.worst > worst || where.empty()) {
            worst = r.worst;
            where = r.where;
        }
    }
};

glm::vec4 at(const host_buffer& b, std::size_t v) {
    const float* f = b.as<float>() + 4 * v;
    return {f[0], f[1], f[2], f[3]};
}

// Window positions come back where the projection puts them (this also
// checks that feedback returns the vertices in order).
constexpr double window_tolerance = 1e-3;

void compare_vertex(const std::string& what, std::size_t v, const glm::vec4& expected, const glm::vec4& got,
                    mesa_result& r) {
    ++r.compared;
    for (int c = 0; c < 4; ++c) {
        const float d = std::fabs(got[c] - expected[c]);
        if (!(d <= r.worst) || r.where.empty()) {  // NaN counts as worst
            r.worst = std::isnan(d) ? std::numeric_limits<float>::infinity() : d;
            std::ostringstream s;
            s.precision(9);
            s << what << " vertex " << v << " channel " << c << ": reference " << str(expected) << ", Mesa "
              << str(got);
            r.where = s.str();
        }
    }
}

// Mesa computes in float32, and a cosine near 1 (the spot factor's x, the
// highlight's n·ĥ) comes out a few units in the last place of 1 off
// whatever the geometry; the exponent multiplies that: d(x^e)/x^e = e·dx/x.
// With a spot exponent or shininess of 128 this alone reaches 1e-5 on a
// bright light. The reference's ill-conditioning test perturbs position and
// normal, not this rounding, so the test bounds it here, per light and
// face: δ · Σ_i (s_rli · light i's share + s_rm · its specular share), with
// δ = 8 units in the last place of 1; channels where that bound exceeds the
// tolerance (and the color is not clamped far away from it) are left out.
constexpr double cosine_rounding = 8.0 / (1 << 24);

std::vector<std::uint8_t> float32_limited(const job& j) {
    scene base = j.scene;
    base.output.clamp = false;
    base.lights.clear();
    std::vector<scene> alone, alone_dark;  // light i alone; and without its specular
    for (const light& l : j.scene.lights) {
        alone.push_back(base);
        alone.back().lights = {l};
        alone_dark.push_back(alone.back());
        alone_dark.back().lights[0].specular = glm::vec4(0.0f, 0.0f, 0.0f, 1.0f);
    }
    scene unclamped = j.scene;
    unclamped.output.clamp = false;

    const float* P = j.mesh.position_data();
    const float* N = j.mesh.normal_data();
    const float* C = j.mesh.color_data();
    std::vector<std::uint8_t> limited(j.mesh.vertex_count, 0);
    for (std::size_t v = 0; v < j.mesh.vertex_count; ++v) {
        const glm::vec3 p(P[3 * v], P[3 * v + 1], P[3 * v + 2]);
        const glm::vec3 n(N[3 * v], N[3 * v + 1], N[3 * v + 2]);
        const glm::vec4 c = C ? glm::vec4(C[4 * v], C[4 * v + 1], C[4 * v + 2], C[4 * v + 3]) : glm::vec4(1.0f);
        const vertex_colors c0 = reference_light_vertex(base, p, n, c);
        const vertex_colors all = reference_light_vertex(unclamped, p, n, c);
        glm::dvec3 bound_front(0.0), bound_back(0.0);
        for (std::size_t i = 0; i < alone.size(); ++i) {
            const light& l = j.scene.lights[i];
            const double spot = l.spot_cutoff != 180.0f ? l.spot_exponent : 0.0;
            const vertex_colors ci = reference_light_vertex(alone[i], p, n, c);
            const vertex_colors di = reference_light_vertex(alone_dark[i], p, n, c);
            bound_front += spot * glm::abs(glm::dvec3(ci.front - c0.front)) +
                           double(j.scene.front.shininess) * glm::abs(glm::dvec3(ci.front - di.front));
            bound_back += spot * glm::abs(glm::dvec3(ci.back - c0.back)) +
                          double(j.scene.back.shininess) * glm::abs(glm::dvec3(ci.back - di.back));
        }
        auto exceeds = [](const glm::dvec3& bound, const glm::vec4& color) {
            for (int k = 0; k < 3; ++k) {
                const double b = cosine_rounding * bound[k];
                if (b > color_tolerance && color[k] > -b && color[k] < 1.0 + b) return true;
            }
            return false;
        };
        limited[v] = exceeds(bound_front, all.front) || (j.scene.has_back() && exceeds(bound_back, all.back));
    }
    return limited;
}

// The reference against Mesa for one job: front colors of every vertex as
// points; in two-sided scenes (or with `triangles`) also the color of the
// face each triangle shows.
mesa_result check_job(const job& j, bool triangles = false) {
    const scene& s = j.scene;
    REQUIRE(s.output.clamp);
    REQUIRE(s.output.format == color_format::float32);
    std::vector<std::uint8_t> ill;
    const lit_colors expected = run_reference(j, &ill);
    const std::vector<std::uint8_t> limited = float32_limited(j);

    const mesa_input in = mesa_input::of(s);
    set_state(s, in);
    const projection proj = projection::enclosing(j);
    proj.load();
    mesa_result r;

    const std::size_t n = j.mesh.vertex_count;
    const std::vector<feedback_primitive> points = feedback(j, in, GL_POINTS, n);
    REQUIRE(points.size() == n);
    for (std::size_t v = 0; v < n; ++v) {
        const feedback_primitive& p = points[v];
        REQUIRE(p.token == GL_POINT_TOKEN);
        REQUIRE(p.vertices.size() == 1);
        const glm::dvec3 w = proj.window(eye_position(j, v));
        INFO("point " << v);
        REQUIRE(glm::all(glm::lessThan(glm::abs(p.vertices[0].window - w), glm::dvec3(window_tolerance))));
        if (ill[v] || limited[v]) {
            ++(ill[v] ? r.skipped : r.limited);
            continue;
        }
        compare_vertex("point", v, at(expected.front, v), p.vertices[0].color, r);
    }

    if (!s.has_back() && !triangles) return r;
    const std::size_t count = n / 3;
    const std::vector<feedback_primitive> tris = feedback(j, in, GL_TRIANGLES, 3 * count);
    REQUIRE(tris.size() == count);
    for (std::size_t t = 0; t < count; ++t) {
        const feedback_primitive& p = tris[t];
        REQUIRE(p.token == GL_POLYGON_TOKEN);
        REQUIRE(p.vertices.size() == 3);
        glm::dvec3 w[3];
        for (int k = 0; k < 3; ++k) {
            w[k] = proj.window(eye_position(j, 3 * t + k));
            INFO("triangle " << t << ", vertex " << k);
            REQUIRE(glm::all(glm::lessThan(glm::abs(p.vertices[k].window - w[k]), glm::dvec3(window_tolerance))));
        }
        // Twice the signed window-space area (GL 2.1 eq. 2.6); CCW is front.
        const double area2 = (w[1].x - w[0].x) * (w[2].y - w[0].y) - (w[2].x - w[0].x) * (w[1].y - w[0].y);
        double longest2 = 0.0;
        for (int k = 0; k < 3; ++k) {
            const glm::dvec2 e = glm::dvec2(w[(k + 1) % 3]) - glm::dvec2(w[k]);
            longest2 = std::max(longest2, glm::dot(e, e));
        }
        if (std::fabs(area2) <= 1e-3 * longest2) {  // nearly edge-on: Mesa's facing is a rounding
            ++r.edge_on;
            continue;
        }
        const bool back = s.has_back() && area2 < 0.0;
        for (int k = 0; k < 3; ++k) {
            const std::size_t v = 3 * t + static_cast<std::size_t>(k);
            if (ill[v] || limited[v]) {
                ++(ill[v] ? r.skipped : r.limited);
                continue;
            }
            compare_vertex(back ? "back-facing triangle" : "front-facing triangle", v,
                           at(back ? expected.back : expected.front, v), p.vertices[k].color, r);
        }
    }
    return r;
}

// A mesh of `n` vertices in [-2,2]³ with unit normals, for hand-made scenes.
mesh random_mesh(std::uint64_t seed, std::size_t n, bool with_colors = false) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    mesh m = mesh::allocate(n, with_colors);
    for (std::size_t v = 0; v < n; ++v) {
        glm::vec3 nrm;
        do nrm = glm::vec3(u(rng), u(rng), u(rng));
        while (glm::length(nrm) < 0.1f || glm::length(nrm) > 1.0f);
        nrm = glm::normalize(nrm);
        for (int k = 0; k < 3; ++k) {
            m.position_data()[3 * v + k] = 2.0f * u(rng);
            m.normal_data()[3 * v + k] = nrm[k];
        }
        for (int k = 0; with_colors && k < 4; ++k) {
            m.color_data()[4 * v + k] = 0.5f + 0.5f * u(rng);
        }
    }
    return m;
}

light positional(glm::vec3 p, glm::vec4 diffuse, glm::vec4 specular) {
    light l;
    l.position = glm::vec4(p, 1.0f);
    l.diffuse = diffuse;
    l.specular = specular;
    return l;
}

void report(const std::string& what, const mesa_result& r) {
    std::cout << what << ": " << r.compared << " vertex colors compared, " << r.skipped << " ill-conditioned skipped, "
              << r.limited << " float32-limited skipped, " << r.edge_on << " edge-on triangles skipped, worst "
              << "difference " << r.worst << " (" << r.where << ")\n";
}

}  // namespace

TEST_CASE("an OSMesa context with at least 8 lights", "[mesa]") {
    const mesa_context& m = mesa();
    CHECK(m.max_lights >= 8);
    INFO("GL_RENDERER " << reinterpret_cast<const char*>(glGetString(GL_RENDERER)));
    CHECK(glGetString(GL_VERSION) != nullptr);
}

TEST_CASE("the reference matches Mesa on random scenes", "[mesa]") {
    random_scene_options o;
    o.mesa_safe = true;
    o.allow_unclamped = false;
    o.allow_unorm8 = false;
    o.max_lights = 8;
    mesa_result all;
    std::size_t scenes = 0, two_sided = 0;
    for (std::uint64_t k = 0; k < 60; ++k) {
        const std::uint64_t seed = base_seed + k;
        o.vertices = 300 + static_cast<std::size_t>((seed * 7919) % 701);
        std::mt19937_64 rng(seed);
        const job j = random_job(rng, o);
        const mesa_result r = check_job(j);
        INFO("seed " << seed << ": " << j.scene.lights.size() << " lights, worst difference " << r.worst << " at "
                     << r.where);
        CHECK(r.worst <= color_tolerance);
        all.merge(r);
        ++scenes;
        two_sided += j.scene.has_back() ? 1 : 0;
    }
    report("Mesa, " + std::to_string(scenes) + " random scenes (" + std::to_string(two_sided) + " two-sided)", all);
    CHECK(all.compared > 10000);
}

TEST_CASE("the reference matches Mesa on hand-made scenes, one feature each", "[mesa]") {
    job j;
    j.mesh = random_mesh(base_seed + 100, 600);
    scene& s = j.scene;
    s.front.specular = {0.7f, 0.6f, 0.5f, 1.0f};
    s.front.shininess = 20.0f;
    bool triangles = false;
    std::string name;

    SECTION("a positional spotlight: cone, exponent, ambient only inside") {
        name = "a positional spotlight: cone, exponent, ambient only inside";
        light l = positional({0.5f, 0.3f, 4.0f}, {0.9f, 0.8f, 0.7f, 1.0f}, {1, 1, 1, 1});
        l.ambient = {0.3f, 0.2f, 0.1f, 1.0f};
        l.spot_direction = {-0.1f, 0.0f, -1.0f};
        l.spot_cutoff = 25.0f;
        l.spot_exponent = 12.0f;
        s.lights = {l};
    }
    SECTION("a spotlight with cutoff 90: the half-space behind it stays dark") {
        name = "a spotlight with cutoff 90: the half-space behind it stays dark";
        light l = positional({0.0f, 0.0f, 0.0f}, {0.9f, 0.8f, 0.7f, 1.0f}, {1, 1, 1, 1});
        l.ambient = {0.3f, 0.2f, 0.1f, 1.0f};
        l.spot_direction = {0.3f, 1.0f, 0.2f};
        l.spot_cutoff = 90.0f;
        l.spot_exponent = 3.0f;
        s.lights = {l};
    }
    SECTION("a directional spotlight: the cone applies, attenuation does not") {
        name = "a directional spotlight: the cone applies, attenuation does not";
        light l = light::gl_default(0);
        l.position = {0.2f, 0.3f, 1.0f, 0.0f};
        l.ambient = {0.2f, 0.3f, 0.1f, 1.0f};
        // x = cos 26.8° (between -P and the spot direction) at every vertex: spot = x^6 = 0.50.
        l.spot_direction = {0.3f, -0.3f, -1.0f};
        l.spot_cutoff = 40.0f;
        l.spot_exponent = 6.0f;
        l.attenuation = {0.5f, 0.2f, 0.1f};
        light outside = l;  // aimed away: outside its cone, no light at all, ambient included
        outside.position = {0.5f, 0.0f, 1.0f, 0.0f};
        outside.spot_direction = {0.0f, 0.0f, 1.0f};
        outside.ambient = {0.5f, 0.5f, 0.5f, 1.0f};
        s.lights = {l, outside};
    }
    SECTION("a modelview with w = 2: positions are divided by it, normals scaled") {
        name = "a modelview with w = 2: positions are divided by it, normals scaled";
        s.modelview = glm::mat4(glm::vec4(1.6f, 0.0f, 0.6f, 0.0f), glm::vec4(0.0f, 2.0f, 0.0f, 0.0f),
                                glm::vec4(-0.6f, 0.0f, 1.6f, 0.0f), glm::vec4(0.4f, -0.2f, -6.0f, 2.0f));
        light a = positional({1.0f, 1.5f, 1.0f}, {0.8f, 0.7f, 0.6f, 1}, {1, 1, 1, 1});
        a.attenuation = {0.6f, 0.2f, 0.05f};
        s.lights = {a};
    }
    SECTION("local viewer: the halfway vector uses the direction to the eye") {
        name = "local viewer: the halfway vector uses the direction to the eye";
        s.modelview[3] = glm::vec4(0.3f, -0.2f, -4.0f, 1.0f);
        s.light_model.local_viewer = true;
        s.front.shininess = 40.0f;
        s.lights = {positional({1.0f, 2.0f, 1.0f}, {0.6f, 0.6f, 0.6f, 1}, {1, 1, 1, 1}), light::gl_default(0)};
        s.lights[1].position = {0.3f, 0.4f, 0.8f, 0.0f};
    }
    SECTION("two positional lights with attenuation: the distance, not the unit vector") {
        name = "two positional lights with attenuation: the distance, not the unit vector";
        light a = positional({2.5f, 0.0f, 1.0f}, {1.0f, 0.4f, 0.2f, 1}, {1, 1, 1, 1});
        a.ambient = {0.2f, 0.2f, 0.2f, 1.0f};
        a.attenuation = {0.5f, 0.3f, 0.1f};
        light b = positional({-1.0f, -2.5f, -1.0f}, {0.2f, 0.5f, 1.0f, 1}, {0.5f, 0.5f, 1, 1});
        b.ambient = {0.1f, 0.0f, 0.3f, 1.0f};
        b.attenuation = {1.0f, 0.0f, 0.4f};
        b.position *= 2.0f;  // w = 2: the same point
        s.lights = {a, b};
    }
    SECTION("separate specular color: feedback returns the primary color only") {
        name = "separate specular color: feedback returns the primary color only";
        s.light_model.color_control = color_control::separate_specular_color;
        s.front.specular = {1.0f, 1.0f, 1.0f, 1.0f};
        s.front.shininess = 5.0f;
        s.lights = {positional({0.0f, 1.0f, 3.0f}, {0.5f, 0.4f, 0.3f, 1}, {1, 1, 1, 1})};
    }
    SECTION("non-uniform modelview with GL_NORMALIZE: the inverse transpose") {
        name = "non-uniform modelview with GL_NORMALIZE: the inverse transpose";
        s.modelview = glm::mat4(glm::vec4(1.5f, 0.2f, 0.0f, 0.0f), glm::vec4(0.0f, 0.6f, 0.3f, 0.0f),
                                glm::vec4(0.1f, 0.0f, 1.2f, 0.0f), glm::vec4(0.0f, 0.0f, -3.0f, 1.0f));
        s.normalize = true;
        s.lights = {positional({1.0f, 1.0f, 2.0f}, {0.8f, 0.8f, 0.8f, 1}, {1, 1, 1, 1})};
    }
    SECTION("uniform scale with GL_RESCALE_NORMAL, normals not normalized") {
        name = "uniform scale with GL_RESCALE_NORMAL, normals not normalized";
        s.modelview = glm::mat4(glm::vec4(0.0f, 0.5f, 0.0f, 0.0f), glm::vec4(-0.5f, 0.0f, 0.0f, 0.0f),
                                glm::vec4(0.0f, 0.0f, 0.5f, 0.0f), glm::vec4(0.2f, 0.0f, -2.0f, 1.0f));
        s.rescale_normal = true;
        s.lights = {positional({1.0f, -1.0f, 2.0f}, {0.8f, 0.8f, 0.8f, 1}, {1, 1, 1, 1})};
    }
    SECTION("two-sided lighting: back material and -n on back-facing triangles") {
        name = "two-sided lighting: back material and -n on back-facing triangles";
        s.light_model.two_side = true;
        s.back.ambient = {0.1f, 0.3f, 0.1f, 1.0f};
        s.back.diffuse = {0.2f, 0.9f, 0.4f, 0.6f};
        s.back.specular = {0.3f, 0.3f, 0.9f, 1.0f};
        s.back.shininess = 7.0f;
        s.lights = {positional({0.0f, 0.0f, 3.0f}, {0.8f, 0.8f, 0.8f, 1}, {1, 1, 1, 1}), light::gl_default(0)};
        s.lights[1].position = {0.0f, 0.0f, -1.0f, 0.0f};
        triangles = true;
    }
    SECTION("color material, ambient and diffuse from the vertex color") {
        name = "color material, ambient and diffuse from the vertex color";
        j.mesh = random_mesh(base_seed + 101, 600, true);
        s.color_material = color_material{face::front_and_back, color_material_mode::ambient_and_diffuse};
        s.lights = {positional({0.0f, 1.0f, 3.0f}, {0.8f, 0.8f, 0.8f, 1}, {1, 1, 1, 1})};
        s.lights[0].ambient = {0.3f, 0.3f, 0.3f, 1.0f};
    }

    const mesa_result r = check_job(j, triangles);
    INFO("worst difference " << r.worst << " at " << r.where);
    CHECK(r.worst <= color_tolerance);
    CHECK(r.compared >= 500);
    report("Mesa, " + name, r);
}
