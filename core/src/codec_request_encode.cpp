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

}  // namespace
}  // namespace codec

using namespace codec;

std::string encode_json_request(std::string_view id, const job& j, std::string_view token) {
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
