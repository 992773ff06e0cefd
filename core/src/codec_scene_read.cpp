// A job's scene fields read from JSON (codec_scene_read.hpp), and scene
// files (decode_scene).
#include "codec_scene_read.hpp"

#include <limits>

#include "codec_names.hpp"
#include "fflight/validate.hpp"

namespace fflight {
namespace codec {
namespace {

void read_material(element e, const field_path& path, material& m) {
    for (auto [key, v] : read_object(e, path)) {
        const field_path p = path.member(key);
        if (key == "emission")
            m.emission = read_vec<4>(v, p);
        else if (key == "ambient")
            m.ambient = read_vec<4>(v, p);
        else if (key == "diffuse")
            m.diffuse = read_vec<4>(v, p);
        else if (key == "specular")
            m.specular = read_vec<4>(v, p);
        else if (key == "shininess")
            m.shininess = read_number(v, p);
        else
            unknown_field(p);
    }
}

void read_light(element e, const field_path& path, light& l) {
    for (auto [key, v] : read_object(e, path)) {
        const field_path p = path.member(key);
        if (key == "ambient")
            l.ambient = read_vec<4>(v, p);
        else if (key == "diffuse")
            l.diffuse = read_vec<4>(v, p);
        else if (key == "specular")
            l.specular = read_vec<4>(v, p);
        else if (key == "position")
            l.position = read_vec<4>(v, p);
        else if (key == "spot_direction")
            l.spot_direction = read_vec<3>(v, p);
        else if (key == "spot_exponent")
            l.spot_exponent = read_number(v, p);
        else if (key == "spot_cutoff")
            l.spot_cutoff = read_number(v, p);
        else if (key == "attenuation")
            l.attenuation = read_vec<3>(v, p);
        else
            unknown_field(p);
    }
}

void read_lights(element e, const decode_limits& limits, std::vector<light>& lights) {
    const array a = read_array(e, "lights");
    const std::size_t n = count(a);
    if (n > limits.max_lights) {
        throw error(error_code::too_large, "lights",
                    std::to_string(n) + " lights is over the limit of " + std::to_string(limits.max_lights));
    }
    lights.clear();
    lights.reserve(n);
    for (element v : a) {
        light l = light::gl_default(lights.size());
        read_light(v, field_path("lights").at(lights.size()), l);
        lights.push_back(l);
    }
}

}  // namespace

// Reads one top-level job field into `s`; false when `key` is not one.
bool read_scene_field(std::string_view key, element v, scene& s, const decode_limits& limits) {
    const field_path p(key);
    if (key == "modelview") {
        const array a = read_array(v, p);
        const std::size_t n = count(a);
        if (n != 16) fail(p.str(), "expected 16 numbers (column-major, as glLoadMatrixf), got " + std::to_string(n));
        std::size_t i = 0;
        for (element x : a) {
            s.modelview[static_cast<int>(i / 4)][static_cast<int>(i % 4)] = read_number(x, p.at(i));
            ++i;
        }
    } else if (key == "normalize") {
        s.normalize = read_bool(v, p);
    } else if (key == "rescale_normal") {
        s.rescale_normal = read_bool(v, p);
    } else if (key == "material") {
        for (auto [k, m] : read_object(v, p)) {
            if (k == "front")
                read_material(m, "material.front", s.front);
            else if (k == "back")
                read_material(m, "material.back", s.back);
            else
                unknown_field(p.member(k));
        }
    } else if (key == "lights") {
        read_lights(v, limits, s.lights);
    } else if (key == "light_model") {
        for (auto [k, x] : read_object(v, p)) {
            const field_path q = p.member(k);
            if (k == "ambient")
                s.light_model.ambient = read_vec<4>(x, q);
            else if (k == "local_viewer")
                s.light_model.local_viewer = read_bool(x, q);
            else if (k == "two_side")
                s.light_model.two_side = read_bool(x, q);
            else if (k == "color_control")
                s.light_model.color_control = read_enum(x, q, color_control_names);
            else
                unknown_field(q);
        }
    } else if (key == "color_material") {
        color_material cm;
        for (auto [k, x] : read_object(v, p)) {
            const field_path q = p.member(k);
            if (k == "face")
                cm.face = read_enum(x, q, face_names);
            else if (k == "mode")
                cm.mode = read_enum(x, q, mode_names);
            else
                unknown_field(q);
        }
        s.color_material = cm;
    } else if (key == "output") {
        for (auto [k, x] : read_object(v, p)) {
            const field_path q = p.member(k);
            if (k == "clamp")
                s.output.clamp = read_bool(x, q);
            else if (k == "format")
                s.output.format = read_enum(x, q, format_names);
            else
                unknown_field(q);
        }
    } else {
        return false;
    }
    return true;
}

}  // namespace codec

using namespace codec;

scene decode_scene(std::string_view json) {
    const element root = parse(json, false);
    object o;
    if (root.get_object().get(o)) fail("", "a scene file is a JSON object");
    scene s;
    const decode_limits limits{std::numeric_limits<std::size_t>::max(), std::numeric_limits<std::size_t>::max(),
                               nullptr};
    for (auto [key, v] : o) {
        if (key == "id") continue;
        if (key == "op") {
            if (read_string(v, "op") != "light") fail("op", "a scene file describes a \"light\" job");
            continue;
        }
        if (key == "mesh") fail("mesh", "a scene file has no mesh: the mesh comes from the mesh file");
        if (!read_scene_field(key, v, s, limits)) unknown_field(field_path(key));
    }
    validate(s);
    return s;
}

}  // namespace fflight
