// The server's encoder: typed responses into JSON lines (a big answer's
// colors written straight into pooled memory) and binary frames.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include <nlohmann/json.hpp>

#include "codec_json_write.hpp"
#include "fflight/job_codec.hpp"

namespace fflight {
namespace codec {
namespace {

// Vertices [first, first + count) of output `b`, as `,"name":[…]`.
void append_colors(std::string& out, std::string_view name, const host_buffer& b, const lit_colors& c,
                   std::size_t first, std::size_t count) {
    out += ",\"";
    out += name;
    out += "\":";
    if (c.format == color_format::unorm8)
        append_json_bytes(out, b.as<unsigned char>() + 4 * first, 4 * count);
    else
        append_json_floats(out, b.as<float>() + 4 * first, 4 * count);
}

void append_all_colors(std::string& out, const lit_colors& c, std::size_t first, std::size_t count) {
    append_colors(out, "front", c.front, c, first, count);
    if (!c.back.empty()) append_colors(out, "back", c.back, c, first, count);
    if (!c.front_secondary.empty()) append_colors(out, "front_secondary", c.front_secondary, c, first, count);
    if (!c.back_secondary.empty()) append_colors(out, "back_secondary", c.back_secondary, c, first, count);
}

// A scene's colors: `,"objects":[{"front":[…],…},…]`, each object's own.
void append_objects(std::string& out, const response& r) {
    out += ",\"objects\":[";
    for (std::size_t k = 0; k < r.objects.size(); ++k) {
        std::string one;
        append_all_colors(one, *r.colors, r.objects[k].first, r.objects[k].count);
        if (k) out += ',';
        out += '{';
        out.append(one, 1);  // without its leading ','
        out += '}';
    }
    out += ']';
}

nlohmann::json stats_json(const response& r) {
    return {{"vertices", r.vertices},           {"device", r.stats.device},         {"queue_us", r.stats.queue_us},
            {"compute_us", r.stats.compute_us}, {"batch_size", r.stats.batch_size}, {"slices", r.stats.slices}};
}

// A counter (a whole number) as an integer, "jobs":4 rather than 4.0; a
// gauge's fraction as it is.
nlohmann::json counter_json(double value) {
    if (value == std::trunc(value) && std::abs(value) < 0x1p63) return static_cast<std::int64_t>(value);
    return value;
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
        for (const auto& [name, value] : s->values) values[name] = counter_json(value);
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
        if (r.retry_after_ms != 0) e["retry_after_ms"] = r.retry_after_ms;
        if (!r.notice.empty()) e["notice"] = r.notice;
        out += ",\"error\":" + e.dump();
    } else if (r.op == op_kind::light) {
        if (r.colors && r.colors->format == color_format::unorm8) out += ",\"format\":\"unorm8\"";
        if (with_colors && r.colors) {
            const lit_colors& c = *r.colors;
            out.reserve(out.size() + 4 * c.vertex_count * 12 * (1 + !c.back.empty()) + 256);
            if (r.objects.empty())
                append_all_colors(out, c, 0, c.vertex_count);
            else
                append_objects(out, r);
        }
        if (!with_colors && !r.objects.empty()) {
            // A binary answer's objects: their colors back to back in each section.
            out += ",\"objects\":[";
            for (std::size_t k = 0; k < r.objects.size(); ++k) {
                out += (k ? ",{\"vertices\":" : "{\"vertices\":") + std::to_string(r.objects[k].count) + "}";
            }
            out += ']';
        }
        out += ",\"stats\":" + stats_json(r).dump();
    } else {
        const std::string body = body_json(r).dump();
        if (body.size() > 2) out += "," + body.substr(1, body.size() - 2);
    }
    out += '}';
    return out;
}

}  // namespace
}  // namespace codec

using namespace codec;

std::string encode_json_response(const response& r) {
    std::string out = envelope(r, true);
    out += '\n';
    return out;
}

json_text encode_json_response_pooled(const response& r) {
    json_text t;
    // A scene's text is built as a string (its objects' arrays each small).
    if (!(r.ok && r.op == op_kind::light && r.colors) || !r.objects.empty()) {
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
        const std::size_t bpv = lit_colors::bytes_per_vertex(c.format);
        std::size_t scene_bytes = 0;
        for (const auto& o : r.objects) scene_bytes += o.count * bpv;
        for (const auto& [kind, buffer] : parts) {
            if (buffer->empty() && kind != binary::section_kind::front) continue;
            if (r.objects.empty()) {
                table.push_back({kind, format, bytes});
                m.sections.push_back(bytes_of(*buffer, bytes));
                continue;
            }
            // A scene: one section an output, its objects' colors back to back.
            table.push_back({kind, format, scene_bytes});
            for (const auto& o : r.objects) {
                if (o.count)
                    m.sections.push_back(std::span<const std::byte>(buffer->data() + o.first * bpv, o.count * bpv));
            }
        }
    }
    m.head = binary::encode_head(table, envelope(r, false));
    return m;
}

}  // namespace fflight
