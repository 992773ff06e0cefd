// JSON and binary to and from the typed messages. Field paths in errors
// follow the request's structure: `lights[3].spot_cutoff`, `mesh.normals[7]`.
#include "fflight/job_codec.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include <simdjson.h>
#include <nlohmann/json.hpp>

#include "fflight/json_bulk.hpp"
#include "fflight/validate.hpp"

namespace fflight {

std::string_view to_string(error_code code) {
    switch (code) {
        case error_code::parse_error:
            return "parse_error";
        case error_code::invalid_argument:
            return "invalid_argument";
        case error_code::too_large:
            return "too_large";
        case error_code::busy:
            return "busy";
        case error_code::unavailable:
            return "unavailable";
        case error_code::internal:
            return "internal";
        case error_code::unauthorized:
            return "unauthorized";
    }
    return "internal";
}

std::string_view to_string(op_kind op) {
    switch (op) {
        case op_kind::light:
            return "light";
        case op_kind::health:
            return "health";
        case op_kind::info:
            return "info";
        case op_kind::stats:
            return "stats";
    }
    return "light";
}

static_assert(json_padding >= simdjson::SIMDJSON_PADDING);

namespace {

using simdjson::dom::array;
using simdjson::dom::element;
using simdjson::dom::element_type;
using simdjson::dom::object;

// ---- reading typed values with their paths --------------------------------

const char* type_name(element_type t) {
    switch (t) {
        case element_type::ARRAY:
            return "an array";
        case element_type::OBJECT:
            return "an object";
        case element_type::INT64:
        case element_type::UINT64:
        case element_type::DOUBLE:
            return "a number";
        case element_type::STRING:
            return "a string";
        case element_type::BOOL:
            return "true or false";
        case element_type::NULL_VALUE:
            return "null";
    }
    return "something else";
}

// A field's path (`lights[3].spot_cutoff`), spelt out only when an error
// names it: reading a valid job builds no strings. A child points at its
// parent, so it lives within the parent's scope (a call's arguments).
class field_path {
  public:
    field_path(const char* name) : key_(name) {}
    field_path(std::string_view name) : key_(name) {}
    field_path(const std::string& name) : key_(name) {}
    field_path member(std::string_view key) const { return {this, key, no_index}; }
    field_path at(std::size_t index) const { return {this, {}, index}; }
    std::string str() const {
        std::string s = parent_ ? parent_->str() : std::string();
        if (index_ != no_index) return s + "[" + std::to_string(index_) + "]";
        return s.empty() ? std::string(key_) : s + "." + std::string(key_);
    }

  private:
    static constexpr std::size_t no_index = static_cast<std::size_t>(-1);
    field_path(const field_path* parent, std::string_view key, std::size_t index)
        : parent_(parent), key_(key), index_(index) {}
    const field_path* parent_ = nullptr;
    std::string_view key_;
    std::size_t index_ = no_index;
};

[[noreturn]] void wrong_type(const field_path& path, const char* expected, element e) {
    fail(path.str(), std::string("expected ") + expected + ", got " + type_name(e.type()));
}

[[noreturn]] void unknown_field(const field_path& path) {
    fail(path.str(), "unknown field (a typo would otherwise silently become a default)");
}

float to_float(double d, const field_path& path) {
    const float f = static_cast<float>(d);
    if (!std::isfinite(f)) fail(path.str(), format_number(d) + " is beyond float32's finite range");
    return f;
}

float read_number(element e, const field_path& path) {
    double d;
    if (e.get_double().get(d)) wrong_type(path, "a number", e);
    return to_float(d, path);
}

bool read_bool(element e, const field_path& path) {
    bool b;
    if (e.get_bool().get(b)) wrong_type(path, "true or false", e);
    return b;
}

std::string_view read_string(element e, const field_path& path) {
    std::string_view s;
    if (e.get_string().get(s)) wrong_type(path, "a string", e);
    return s;
}

object read_object(element e, const field_path& path) {
    object o;
    if (e.get_object().get(o)) wrong_type(path, "an object", e);
    return o;
}

array read_array(element e, const field_path& path) {
    array a;
    if (e.get_array().get(a)) wrong_type(path, "an array", e);
    return a;
}

// simdjson saturates array sizes at 0xFFFFFF; count past that.
std::size_t count(array a) {
    std::size_t n = a.size();
    if (n == 0xFFFFFF) {
        n = 0;
        for ([[maybe_unused]] element v : a) ++n;
    }
    return n;
}

template <int N>
glm::vec<N, float> read_vec(element e, const field_path& path) {
    const array a = read_array(e, path);
    const std::size_t n = count(a);
    if (n != N) fail(path.str(), "expected " + std::to_string(N) + " numbers, got " + std::to_string(n));
    glm::vec<N, float> v;
    int i = 0;
    for (element x : a) {
        v[i] = read_number(x, path.at(static_cast<std::size_t>(i)));
        ++i;
    }
    return v;
}

// The bulk arrays: one pass, straight into the padded mesh buffers.
void read_floats(array a, const char* path, float* dst) {
    std::size_t i = 0;
    for (element v : a) {
        double d;
        if (v.get_double().get(d)) [[unlikely]]
            wrong_type(field_path(path).at(i), "a number", v);
        const float f = static_cast<float>(d);
        if (!std::isfinite(f)) [[unlikely]]
            fail(field_path(path).at(i).str(), format_number(d) + " is beyond float32's finite range");
        dst[i++] = f;
    }
}

template <class Enum, std::size_t N>
Enum read_enum(element e, const field_path& path, const std::pair<std::string_view, Enum> (&names)[N]) {
    const std::string_view s = read_string(e, path);
    for (const auto& [name, value] : names) {
        if (s == name) return value;
    }
    std::string allowed;
    for (const auto& [name, value] : names) allowed += (allowed.empty() ? "\"" : ", \"") + std::string(name) + "\"";
    fail(path.str(), "\"" + std::string(s) + "\" is not one of " + allowed);
}

// ---- the scene ----------------------------------------------------------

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

constexpr std::pair<std::string_view, color_control> color_control_names[] = {
    {"single_color", color_control::single_color}, {"separate_specular_color", color_control::separate_specular_color}};
constexpr std::pair<std::string_view, face> face_names[] = {
    {"front", face::front}, {"back", face::back}, {"front_and_back", face::front_and_back}};
constexpr std::pair<std::string_view, color_material_mode> mode_names[] = {
    {"emission", color_material_mode::emission},
    {"ambient", color_material_mode::ambient},
    {"diffuse", color_material_mode::diffuse},
    {"specular", color_material_mode::specular},
    {"ambient_and_diffuse", color_material_mode::ambient_and_diffuse}};
constexpr std::pair<std::string_view, color_format> format_names[] = {{"float32", color_format::float32},
                                                                      {"unorm8", color_format::unorm8}};
constexpr std::pair<std::string_view, op_kind> op_names[] = {
    {"light", op_kind::light}, {"health", op_kind::health}, {"info", op_kind::info}, {"stats", op_kind::stats}};

template <class Enum, std::size_t N>
std::string_view name_of(Enum value, const std::pair<std::string_view, Enum> (&names)[N]) {
    for (const auto& [name, v] : names) {
        if (v == value) return name;
    }
    return names[0].first;
}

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

mesh read_mesh(element e, const decode_limits& limits) {
    element positions, normals, colors;
    bool has_positions = false, has_normals = false, has_colors = false;
    for (auto [key, v] : read_object(e, "mesh")) {
        if (key == "positions")
            positions = v, has_positions = true;
        else if (key == "normals")
            normals = v, has_normals = true;
        else if (key == "colors")
            colors = v, has_colors = true;
        else
            unknown_field(field_path("mesh").member(key));
    }
    if (!has_positions) fail("mesh.positions", "required (3 numbers per vertex)");
    if (!has_normals) fail("mesh.normals", "required (3 numbers per vertex)");
    const array pa = read_array(positions, "mesh.positions");
    const std::size_t pn = count(pa);
    if (pn % 3 != 0) fail("mesh.positions", std::to_string(pn) + " numbers is not 3 per vertex");
    const std::size_t n = pn / 3;
    if (n > limits.max_vertices) {
        throw error(error_code::too_large, "mesh.positions",
                    std::to_string(n) + " vertices is over the limit of " + std::to_string(limits.max_vertices));
    }
    const array na = read_array(normals, "mesh.normals");
    const std::size_t nn = count(na);
    if (nn != pn) {
        fail("mesh.normals", std::to_string(nn) + " numbers, but positions has " + std::to_string(n) +
                                 " vertices: expected " + std::to_string(pn));
    }
    array ca;
    if (has_colors) {
        ca = read_array(colors, "mesh.colors");
        const std::size_t cn = count(ca);
        if (cn != 4 * n) {
            fail("mesh.colors", std::to_string(cn) + " numbers, but positions has " + std::to_string(n) +
                                    " vertices: expected " + std::to_string(4 * n) + " (RGBA)");
        }
    }
    mesh m = mesh::allocate(n, has_colors);
    read_floats(pa, "mesh.positions", m.position_data());
    read_floats(na, "mesh.normals", m.normal_data());
    if (has_colors) read_floats(ca, "mesh.colors", m.color_data());
    return m;
}

// The parser keeps its buffers between messages (they are about twice the
// document: fresh, they cost more to touch than the parse itself); one grown
// past 1 GiB, beyond the server's default message limit, is let go.
simdjson::dom::parser& thread_parser() {
    thread_local simdjson::dom::parser parser;
    constexpr std::size_t keep = std::size_t{1} << 30;
    if (parser.capacity() > keep) parser = simdjson::dom::parser();
    return parser;
}

element parse(std::string_view text, bool padded) {
    element root;
    const auto err = thread_parser().parse(text.data(), text.size(), !padded).get(root);
    if (err) {
        std::string what = simdjson::error_message(err);
        if (err == simdjson::NUMBER_ERROR) {
            what += " (beyond double's range, or an integer literal beyond 64 bits: write it with an exponent)";
        }
        throw error(error_code::parse_error, "", "invalid JSON: " + what);
    }
    return root;
}

// Texts from this size up may take json_bulk's fast path for their arrays.
constexpr std::size_t bulk_bytes = 16384;

// What json_bulk left of a big text: an object, or false (the caller then
// reads the whole text, which names whatever is wrong).
bool parse_envelope(const std::string& text, element& root, object& o) {
    return !thread_parser().parse(text).get(root) && !root.get_object().get(o);
}

std::string id_text(element e) {
    switch (e.type()) {
        case element_type::STRING:
        case element_type::INT64:
        case element_type::UINT64:
        case element_type::DOUBLE:
            return simdjson::minify(e);
        default:
            wrong_type("id", "a string or a number", e);
    }
}

// Before anything else of a request is read: its token, if the server wants one.
void check_token(object o, op_kind op, const decode_limits& limits) {
    element v;
    std::string_view given;
    const bool present = !o["token"].get(v);
    if (present && v.get_string().get(given)) wrong_type("token", "a string", v);
    if (!limits.token || !limits.token->required() || op == op_kind::health) return;
    if (!present) throw error(error_code::unauthorized, "token", "this server requires a token (fflight --token-file)");
    if (!limits.token->matches(given)) throw error(error_code::unauthorized, "token", "not the server's token");
}

// The envelope of every request: id, op, token, the job's fields, and (JSON
// only) the mesh; `binary_mesh` the vertex arrays when they were read apart
// (a binary frame's sections, or json_bulk's arrays of a big JSON job).
request decode_request(element root, const decode_limits& limits, std::string& id, mesh* binary_mesh) {
    object o;
    if (root.get_object().get(o)) fail("", std::string("a request is a JSON object, not ") + type_name(root.type()));
    request r;
    element id_value;
    if (!o["id"].get(id_value)) id = r.id = id_text(id_value);
    element op_value;
    if (!o["op"].get(op_value)) r.op = read_enum(op_value, "op", op_names);
    check_token(o, r.op, limits);

    auto j = std::make_unique<job>();
    bool has_mesh = false;
    std::string first_job_field;
    for (auto [key, v] : o) {
        if (key == "id" || key == "op" || key == "token") continue;
        if (key == "mesh") {
            if (binary_mesh)
                fail("mesh", "in a binary frame the vertex arrays travel as sections, not in the envelope");
            if (r.op == op_kind::light) j->mesh = read_mesh(v, limits);
            has_mesh = true;
        } else if (!read_scene_field(key, v, j->scene, limits)) {
            unknown_field(field_path(key));
        }
        if (first_job_field.empty()) first_job_field = std::string(key);
    }
    if (r.op != op_kind::light) {
        if (!first_job_field.empty()) {
            fail(first_job_field, "op \"" + std::string(to_string(r.op)) + "\" takes no job fields");
        }
        return r;
    }
    if (binary_mesh) {
        j->mesh = std::move(*binary_mesh);
    } else if (!has_mesh) {
        fail("mesh", "required for op \"light\"");
    }
    validate(*j);
    r.job = std::move(j);
    return r;
}

// ---- writing -------------------------------------------------------------

void append_float(char*& p, float v) {
    if (!std::isfinite(v)) [[unlikely]]
        v = v > 0 ? std::numeric_limits<float>::max() : v < 0 ? -std::numeric_limits<float>::max() : 0.0f;
    if (v == 0.0f && std::signbit(v)) [[unlikely]] {
        // "-0" would read back as the integer 0: keep the sign with a fraction.
        std::memcpy(p, "-0.0", 4);
        p += 4;
        return;
    }
    p = std::to_chars(p, p + 24, v).ptr;
}

// `count` floats as a JSON array at p; returns the end. At most 16 bytes a
// value. Colors come as RGBA: the text of each lane's last value is kept, and
// a value that repeats its lane's last (alpha, for one, is the same for every
// vertex of most jobs) is copied, not written again.
char* write_json_floats(char* p, const float* values, std::size_t count) {
    struct last_text {
        std::uint32_t bits = 0;  // +0, written "0"
        std::uint8_t length = 1;
        char text[16] = {'0'};
    };
    last_text lanes[4];
    *p++ = '[';
    for (std::size_t i = 0; i < count; ++i) {
        if (i) *p++ = ',';
        std::uint32_t bits;
        std::memcpy(&bits, &values[i], sizeof bits);
        last_text& last = lanes[i & 3];
        if (bits == last.bits) {
            std::memcpy(p, last.text, sizeof last.text);  // the buffer has 16 bytes a value
            p += last.length;
            continue;
        }
        char* const start = p;
        append_float(p, values[i]);
        last.bits = bits;
        last.length = static_cast<std::uint8_t>(p - start);
        std::memcpy(last.text, start, sizeof last.text);  // whole: a call for a length that varies costs more
    }
    *p++ = ']';
    return p;
}

char* write_json_bytes(char* p, const unsigned char* values, std::size_t count) {
    *p++ = '[';
    for (std::size_t i = 0; i < count; ++i) {
        if (i) *p++ = ',';
        p = std::to_chars(p, p + 3, values[i]).ptr;
    }
    *p++ = ']';
    return p;
}

char* write_text(char* p, std::string_view text) {
    std::memcpy(p, text.data(), text.size());
    return p + text.size();
}

void append_json_bytes(std::string& out, const unsigned char* values, std::size_t count) {
    const std::size_t start = out.size();
    out.resize(start + 2 + count * 4);
    char* p = out.data() + start;
    *p++ = '[';
    for (std::size_t i = 0; i < count; ++i) {
        if (i) *p++ = ',';
        p = std::to_chars(p, p + 3, values[i]).ptr;
    }
    *p++ = ']';
    out.resize(static_cast<std::size_t>(p - out.data()));
}

void append_colors(std::string& out, std::string_view name, const host_buffer& b, const lit_colors& c) {
    out += ",\"";
    out += name;
    out += "\":";
    if (c.format == color_format::unorm8)
        append_json_bytes(out, b.as<unsigned char>(), 4 * c.vertex_count);
    else
        append_json_floats(out, b.as<float>(), 4 * c.vertex_count);
}

nlohmann::json stats_json(const response& r) {
    return {{"vertices", r.vertices},
            {"device", r.stats.device},
            {"queue_us", r.stats.queue_us},
            {"compute_us", r.stats.compute_us},
            {"batch_size", r.stats.batch_size}};
}

nlohmann::json body_json(const response& r) {
    nlohmann::json j = nlohmann::json::object();
    if (const auto* h = std::get_if<health_status>(&r.body)) {
        j["live"] = h->live;
        j["ready"] = h->ready;
        j["state"] = h->state;
    } else if (const auto* info = std::get_if<server_info>(&r.body)) {
        j["version"] = info->version;
        j["protocol"] = protocol_version;
        j["device"] = info->device;
        nlohmann::json devices = nlohmann::json::array();
        for (const auto& d : info->devices) {
            devices.push_back({{"name", d.name},
                               {"path", d.path},
                               {"compute_units", d.compute_units},
                               {"vector_width", d.vector_width}});
        }
        j["devices"] = devices;
        nlohmann::json limits = nlohmann::json::object();
        for (const auto& [name, value] : info->limits) limits[name] = value;
        j["limits"] = limits;
        j["encodings"] = {"json", "binary"};
        j["color_formats"] = {"float32", "unorm8"};
    } else if (const auto* s = std::get_if<stats_snapshot>(&r.body)) {
        nlohmann::json values = nlohmann::json::object();
        for (const auto& [name, value] : s->values) values[name] = value;
        j["counters"] = values;
    }
    return j;
}

// `{"id":…,"ok":…` + members + `}`; `members` is a dumped object whose braces are dropped.
std::string envelope(const response& r, bool with_colors) {
    std::string out = "{\"id\":" + r.id + ",\"ok\":" + (r.ok ? "true" : "false");
    if (!r.ok) {
        nlohmann::json e = {{"code", to_string(r.code)}, {"message", r.message}};
        if (!r.field.empty()) e["field"] = r.field;
        out += ",\"error\":" + e.dump();
    } else if (r.op == op_kind::light) {
        if (r.colors && r.colors->format == color_format::unorm8) out += ",\"format\":\"unorm8\"";
        if (with_colors && r.colors) {
            const lit_colors& c = *r.colors;
            out.reserve(out.size() + 4 * c.vertex_count * 12 * (1 + !c.back.empty()) + 256);
            append_colors(out, "front", c.front, c);
            if (!c.back.empty()) append_colors(out, "back", c.back, c);
            if (!c.front_secondary.empty()) append_colors(out, "front_secondary", c.front_secondary, c);
            if (!c.back_secondary.empty()) append_colors(out, "back_secondary", c.back_secondary, c);
        }
        out += ",\"stats\":" + stats_json(r).dump();
    } else {
        const std::string body = body_json(r).dump();
        if (body.size() > 2) out += "," + body.substr(1, body.size() - 2);
    }
    out += '}';
    return out;
}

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

std::span<const std::byte> bytes_of(const host_buffer& b, std::size_t n) { return {b.data(), n}; }

// ---- reading responses (client side) --------------------------------------

job_stats read_stats(element e, std::size_t& vertices) {
    job_stats s;
    for (auto [key, v] : read_object(e, "stats")) {
        std::uint64_t u = 0;
        std::string_view str;
        if (key == "device" && !v.get_string().get(str))
            s.device = std::string(str);
        else if (v.get_uint64().get(u))
            continue;
        else if (key == "queue_us")
            s.queue_us = u;
        else if (key == "compute_us")
            s.compute_us = u;
        else if (key == "batch_size")
            s.batch_size = u;
        else if (key == "vertices")
            vertices = u;
    }
    return s;
}

host_buffer read_color_array(element e, const std::string& path, color_format format, std::size_t& vertices) {
    const array a = read_array(e, path);
    const std::size_t n = count(a);
    if (n % 4 != 0) fail(path, std::to_string(n) + " numbers is not 4 per vertex");
    vertices = n / 4;
    host_buffer b = lit_colors::output_buffer(format, vertices);
    if (format == color_format::float32) {
        read_floats(a, path.c_str(), b.as<float>());
    } else {
        std::size_t i = 0;
        for (element v : a) {
            std::uint64_t u;
            if (v.get_uint64().get(u) || u > 255) fail(field_path(path).at(i).str(), "expected an integer in [0,255]");
            b.as<unsigned char>()[i++] = static_cast<unsigned char>(u);
        }
    }
    return b;
}

response read_response(element root, lit_colors* binary_colors) {
    response r;
    const object o = read_object(root, "");
    element v;
    if (!o["id"].get(v)) r.id = simdjson::minify(v);
    if (!o["ok"].get(v)) r.ok = read_bool(v, "ok");
    if (!r.ok) {
        if (!o["error"].get(v)) {
            const object e = read_object(v, "error");
            element x;
            std::string_view code;
            if (!e["code"].get(x) && !x.get_string().get(code)) {
                for (error_code c :
                     {error_code::parse_error, error_code::invalid_argument, error_code::too_large, error_code::busy,
                      error_code::unavailable, error_code::internal, error_code::unauthorized}) {
                    if (to_string(c) == code) r.code = c;
                }
            }
            std::string_view s;
            if (!e["field"].get(x) && !x.get_string().get(s)) r.field = std::string(s);
            if (!e["message"].get(x) && !x.get_string().get(s)) r.message = std::string(s);
        }
        return r;
    }
    if (!o["live"].get(v)) {
        r.op = op_kind::health;
        health_status h;
        h.live = read_bool(v, "live");
        if (!o["ready"].get(v)) h.ready = read_bool(v, "ready");
        if (!o["state"].get(v)) h.state = std::string(read_string(v, "state"));
        r.body = h;
        return r;
    }
    if (!o["version"].get(v)) {
        r.op = op_kind::info;
        server_info info;
        info.version = std::string(read_string(v, "version"));
        if (!o["device"].get(v)) info.device = std::string(read_string(v, "device"));
        if (!o["devices"].get(v)) {
            for (element d : read_array(v, "devices")) {
                device_description dd;
                element x;
                std::string_view s;
                std::uint64_t u;
                if (!d["name"].get(x) && !x.get_string().get(s)) dd.name = std::string(s);
                if (!d["path"].get(x) && !x.get_string().get(s)) dd.path = std::string(s);
                if (!d["compute_units"].get(x) && !x.get_uint64().get(u)) dd.compute_units = static_cast<unsigned>(u);
                if (!d["vector_width"].get(x) && !x.get_uint64().get(u)) dd.vector_width = static_cast<unsigned>(u);
                info.devices.push_back(dd);
            }
        }
        if (!o["limits"].get(v)) {
            for (auto [key, x] : read_object(v, "limits")) {
                std::uint64_t u;
                if (!x.get_uint64().get(u)) info.limits.emplace_back(std::string(key), u);
            }
        }
        r.body = info;
        return r;
    }
    if (!o["counters"].get(v)) {
        r.op = op_kind::stats;
        stats_snapshot s;
        {
            for (auto [key, x] : read_object(v, "counters")) {
                double d;
                if (!x.get_double().get(d)) s.values.emplace_back(std::string(key), d);
            }
        }
        r.body = s;
        return r;
    }
    r.op = op_kind::light;
    color_format format = color_format::float32;
    if (!o["format"].get(v) && read_string(v, "format") == "unorm8") format = color_format::unorm8;
    if (!o["stats"].get(v)) r.stats = read_stats(v, r.vertices);
    if (binary_colors) {
        r.colors = std::move(*binary_colors);
        return r;
    }
    lit_colors c;
    c.format = format;
    std::size_t n = 0;
    c.front = read_color_array(o["front"].value(), "front", format, n);
    c.vertex_count = n;
    if (!o["back"].get(v)) c.back = read_color_array(v, "back", format, n);
    if (!o["front_secondary"].get(v)) c.front_secondary = read_color_array(v, "front_secondary", format, n);
    if (!o["back_secondary"].get(v)) c.back_secondary = read_color_array(v, "back_secondary", format, n);
    r.colors = std::move(c);
    return r;
}

}  // namespace

// ---- the public functions ---------------------------------------------------

void append_json_floats(std::string& out, const float* values, std::size_t count) {
    const std::size_t start = out.size();
    out.resize(start + 2 + count * 16);
    char* p = write_json_floats(out.data() + start, values, count);
    out.resize(static_cast<std::size_t>(p - out.data()));
}

request decode_json_request(std::string_view text, bool padded, const decode_limits& limits, std::string& id) {
    // A big job: its vertex arrays read by json_bulk, the rest by simdjson's
    // DOM, when both are plain; anything else (errors included) is read
    // whole below, as a small job is, so the answer is the same either way.
    if (text.size() >= bulk_bytes) {
        if (auto split = json_bulk::split_mesh(text, limits.max_vertices)) {
            element root;
            object o;
            element op;
            std::string_view op_name = "light";
            if (parse_envelope(split->envelope, root, o) && (o["op"].get(op) || !op.get_string().get(op_name)) &&
                op_name == "light") {
                return decode_request(root, limits, id, &split->vertices);
            }
        }
    }
    return decode_request(parse(text, padded), limits, id, nullptr);
}

binary_layout check_binary_request(const std::vector<binary::section>& sections, const decode_limits& limits) {
    binary_layout layout;
    std::uint64_t bytes[4] = {};
    bool seen[4] = {};
    for (const binary::section& s : sections) {
        const auto k = static_cast<std::uint32_t>(s.kind);
        if (k < 1 || k > 3) {
            fail("sections",
                 "section kind " + std::to_string(k) + " is not one of a request's (1 positions, 2 normals, 3 colors)");
        }
        const std::string name(binary::to_string(s.kind));
        if (seen[k]) fail("mesh." + name, "given twice");
        if (s.format != binary::section_format::float32)
            fail("mesh." + name, "a request's arrays are float32 (format 1)");
        seen[k] = true;
        bytes[k] = s.bytes;
    }
    if (!seen[1]) fail("mesh.positions", "required (a float32 section, 12 bytes per vertex)");
    if (!seen[2]) fail("mesh.normals", "required (a float32 section, 12 bytes per vertex)");
    if (bytes[1] % 12 != 0) fail("mesh.positions", std::to_string(bytes[1]) + " bytes is not 12 per vertex");
    layout.vertices = bytes[1] / 12;
    if (layout.vertices > limits.max_vertices) {
        throw error(
            error_code::too_large, "mesh.positions",
            std::to_string(layout.vertices) + " vertices is over the limit of " + std::to_string(limits.max_vertices));
    }
    if (bytes[2] != bytes[1]) {
        fail("mesh.normals", std::to_string(bytes[2]) + " bytes, but positions has " + std::to_string(bytes[1]));
    }
    if (seen[3]) {
        layout.colors = true;
        if (bytes[3] != layout.vertices * 16) {
            fail("mesh.colors", std::to_string(bytes[3]) + " bytes for " + std::to_string(layout.vertices) +
                                    " vertices: expected " + std::to_string(layout.vertices * 16) + " (RGBA float32)");
        }
    }
    return layout;
}

request decode_binary_request(std::string_view envelope_text, mesh m, const decode_limits& limits, std::string& id) {
    return decode_request(parse(envelope_text, false), limits, id, &m);
}

std::string peek_id(std::string_view envelope_text) {
    try {
        element root = parse(envelope_text, false);
        element v;
        if (root.type() == element_type::OBJECT && !root["id"].get(v)) return id_text(v);
    } catch (const error&) {
    }
    return "null";
}

void check_token(std::string_view envelope_text, const decode_limits& limits) {
    if (!limits.token || !limits.token->required()) return;
    element root = parse(envelope_text, false);
    object o;
    if (root.get_object().get(o)) return;  // the decoder says what is wrong
    op_kind op = op_kind::light;
    element op_value;
    if (!o["op"].get(op_value)) op = read_enum(op_value, "op", op_names);
    check_token(o, op, limits);
}

std::string encode_json_response(const response& r) {
    std::string out = envelope(r, true);
    out += '\n';
    return out;
}

json_text encode_json_response_pooled(const response& r) {
    json_text t;
    if (!(r.ok && r.op == op_kind::light && r.colors)) {
        const std::string line = encode_json_response(r);
        t.buffer = host_buffer(line.size());
        std::memcpy(t.buffer.data(), line.data(), line.size());
        t.length = line.size();
        return t;
    }
    const lit_colors& c = *r.colors;
    const std::string stats = stats_json(r).dump();
    const std::size_t n = 4 * c.vertex_count;
    // At most 16 bytes a value (4 for unorm8), for the arrays present only:
    // an estimate of all four would put a big job's text in a class of the
    // pool twice the size it needs.
    const std::size_t per_value = c.format == color_format::unorm8 ? 4 : 16;
    std::size_t arrays_present = 0;
    for (const host_buffer* b : {&c.front, &c.back, &c.front_secondary, &c.back_secondary})
        arrays_present += !b->empty();
    t.buffer = host_buffer(256 + r.id.size() + stats.size() + arrays_present * (32 + n * per_value));
    char* const base = t.buffer.as<char>();
    char* p = write_text(base, "{\"id\":");
    p = write_text(p, r.id);
    p = write_text(p, ",\"ok\":true");
    if (c.format == color_format::unorm8) p = write_text(p, ",\"format\":\"unorm8\"");
    const std::pair<std::string_view, const host_buffer*> arrays[] = {{",\"front\":", &c.front},
                                                                      {",\"back\":", &c.back},
                                                                      {",\"front_secondary\":", &c.front_secondary},
                                                                      {",\"back_secondary\":", &c.back_secondary}};
    for (const auto& [name, b] : arrays) {
        if (b->empty()) continue;
        p = write_text(p, name);
        p = c.format == color_format::unorm8 ? write_json_bytes(p, b->as<unsigned char>(), n)
                                             : write_json_floats(p, b->as<float>(), n);
    }
    p = write_text(p, ",\"stats\":");
    p = write_text(p, stats);
    p = write_text(p, "}\n");
    t.length = static_cast<std::size_t>(p - base);
    return t;
}

std::size_t binary_message::size() const {
    std::size_t n = head.size();
    for (const auto& s : sections) n += s.size();
    return n;
}

binary_message encode_binary_response(const response& r) {
    binary_message m;
    std::vector<binary::section> table;
    if (r.ok && r.op == op_kind::light && r.colors) {
        const lit_colors& c = *r.colors;
        const auto format =
            c.format == color_format::float32 ? binary::section_format::float32 : binary::section_format::unorm8;
        const std::size_t bytes = c.vertex_count * lit_colors::bytes_per_vertex(c.format);
        const std::pair<binary::section_kind, const host_buffer*> parts[] = {
            {binary::section_kind::front, &c.front},
            {binary::section_kind::back, &c.back},
            {binary::section_kind::front_secondary, &c.front_secondary},
            {binary::section_kind::back_secondary, &c.back_secondary}};
        for (const auto& [kind, buffer] : parts) {
            if (buffer->empty() && kind != binary::section_kind::front) continue;
            table.push_back({kind, format, bytes});
            m.sections.push_back(bytes_of(*buffer, bytes));
        }
    }
    m.head = binary::encode_head(table, envelope(r, false));
    return m;
}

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

response decode_json_response(std::string_view text) {
    // A big answer's float32 colors read by json_bulk, as a big job's mesh is
    // (an answer with a "format" is left whole: unorm8 are integers).
    if (text.size() >= bulk_bytes) {
        if (auto split = json_bulk::split_colors(text)) {
            element root;
            object o;
            element format;
            if (parse_envelope(split->envelope, root, o) && o["format"].get(format)) {
                return read_response(root, &split->colors);
            }
        }
    }
    return read_response(parse(text, false), nullptr);
}

response decode_binary_response(std::string_view envelope_text, lit_colors colors) {
    return read_response(parse(envelope_text, false), &colors);
}

}  // namespace fflight
