// The client's encoder: jobs into JSON requests and binary frames, and the
// simple requests (health, info, stats).
#include <string>

#include <nlohmann/json.hpp>

#include "codec_json_write.hpp"
#include "codec_names.hpp"
#include "fflight/job_codec.hpp"

namespace fflight {
namespace codec {
namespace {

nlohmann::json scene_json(const scene& s) {
    auto vec = [](const auto& v) {
        nlohmann::json a = nlohmann::json::array();
        for (int i = 0; i < v.length(); ++i) a.push_back(v[i]);
        return a;
    };
    auto mat = [&](const material& m) {
        return nlohmann::json{{"emission", vec(m.emission)},
                              {"ambient", vec(m.ambient)},
                              {"diffuse", vec(m.diffuse)},
                              {"specular", vec(m.specular)},
                              {"shininess", m.shininess}};
    };
    nlohmann::json j;
    nlohmann::json mv = nlohmann::json::array();
    for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 4; ++r) mv.push_back(s.modelview[c][r]);
    }
    j["modelview"] = mv;
    j["normalize"] = s.normalize;
    j["rescale_normal"] = s.rescale_normal;
    j["material"] = {{"front", mat(s.front)}, {"back", mat(s.back)}};
    nlohmann::json lights = nlohmann::json::array();
    for (const light& l : s.lights) {
        lights.push_back({{"ambient", vec(l.ambient)},
                          {"diffuse", vec(l.diffuse)},
                          {"specular", vec(l.specular)},
                          {"position", vec(l.position)},
                          {"spot_direction", vec(l.spot_direction)},
                          {"spot_exponent", l.spot_exponent},
                          {"spot_cutoff", l.spot_cutoff},
                          {"attenuation", vec(l.attenuation)}});
    }
    j["lights"] = lights;
    j["light_model"] = {{"ambient", vec(s.light_model.ambient)},
                        {"local_viewer", s.light_model.local_viewer},
                        {"two_side", s.light_model.two_side},
                        {"color_control", name_of(s.light_model.color_control, color_control_names)}};
    if (s.color_material) {
        j["color_material"] = {{"face", name_of(s.color_material->face, face_names)},
                               {"mode", name_of(s.color_material->mode, mode_names)}};
    }
    j["output"] = {{"clamp", s.output.clamp}, {"format", name_of(s.output.format, format_names)}};
    return j;
}

// `,"token":"…"` when there is one.
std::string token_member(std::string_view token) {
    return token.empty() ? std::string() : ",\"token\":" + nlohmann::json(std::string(token)).dump();
}

// `{"id":…[,"token":…],"op":"light",<scene fields>` (no closing brace).
std::string request_head(std::string_view id, const scene& s, std::string_view token) {
    const std::string fields = scene_json(s).dump();
    return "{\"id\":" + std::string(id) + token_member(token) + ",\"op\":\"light\"," +
           fields.substr(1, fields.size() - 2);
}

constexpr const char* object_fields[] = {"modelview", "normalize", "rescale_normal", "material", "color_material"};

// `"positions":[…],"normals":[…][,"colors":[…]]` of vertices [first, first + n).
void append_mesh(std::string& out, const mesh& m, std::size_t first, std::size_t n, bool colors) {
    out += "\"positions\":";
    append_json_floats(out, m.position_data() + 3 * first, 3 * n);
    out += ",\"normals\":";
    append_json_floats(out, m.normal_data() + 3 * first, 3 * n);
    if (colors) {
        out += ",\"colors\":";
        append_json_floats(out, m.color_data() + 4 * first, 4 * n);
    }
}

// Object `k`'s own fields.
nlohmann::json object_fields_json(const job& j, std::size_t k) {
    const nlohmann::json all = scene_json(j.objects[k].scene_of(j.scene, false));
    nlohmann::json own = nlohmann::json::object();
    for (const char* f : object_fields) {
        if (all.contains(f)) own[f] = all[f];
    }
    return own;
}

// A scene job: the shared fields at the top, each object's own in `objects`.
std::string encode_scene_request(std::string_view id, const job& j, std::string_view token) {
    nlohmann::json shared = scene_json(j.scene);
    for (const char* f : object_fields) shared.erase(f);
    const std::string fields = shared.dump();
    std::string out = "{\"id\":" + std::string(id) + token_member(token) + ",\"op\":\"light\"," +
                      fields.substr(1, fields.size() - 2) + ",\"objects\":[";
    for (std::size_t k = 0; k < j.objects.size(); ++k) {
        const scene_object& o = j.objects[k];
        const nlohmann::json own = object_fields_json(j, k);
        const std::string text = own.dump();
        if (k) out += ',';
        out += text.substr(0, text.size() - 1);
        out += own.empty() ? "\"mesh\":{" : ",\"mesh\":{";
        append_mesh(out, j.mesh, o.first, o.vertex_count, o.has_colors);
        out += "}}";
    }
    out += "]}\n";
    return out;
}

// A scene as a binary frame: each object's positions, normals and colors
// (if it has them) as sections, in object order; its other fields in the
// envelope's objects.
binary_message encode_binary_scene(std::string_view id, const job& j, std::string_view token) {
    binary_message m;
    std::vector<binary::section> table;
    std::string objects;
    for (std::size_t k = 0; k < j.objects.size(); ++k) {
        const scene_object& o = j.objects[k];
        const std::size_t n = o.vertex_count;
        const auto* p = reinterpret_cast<const std::byte*>(j.mesh.position_data() + 3 * o.first);
        const auto* q = reinterpret_cast<const std::byte*>(j.mesh.normal_data() + 3 * o.first);
        table.push_back({binary::section_kind::positions, binary::section_format::float32, n * 12});
        table.push_back({binary::section_kind::normals, binary::section_format::float32, n * 12});
        m.sections.push_back({p, n * 12});
        m.sections.push_back({q, n * 12});
        if (o.has_colors) {
            const auto* c = reinterpret_cast<const std::byte*>(j.mesh.color_data() + 4 * o.first);
            table.push_back({binary::section_kind::colors, binary::section_format::float32, n * 16});
            m.sections.push_back({c, n * 16});
        }
        (objects += k ? "," : "") += object_fields_json(j, k).dump();
    }
    nlohmann::json shared = scene_json(j.scene);
    for (const char* f : object_fields) shared.erase(f);
    const std::string fields = shared.dump();
    m.head = binary::encode_head(table, "{\"id\":" + std::string(id) + token_member(token) + ",\"op\":\"light\"," +
                                            fields.substr(1, fields.size() - 2) + ",\"objects\":[" + objects + "]}");
    return m;
}

}  // namespace
}  // namespace codec

using namespace codec;

std::string encode_json_request(std::string_view id, const job& j, std::string_view token) {
    if (j.is_scene()) return encode_scene_request(id, j, token);
    std::string out = request_head(id, j.scene, token);
    const std::size_t n = j.mesh.vertex_count;
    out.reserve(out.size() + n * (!j.mesh.has_colors ? 6 : 10) * 14 + 64);
    out += ",\"mesh\":{\"positions\":";
    append_json_floats(out, j.mesh.position_data(), 3 * n);
    out += ",\"normals\":";
    append_json_floats(out, j.mesh.normal_data(), 3 * n);
    if (j.mesh.has_colors) {
        out += ",\"colors\":";
        append_json_floats(out, j.mesh.color_data(), 4 * n);
    }
    out += "}}\n";
    return out;
}

binary_message encode_binary_request(std::string_view id, const job& j, std::string_view token) {
    if (j.is_scene()) return encode_binary_scene(id, j, token);
    const std::size_t n = j.mesh.vertex_count;
    binary_message m;
    std::vector<binary::section> table = {{binary::section_kind::positions, binary::section_format::float32, n * 12},
                                          {binary::section_kind::normals, binary::section_format::float32, n * 12}};
    m.sections = {bytes_of(j.mesh.positions, n * 12), bytes_of(j.mesh.normals, n * 12)};
    if (j.mesh.has_colors) {
        table.push_back({binary::section_kind::colors, binary::section_format::float32, n * 16});
        m.sections.push_back(bytes_of(j.mesh.colors, n * 16));
    }
    m.head = binary::encode_head(table, request_head(id, j.scene, token) + "}");
    return m;
}

std::string encode_simple_request(std::string_view id, op_kind op, std::string_view token) {
    return "{\"id\":" + std::string(id) + token_member(token) + ",\"op\":\"" + std::string(to_string(op)) + "\"}\n";
}

}  // namespace fflight
