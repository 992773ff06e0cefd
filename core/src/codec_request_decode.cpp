// The server's decoder: JSON requests and binary frames' envelopes and
// section tables into typed requests. Field paths in errors follow the
// request's structure: `lights[3].spot_cutoff`, `mesh.normals[7]`.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "codec_json_read.hpp"
#include "codec_names.hpp"
#include "codec_scene_read.hpp"
#include "fflight/job_codec.hpp"
#include "fflight/json_bulk.hpp"
#include "fflight/validate.hpp"

namespace fflight {
namespace codec {
namespace {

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

// The op `v` names, or unknown (for the metrics of a request refused unread).
op_kind named_op(element v) {
    std::string_view name;
    if (v.get_string().get(name)) return op_kind::unknown;
    for (const auto& [n, k] : op_names) {
        if (n == name) return k;
    }
    return op_kind::unknown;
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

// deadline_ms: a positive, finite number of milliseconds up to max_deadline_ms.
std::chrono::microseconds read_deadline(element v) {
    double ms = 0;
    if (v.get_double().get(ms)) wrong_type("deadline_ms", "a number of milliseconds", v);
    if (!std::isfinite(ms) || ms <= 0) fail("deadline_ms", "must be a positive number of milliseconds");
    if (ms > static_cast<double>(max_deadline_ms)) {
        fail("deadline_ms", "at most " + std::to_string(max_deadline_ms) + " (an hour)");
    }
    return std::chrono::microseconds(std::max<std::int64_t>(1, std::llround(ms * 1000.0)));
}

// The envelope of every request: id, op, token, the job's fields, and (JSON
// only) the mesh; `binary_mesh` the vertex arrays when they were read apart
// (a binary frame's sections, or json_bulk's arrays of a big JSON job).
request decode_request(element root, const decode_limits& limits, std::string& id, mesh* binary_mesh, op_kind* op) {
    object o;
    if (root.get_object().get(o)) fail("", std::string("a request is a JSON object, not ") + type_name(root.type()));
    request r;
    element op_value;
    const bool has_op = !o["op"].get(op_value);
    if (op) *op = has_op ? named_op(op_value) : op_kind::light;  // before the id, which may be what fails
    element id_value;
    if (!o["id"].get(id_value)) id = r.id = id_text(id_value);
    if (has_op) r.op = read_enum(op_value, "op", op_names);
    check_token(o, r.op, limits);

    auto j = std::make_unique<job>();
    bool has_mesh = false;
    std::string first_job_field;
    for (auto [key, v] : o) {
        if (key == "id" || key == "op" || key == "token") continue;
        if (key == "priority") {
            r.priority = read_enum(v, "priority", priority_names);
        } else if (key == "deadline_ms") {
            r.deadline = read_deadline(v);
        } else if (key == "mesh") {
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

}  // namespace
}  // namespace codec

using namespace codec;

request decode_json_request(std::string_view text, bool padded, const decode_limits& limits, std::string& id,
                            op_kind* op) {
    // A big job: its vertex arrays read by json_bulk, the rest by simdjson's
    // DOM, when both are plain; anything else (errors included) is read
    // whole below, as a small job is, so the answer is the same either way.
    if (text.size() >= bulk_bytes) {
        if (auto split = json_bulk::split_mesh(text, limits.max_vertices)) {
            element root;
            object o;
            element op_value;
            std::string_view op_name = "light";
            if (parse_envelope(split->envelope, root, o) &&
                (o["op"].get(op_value) || !op_value.get_string().get(op_name)) && op_name == "light") {
                return decode_request(root, limits, id, &split->vertices, op);
            }
        }
    }
    return decode_request(parse(text, padded), limits, id, nullptr, op);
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

request decode_binary_request(std::string_view envelope_text, mesh m, const decode_limits& limits, std::string& id,
                              op_kind* op) {
    return decode_request(parse(envelope_text, false), limits, id, &m, op);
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

}  // namespace fflight
