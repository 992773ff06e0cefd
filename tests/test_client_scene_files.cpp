// fflight light on model files of several meshes (issue 16): a glTF file of three nodes in a
// hierarchy and an OBJ file of two groups with two .mtl materials, lit as scenes of objects against
// one real fflightd, their colors checked against GL's lighting equation written out here by hand.
#include "client_test_support.hpp"

#include <glm/ext/vector_relational.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "scene_file.hpp"
#include "server_limits.hpp"

namespace {

std::string base64(const std::string& in) {
    static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    std::size_t i = 0;
    for (; i + 2 < in.size(); i += 3) {
        const auto b = [&](std::size_t k) { return static_cast<unsigned>(static_cast<unsigned char>(in[i + k])); };
        const unsigned v = b(0) << 16 | b(1) << 8 | b(2);
        for (int s = 18; s >= 0; s -= 6) out += digits[(v >> s) & 63];
    }
    if (const std::size_t rest = in.size() - i) {
        unsigned v = static_cast<unsigned>(static_cast<unsigned char>(in[i])) << 16;
        if (rest == 2) v |= static_cast<unsigned>(static_cast<unsigned char>(in[i + 1])) << 8;
        out += digits[(v >> 18) & 63];
        out += digits[(v >> 12) & 63];
        out += rest == 2 ? digits[(v >> 6) & 63] : '=';
        out += '=';
    }
    return out;
}

// One triangle: its corners and their (unit) normals, in the mesh's own coordinates.
const std::vector<glm::vec3> corners = {{0.0f, 0.0f, 0.0f}, {1.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}};
const std::vector<glm::vec3> corner_normals = {glm::normalize(glm::vec3(0.2f, 0.3f, 1.0f)),
                                               glm::normalize(glm::vec3(1.0f, 0.1f, 0.2f)),
                                               glm::normalize(glm::vec3(-0.3f, 1.0f, 0.4f))};

// A node's translation, rotation (about an axis, degrees) and uniform scale.
struct trs {
    glm::vec3 t;
    glm::vec3 axis;
    float degrees;
    float scale;
    glm::vec4 base_color, emissive;
    glm::quat q() const { return glm::angleAxis(glm::radians(degrees), glm::normalize(axis)); }
};

const std::vector<trs> nodes = {
    {{1.0f, 2.0f, -3.0f}, {0.0f, 0.0f, 1.0f}, 40.0f, 2.0f, {0.8f, 0.4f, 0.2f, 1.0f}, {0.1f, 0.0f, 0.05f, 1.0f}},
    {{0.5f, -1.0f, 0.25f}, {1.0f, 0.0f, 0.0f}, 65.0f, 0.5f, {0.2f, 0.7f, 0.3f, 1.0f}, {0.0f, 0.08f, 0.0f, 1.0f}},
    {{-2.0f, 0.0f, 1.5f}, {0.0f, 1.0f, 0.3f}, -110.0f, 1.5f, {0.3f, 0.3f, 0.9f, 1.0f}, {0.02f, 0.02f, 0.2f, 1.0f}},
};

// The grandchild's vertex colors (COLOR_0): glTF multiplies them by its base color.
const std::vector<glm::vec4> corner_colors = {
    {1.0f, 0.5f, 0.25f, 1.0f}, {0.5f, 1.0f, 0.5f, 1.0f}, {0.25f, 0.75f, 1.0f, 1.0f}};
constexpr std::size_t colored_node = 2;

template <class V>
std::string floats(const std::vector<V>& v) {
    std::string bytes(v.size() * sizeof(V), '\0');
    std::memcpy(bytes.data(), v.data(), bytes.size());
    return bytes;
}

std::string vec(const glm::vec4& v, int n) {
    std::string s = "[";
    for (int k = 0; k < n; ++k) s += (k ? "," : "") + std::to_string(v[k]);
    return s + "]";
}

// The glTF file: node 0 the root, node 1 its child, node 2 the grandchild, each with its own mesh
// (the same triangle) and material.
std::string hierarchy_gltf() {
    const std::string buffer = floats(corners) + floats(corner_normals) + floats(corner_colors);
    json g;
    g["asset"] = {{"version", "2.0"}};
    g["scene"] = 0;
    g["scenes"] = json::array({{{"nodes", {0}}}});
    g["buffers"] = json::array(
        {{{"byteLength", buffer.size()}, {"uri", "data:application/octet-stream;base64," + base64(buffer)}}});
    g["bufferViews"] = json::array({{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 36}},
                                    {{"buffer", 0}, {"byteOffset", 36}, {"byteLength", 36}},
                                    {{"buffer", 0}, {"byteOffset", 72}, {"byteLength", 48}}});
    g["accessors"] = json::array({{{"bufferView", 0},
                                   {"componentType", 5126},
                                   {"count", 3},
                                   {"type", "VEC3"},
                                   {"min", {0, 0, 0}},
                                   {"max", {1, 1, 0}}},
                                  {{"bufferView", 1}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"}},
                                  {{"bufferView", 2}, {"componentType", 5126}, {"count", 3}, {"type", "VEC4"}}});
    g["meshes"] = json::array();
    g["materials"] = json::array();
    g["nodes"] = json::array();
    for (std::size_t k = 0; k < nodes.size(); ++k) {
        const trs& n = nodes[k];
        json attributes = {{"POSITION", 0}, {"NORMAL", 1}};
        if (k == colored_node) attributes["COLOR_0"] = 2;
        g["meshes"].push_back({{"primitives", json::array({{{"attributes", attributes}, {"material", k}}})}});
        g["materials"].push_back({{"pbrMetallicRoughness", {{"baseColorFactor", json::parse(vec(n.base_color, 4))}}},
                                  {"emissiveFactor", json::parse(vec(n.emissive, 3))}});
        json node = {{"name", "node" + std::to_string(k)},
                     {"mesh", k},
                     {"translation", {n.t.x, n.t.y, n.t.z}},
                     {"rotation", {n.q().x, n.q().y, n.q().z, n.q().w}},
                     {"scale", {n.scale, n.scale, n.scale}}};
        if (k + 1 < nodes.size()) node["children"] = {k + 1};
        g["nodes"].push_back(node);
    }
    return g.dump();
}

// The lighting both files are lit under: the eye at the origin (no modelview), one white directional
// light from (1, 2, 3), GL's light model ambient (0.2) plus the light's own ambient.
const glm::vec3 light_direction = glm::normalize(glm::vec3(1.0f, 2.0f, 3.0f));
const glm::vec3 light_ambient(0.1f), light_diffuse(1.0f), light_specular(1.0f), model_ambient(0.2f);

std::string scene_json() {
    return R"({"lights":[{"position":[1,2,3,0],"ambient":[0.1,0.1,0.1,1],"diffuse":[1,1,1,1],)"
           R"("specular":[1,1,1,1]}]})";
}

// GL's color for a vertex of normal `n` (unit, eye coordinates), non-local viewer: emission, the
// ambient terms, the diffuse term and, facing the light, the specular one; each channel clamped.
glm::vec3 gl_color(const glm::vec3& n, const glm::vec3& emission, const glm::vec3& ambient, const glm::vec3& diffuse,
                   const glm::vec3& specular, float shininess) {
    const float n_dot_l = glm::dot(n, light_direction);
    glm::vec3 c = emission + ambient * model_ambient + ambient * light_ambient +
                  std::max(n_dot_l, 0.0f) * diffuse * light_diffuse;
    if (n_dot_l > 0.0f) {
        const glm::vec3 h = glm::normalize(light_direction + glm::vec3(0.0f, 0.0f, 1.0f));
        c += std::pow(std::max(glm::dot(n, h), 0.0f), shininess) * specular * light_specular;
    }
    return glm::clamp(c, 0.0f, 1.0f);
}

struct expected_vertex {
    glm::vec3 position, color;
};

// The vertices of the glTF file in world (= eye) coordinates with their colors: node k's transform
// is T_0 R_0 S_0 ... T_k R_k S_k, its normals turned by R_0 ... R_k (the scales are uniform).
std::vector<expected_vertex> hierarchy_expected() {
    std::vector<expected_vertex> out;
    glm::mat4 world(1.0f);
    glm::mat3 rotation(1.0f);
    for (const trs& n : nodes) {
        world = world * glm::translate(glm::mat4(1.0f), n.t) * glm::mat4_cast(n.q()) *
                glm::scale(glm::mat4(1.0f), glm::vec3(n.scale));
        rotation = rotation * glm::mat3_cast(n.q());
        for (std::size_t i = 0; i < corners.size(); ++i) {
            const glm::vec3 normal = glm::normalize(rotation * corner_normals[i]);
            // Vertex colors are lit through color_material ambient_and_diffuse.
            const glm::vec3 base =
                &n == &nodes[colored_node] ? glm::vec3(corner_colors[i] * n.base_color) : glm::vec3(n.base_color);
            out.push_back({glm::vec3(world * glm::vec4(corners[i], 1.0f)),
                           gl_color(normal, glm::vec3(n.emissive), base, base, glm::vec3(0.0f), 0.0f)});
        }
    }
    return out;
}

// Two groups, each a triangle facing a different way, each with its material.
std::string two_groups_obj() {
    return "mtllib two.mtl\n"
           "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
           "v 2 0 0\nv 2 1 0\nv 2 0 1\n"
           "vn 0 0 1\nvn 0.6 0 0.8\nvn 0 0.6 0.8\n"
           "vn 1 0 0\nvn 0.8 0.6 0\nvn 0.6 0 0.8\n"
           "g red\nusemtl red\nf 1//1 2//2 3//3\n"
           "g blue\nusemtl blue\nf 4//4 5//5 6//6\n";
}

struct mtl {
    glm::vec3 ka, kd, ks, ke;
    float ns;
};
const mtl red{{0.3f, 0.1f, 0.1f}, {0.7f, 0.2f, 0.1f}, {0.5f, 0.5f, 0.5f}, {0.05f, 0.0f, 0.0f}, 10.0f};
const mtl blue{{0.1f, 0.1f, 0.4f}, {0.1f, 0.3f, 0.8f}, {0.2f, 0.2f, 0.3f}, {0.0f, 0.0f, 0.1f}, 30.0f};

std::string mtl_text(const std::string& name, const mtl& m) {
    const auto v = [](const glm::vec3& c) {
        return std::to_string(c.r) + " " + std::to_string(c.g) + " " + std::to_string(c.b) + "\n";
    };
    return "newmtl " + name + "\nillum 2\nKa " + v(m.ka) + "Kd " + v(m.kd) + "Ks " + v(m.ks) + "Ke " + v(m.ke) + "Ns " +
           std::to_string(m.ns) + "\n";
}

std::vector<expected_vertex> two_groups_expected() {
    const std::vector<glm::vec3> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}, {2, 1, 0}, {2, 0, 1}};
    const std::vector<glm::vec3> n = {{0, 0, 1}, {0.6f, 0, 0.8f}, {0, 0.6f, 0.8f},
                                      {1, 0, 0}, {0.8f, 0.6f, 0}, {0.6f, 0, 0.8f}};
    std::vector<expected_vertex> out;
    for (std::size_t i = 0; i < p.size(); ++i) {
        const mtl& m = i < 3 ? red : blue;
        out.push_back({p[i], gl_color(n[i], m.ke, m.ka, m.kd, m.ks, m.ns)});
    }
    return out;
}

// Every vertex of `lit` is one of `expected` (found by its position) with its color, to 8 bits.
void check_colors(const client::triangle_mesh& lit, const std::vector<expected_vertex>& expected) {
    REQUIRE(lit.vertex_count() == expected.size());
    REQUIRE(lit.colors.size() == lit.vertex_count());
    std::set<std::size_t> seen;
    for (std::size_t v = 0; v < lit.vertex_count(); ++v) {
        std::size_t found = expected.size();
        for (std::size_t e = 0; e < expected.size(); ++e)
            if (glm::length(lit.positions[v] - expected[e].position) < 1e-4f) found = e;
        INFO("vertex " << v << " at " << lit.positions[v].x << " " << lit.positions[v].y << " " << lit.positions[v].z);
        REQUIRE(found < expected.size());
        seen.insert(found);
        for (int k = 0; k < 3; ++k) {
            INFO("channel " << k);
            CHECK(lit.colors[v][k] == Approx(expected[found].color[k]).margin(1.0 / 255.0));
        }
        CHECK(lit.colors[v].a == Approx(1.0f).margin(1.0 / 255.0));
    }
    CHECK(seen.size() == expected.size());
}

}  // namespace

TEST_CASE("a glTF hierarchy as objects: world transforms composed parent to child, materials mapped",
          "[client][scenes][scene_files]") {
    temp_dir dir("fflight_scene_file");
    write_file(dir.file("tree.gltf"), hierarchy_gltf());
    const client::file_scene fs = client::load_scene_file(dir.file("tree.gltf"));
    REQUIRE(fs.objects.size() == 3);
    const std::vector<expected_vertex> expected = hierarchy_expected();
    for (std::size_t k = 0; k < 3; ++k) {
        const client::file_object& o = fs.objects[k];
        CHECK(o.name == "node" + std::to_string(k));
        CHECK(glm::all(glm::equal(o.mat.diffuse, nodes[k].base_color, 1e-6f)));
        CHECK(glm::all(glm::equal(o.mat.ambient, nodes[k].base_color, 1e-6f)));
        CHECK(glm::all(glm::equal(glm::vec3(o.mat.emission), glm::vec3(nodes[k].emissive), 1e-6f)));
        REQUIRE(o.mesh.vertex_count() == 3);
        CHECK(o.vertex_colors == (k == colored_node));
        CHECK(o.mesh.colors.size() == (k == colored_node ? 3u : 0u));
        for (std::size_t i = 0; i < 3; ++i) {
            const glm::vec3 world = glm::vec3(o.world * glm::vec4(o.mesh.positions[i], 1.0f));
            CHECK(glm::length(world - expected[3 * k + i].position) < 1e-4f);
        }
    }
}

TEST_CASE("fflight light on a glTF hierarchy and an OBJ of two materials: scenes of objects, colors by hand",
          "[client][scenes][scene_files]") {
    // 6 vertices a job: the glTF file's 9 go as two scene jobs, as its limits require.
    server_process s = server_process::start({"--max-vertices", "6"});
    const std::string server = s.address().to_string();
    temp_dir dir("fflight_scene_files");
    write_file(dir.file("tree.gltf"), hierarchy_gltf());
    write_file(dir.file("scene.json"), scene_json());
    write_file(dir.file("two.obj"), two_groups_obj());
    write_file(dir.file("two.mtl"), mtl_text("red", red) + mtl_text("blue", blue));

    // info lists the objects limit.
    {
        client::connection c = client::connection::open(s.address(), 10s);
        std::string note;
        const auto info = client::ask_info(c, "", 10s, note);
        REQUIRE(info);
        std::optional<std::uint64_t> max_objects;
        for (const auto& [name, value] : info->limits)
            if (name == "max_objects") max_objects = value;
        REQUIRE(max_objects);
        CHECK(*max_objects == decode_limits{}.max_objects);
    }

    // The glTF file, merged into one PLY, with a picture; then one PLY per object.
    const run_result merged =
        run_fflight({"light", dir.file("tree.gltf"), "--scene", dir.file("scene.json"), "--server", server, "-o",
                     dir.file("tree.ply"), "--png", dir.file("tree.png")});
    INFO(merged);
    REQUIRE(merged.status == 0);
    CHECK(contains(merged.out, "in 3 objects (2 scene job(s))"));
    check_colors(client::read_ply(dir.file("tree.ply")), hierarchy_expected());
    CHECK(has_png_signature(dir.file("tree.png")));

    const run_result split = run_fflight({"light", dir.file("tree.gltf"), "--scene", dir.file("scene.json"), "--server",
                                          server, "-o", dir.file("tree") + "/", "--encoding", "binary"});
    INFO(split);
    REQUIRE(split.status == 0);
    const std::vector<expected_vertex> all = hierarchy_expected();
    for (std::size_t k = 0; k < 3; ++k) {
        const std::string ply = dir.file("tree") + "/" + std::to_string(k) + "-node" + std::to_string(k) + ".ply";
        INFO(ply);
        REQUIRE(fs::exists(ply));
        check_colors(client::read_ply(ply), {all.begin() + 3 * k, all.begin() + 3 * (k + 1)});
    }

    // The OBJ file: two groups, two materials, Ka Kd Ks Ns Ke each.
    const run_result obj = run_fflight({"light", dir.file("two.obj"), "--scene", dir.file("scene.json"), "--server",
                                        server, "-o", dir.file("two.ply")});
    INFO(obj);
    REQUIRE(obj.status == 0);
    CHECK(contains(obj.out, "in 2 objects (1 scene job(s))"));
    check_colors(client::read_ply(dir.file("two.ply")), two_groups_expected());
}
