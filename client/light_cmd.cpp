// fflight light: a mesh file (or the demo mesh) and a scene in, the lit mesh
// out as PLY with per-vertex colors, and optionally a picture.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>

#include "command_line.hpp"
#include "commands.hpp"
#include "connection.hpp"
#include "default_scene.hpp"
#include "demo_mesh.hpp"
#include "fflight/error.hpp"
#include "fflight/job_codec.hpp"
#include "file_io.hpp"
#include "job_builder.hpp"
#include "mesh_io.hpp"
#include "picture.hpp"
#include "ply.hpp"
#include "progress.hpp"
#include "scene_file.hpp"
#include "server_limits.hpp"
#include "spread.hpp"
#include "tls_client.hpp"

namespace fflight::client {

namespace {

constexpr std::size_t binary_above_vertices = 10000;

// A scene file; its errors name the file and the field, or the line and column of a JSON syntax
// error ("scene.json:3:14: invalid JSON: ...").
scene read_scene(const std::string& path) {
    const std::string text = read_whole_file(path);
    try {
        return decode_scene(text);
    } catch (const fflight::error& e) {
        if (e.code() == error_code::parse_error) {
            if (const auto at = json_syntax_error(text))
                throw std::runtime_error(path + ":" + line_column(text, *at) + ": " + e.what());
        }
        throw std::runtime_error(path + ": " + (e.field().empty() ? "" : e.field() + ": ") + e.what());
    }
}

double ms_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

// One color of a lit_colors buffer, as a float in [0,1].
float component(const lit_colors& c, const host_buffer& b, std::size_t i) {
    return c.format == color_format::unorm8 ? b.as<unsigned char>()[i] / 255.0f : b.as<float>()[i];
}

// 4 floats per vertex in [0,1] from the chosen face's colors and the chosen array (--colors):
// "sum" is what GL shows, the primary color plus the secondary one (separate specular color only;
// GL's color sum adds RGB, clamps each channel to [0,1] and keeps the primary's alpha);
// "primary" the primary color alone; "secondary" the secondary color (black without separate
// specular color) with alpha 1, its own alpha being 0.
std::vector<float> colors_of(const lit_colors& c, bool back, const std::string& which) {
    const bool two_sided = back && !c.back.empty();
    const host_buffer& primary = two_sided ? c.back : c.front;
    const host_buffer& secondary = two_sided ? c.back_secondary : c.front_secondary;
    const bool with_primary = which != "secondary";
    const bool with_secondary = which != "primary" && !secondary.empty();
    std::vector<float> rgba(4 * c.vertex_count);
    for (std::size_t i = 0; i < rgba.size(); ++i) {
        const bool alpha = i % 4 == 3;
        float v = with_primary ? component(c, primary, i) : (alpha ? 1.0f : 0.0f);
        if (with_secondary && !alpha) v += component(c, secondary, i);
        rgba[i] = std::clamp(v, 0.0f, 1.0f);
    }
    return rgba;
}

// Sends the job in its encoding, with a progress bar when `bar_shown`, unless its message is over
// the server's limit (`what` names the job); the bytes sent.
std::size_t send_job(connection& c, const job& j, bool binary, const std::string& token,
                     std::chrono::milliseconds timeout, bool bar_shown, const server_limits& limits,
                     const std::string& what) {
    const auto fits = [&](std::size_t bytes) {
        limits.check_message_bytes(
            bytes, what + " as a " + (binary ? "binary" : "JSON") + " request of " + std::to_string(bytes) + " bytes");
    };
    if (binary) {
        const binary_message m = encode_binary_request("1", j, token);
        fits(m.size());
        progress_bar bar("sending", bar_shown);
        c.send(m, timeout, [&](std::size_t done, std::size_t total) { bar.update(done, total); });
        return m.size();
    }
    const std::string m = encode_json_request("1", j, token);
    fits(m.size());
    progress_bar bar("sending", bar_shown);
    c.send(m, timeout, [&](std::size_t done, std::size_t total) { bar.update(done, total); });
    return m.size();
}

// Whether -o names a directory (it ends with '/' or is one): one PLY per object goes there.
bool names_directory(const std::string& path) {
    return !path.empty() && (path.back() == '/' || std::filesystem::is_directory(path));
}

// "003-Name.ply": the object's place and its name with only file-safe characters.
std::string object_file_name(std::size_t k, std::size_t count, const std::string& name) {
    std::string digits = std::to_string(k);
    const std::size_t width = std::to_string(count > 0 ? count - 1 : 0).size();
    digits.insert(0, width > digits.size() ? width - digits.size() : 0, '0');
    std::string safe;
    for (const char c : name) safe += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ? c : '_';
    return digits + (safe.empty() ? "" : "-" + safe) + ".ply";
}

// The scene job of objects [begin, end) of `fs` under `s`'s lights, light model and output, each
// object's modelview the view (`s.modelview`) times its world transform.
job scene_job(const file_scene& fs, std::size_t begin, std::size_t end, const scene& s) {
    std::vector<job> singles;
    singles.reserve(end - begin);
    for (std::size_t k = begin; k < end; ++k) {
        const file_object& o = fs.objects[k];
        scene single = object_state(o, s.modelview).scene_of(s);
        singles.push_back(make_job(o.mesh, single));
    }
    std::vector<const job*> parts;
    for (const job& single : singles) parts.push_back(&single);
    return make_scene(s, parts);
}

struct scene_run {
    std::vector<float> rgba;  // 4 floats a vertex, the objects one after another
    std::size_t jobs = 0, sent = 0, received = 0;
    std::string device;
    double compute_ms = 0.0;
};

// Lights `fs` on `c` as scene jobs that fit the server's limits (its objects, vertices and message
// bytes per job), one after another; false when the server refused one (said on stderr).
bool light_scene(connection& c, const file_scene& fs, const scene& s, const server_limits& limits, bool binary,
                 const std::string& token, std::chrono::milliseconds timeout, const std::string& name, bool back,
                 const std::string& which, const std::string& server, scene_run& run) {
    const std::uint64_t max_objects = limits.max_objects ? limits.max_objects->value : decode_limits{}.max_objects;
    std::uint64_t max_vertices = limits.max_vertices ? limits.max_vertices->value : ~std::uint64_t{0};
    if (limits.max_message_bytes) {
        // As a chunk's cap: the request's bytes per vertex, with room for the envelope and the
        // objects' fields.
        const std::uint64_t per_vertex = request_floor_bytes(1, binary) + 16;
        const std::uint64_t room =
            limits.max_message_bytes->value > 65536 ? limits.max_message_bytes->value - 65536 : 0;
        max_vertices = std::min<std::uint64_t>(max_vertices, std::max<std::uint64_t>(1, room / per_vertex));
    }
    std::size_t begin = 0;
    while (begin < fs.objects.size()) {
        std::size_t end = begin;
        std::uint64_t vertices = 0;
        while (end < fs.objects.size() && end - begin < max_objects &&
               (end == begin || vertices + fs.objects[end].mesh.vertex_count() <= max_vertices)) {
            vertices += fs.objects[end].mesh.vertex_count();
            ++end;
        }
        const std::string what = name + "'s object " + std::to_string(begin) + " (" + fs.objects[begin].name + ", " +
                                 std::to_string(fs.objects[begin].mesh.vertex_count()) + " vertices)";
        if (end == begin + 1) limits.check_vertices(vertices, what);
        const job j = scene_job(fs, begin, end, s);
        run.sent += send_job(c, j, binary, token, timeout, false, limits, name);
        raw_message raw = c.receive_raw(timeout);
        run.received += raw.bytes;
        const response r = raw.encoding == wire_encoding::json
                               ? decode_json_response(raw.text)
                               : decode_binary_response(raw.text, std::move(raw.colors));
        if (!r.ok) {
            std::cerr << "fflight light: " << server << " refused the job of objects " << begin << " to " << end - 1
                      << ": " << to_string(r.code) << ": " << (r.field.empty() ? "" : r.field + ": ") << r.message
                      << "\n";
            return false;
        }
        if (!r.colors || r.objects.size() != end - begin)
            throw std::runtime_error(server + " answered a scene of " + std::to_string(end - begin) + " objects with " +
                                     std::to_string(r.objects.size()));
        const std::vector<float> all = colors_of(*r.colors, back, which);
        for (std::size_t k = 0; k < r.objects.size(); ++k) {
            const response::object_span& span = r.objects[k];
            if (span.count != fs.objects[begin + k].mesh.vertex_count() || 4 * (span.first + span.count) > all.size())
                throw std::runtime_error(server + " answered object " + std::to_string(begin + k) + " with " +
                                         std::to_string(span.count) + " vertices");
            run.rgba.insert(run.rgba.end(), all.begin() + 4 * span.first, all.begin() + 4 * (span.first + span.count));
        }
        run.device = r.stats.device;
        run.compute_ms += static_cast<double>(r.stats.compute_us) / 1000.0;
        ++run.jobs;
        begin = end;
    }
    return true;
}

}  // namespace

int light_command(int argc, char** argv) {
    command_line cl(
        "light", "[MESH] [--scene SCENE.json] [--server HOST:PORT] -o OUT.ply [--png OUT.png]",
        {{"--scene", "SCENE.json",
          "a job of JOB-FORMAT.md without the mesh: material, lights, ... It replaces the default scene "
          "whole, its modelview included (the identity when absent: the eye at the mesh file's origin), so "
          "the default framing (the mesh scaled to radius 1, turned, 4 units in front of the eye) applies "
          "only without --scene. The picture is taken from the scene's eye either way",
          ""},
         {"--server", "HOST:PORT[,HOST:PORT...]",
          "the fflightd (or balancer) to send the job to; with several, the mesh is cut into chunks lit on all "
          "of them at once and put back in order (the same colors as on one server)",
          "127.0.0.1:7878"},
         {"--chunk-vertices", "N",
          "vertices per chunk: with several servers, the job is cut into chunks of N (0: 262144), fewer where "
          "a server's limits require; with one, N > 0 cuts a mesh over N vertices (or over the server's "
          "limits) into chunks too",
          "0"},
         {"--connections", "N", "when spreading: connections per server, each with one chunk in flight", "2"},
         {"-o", "OUT.ply|DIR/", "the lit mesh, PLY with per-vertex colors; DIR/: one PLY per object of a scene file",
          "lit.ply"},
         {"--png", "OUT.png", "also a picture of the lit mesh", ""},
         {"--encoding", "auto|json|binary", "auto: binary above 10k vertices", "auto"},
         {"--face", "front|back", "the face whose colors are written (back: two-sided scenes only)", "front"},
         {"--colors", "sum|primary|secondary",
          "the colors written: sum is what GL shows (primary + secondary, clamped, for "
          "separate_specular_color scenes; the primary alone otherwise), primary or secondary "
          "one array alone (secondary with alpha 1)",
          "sum"},
         {"--crease-angle", "DEG",
          "for a mesh file without normals: a face adds to a vertex's normal only if its normal is "
          "within DEG degrees of the vertex's own face's (sharper edges stay hard); 180: smooth everywhere",
          "180"},
         {"--timeout", "DURATION", "for the whole exchange", "300"},
         token_file_option()},
        1);
    cl.set_notes(
        "Before the job is built, light asks the server's info for its limits: a mesh with more vertices\n"
        "than its max_vertices, a scene with more lights than its max_lights, or a request over its\n"
        "max_message_bytes exits 1 with the server's numbers. A server that does not answer info (a token\n"
        "required, an older server) is not checked, with a note.\n"
        "A spread job is cut into chunks of consecutive vertices, each sent as a job of its own (binary\n"
        "unless --encoding json) over --connections connections per server. When a connection breaks or a\n"
        "server answers unavailable, its chunk goes back to the queue for any server and that server is\n"
        "reconnected with a growing pause (through a balancer, to another replica); one that keeps failing\n"
        "for 10 s, or answers internal, is dropped. The summary says what each server did and resent;\n"
        "busy answers are retried.\n"
        "A glTF/GLB or OBJ file of several meshes is sent as a scene of objects, one per mesh of each node,\n"
        "each with the view times its node's world transform and its material (glTF: baseColorFactor as\n"
        "diffuse and ambient, emissiveFactor as emission, vertex colors through color_material; OBJ .mtl:\n"
        "Ka Kd Ks Ns Ke), in as many scene jobs as the server's limits require; -o DIR/ writes one PLY per\n"
        "object. A file of one mesh, or any file with several servers or --chunk-vertices, is one mesh.\n"
        "Exit status: 0 when the files were written; 1 when a file cannot be read or written, the server\n"
        "cannot be reached or refused the job; 2 for a usage error.\n");
    cl.add_options(tls_option_specs());
    if (!cl.parse(argc, argv, 2)) return 0;
    apply_tls_options(cl);
    const std::string encoding = cl.get("--encoding");
    if (encoding != "auto" && encoding != "json" && encoding != "binary") {
        throw usage_error("light: --encoding: '" + encoding + "' is not auto, json or binary");
    }
    const std::string face = cl.get("--face");
    if (face != "front" && face != "back") throw usage_error("light: --face: '" + face + "' is not front or back");
    const std::string which = cl.get("--colors");
    if (which != "sum" && which != "primary" && which != "secondary") {
        throw usage_error("light: --colors: '" + which + "' is not sum, primary or secondary");
    }
    const double crease = cl.number("--crease-angle");
    if (!(crease >= 0.0 && crease <= 180.0)) {
        throw usage_error("light: --crease-angle: '" + cl.get("--crease-angle") + "' is not in [0, 180] degrees");
    }
    const auto timeout = cl.timeout("--timeout");
    const std::vector<server_address> servers = server_address::parse_list(cl.get("--server"));
    const double chunk_option = cl.number("--chunk-vertices");
    if (!(chunk_option >= 0 && chunk_option == static_cast<double>(static_cast<std::size_t>(chunk_option)))) {
        throw usage_error("light: --chunk-vertices: '" + cl.get("--chunk-vertices") + "' is not a whole number >= 0");
    }
    const double connections = cl.number("--connections");
    if (!(connections >= 1 && connections <= 64 && connections == static_cast<double>(static_cast<int>(connections)))) {
        throw usage_error("light: --connections: '" + cl.get("--connections") + "' is not a whole number in [1, 64]");
    }
    const bool tty = progress_bar::stderr_is_terminal();
    const std::string token = read_token(cl);

    const auto t0 = std::chrono::steady_clock::now();
    // A file of several meshes is a scene: its objects, each with its transform and material.
    if (!cl.positional().empty()) {
        const std::string& path = cl.positional()[0];
        const file_scene fs = load_scene_file(path, crease);
        if (fs.objects.size() > 1 && (servers.size() > 1 || chunk_option > 0)) {
            std::cerr
                << "fflight light: " << path << " has " << fs.objects.size()
                << " meshes, lit as one (its nodes' transforms applied, the scene's material): a scene of objects "
                   "is lit on one server, without --chunk-vertices\n";
        } else if (fs.objects.size() > 1) {
            const triangle_mesh merged = merged_world_mesh(fs);
            const scene s = cl.has("--scene") ? read_scene(cl.get("--scene")) : default_scene(merged);
            const double load_ms = ms_since(t0);
            connection c = connection::open(servers[0], std::chrono::seconds(10));
            server_limits limits;
            std::string note;
            if (const auto info = ask_info(c, token, timeout, note))
                limits.merge(*info, servers[0].to_string());
            else
                std::cerr << "fflight light: limits of " << servers[0].to_string() << " not checked: " << note << "\n";
            limits.check_lights(s.lights.size(),
                                (cl.has("--scene") ? cl.get("--scene") : std::string("the default scene")) + " (" +
                                    std::to_string(s.lights.size()) + " lights)");
            const std::size_t vertex_count = fs.vertex_count();
            const bool binary = encoding == "binary" || (encoding == "auto" && vertex_count > binary_above_vertices);
            const auto t1 = std::chrono::steady_clock::now();
            scene_run run;
            if (!light_scene(c, fs, s, limits, binary, token, timeout, path, face == "back", which,
                             servers[0].to_string(), run))
                return 1;
            const double light_ms = ms_since(t1);
            const std::string out = cl.get("-o");
            if (names_directory(out)) {
                std::filesystem::create_directories(out);
                std::size_t at = 0;
                for (std::size_t k = 0; k < fs.objects.size(); ++k) {
                    const file_object& o = fs.objects[k];
                    write_ply((std::filesystem::path(out) / object_file_name(k, fs.objects.size(), o.name)).string(),
                              world_mesh(o), run.rgba.data() + 4 * at);
                    at += o.mesh.vertex_count();
                }
            } else {
                write_ply(out, merged, run.rgba.data());
            }
            if (cl.has("--png")) write_png(cl.get("--png"), merged, run.rgba.data(), s.modelview);
            std::printf("lit %zu vertices of %s in %zu objects (%zu scene job(s)) with %zu lights on %s (%s)\n",
                        vertex_count, path.c_str(), fs.objects.size(), run.jobs, s.lights.size(), run.device.c_str(),
                        servers[0].to_string().c_str());
            std::printf("  load %.1f ms, light %.1f ms (%s, sent %s, received %s), server compute %.2f ms\n", load_ms,
                        light_ms, binary ? "binary" : "json", human_bytes(static_cast<double>(run.sent)).c_str(),
                        human_bytes(static_cast<double>(run.received)).c_str(), run.compute_ms);
            std::printf("  wrote %s%s%s%s\n", out.c_str(),
                        names_directory(out) ? (" (" + std::to_string(fs.objects.size()) + " PLY files)").c_str() : "",
                        cl.has("--png") ? " and " : "", cl.has("--png") ? cl.get("--png").c_str() : "");
            return 0;
        }
    }
    const std::string mesh_name = cl.positional().empty() ? "the demo mesh" : cl.positional()[0];
    const triangle_mesh geometry = cl.positional().empty() ? demo_mesh() : load_mesh(cl.positional()[0], crease);
    const scene s = cl.has("--scene") ? read_scene(cl.get("--scene")) : default_scene(geometry);
    const double load_ms = ms_since(t0);

    // The servers' limits, before the job is built: a scene they would refuse is refused here with
    // their numbers; a mesh over one server's limits is spread in chunks that fit.
    connection c;
    server_limits limits;
    if (servers.size() == 1) {
        c = connection::open(servers[0], std::chrono::seconds(10));
        std::string note;
        if (const auto info = ask_info(c, token, timeout, note))
            limits.merge(*info, servers[0].to_string());
        else
            std::cerr << "fflight light: limits of " << servers[0].to_string() << " not checked: " << note << "\n";
    } else {
        limits = ask_limits(servers, token, timeout, "light");
    }
    const std::size_t vertex_count = geometry.vertex_count();
    const std::string mesh_what = mesh_name + " (" + std::to_string(vertex_count) + " vertices)";
    limits.check_lights(s.lights.size(), (cl.has("--scene") ? cl.get("--scene") : std::string("the default scene")) +
                                             " (" + std::to_string(s.lights.size()) + " lights)");
    const job j = make_job(geometry, s);
    // The largest chunk the servers take: their max_vertices, and their message limit at the
    // request's bytes per vertex (with room for the envelope).
    const bool spread_binary = encoding != "json";
    std::size_t chunk_cap = std::numeric_limits<std::size_t>::max();
    if (limits.max_vertices) chunk_cap = std::min<std::uint64_t>(chunk_cap, limits.max_vertices->value);
    if (limits.max_message_bytes) {
        const std::uint64_t per_vertex = request_floor_bytes(1, spread_binary) + (j.mesh.has_colors ? 16 : 0);
        const std::uint64_t room =
            limits.max_message_bytes->value > 65536 ? limits.max_message_bytes->value - 65536 : 0;
        chunk_cap = std::min<std::uint64_t>(chunk_cap, std::max<std::uint64_t>(1, room / per_vertex));
    }
    // Spread over several servers; on one, only when asked (--chunk-vertices): a mesh over its limits
    // is otherwise refused with the numbers, below.
    const bool chunked =
        servers.size() > 1 ||
        (chunk_option > 0 && (static_cast<double>(vertex_count) > chunk_option || vertex_count > chunk_cap));
    if (chunked) {
        spread_options o;
        o.servers = servers;
        o.chunk_vertices = std::min<std::size_t>(chunk_option > 0 ? static_cast<std::size_t>(chunk_option) : 262144,
                                                 std::max<std::size_t>(1, chunk_cap));
        o.connections_per_server = static_cast<std::size_t>(connections);
        o.binary = spread_binary;
        o.token = token;
        o.timeout = timeout;
        c.close();  // the spread opens its own connections
        spread_report report;
        const auto t1 = std::chrono::steady_clock::now();
        lit_colors colors;
        {
            progress_bar bar("lighting", tty);
            colors =
                light_spread(j, o, report, [&](const spread_progress& p) { bar.update(p.vertices_done, p.vertices); });
        }
        const double light_ms = ms_since(t1);
        const std::vector<float> rgba = colors_of(colors, face == "back", which);
        write_ply(cl.get("-o"), geometry, rgba.data());
        if (cl.has("--png")) write_png(cl.get("--png"), geometry, rgba.data(), s.modelview);
        std::printf("lit %zu vertices of %s with %zu lights on %zu server(s) in %zu chunk(s) of up to %zu vertices\n",
                    j.mesh.vertex_count, mesh_name.c_str(), s.lights.size(), servers.size(), report.chunks,
                    report.chunk_vertices);
        std::printf("  load %.1f ms, light %.1f ms (%s, %zu connection(s) per server)\n", load_ms, light_ms,
                    spread_binary ? "binary" : "json", o.connections_per_server);
        for (const spread_server_report& r : report.servers) {
            std::printf("  %s: %zu chunk(s), %zu vertices%s", r.server.c_str(), r.chunks, r.vertices,
                        r.busy ? (", " + std::to_string(r.busy) + " busy answer(s) retried").c_str() : "");
            if (r.failures)
                std::printf("; %s after %zu failure(s) (last: %s), %zu chunk(s) it held sent again",
                            r.failed ? "DROPPED" : "recovered", r.failures, r.failure.c_str(), r.resent);
            std::printf("\n");
        }
        std::printf("  wrote %s%s%s\n", cl.get("-o").c_str(), cl.has("--png") ? " and " : "",
                    cl.has("--png") ? cl.get("--png").c_str() : "");
        return 0;
    }
    const server_address server = servers[0];
    try {
        limits.check_vertices(vertex_count, mesh_what);
    } catch (const std::runtime_error& e) {
        throw std::runtime_error(std::string(e.what()) + "; --chunk-vertices N lights it as jobs of N vertices");
    }
    const bool binary = encoding == "binary" || (encoding == "auto" && vertex_count > binary_above_vertices);
    limits.check_message_bytes(request_floor_bytes(vertex_count, binary),
                               mesh_what + " as a " + (binary ? "binary" : "JSON") + " request of at least " +
                                   std::to_string(request_floor_bytes(vertex_count, binary)) + " bytes");

    const auto t1 = std::chrono::steady_clock::now();
    const std::size_t sent =
        send_job(c, j, binary, token, timeout, tty && j.mesh.vertex_count > binary_above_vertices, limits, mesh_what);
    const double send_ms = ms_since(t1);
    const auto t2 = std::chrono::steady_clock::now();
    raw_message raw;
    {
        progress_bar bar("receiving", tty && j.mesh.vertex_count > binary_above_vertices);
        raw = c.receive_raw(timeout, [&](std::size_t done, std::size_t total) { bar.update(done, total); });
    }
    const double receive_ms = ms_since(t2);
    const std::size_t received = raw.bytes;
    const response r = raw.encoding == wire_encoding::json ? decode_json_response(raw.text)
                                                           : decode_binary_response(raw.text, std::move(raw.colors));
    if (!r.ok) {
        // As bench and verify print the server's errors: "code: field: message".
        std::cerr << "fflight light: " << server.to_string() << " refused the job: " << to_string(r.code) << ": "
                  << (r.field.empty() ? "" : r.field + ": ") << r.message << "\n";
        return 1;
    }
    const std::vector<float> rgba = colors_of(*r.colors, face == "back", which);
    write_ply(cl.get("-o"), geometry, rgba.data());
    if (cl.has("--png")) write_png(cl.get("--png"), geometry, rgba.data(), s.modelview);

    std::printf("lit %zu vertices of %s with %zu lights on %s (%s)\n", j.mesh.vertex_count, mesh_name.c_str(),
                s.lights.size(), r.stats.device.c_str(), server.to_string().c_str());
    std::printf(
        "  load %.1f ms, send %.1f ms (%s %s), server: queue %.2f ms, compute %.2f ms, receive "
        "%.1f ms (%s)\n",
        load_ms, send_ms, binary ? "binary" : "json", human_bytes(static_cast<double>(sent)).c_str(),
        static_cast<double>(r.stats.queue_us) / 1000.0, static_cast<double>(r.stats.compute_us) / 1000.0, receive_ms,
        human_bytes(static_cast<double>(received)).c_str());
    std::printf("  wrote %s%s%s\n", cl.get("-o").c_str(), cl.has("--png") ? " and " : "",
                cl.has("--png") ? cl.get("--png").c_str() : "");
    return 0;
}

}  // namespace fflight::client
