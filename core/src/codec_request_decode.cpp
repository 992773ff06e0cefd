// The server's decoder: JSON requests and binary frames' envelopes and
// section tables into typed requests. Field paths in errors follow the
// request's structure: `lights[3].spot_cutoff`, `mesh.normals[7]`.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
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

// The fields each object of a scene has of its own, and those its objects share.
bool is_object_field(std::string_view key) {
    return key == "modelview" || key == "normalize" || key == "rescale_normal" || key == "material" ||
           key == "color_material";
}

// Object `k` of `objects`: its fields into `s`, its mesh returned (none
// when `sections`: a binary frame's objects have theirs as sections).
mesh read_object_entry(element e, const decode_limits& limits, scene& s, bool sections) {
    object o;
    if (e.get_object().get(o)) wrong_type("", "an object (mesh, modelview, material, ...)", e);
    bool has_mesh = sections;
    mesh m;
    for (auto [key, v] : o) {
        if (key == "mesh") {
            if (sections) fail("mesh", "in a binary frame the vertex arrays travel as sections, not in the envelope");
            m = read_mesh(v, limits);
            has_mesh = true;
        } else if (key == "lights" || key == "light_model" || key == "output") {
            fail(std::string(key), "shared by all objects of a scene: it belongs at the top level of the job");
        } else if (!is_object_field(key) || !read_scene_field(key, v, s, limits)) {
            unknown_field(field_path(key));
        }
    }
    if (!has_mesh) fail("mesh", "required in each object");
    return m;
}

// `objects`: the objects' state into j.objects, their vertices one after
// another (each from a multiple of mesh::pad_vertices) into j.mesh.
// A binary frame's objects: their fields from the envelope, their vertices
// already in `m` (placed by mesh::allocate_parts, or a lone object's mesh).
void read_binary_objects(const array& a, std::size_t n, const decode_limits& limits, job& j, mesh& m) {
    const std::size_t declared = m.parts.empty() ? 1 : m.parts.size();
    if (n != declared) {
        fail("objects", std::to_string(n) + " objects, but the sections declare " + std::to_string(declared));
    }
    for (element e : a) {
        const std::size_t k = j.objects.size();
        scene s;
        try {
            read_object_entry(e, limits, s, true);
        } catch (const error& x) {
            const std::string at = "objects[" + std::to_string(k) + "]";
            throw error(x.code(), x.field().empty() ? at : at + "." + x.field(), x.what());
        }
        scene_object o = scene_object::from(s);
        o.vertex_count = m.parts.empty() ? m.vertex_count : m.parts[k].vertices;
        o.has_colors = m.parts.empty() ? m.has_colors : m.parts[k].colors;
        j.objects.push_back(o);
    }
    const std::size_t placed = job::place_objects(j.objects);
    j.mesh = std::move(m);
    // As a JSON scene's mesh: the objects say where each is (a lone object's
    // mesh, allocated padded, counted to its padding's end).
    j.mesh.parts.clear();
    j.mesh.vertex_count = placed;
}

void read_objects(element v, const decode_limits& limits, job& j, mesh* binary_mesh) {
    const array a = read_array(v, "objects");
    const std::size_t n = count(a);
    if (n == 0) fail("objects", "a scene has at least one object");
    if (n > limits.max_objects) {
        throw error(error_code::too_large, "objects",
                    std::to_string(n) + " objects is over the limit of " + std::to_string(limits.max_objects));
    }
    if (binary_mesh) return read_binary_objects(a, n, limits, j, *binary_mesh);
    std::vector<mesh> meshes;
    meshes.reserve(n);
    j.objects.reserve(n);
    std::size_t total = 0;
    bool any_colors = false;
    for (element e : a) {
        const std::size_t k = meshes.size();
        scene s;
        try {
            meshes.push_back(read_object_entry(e, limits, s, false));
        } catch (const error& x) {
            const std::string at = "objects[" + std::to_string(k) + "]";
            throw error(x.code(), x.field().empty() ? at : at + "." + x.field(), x.what());
        }
        scene_object o = scene_object::from(s);
        o.vertex_count = meshes.back().vertex_count;
        o.has_colors = meshes.back().has_colors;
        any_colors |= o.has_colors;
        total += o.vertex_count;
        if (total > limits.max_vertices) {
            throw error(error_code::too_large, "objects",
                        "the objects' " + std::to_string(total) + "+ vertices are over the limit of " +
                            std::to_string(limits.max_vertices) + " (counted over all objects together)");
        }
        j.objects.push_back(o);
    }
    j.mesh = mesh::allocate(job::place_objects(j.objects), any_colors);
    for (std::size_t k = 0; k < n; ++k) {
        const scene_object& o = j.objects[k];
        const std::size_t padded = mesh::padded(o.vertex_count);
        if (padded == 0) continue;
        std::memcpy(j.mesh.position_data() + 3 * o.first, meshes[k].position_data(), 3 * padded * sizeof(float));
        std::memcpy(j.mesh.normal_data() + 3 * o.first, meshes[k].normal_data(), 3 * padded * sizeof(float));
        if (!any_colors) continue;
        float* to = j.mesh.color_data() + 4 * o.first;
        if (o.has_colors)
            std::memcpy(to, meshes[k].color_data(), 4 * padded * sizeof(float));
        else
            std::fill_n(to, 4 * padded, 0.0f);
    }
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
    bool has_mesh = false, has_objects = false;
    std::string first_job_field, first_object_field;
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
        } else if (key == "objects") {
            if (r.op == op_kind::light) read_objects(v, limits, *j, binary_mesh);
            has_objects = true;
        } else if (!read_scene_field(key, v, j->scene, limits)) {
            unknown_field(field_path(key));
        } else if (is_object_field(key) && first_object_field.empty()) {
            first_object_field = std::string(key);
        }
        if (first_job_field.empty()) first_job_field = std::string(key);
    }
    if (r.op != op_kind::light) {
        if (!first_job_field.empty()) {
            fail(first_job_field, "op \"" + std::string(to_string(r.op)) + "\" takes no job fields");
        }
        return r;
    }
    if (has_objects) {
        if (has_mesh) fail("objects", "a job has either mesh or objects, never both");
        if (!first_object_field.empty()) {
            fail(first_object_field, "a field of each object in a scene: give it in the objects");
        }
    } else if (binary_mesh) {
        if (!binary_mesh->parts.empty()) {
            fail("objects", "the sections declare " + std::to_string(binary_mesh->parts.size()) +
                                " objects: a scene's envelope lists them in objects");
        }
        j->mesh = std::move(*binary_mesh);
    } else if (!has_mesh) {
        fail("mesh", "required for op \"light\" (or objects, for a scene)");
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

namespace {

void check_vertices(std::uint64_t n, const decode_limits& limits, const char* field) {
    if (n > limits.max_vertices) {
        throw error(error_code::too_large, field,
                    std::to_string(n) + " vertices is over the limit of " + std::to_string(limits.max_vertices) +
                        (std::string_view(field) == "objects" ? " (counted over all objects together)" : ""));
    }
}

// One mesh's sections (kinds 1 to 3, each at most once, in any order): its
// vertex count and whether it has colors; errors under `prefix`.
mesh::part check_mesh_sections(std::span<const binary::section> sections, const std::string& prefix,
                               const decode_limits& limits, const char* too_large_field) {
    std::uint64_t bytes[4] = {};
    bool seen[4] = {};
    for (const binary::section& s : sections) {
        const auto k = static_cast<std::uint32_t>(s.kind);
        if (k < 1 || k > 3) {
            fail("sections",
                 "section kind " + std::to_string(k) + " is not one of a request's (1 positions, 2 normals, 3 colors)");
        }
        const std::string name(binary::to_string(s.kind));
        if (seen[k]) fail(prefix + "mesh." + name, "given twice");
        if (s.format != binary::section_format::float32)
            fail(prefix + "mesh." + name, "a request's arrays are float32 (format 1)");
        seen[k] = true;
        bytes[k] = s.bytes;
    }
    if (!seen[1]) fail(prefix + "mesh.positions", "required (a float32 section, 12 bytes per vertex)");
    if (!seen[2]) fail(prefix + "mesh.normals", "required (a float32 section, 12 bytes per vertex)");
    if (bytes[1] % 12 != 0) fail(prefix + "mesh.positions", std::to_string(bytes[1]) + " bytes is not 12 per vertex");
    check_vertices(bytes[1] / 12, limits, too_large_field);
    mesh::part p;
    p.vertices = static_cast<std::size_t>(bytes[1] / 12);
    if (bytes[2] != bytes[1]) {
        fail(prefix + "mesh.normals",
             std::to_string(bytes[2]) + " bytes, but positions has " + std::to_string(bytes[1]));
    }
    if (seen[3]) {
        p.colors = true;
        if (bytes[3] != bytes[1] / 12 * 16) {
            fail(prefix + "mesh.colors", std::to_string(bytes[3]) + " bytes for " + std::to_string(bytes[1] / 12) +
                                             " vertices: expected " + std::to_string(bytes[1] / 12 * 16) +
                                             " (RGBA float32)");
        }
    }
    return p;
}

}  // namespace

binary_layout check_binary_request(const std::vector<binary::section>& sections, const decode_limits& limits) {
    binary_layout layout;
    std::size_t objects = 0;
    for (const binary::section& s : sections) objects += s.kind == binary::section_kind::positions;
    if (objects <= 1) {
        // One mesh: its sections in any order.
        // (A one-object scene's sections are the same.)
        const mesh::part p = check_mesh_sections(sections, "", limits, "mesh.positions");
        layout.vertices = p.vertices;
        layout.colors = p.colors;
        return layout;
    }
    // A scene: each object's sections from its positions on.
    if (sections.front().kind != binary::section_kind::positions) {
        fail("sections", "a scene's sections are each object's positions, normals and (optionally) colors, in order");
    }
    if (objects > limits.max_objects) {
        throw error(error_code::too_large, "objects",
                    std::to_string(objects) + " objects is over the limit of " + std::to_string(limits.max_objects));
    }
    std::uint64_t total = 0;
    for (std::size_t i = 0; i < sections.size();) {
        std::size_t end = i + 1;
        while (end < sections.size() && sections[end].kind != binary::section_kind::positions) ++end;
        const std::string prefix = "objects[" + std::to_string(layout.parts.size()) + "].";
        const mesh::part p = check_mesh_sections(std::span(sections).subspan(i, end - i), prefix, limits, "objects");
        total += p.vertices;
        check_vertices(total, limits, "objects");
        layout.parts.push_back(p);
        layout.colors |= p.colors;
        i = end;
    }
    layout.vertices = static_cast<std::size_t>(total);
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
