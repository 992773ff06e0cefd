// The client's decoder: JSON responses (a big answer's float32 colors read
// by json_bulk) and binary frames' envelopes into typed responses.
#include <cstdint>
#include <cstring>
#include <string>

#include "codec_json_read.hpp"
#include "fflight/job_codec.hpp"
#include "fflight/json_bulk.hpp"

namespace fflight {
namespace codec {
namespace {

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
        else if (key == "slices")
            s.slices = u;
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

void read_error(element v, response& r) {
    const object e = read_object(v, "error");
    element x;
    std::string_view code;
    if (!e["code"].get(x) && !x.get_string().get(code)) {
        for (error_code c : all_error_codes) {
            if (to_string(c) == code) r.code = c;
        }
    }
    std::string_view s;
    if (!e["field"].get(x) && !x.get_string().get(s)) r.field = std::string(s);
    if (!e["message"].get(x) && !x.get_string().get(s)) r.message = std::string(s);
    std::uint64_t u = 0;
    if (!e["retry_after_ms"].get(x) && !x.get_uint64().get(u)) r.retry_after_ms = u;
    if (!e["notice"].get(x) && !x.get_string().get(s)) r.notice = std::string(s);
}

health_status read_health(object o, element live) {
    health_status h;
    element v;
    h.live = read_bool(live, "live");
    if (!o["ready"].get(v)) h.ready = read_bool(v, "ready");
    if (!o["state"].get(v)) h.state = std::string(read_string(v, "state"));
    return h;
}

device_description read_device(element d) {
    device_description dd;
    element x;
    std::string_view s;
    std::uint64_t u;
    if (!d["name"].get(x) && !x.get_string().get(s)) dd.name = std::string(s);
    if (!d["path"].get(x) && !x.get_string().get(s)) dd.path = std::string(s);
    if (!d["compute_units"].get(x) && !x.get_uint64().get(u)) dd.compute_units = static_cast<unsigned>(u);
    if (!d["vector_width"].get(x) && !x.get_uint64().get(u)) dd.vector_width = static_cast<unsigned>(u);
    return dd;
}

server_info read_info(object o, element version) {
    server_info info;
    element v;
    info.version = std::string(read_string(version, "version"));
    if (!o["device"].get(v)) info.device = std::string(read_string(v, "device"));
    if (!o["devices"].get(v)) {
        for (element d : read_array(v, "devices")) info.devices.push_back(read_device(d));
    }
    if (!o["limits"].get(v)) {
        for (auto [key, x] : read_object(v, "limits")) {
            std::uint64_t u;
            if (!x.get_uint64().get(u)) info.limits.emplace_back(std::string(key), u);
        }
    }
    return info;
}

stats_snapshot read_counters(element counters) {
    stats_snapshot s;
    for (auto [key, x] : read_object(counters, "counters")) {
        double d;
        if (!x.get_double().get(d)) s.values.emplace_back(std::string(key), d);
    }
    return s;
}

// A scene's answer: its objects' colors one after another in r.colors,
// r.objects saying where each is.
void read_objects(element objects, color_format format, response& r) {
    static constexpr const char* names[] = {"front", "back", "front_secondary", "back_secondary"};
    std::vector<lit_colors> parts;
    std::size_t total = 0;
    for (element e : read_array(objects, "objects")) {
        const std::string at = "objects[" + std::to_string(parts.size()) + "].";
        const object o = read_object(e, at);
        lit_colors c;
        c.format = format;
        host_buffer* outs[] = {&c.front, &c.back, &c.front_secondary, &c.back_secondary};
        for (int k = 0; k < 4; ++k) {
            element v;
            if (!o[names[k]].get(v)) *outs[k] = read_color_array(v, at + names[k], format, c.vertex_count);
        }
        if (c.front.empty()) fail(at + "front", "required");
        r.objects.push_back({total, c.vertex_count});
        total += c.vertex_count;
        parts.push_back(std::move(c));
    }
    lit_colors all;
    all.format = format;
    all.vertex_count = total;
    const std::size_t bpv = lit_colors::bytes_per_vertex(format);
    host_buffer* outs[] = {&all.front, &all.back, &all.front_secondary, &all.back_secondary};
    auto part = [&](std::size_t i, int k) {
        const host_buffer* b[] = {&parts[i].front, &parts[i].back, &parts[i].front_secondary, &parts[i].back_secondary};
        return b[k];
    };
    for (int k = 0; k < 4; ++k) {
        if (k > 0 && (parts.empty() || part(0, k)->empty())) continue;
        *outs[k] = lit_colors::output_buffer(format, total);
        for (std::size_t i = 0; i < parts.size(); ++i) {
            const host_buffer* from = part(i, k);
            if (from->empty() || parts[i].vertex_count == 0) continue;
            std::memcpy(outs[k]->data() + r.objects[i].first * bpv, from->data(), parts[i].vertex_count * bpv);
        }
    }
    r.colors = std::move(all);
}

// A light answer's stats and colors (`binary_colors` when they came apart).
void read_light(object o, lit_colors* binary_colors, response& r) {
    element v;
    r.op = op_kind::light;
    color_format format = color_format::float32;
    if (!o["format"].get(v) && read_string(v, "format") == "unorm8") format = color_format::unorm8;
    if (!o["stats"].get(v)) r.stats = read_stats(v, r.vertices);
    if (binary_colors) {
        r.colors = std::move(*binary_colors);
        if (!o["objects"].get(v)) {
            // A scene's: each object's vertices, its colors back to back.
            std::size_t at = 0;
            for (element e : read_array(v, "objects")) {
                element n;
                std::uint64_t u = 0;
                // (A skimmed JSON answer's objects have their arrays, emptied, instead: 0.)
                if (!e["vertices"].get(n) && n.get_uint64().get(u)) fail("objects", "vertices: a count");
                r.objects.push_back({at, static_cast<std::size_t>(u)});
                at += static_cast<std::size_t>(u);
            }
            // (Colors not given, as a load tester's skipped sections: no counts to check.)
            if (!r.colors->front.empty() && at != r.colors->vertex_count) {
                fail("objects", "the objects' " + std::to_string(at) + " vertices are not the sections' " +
                                    std::to_string(r.colors->vertex_count));
            }
        }
        return;
    }
    if (!o["objects"].get(v)) return read_objects(v, format, r);
    lit_colors c;
    c.format = format;
    std::size_t n = 0;
    c.front = read_color_array(o["front"].value(), "front", format, n);
    c.vertex_count = n;
    if (!o["back"].get(v)) c.back = read_color_array(v, "back", format, n);
    if (!o["front_secondary"].get(v)) c.front_secondary = read_color_array(v, "front_secondary", format, n);
    if (!o["back_secondary"].get(v)) c.back_secondary = read_color_array(v, "back_secondary", format, n);
    r.colors = std::move(c);
}

// The op of an answer is told by its members: "live" (health), "version"
// (info), "counters" (stats), else a light job's.
response read_response(element root, lit_colors* binary_colors) {
    response r;
    const object o = read_object(root, "");
    element v;
    if (!o["id"].get(v)) r.id = simdjson::minify(v);
    if (!o["ok"].get(v)) r.ok = read_bool(v, "ok");
    if (!r.ok) {
        if (!o["error"].get(v)) read_error(v, r);
    } else if (!o["live"].get(v)) {
        r.op = op_kind::health;
        r.body = read_health(o, v);
    } else if (!o["version"].get(v)) {
        r.op = op_kind::info;
        r.body = read_info(o, v);
    } else if (!o["counters"].get(v)) {
        r.op = op_kind::stats;
        r.body = read_counters(v);
    } else {
        read_light(o, binary_colors, r);
    }
    return r;
}

}  // namespace
}  // namespace codec

using namespace codec;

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
