// The client's mesh input and output: loading OBJ, PLY and glTF through assimp, the demo mesh,
// the PLY round trip and the PNG picture. The model files are written by the tests themselves.
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <png.h>
#include <catch2/catch.hpp>
#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "default_scene.hpp"
#include "demo_mesh.hpp"
#include "fflight/reference.hpp"
#include "job_builder.hpp"
#include "mesh_io.hpp"
#include "picture.hpp"
#include "ply.hpp"
#include "test_support.hpp"

using namespace fflight::client;
using fflight::test::temp_dir;
using fflight::test::write_file;
namespace fs = std::filesystem;

namespace {

// The 2×2×2 cube around the origin, faces counter-clockwise seen from outside.
const char* const cube_vertices =
    "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n";

std::string cube_obj(bool with_normals) {
    const int faces[6][4] = {{1, 4, 3, 2}, {5, 6, 7, 8}, {1, 2, 6, 5}, {4, 8, 7, 3}, {1, 5, 8, 4}, {2, 3, 7, 6}};
    std::string obj = cube_vertices;
    if (with_normals) obj += "vn 0 0 -1\nvn 0 0 1\nvn 0 -1 0\nvn 0 1 0\nvn -1 0 0\nvn 1 0 0\n";
    for (int f = 0; f < 6; ++f) {
        obj += "f";
        for (const int v : faces[f])
            obj += " " + std::to_string(v) + (with_normals ? "//" + std::to_string(f + 1) : "");
        obj += "\n";
    }
    return obj;
}

bool near(const glm::vec3& a, const glm::vec3& b, float eps = 1e-5f) {
    return glm::all(glm::lessThanEqual(glm::abs(a - b), glm::vec3(eps)));
}

bool near(const glm::vec4& a, const glm::vec4& b, float eps = 1e-5f) {
    return glm::all(glm::lessThanEqual(glm::abs(a - b), glm::vec4(eps)));
}

std::string str(const glm::vec3& v) {
    return "(" + std::to_string(v.x) + ", " + std::to_string(v.y) + ", " + std::to_string(v.z) + ")";
}

glm::vec3 corner(const triangle_mesh& m, std::size_t t, int k) { return m.positions[m.indices[3 * t + k]]; }

glm::vec3 face_normal(const triangle_mesh& m, std::size_t t) {
    return glm::cross(corner(m, t, 1) - corner(m, t, 0), corner(m, t, 2) - corner(m, t, 0));
}

void check_unit_normals(const triangle_mesh& m) {
    for (const glm::vec3& n : m.normals) {
        INFO("normal " << str(n));
        REQUIRE(std::abs(glm::length(n) - 1.0f) < 1e-4f);
    }
}

// Each triangle's winding (counter-clockwise) agrees with its corners' normals.
void check_winding(const triangle_mesh& m) {
    for (std::size_t t = 0; t < m.triangle_count(); ++t)
        for (int k = 0; k < 3; ++k) {
            INFO("triangle " << t << " corner " << k);
            REQUIRE(glm::dot(face_normal(m, t), m.normals[m.indices[3 * t + k]]) > 0.0f);
        }
}

// --- glTF files, written by hand ---

std::string base64(const std::vector<std::uint8_t>& bytes) {
    static const char digits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (std::size_t i = 0; i < bytes.size(); i += 3) {
        std::uint32_t n = std::uint32_t(bytes[i]) << 16;
        if (i + 1 < bytes.size()) n |= std::uint32_t(bytes[i + 1]) << 8;
        if (i + 2 < bytes.size()) n |= bytes[i + 2];
        out += digits[(n >> 18) & 63];
        out += digits[(n >> 12) & 63];
        out += i + 1 < bytes.size() ? digits[(n >> 6) & 63] : '=';
        out += i + 2 < bytes.size() ? digits[n & 63] : '=';
    }
    return out;
}

template <class T>
void append(std::vector<std::uint8_t>& buffer, const std::vector<T>& values) {
    const std::size_t at = buffer.size();
    buffer.resize(at + values.size() * sizeof(T));
    if (!values.empty())
        std::memcpy(buffer.data() + at, values.data(), values.size() * sizeof(T));  // data() may be null
}

// One mesh primitive: positions, optional normals and colors (vec4), 16-bit indices, used by the
// nodes in `nodes_json` (the scene's root is node 0). `uri` false: the buffer for a .glb.
struct gltf_asset {
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;
    std::vector<glm::vec4> colors;
    std::vector<std::uint16_t> indices;
    std::string nodes_json;

    std::vector<std::uint8_t> buffer() const {
        std::vector<std::uint8_t> b;
        append(b, positions);
        append(b, normals);
        append(b, colors);
        append(b, indices);
        while (b.size() % 4) b.push_back(0);
        return b;
    }

    std::string json(bool uri) const {
        std::string views, accessors, attributes;
        std::size_t offset = 0;
        int index = 0;
        const auto add = [&](std::size_t bytes, std::size_t count, int component, const std::string& type,
                             const std::string& attribute) {
            if (count == 0) return;
            if (index) views += ",", accessors += ",";
            views += R"({"buffer":0,"byteOffset":)" + std::to_string(offset) + R"(,"byteLength":)" +
                     std::to_string(bytes) + "}";
            accessors += R"({"bufferView":)" + std::to_string(index) + R"(,"componentType":)" +
                         std::to_string(component) + R"(,"count":)" + std::to_string(count) + R"(,"type":")" + type +
                         "\"";
            if (attribute == "POSITION") accessors += R"(,"min":[-100,-100,-100],"max":[100,100,100])";
            accessors += "}";
            if (!attribute.empty())
                attributes += (attributes.empty() ? "" : ",") + ("\"" + attribute + "\":") + std::to_string(index);
            offset += bytes;
            ++index;
        };
        add(positions.size() * 12, positions.size(), 5126, "VEC3", "POSITION");
        add(normals.size() * 12, normals.size(), 5126, "VEC3", "NORMAL");
        add(colors.size() * 16, colors.size(), 5126, "VEC4", "COLOR_0");
        add(indices.size() * 2, indices.size(), 5123, "SCALAR", "");
        const std::vector<std::uint8_t> b = buffer();
        std::string buffer_json = R"({"byteLength":)" + std::to_string(b.size());
        if (uri) buffer_json += R"(,"uri":"data:application/octet-stream;base64,)" + base64(b) + "\"";
        buffer_json += "}";
        return R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":)" + nodes_json +
               R"(,"meshes":[{"primitives":[{"attributes":{)" + attributes + R"(},"indices":)" +
               std::to_string(index - 1) + R"(}]}],"buffers":[)" + buffer_json + R"(],"bufferViews":[)" + views +
               R"(],"accessors":[)" + accessors + "]}";
    }

    void write_gltf(const std::string& path) const { write_file(path, json(true)); }

    void write_glb(const std::string& path) const {
        std::string text = json(false);
        while (text.size() % 4) text += ' ';
        const std::vector<std::uint8_t> bin = buffer();
        std::vector<std::uint8_t> file;
        const auto u32 = [&](std::uint32_t v) { append(file, std::vector<std::uint32_t>{v}); };
        u32(0x46546C67);  // "glTF"
        u32(2);
        u32(static_cast<std::uint32_t>(12 + 8 + text.size() + 8 + bin.size()));
        u32(static_cast<std::uint32_t>(text.size()));
        u32(0x4E4F534A);  // "JSON"
        file.insert(file.end(), text.begin(), text.end());
        u32(static_cast<std::uint32_t>(bin.size()));
        u32(0x004E4942);  // "BIN"
        file.insert(file.end(), bin.begin(), bin.end());
        write_file(path, std::string(file.begin(), file.end()));
    }
};

// The unit square in z = 0, counter-clockwise seen from +z, a color per corner.
gltf_asset colored_square(const std::string& nodes_json) {
    gltf_asset a;
    a.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    a.colors = {{1, 0, 0, 1}, {0, 1, 0, 1}, {0, 0, 1, 1}, {1, 1, 1, 0.5f}};
    a.indices = {0, 1, 2, 0, 2, 3};
    a.nodes_json = nodes_json;
    return a;
}

// The input corner a loaded vertex came from, after the loaded mesh's offset is removed.
int square_corner(const glm::vec3& p, const glm::vec3& offset) {
    const gltf_asset square = colored_square("");
    for (std::size_t c = 0; c < square.positions.size(); ++c)
        if (near(p - offset, square.positions[c])) return int(c);
    return -1;
}

// Lambert plus a highlight from the upper left front: enough to look lit.
std::vector<float> simple_lighting(const triangle_mesh& m) {
    const glm::vec3 l = glm::normalize(glm::vec3(-0.4f, 0.7f, 1.0f));
    const glm::vec3 h = glm::normalize(l + glm::vec3(0, 0, 1));
    std::vector<float> rgba;
    for (const glm::vec3& n : m.normals) {
        const float diffuse = std::max(0.0f, glm::dot(n, l));
        const float specular = std::pow(std::max(0.0f, glm::dot(n, h)), 40.0f);
        const glm::vec3 c = glm::vec3(0.08f) + diffuse * glm::vec3(0.9f, 0.55f, 0.2f) + specular;
        rgba.insert(rgba.end(), {c.r, c.g, c.b, 1.0f});
    }
    return rgba;
}

struct picture {
    int width = 0, height = 0;
    bool rgb = false;  // stored as RGB without alpha
    std::vector<std::uint8_t> pixels;

    glm::ivec3 at(int x, int y) const {
        const std::size_t i = (std::size_t(y) * width + x) * 3;
        return {pixels[i], pixels[i + 1], pixels[i + 2]};
    }
};

picture read_png(const std::string& path) {
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    REQUIRE(png_image_begin_read_from_file(&image, path.c_str()));
    picture p;
    p.rgb = image.format == PNG_FORMAT_RGB;
    image.format = PNG_FORMAT_RGB;
    p.width = int(image.width);
    p.height = int(image.height);
    p.pixels.resize(PNG_IMAGE_SIZE(image));
    REQUIRE(png_image_finish_read(&image, nullptr, p.pixels.data(), 0, nullptr));
    return p;
}

// --- meshes without normals, in every format, against analytic normals ---

// Positions and triangles (counter-clockwise seen from outside).
struct indexed_mesh {
    std::vector<glm::vec3> positions;
    std::vector<std::uint32_t> indices;
};

// The 2×2×2 cube: 8 shared corners, 12 triangles.
indexed_mesh cube_mesh() {
    indexed_mesh m;
    for (int i = 0; i < 8; ++i) m.positions.push_back({i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1});
    // Each face's corners counter-clockwise from outside (bits: x 1, y 2, z 4).
    const std::uint32_t faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                       {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : faces) m.indices.insert(m.indices.end(), {f[0], f[1], f[2], f[0], f[2], f[3]});
    return m;
}

// The icosahedron subdivided `levels` times, every vertex on the unit sphere.
indexed_mesh icosphere(int levels) {
    const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
    indexed_mesh m;
    for (const glm::vec3 p : {glm::vec3(-1, t, 0),
                              {1, t, 0},
                              {-1, -t, 0},
                              {1, -t, 0},
                              {0, -1, t},
                              {0, 1, t},
                              {0, -1, -t},
                              {0, 1, -t},
                              {t, 0, -1},
                              {t, 0, 1},
                              {-t, 0, -1},
                              {-t, 0, 1}})
        m.positions.push_back(glm::normalize(p));
    m.indices = {0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4,  11, 10, 2,  10, 7, 6, 7, 1, 8,
                 3, 9,  4, 3, 4, 2, 3, 2, 6, 3, 6, 8,  3, 8,  9,  4, 9, 5, 2, 4,  11, 6,  2,  10, 8,  6, 7, 9, 8, 1};
    for (int l = 0; l < levels; ++l) {
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> middle;
        const auto mid = [&](std::uint32_t a, std::uint32_t b) {
            const auto key = std::minmax(a, b);
            const auto [it, added] = middle.try_emplace(key, static_cast<std::uint32_t>(m.positions.size()));
            if (added) m.positions.push_back(glm::normalize(m.positions[a] + m.positions[b]));
            return it->second;
        };
        std::vector<std::uint32_t> next;
        for (std::size_t f = 0; f < m.indices.size(); f += 3) {
            const std::uint32_t a = m.indices[f], b = m.indices[f + 1], c = m.indices[f + 2];
            const std::uint32_t ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
            next.insert(next.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
        }
        m.indices = next;
    }
    return m;
}

// Every triangle with its own three vertices, as files with flat or per-face data have them.
indexed_mesh soup(const indexed_mesh& m) {
    indexed_mesh out;
    for (const std::uint32_t i : m.indices) {
        out.indices.push_back(static_cast<std::uint32_t>(out.positions.size()));
        out.positions.push_back(m.positions[i]);
    }
    return out;
}

std::string number(float v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
}

// `m` written without normals as `format` (obj, ply or gltf) to dir/name.format; the path.
std::string write_without_normals(const temp_dir& dir, const std::string& name, const indexed_mesh& m,
                                  const std::string& format) {
    const std::string path = dir.file(name + "." + format);
    std::string text;
    if (format == "gltf") {
        gltf_asset a;
        a.positions = m.positions;
        for (const std::uint32_t i : m.indices) a.indices.push_back(static_cast<std::uint16_t>(i));
        a.nodes_json = R"([{"mesh":0}])";
        a.write_gltf(path);
        return path;
    }
    if (format == "ply") {
        text = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(m.positions.size()) +
               "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
               std::to_string(m.indices.size() / 3) + "\nproperty list uchar int vertex_indices\nend_header\n";
    }
    for (const glm::vec3& p : m.positions)
        text += (format == "obj" ? "v " : "") + number(p.x) + " " + number(p.y) + " " + number(p.z) + "\n";
    for (std::size_t f = 0; f < m.indices.size(); f += 3) {
        const int one = format == "obj" ? 1 : 0;
        text += format == "obj" ? "f" : "3";
        for (int k = 0; k < 3; ++k) text += " " + std::to_string(m.indices[f + k] + one);
        text += "\n";
    }
    write_file(path, text);
    return path;
}

// The angle between two directions, in radians (accurate near 0, unlike acos of the dot).
double angle(const glm::vec3& a, const glm::vec3& b) {
    const glm::dvec3 x = glm::normalize(glm::dvec3(a)), y = glm::normalize(glm::dvec3(b));
    return 2.0 * std::atan2(glm::length(x - y), glm::length(x + y));
}

template <class F>
void check_error_names(F&& f, const std::string& path) {
    try {
        f();
        FAIL("no exception for " << path);
    } catch (const std::runtime_error& e) {
        INFO(e.what());
        CHECK(std::string(e.what()).find(path) != std::string::npos);
    }
}

}  // namespace

TEST_CASE("load_mesh reads an OBJ cube with its normals", "[client]") {
    temp_dir dir("fflight_mesh_io");
    write_file(dir.file("cube.obj"), cube_obj(true));
    const triangle_mesh m = load_mesh(dir.file("cube.obj"));
    CHECK(m.vertex_count() == 24);  // each corner once per face normal
    CHECK(m.triangle_count() == 12);
    CHECK(m.colors.empty());
    check_unit_normals(m);
    check_winding(m);
    for (std::size_t v = 0; v < m.vertex_count(); ++v) {
        const glm::vec3 n = m.normals[v];
        INFO("normal " << str(n) << " at " << str(m.positions[v]));
        CHECK(glm::dot(glm::abs(n), glm::vec3(1)) == Approx(1.0f));  // axis-aligned
        CHECK(glm::dot(n, m.positions[v]) == Approx(1.0f));          // outward, on its face
    }
}

TEST_CASE("load_mesh computes smooth outward normals for an OBJ cube without them", "[client]") {
    temp_dir dir("fflight_mesh_io");
    write_file(dir.file("cube.obj"), cube_obj(false));
    const triangle_mesh m = load_mesh(dir.file("cube.obj"));
    CHECK(m.vertex_count() == 8);  // the corners' copies are joined once the normals agree
    CHECK(m.triangle_count() == 12);
    check_unit_normals(m);
    check_winding(m);
    for (std::size_t v = 0; v < m.vertex_count(); ++v) {
        INFO("normal " << str(m.normals[v]) << " at " << str(m.positions[v]));
        CHECK(near(m.normals[v], glm::normalize(m.positions[v]), 1e-4f));
    }
}

TEST_CASE("load_mesh merges all objects of an OBJ file", "[client]") {
    temp_dir dir("fflight_mesh_io");
    write_file(dir.file("two.obj"), std::string(cube_vertices) +
                                        "v 5 0 0\nv 6 0 0\nv 6 1 0\n"
                                        "o first\nf 1 2 3\no second\nf 9 10 11\n");
    const triangle_mesh m = load_mesh(dir.file("two.obj"));
    CHECK(m.vertex_count() == 6);
    CHECK(m.triangle_count() == 2);
    check_unit_normals(m);
}

TEST_CASE("load_mesh keeps the colors of an ASCII PLY", "[client]") {
    temp_dir dir("fflight_mesh_io");
    write_file(dir.file("square.ply"),
               "ply\nformat ascii 1.0\ncomment a colored square\nelement vertex 4\n"
               "property float x\nproperty float y\nproperty float z\n"
               "property float nx\nproperty float ny\nproperty float nz\n"
               "property uchar red\nproperty uchar green\nproperty uchar blue\n"
               "property uchar alpha\nelement face 1\nproperty list uchar int vertex_indices\n"
               "end_header\n"
               "0 0 0 0 0 1 255 0 0 255\n1 0 0 0 0 1 0 255 0 255\n"
               "1 1 0 0 0 1 0 0 255 255\n0 1 0 0 0 1 51 102 153 204\n"
               "4 0 1 2 3\n");
    const glm::vec4 expected[4] = {{1, 0, 0, 1}, {0, 1, 0, 1}, {0, 0, 1, 1}, {0.2f, 0.4f, 0.6f, 0.8f}};
    for (const bool through_assimp : {true, false}) {
        INFO((through_assimp ? "load_mesh" : "read_ply"));
        const triangle_mesh m = through_assimp ? load_mesh(dir.file("square.ply")) : read_ply(dir.file("square.ply"));
        REQUIRE(m.vertex_count() == 4);
        CHECK(m.triangle_count() == 2);
        REQUIRE(m.colors.size() == 4);
        check_winding(m);
        for (std::size_t v = 0; v < 4; ++v) {
            const int c = square_corner(m.positions[v], glm::vec3(0));
            REQUIRE(c >= 0);
            CHECK(near(m.colors[v], expected[c], 1e-3f));
            CHECK(near(m.normals[v], {0, 0, 1}));
        }
    }
}

TEST_CASE("load_mesh applies glTF node transforms and keeps colors", "[client]") {
    temp_dir dir("fflight_mesh_io");
    // Node 0 lifts both of its children by 5; the children place the square at x = ±10.
    const gltf_asset a = colored_square(R"([{"children":[1,2],"translation":[0,0,5]},)"
                                        R"({"mesh":0,"translation":[10,0,0]},{"mesh":0,"translation":[-10,0,0]}])");
    a.write_gltf(dir.file("squares.gltf"));
    const triangle_mesh m = load_mesh(dir.file("squares.gltf"));
    REQUIRE(m.vertex_count() == 8);
    CHECK(m.triangle_count() == 4);
    REQUIRE(m.colors.size() == 8);
    check_unit_normals(m);
    check_winding(m);
    int right = 0, left = 0;
    for (std::size_t v = 0; v < m.vertex_count(); ++v) {
        const glm::vec3 p = m.positions[v];
        INFO("vertex " << str(p));
        const glm::vec3 offset(p.x > 0 ? 10.0f : -10.0f, 0.0f, 5.0f);
        (p.x > 0 ? right : left)++;
        const int c = square_corner(p, offset);
        REQUIRE(c >= 0);
        CHECK(near(m.colors[v], a.colors[c]));
        CHECK(near(m.normals[v], {0, 0, 1}));  // computed: the file has none
    }
    CHECK(right == 4);
    CHECK(left == 4);
}

TEST_CASE("load_mesh reads a .glb and transforms its normals with the inverse transpose", "[client]") {
    temp_dir dir("fflight_mesh_io");
    gltf_asset a;
    // A wall in the plane x + y = 0, stretched to x/sx + y = 0 by the node's scale.
    a.positions = {{1, -1, 0}, {-1, 1, 0}, {-1, 1, 1}, {1, -1, 1}};
    a.normals.assign(4, glm::normalize(glm::vec3(1, 1, 0)));
    a.indices = {0, 1, 2, 0, 2, 3};
    // A mirroring scale must keep the triangles' winding in step with the normals.
    const float sx = GENERATE(2.0f, -2.0f);
    INFO("scale x " << sx);
    a.nodes_json = R"([{"mesh":0,"scale":[)" + std::to_string(sx) + R"(,1,1]}])";
    a.write_glb(dir.file("wall.glb"));
    const triangle_mesh m = load_mesh(dir.file("wall.glb"));
    REQUIRE(m.vertex_count() == 4);
    CHECK(m.triangle_count() == 2);
    CHECK(m.colors.empty());
    check_winding(m);
    for (std::size_t v = 0; v < 4; ++v) {
        INFO("normal " << str(m.normals[v]));
        CHECK(std::abs(m.positions[v].x) == Approx(2.0f));
        CHECK(near(m.normals[v], glm::normalize(glm::vec3(1.0f / sx, 1.0f, 0.0f))));
    }
}

TEST_CASE("load_mesh names the file in its errors", "[client]") {
    temp_dir dir("fflight_mesh_io");
    SECTION("missing file") {
        const std::string path = dir.file("missing.obj");
        check_error_names([&] { load_mesh(path); }, path);
        CHECK_THROWS_WITH(load_mesh(path), Catch::Contains(path + ": " + std::strerror(ENOENT)));
    }
    SECTION("unreadable format") {
        const std::string path = dir.file("noise.xyz");
        write_file(path, "this is not a mesh\n\x01\x02\x03");
        check_error_names([&] { load_mesh(path); }, path);
    }
    SECTION("no triangles") {
        const std::string path = dir.file("line.obj");
        write_file(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nl 2 3\n");
        check_error_names([&] { load_mesh(path); }, path);
        CHECK_THROWS_WITH(load_mesh(path), Catch::Contains("no triangles"));
    }
}

TEST_CASE("demo_mesh is a fine, smooth, closed shape around the origin", "[client]") {
    const triangle_mesh m = demo_mesh();
    CHECK(m.vertex_count() > 100000);
    CHECK(m.vertex_count() < 300000);
    REQUIRE(m.normals.size() == m.vertex_count());
    CHECK(m.colors.empty());
    REQUIRE_NOTHROW(check_mesh(m, "demo"));
    check_unit_normals(m);
    glm::vec3 lo(1e9f), hi(-1e9f);
    for (std::size_t v = 0; v < m.vertex_count(); ++v) {
        const glm::vec3 p = m.positions[v];
        lo = glm::min(lo, p), hi = glm::max(hi, p);
        REQUIRE(glm::length(p) > 0.8f);
        REQUIRE(glm::length(p) < 1.2f);
        REQUIRE(glm::dot(m.normals[v], p) > 0.0f);  // outward
    }
    CHECK(glm::length(0.5f * (lo + hi)) < 0.05f);
    for (std::size_t t = 0; t < m.triangle_count(); ++t) {
        INFO("triangle " << t);
        REQUIRE(glm::length(face_normal(m, t)) > 1e-7f);  // not degenerate
        // Counter-clockwise from outside, like the normals.
        REQUIRE(glm::dot(face_normal(m, t), m.normals[m.indices[3 * t]]) > 0.0f);
    }
}

TEST_CASE("write_ply and read_ply round-trip a mesh and its colors", "[client]") {
    temp_dir dir("fflight_mesh_io");
    const triangle_mesh m = demo_mesh();
    const std::string path = dir.file("lit.ply");
    SECTION("explicit colors are clamped and rounded to 8 bits") {
        std::vector<float> rgba(4 * m.vertex_count());
        for (std::size_t i = 0; i < rgba.size(); ++i) rgba[i] = float(i % 1001) / 800.0f - 0.1f;  // from -0.1 to 1.15
        write_ply(path, m, rgba.data());
        const triangle_mesh back = read_ply(path);
        REQUIRE(back.vertex_count() == m.vertex_count());
        REQUIRE(back.indices == m.indices);
        REQUIRE(back.colors.size() == m.vertex_count());
        for (std::size_t v = 0; v < m.vertex_count(); ++v) {
            REQUIRE(back.positions[v] == m.positions[v]);
            REQUIRE(back.normals[v] == m.normals[v]);
            for (int k = 0; k < 4; ++k) {
                const float in = std::clamp(rgba[4 * v + k], 0.0f, 1.0f);
                const float stored = back.colors[v][k] * 255.0f;
                INFO("vertex " << v << " channel " << k << " input " << rgba[4 * v + k]);
                REQUIRE(stored == Approx(std::round(stored)).margin(1e-3));
                REQUIRE(std::lround(stored) == std::lround(in * 255.0f));
            }
        }
    }
    SECTION("without colors, the mesh's own or none") {
        write_ply(path, m, nullptr);
        CHECK(read_ply(path).colors.empty());
        triangle_mesh colored = m;
        colored.colors.assign(m.vertex_count(), glm::vec4(0.2f, 0.4f, 0.6f, 1.0f));
        write_ply(path, colored, nullptr);
        const triangle_mesh back = read_ply(path);
        REQUIRE(back.colors.size() == m.vertex_count());
        CHECK(near(back.colors[0], colored.colors[0], 0.5f / 255.0f));
    }
    SECTION("another reader (assimp's) agrees") {
        const std::vector<float> rgba = simple_lighting(m);
        write_ply(path, m, rgba.data());
        const triangle_mesh back = load_mesh(path);
        CHECK(back.triangle_count() == m.triangle_count());
        CHECK(back.colors.size() == back.vertex_count());
        check_unit_normals(back);
    }
}

TEST_CASE("read_ply and write_ply name the file in their errors", "[client]") {
    temp_dir dir("fflight_mesh_io");
    const std::string missing = dir.file("missing.ply");
    check_error_names([&] { read_ply(missing); }, missing);
    const std::string not_ply = dir.file("not.ply");
    write_file(not_ply, "solid cube\n");
    check_error_names([&] { read_ply(not_ply); }, not_ply);
    const std::string truncated = dir.file("truncated.ply");
    write_ply(truncated, demo_mesh(), nullptr);
    fs::resize_file(truncated, fs::file_size(truncated) / 2);
    check_error_names([&] { read_ply(truncated); }, truncated);
    const std::string nowhere = dir.file("no/such/dir/out.ply");
    check_error_names([&] { write_ply(nowhere, demo_mesh(), nullptr); }, nowhere);
    triangle_mesh bad = demo_mesh();
    bad.indices.back() = std::uint32_t(bad.vertex_count());
    const std::string bad_path = dir.file("bad.ply");
    check_error_names([&] { write_ply(bad_path, bad, nullptr); }, bad_path);
}

TEST_CASE("write_png draws the lit demo mesh, framed, on a dark background", "[client]") {
    temp_dir dir("fflight_mesh_io");
    const triangle_mesh m = demo_mesh();
    const std::vector<float> rgba = simple_lighting(m);
    const std::string path = dir.file("demo.png");
    write_png(path, m, rgba.data(), default_scene(m).modelview, 320, 240);
    const picture p = read_png(path);
    CHECK(p.rgb);
    REQUIRE(p.width == 320);
    REQUIRE(p.height == 240);
    const glm::ivec3 bg = p.at(0, 0);
    CHECK(bg.r + bg.g + bg.b < 3 * 64);  // dark
    // The whole mesh is inside the picture: its border is background all round.
    for (int x = 0; x < p.width; ++x) {
        REQUIRE(p.at(x, 0) == bg);
        REQUIRE(p.at(x, p.height - 1) == bg);
    }
    for (int y = 0; y < p.height; ++y) {
        REQUIRE(p.at(0, y) == bg);
        REQUIRE(p.at(p.width - 1, y) == bg);
    }
    CHECK(p.at(p.width / 2, p.height / 2) != bg);
    // Framed: the mesh spans a good part of the picture's height.
    int covered = 0;
    for (int y = 0; y < p.height; ++y) covered += p.at(p.width / 2, y) != bg;
    CHECK(covered > p.height / 2);

    const std::string nowhere = dir.file("no/such/dir/out.png");
    check_error_names([&] { write_png(nowhere, m, rgba.data(), default_scene(m).modelview); }, nowhere);
}

TEST_CASE("computed normals: a cube's are its corner diagonals, in OBJ, PLY and glTF", "[client]") {
    temp_dir dir("fflight_mesh_io");
    for (const std::string format : {"obj", "ply", "gltf"}) {
        for (const bool split : {false, true}) {
            INFO(format << (split ? ", a vertex per triangle corner" : ", 8 shared vertices"));
            const indexed_mesh cube = split ? soup(cube_mesh()) : cube_mesh();
            const triangle_mesh m = load_mesh(write_without_normals(dir, "cube", cube, format));
            CHECK(m.triangle_count() == 12);
            check_unit_normals(m);
            check_winding(m);
            for (std::size_t v = 0; v < m.vertex_count(); ++v) {
                INFO("normal " << str(m.normals[v]) << " at " << str(m.positions[v]));
                CHECK(near(m.normals[v], glm::normalize(m.positions[v]), 1e-6f));
            }
        }
    }
}

// The largest angle between `p` (on the unit sphere) and the normal of a triangle with a corner
// there: the triangle's plane is perpendicular to the direction of its circumcentre, so this is the
// largest angular circumradius around p, and every positive combination of those normals (any
// weighting) lies within it of p.
double cone_bound(const indexed_mesh& m, const glm::vec3& p) {
    double bound = 0.0;
    for (std::size_t f = 0; f < m.indices.size(); f += 3) {
        const glm::vec3 a = m.positions[m.indices[f]], b = m.positions[m.indices[f + 1]],
                        c = m.positions[m.indices[f + 2]];
        if (a == p || b == p || c == p) bound = std::max(bound, angle(glm::cross(b - a, c - a), p));
    }
    return bound;
}

TEST_CASE("computed normals: an icosphere's are radial, in OBJ, PLY and glTF", "[client]") {
    temp_dir dir("fflight_mesh_io");
    // The angle-weighted normal's deviation from radial is first order in the edge length (the
    // fans of a subdivided icosahedron are not symmetric about their vertex): it halves with each
    // subdivision, 5.2e-3 rad after 3, 6.5e-4 after 6, where the test asks < 1e-3. One adjacent
    // face's normal (what assimp gave) is off by the circumradius, ~37.4°/2^6 = 1e-2 rad there.
    // Every vertex must also lie within its cone bound, which holds for any weighting.
    struct level_case {
        int levels;
        bool split;
        double tight;
    };
    for (const level_case lc : {level_case{6, false, 1e-3}, level_case{3, true, 6e-3}}) {
        const indexed_mesh shared = icosphere(lc.levels);
        const indexed_mesh sphere = lc.split ? soup(shared) : shared;
        for (const std::string format : {"obj", "ply", "gltf"}) {
            INFO(format << ", " << lc.levels << " levels" << (lc.split ? ", a vertex per triangle corner" : ""));
            const triangle_mesh m = load_mesh(write_without_normals(dir, "sphere", sphere, format));
            CHECK(m.triangle_count() == sphere.indices.size() / 3);
            check_unit_normals(m);
            check_winding(m);
            double worst = 0.0;
            for (std::size_t v = 0; v < m.vertex_count(); ++v) {
                const double off = angle(m.normals[v], m.positions[v]);
                worst = std::max(worst, off);
                if (lc.levels <= 3) CHECK(off <= cone_bound(shared, m.positions[v]) + 1e-6);
            }
            CHECK(worst < lc.tight);
        }
    }
}

TEST_CASE("computed normals: a crease angle keeps a cube's edges hard and a sphere smooth", "[client]") {
    temp_dir dir("fflight_mesh_io");
    for (const std::string format : {"obj", "ply", "gltf"}) {
        INFO(format);
        const triangle_mesh m = load_mesh(write_without_normals(dir, "cube", cube_mesh(), format), 45.0);
        CHECK(m.triangle_count() == 12);
        CHECK(m.vertex_count() == 24);  // each corner split once per face
        check_unit_normals(m);
        for (std::size_t t = 0; t < m.triangle_count(); ++t)
            for (int k = 0; k < 3; ++k) {
                const glm::vec3 n = m.normals[m.indices[3 * t + k]];
                INFO("triangle " << t << " corner " << k << " normal " << str(n));
                CHECK(near(n, glm::normalize(face_normal(m, t)), 1e-6f));
            }
        // The icosphere's neighbouring faces are ~12° apart at 2 levels: 45° changes nothing there.
        const std::string sphere = write_without_normals(dir, "sphere", icosphere(2), format);
        const triangle_mesh smooth = load_mesh(sphere), creased = load_mesh(sphere, 45.0);
        CHECK(creased.vertex_count() == smooth.vertex_count());
        CHECK(creased.normals == smooth.normals);
    }
}

// The icosphere's vertices as a point cloud file (`format` ply or obj), with radial normals or none.
std::string write_point_cloud(const temp_dir& dir, const std::string& format, bool with_normals) {
    const indexed_mesh sphere = icosphere(1);
    std::string text;
    if (format == "ply") {
        text = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(sphere.positions.size()) +
               "\nproperty float x\nproperty float y\nproperty float z\n" +
               (with_normals ? "property float nx\nproperty float ny\nproperty float nz\n" : "") + "end_header\n";
    }
    for (const glm::vec3& p : sphere.positions) {
        const std::string xyz = number(p.x) + " " + number(p.y) + " " + number(p.z);
        if (format == "ply") text += xyz + (with_normals ? " " + xyz : "") + "\n";
        if (format == "obj") text += "v " + xyz + "\n" + (with_normals ? "vn " + xyz + "\n" : "");
    }
    const std::string path = dir.file(std::string(with_normals ? "points" : "bare") + "." + format);
    write_file(path, text);
    return path;
}

TEST_CASE("load_mesh reads a point cloud with normals, and refuses one without, saying so", "[client]") {
    temp_dir dir("fflight_mesh_io");
    for (const std::string format : {"ply", "obj"}) {
        INFO(format);
        const triangle_mesh m = load_mesh(write_point_cloud(dir, format, true));
        CHECK(m.vertex_count() == icosphere(1).positions.size());
        CHECK(m.triangle_count() == 0);
        check_unit_normals(m);
        for (std::size_t v = 0; v < m.vertex_count(); ++v) {
            INFO("normal " << str(m.normals[v]) << " at " << str(m.positions[v]));
            CHECK(near(m.normals[v], m.positions[v], 1e-6f));  // the file's, radial
        }
        const std::string bare = write_point_cloud(dir, format, false);
        check_error_names([&] { load_mesh(bare); }, bare);
        CHECK_THROWS_WITH(load_mesh(bare), Catch::Contains("point cloud without normals"));
    }
}

TEST_CASE("write_png draws a point cloud's points", "[client]") {
    temp_dir dir("fflight_mesh_io");
    const triangle_mesh m = load_mesh(write_point_cloud(dir, "ply", true));
    std::vector<float> rgba;
    for (std::size_t v = 0; v < m.vertex_count(); ++v) rgba.insert(rgba.end(), {1.0f, 0.0f, 0.0f, 1.0f});
    const std::string path = dir.file("points.png");
    write_png(path, m, rgba.data(), default_scene(m).modelview, 320, 240);
    const picture p = read_png(path);
    int red = 0;
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x) red += p.at(x, y) == glm::ivec3(255, 0, 0);
    // Every point covers a few pixels wholly; some hide others.
    CHECK(red >= int(m.vertex_count()));
    CHECK(red < p.width * p.height / 10);  // points, not a surface
}

TEST_CASE("write_png takes the picture from the scene's eye: a light there makes the centre brightest", "[client]") {
    temp_dir dir("fflight_mesh_io");
    const indexed_mesh sphere = icosphere(4);
    triangle_mesh m;
    m.positions = sphere.positions;
    m.normals = sphere.positions;
    m.indices = sphere.indices;
    // Turned (which a sphere's lighting does not see, but a camera in mesh coordinates would) and
    // moved off the eye's axis, so the camera must follow the modelview to see the bright spot.
    fflight::scene s;
    s.modelview = glm::translate(glm::mat4(1.0f), glm::vec3(0.6f, -0.4f, -5.0f)) *
                  glm::rotate(glm::mat4(1.0f), glm::radians(70.0f), glm::normalize(glm::vec3(1, 1, 0)));
    fflight::light at_eye = fflight::light::gl_default(0);
    at_eye.position = {0, 0, 0, 1};
    at_eye.ambient = at_eye.specular = {0, 0, 0, 1};
    s.lights = {at_eye};
    s.light_model.ambient = {0, 0, 0, 1};
    s.front.ambient = {0, 0, 0, 1};
    const fflight::job j = make_job(m, s);
    fflight::lit_colors lit = fflight::lit_colors::allocate(j.scene, j.mesh.vertex_count);
    fflight::reference_light(j, lit);
    const std::vector<float> rgba(lit.front.as<float>(), lit.front.as<float>() + 4 * m.vertex_count());

    const std::string path = dir.file("eye.png");
    write_png(path, m, rgba.data(), s.modelview, 320, 240);
    const picture p = read_png(path);
    const glm::ivec3 bg = p.at(0, 0);
    glm::ivec2 lo(p.width, p.height), hi(-1, -1);
    int brightest = 0;
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x) {
            if (p.at(x, y) == bg) continue;
            lo = glm::min(lo, glm::ivec2(x, y));
            hi = glm::max(hi, glm::ivec2(x, y));
            brightest = std::max(brightest, p.at(x, y).r + p.at(x, y).g + p.at(x, y).b);
        }
    REQUIRE(hi.x > lo.x);
    CHECK(lo.x > 0);  // framed: the whole sphere inside
    CHECK(hi.y < p.height - 1);
    // The pixels at the brightest value (a small plateau after 8-bit rounding): their centroid
    // is the centre of the sphere's outline, where the nearest point to the eye faces it.
    glm::dvec2 sum(0.0);
    int count = 0;
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x)
            if (p.at(x, y).r + p.at(x, y).g + p.at(x, y).b == brightest) sum += glm::dvec2(x, y), ++count;
    const glm::dvec2 centre = 0.5 * glm::dvec2(lo + hi);
    INFO("brightest at " << sum.x / count << ", " << sum.y / count << "; outline centre " << centre.x << ", "
                         << centre.y << "; outline " << hi.x - lo.x << " pixels wide");
    CHECK(glm::distance(sum / double(count), centre) < 0.03 * (hi.x - lo.x));
}

// The text of the error `f` throws.
template <class F>
std::string error_of(F&& f) {
    try {
        f();
    } catch (const std::runtime_error& e) {
        return e.what();
    }
    FAIL("no exception");
    return {};
}

TEST_CASE("file errors give the reason, the errno's text", "[client][file_errors]") {
    temp_dir dir("fflight_mesh_io");
    const std::string missing = dir.file("missing.obj"), nowhere = dir.file("no/such/dir/out");
    const std::string enoent = std::strerror(ENOENT), eisdir = std::strerror(EISDIR);
    CHECK(error_of([&] { load_mesh(missing); }) == "cannot read " + missing + ": " + enoent);
    CHECK(error_of([&] { load_mesh(dir.path.string()); }) == "cannot read " + dir.path.string() + ": " + eisdir);
    CHECK(error_of([&] { read_ply(missing); }) == "cannot read " + missing + ": " + enoent);
    CHECK(error_of([&] { write_ply(nowhere + ".ply", demo_mesh(), nullptr); }) ==
          "cannot write " + nowhere + ".ply: " + enoent);
    const triangle_mesh mesh = demo_mesh();
    const std::vector<float> white(4 * mesh.vertex_count(), 1.0f);
    CHECK(error_of([&] { write_png(nowhere + ".png", mesh, white.data(), glm::mat4(1.0f)); }) ==
          "cannot write " + nowhere + ".png: " + enoent);
}

TEST_CASE("a truncated or foreign .glb says what is wrong with it, and assimp's word", "[client][file_errors]") {
    temp_dir dir("fflight_mesh_io");
    gltf_asset a;
    a.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    a.normals.assign(3, glm::vec3(0, 0, 1));
    a.indices = {0, 1, 2};
    a.nodes_json = R"([{"mesh":0}])";
    const std::string whole = dir.file("whole.glb");
    a.write_glb(whole);
    REQUIRE(load_mesh(whole).vertex_count() == 3);
    const auto size = fs::file_size(whole);
    SECTION("cut short") {
        const std::string cut = dir.file("cut.glb");
        fs::copy_file(whole, cut);
        fs::resize_file(cut, size / 2);
        const std::string e = error_of([&] { load_mesh(cut); });
        INFO(e);
        CHECK(e.find(cut) != std::string::npos);
        CHECK(e.find("truncated: its glTF header says " + std::to_string(size) + " bytes, the file has " +
                     std::to_string(size / 2)) != std::string::npos);
        CHECK(e.find("(assimp: ") != std::string::npos);
    }
    SECTION("not a glTF binary") {
        const std::string other = dir.file("other.glb");
        write_file(other, "PK\x03\x04 a zip file, not glTF");
        const std::string e = error_of([&] { load_mesh(other); });
        INFO(e);
        CHECK(e.find(other + ": not a glTF binary") != std::string::npos);
        CHECK(e.find("(assimp: ") != std::string::npos);
    }
    SECTION("empty") {
        const std::string empty = dir.file("empty.glb");
        write_file(empty, "");
        const std::string e = error_of([&] { load_mesh(empty); });
        INFO(e);
        CHECK(e.find(empty + ": an empty file") != std::string::npos);
    }
}
