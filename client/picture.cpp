// The PNG picture: project with the scene's camera, rasterize with a z-buffer at twice the
// resolution (edges come out smooth after the box filter), write with libpng's simplified API
// (no setjmp error handling to mix with C++).
#include "picture.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>

#include <png.h>
#include <glm/gtc/matrix_transform.hpp>

namespace fflight::client {

namespace {

constexpr int supersample = 2;  // per axis
constexpr glm::vec3 background{0.08f, 0.09f, 0.11f};

// The scene's own camera: GL's eye at the origin looking down -z once `modelview` has taken the
// mesh to eye coordinates, with a symmetric perspective just wide enough (10% margin, at most
// 120 degrees) for every vertex in front of the eye, near and far planes around them. Vertices
// behind the eye are clipped; with none in front, a 90-degree view of nothing.
glm::mat4 eye_camera(const triangle_mesh& mesh, const glm::mat4& modelview, float aspect) {
    float tan_half = 0.0f, nearest = std::numeric_limits<float>::max(), farthest = 0.0f;
    for (const glm::vec3& p : mesh.positions) {
        const glm::vec4 e = modelview * glm::vec4(p, 1.0f);
        if (e.w == 0.0f) continue;
        const glm::vec3 q = glm::vec3(e) / e.w;
        if (!(q.z < 0.0f)) continue;
        const float depth = -q.z;
        tan_half = std::max({tan_half, std::abs(q.y) / depth, std::abs(q.x) / depth / aspect});
        nearest = std::min(nearest, depth);
        farthest = std::max(farthest, depth);
    }
    if (farthest == 0.0f) return glm::perspective(glm::radians(90.0f), aspect, 0.1f, 100.0f) * modelview;
    tan_half = std::clamp(1.1f * tan_half, 1e-3f, std::tan(glm::radians(60.0f)));
    const float near_plane = 0.5f * nearest, far_plane = 1.5f * farthest + near_plane;
    return glm::perspective(2.0f * std::atan(tan_half), aspect, near_plane, far_plane) * modelview;
}

std::vector<glm::vec3> vertex_colors(const triangle_mesh& mesh, const float* rgba) {
    std::vector<glm::vec3> out(mesh.vertex_count(), glm::vec3(0.6f));
    for (std::size_t v = 0; v < out.size(); ++v) {
        if (rgba)
            out[v] = glm::vec3(rgba[4 * v], rgba[4 * v + 1], rgba[4 * v + 2]);
        else if (!mesh.colors.empty())
            out[v] = glm::vec3(mesh.colors[v]);
        out[v] = glm::clamp(out[v], 0.0f, 1.0f);
    }
    return out;
}

// A vertex in pixel coordinates, with what perspective-correct interpolation needs.
struct screen_vertex {
    glm::vec2 xy;
    float z = 0.0f;      // NDC depth, -1 near to 1 far
    float inv_w = 0.0f;  // 0: behind the eye, not drawn
    glm::vec3 color_over_w{0.0f};
};

screen_vertex project(const glm::mat4& vp, const glm::vec3& p, const glm::vec3& color, int width, int height) {
    const glm::vec4 clip = vp * glm::vec4(p, 1.0f);
    screen_vertex s;
    if (clip.w <= 0.0f) return s;
    s.inv_w = 1.0f / clip.w;
    const glm::vec3 ndc = glm::vec3(clip) * s.inv_w;
    s.xy = {(0.5f + 0.5f * ndc.x) * static_cast<float>(width),
            (0.5f - 0.5f * ndc.y) * static_cast<float>(height)};  // row 0 at the top
    s.z = ndc.z;
    s.color_over_w = color * s.inv_w;
    return s;
}

struct raster {
    int width = 0, height = 0;
    std::vector<float> depth;
    std::vector<glm::vec3> color;

    raster(int w, int h) : width(w), height(h), depth(std::size_t(w) * h, 1.0f), color(depth.size(), background) {}
};

float edge(const glm::vec2& a, const glm::vec2& b, const glm::vec2& p) {
    return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
}

// Both windings are drawn: dividing by the signed area makes the weights positive inside.
void draw_triangle(raster& r, const screen_vertex& a, const screen_vertex& b, const screen_vertex& c) {
    if (a.inv_w == 0.0f || b.inv_w == 0.0f || c.inv_w == 0.0f) return;
    const float area = edge(a.xy, b.xy, c.xy);
    if (std::abs(area) < 1e-12f) return;
    const glm::vec2 lo = glm::max(glm::floor(glm::min(a.xy, glm::min(b.xy, c.xy))), 0.0f);
    const glm::vec2 hi =
        glm::min(glm::ceil(glm::max(a.xy, glm::max(b.xy, c.xy))), glm::vec2(float(r.width - 1), float(r.height - 1)));
    for (int y = int(lo.y); y <= int(hi.y); ++y) {
        for (int x = int(lo.x); x <= int(hi.x); ++x) {
            const glm::vec2 p(float(x) + 0.5f, float(y) + 0.5f);
            const float wa = edge(b.xy, c.xy, p) / area, wb = edge(c.xy, a.xy, p) / area;
            const float wc = 1.0f - wa - wb;
            if (wa < 0.0f || wb < 0.0f || wc < 0.0f) continue;
            const float z = wa * a.z + wb * b.z + wc * c.z;  // NDC depth is linear on screen
            const std::size_t i = std::size_t(y) * r.width + x;
            if (z < -1.0f || z >= r.depth[i]) continue;
            const float inv_w = wa * a.inv_w + wb * b.inv_w + wc * c.inv_w;
            r.depth[i] = z;
            r.color[i] = (wa * a.color_over_w + wb * b.color_over_w + wc * c.color_over_w) / inv_w;
        }
    }
}

// A point of a point cloud: a disc of `radius` pixels, z-tested, in the point's color.
void draw_point(raster& r, const screen_vertex& s, float radius) {
    if (s.inv_w == 0.0f || s.z < -1.0f || s.z > 1.0f) return;
    const glm::vec3 color = s.color_over_w / s.inv_w;
    const int x0 = std::max(0, int(std::floor(s.xy.x - radius))), x1 = std::min(r.width - 1, int(s.xy.x + radius));
    const int y0 = std::max(0, int(std::floor(s.xy.y - radius))), y1 = std::min(r.height - 1, int(s.xy.y + radius));
    for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
            const glm::vec2 d = glm::vec2(float(x) + 0.5f, float(y) + 0.5f) - s.xy;
            const std::size_t i = std::size_t(y) * r.width + x;
            if (glm::dot(d, d) > radius * radius || s.z >= r.depth[i]) continue;
            r.depth[i] = s.z;
            r.color[i] = color;
        }
    }
}

raster render(const triangle_mesh& mesh, const float* rgba, const glm::mat4& modelview, int width, int height) {
    raster r(width, height);
    const glm::mat4 vp = eye_camera(mesh, modelview, float(width) / float(height));
    const std::vector<glm::vec3> colors = vertex_colors(mesh, rgba);
    std::vector<screen_vertex> screen(mesh.vertex_count());
    for (std::size_t v = 0; v < screen.size(); ++v)
        screen[v] = project(vp, mesh.positions[v], colors[v], width, height);
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t)
        draw_triangle(r, screen[mesh.indices[3 * t]], screen[mesh.indices[3 * t + 1]], screen[mesh.indices[3 * t + 2]]);
    // A point cloud (no triangles): its points as discs 2.5 pixels across (at the written size).
    if (mesh.indices.empty())
        for (const screen_vertex& s : screen) draw_point(r, s, 1.25f * supersample);
    return r;
}

// Box-filters `factor`×`factor` blocks into 8-bit RGB.
std::vector<std::uint8_t> downsample(const raster& r, int factor) {
    const int w = r.width / factor, h = r.height / factor;
    std::vector<std::uint8_t> rgb(std::size_t(w) * h * 3);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            glm::vec3 sum(0.0f);
            for (int dy = 0; dy < factor; ++dy)
                for (int dx = 0; dx < factor; ++dx)
                    sum += r.color[std::size_t(y * factor + dy) * r.width + x * factor + dx];
            const glm::vec3 c = glm::clamp(sum / float(factor * factor), 0.0f, 1.0f);
            for (int k = 0; k < 3; ++k)
                rgb[(std::size_t(y) * w + x) * 3 + k] = static_cast<std::uint8_t>(std::lround(c[k] * 255.0f));
        }
    }
    return rgb;
}

}  // namespace

void save_png(const std::string& path, int width, int height, const std::vector<std::uint8_t>& rgb) {
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    image.width = static_cast<png_uint_32>(width);
    image.height = static_cast<png_uint_32>(height);
    image.format = PNG_FORMAT_RGB;
    // Opened here, not by libpng, so that a file that cannot be created says why (errno).
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
    const bool written = png_image_write_to_stdio(&image, f, 0, rgb.data(), 0, nullptr) != 0;
    const int write_errno = std::ferror(f) ? errno : 0;
    if (std::fclose(f) != 0 && written) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
    if (!written)
        throw std::runtime_error("cannot write " + path + ": " +
                                 (write_errno != 0 ? std::strerror(write_errno) : std::string(image.message)));
}

void write_png(const std::string& path, const triangle_mesh& mesh, const float* rgba, const glm::mat4& modelview,
               int width, int height) {
    check_mesh(mesh, "cannot write " + path);
    constexpr int max_size = 16384;
    if (width <= 0 || height <= 0 || width > max_size || height > max_size)
        throw std::runtime_error("cannot write " + path + ": bad picture size " + std::to_string(width) + "x" +
                                 std::to_string(height));
    const raster r = render(mesh, rgba, modelview, width * supersample, height * supersample);
    save_png(path, width, height, downsample(r, supersample));
}

}  // namespace fflight::client
